"""Diagnostics: what the front end says about a behaviour file.

A :class:`Diagnostic` is one finding (an error or a warning) at a :class:`Loc`.
Its text form is the one compilers have taught every programmer to read::

    room.hpts:12:9: expected a state name or 'resume' after '->'
            ->
              ^

that is ``file:line:col: message``, then the source line, then a caret under
the column (tabs in the line are kept in the caret's padding so the caret
lines up in any terminal).  Warnings read ``file:line:col: warning: message``.

:class:`CompileError` carries every diagnostic of a compilation (the compiler
collects them all before raising) and prints them, sorted by place.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from hpts.errors import HptsError
from hpts.model import Loc

ERROR = "error"
WARNING = "warning"


@dataclass(frozen=True)
class Diagnostic:
    """One finding of the front end: where, what, how bad."""

    loc: Loc
    message: str
    severity: str = ERROR  # ERROR | WARNING

    @property
    def is_error(self) -> bool:
        return self.severity == ERROR

    @property
    def file(self) -> str:
        return self.loc.file

    @property
    def line(self) -> int:
        return self.loc.line

    @property
    def col(self) -> int:
        """1-based column; 0 for a diagnostic about a whole line (story files)."""
        return self.loc.col

    def headline(self) -> str:
        """``file:line:col: message`` (``warning:`` before the message of a warning);
        ``file:line: message`` when the column is 0 (a whole line)."""
        tag = "" if self.is_error else "warning: "
        where = str(self.loc) if self.loc.col else f"{self.loc.file}:{self.loc.line}"
        return f"{where}: {tag}{self.message}"

    def __str__(self) -> str:
        return self.headline()

    def format(self, sources: Mapping[str, str] | None = None) -> str:
        """The headline, then the source line and a caret when the text is known."""
        text = (sources or {}).get(self.loc.file)
        if text is None:
            return self.headline()
        lines = _lines(text)
        if not lines or self.loc.line < 1:
            return self.headline()
        if self.loc.line > len(lines):  # past the end: the caret after the last line
            line = lines[-1]
            col = len(line) + 1
        else:
            line = lines[self.loc.line - 1]
            col = max(1, min(self.loc.col, len(line) + 1))
        pad = "".join("\t" if ch == "\t" else " " for ch in line[: col - 1])
        return f"{self.headline()}\n    {line}\n    {pad}^"


_LINES_CACHE: dict[int, tuple[str, list[str]]] = {}


def _lines(text: str) -> list[str]:
    """``text.splitlines()``, computed once per source text (a file with thousands
    of diagnostics must not split itself once per diagnostic)."""
    hit = _LINES_CACHE.get(id(text))
    if hit is not None and hit[0] is text:
        return hit[1]
    lines = text.splitlines()
    if len(_LINES_CACHE) > 16:
        _LINES_CACHE.clear()
    _LINES_CACHE[id(text)] = (text, lines)
    return lines


def sort_key(d: Diagnostic) -> tuple:
    return (d.loc.file, d.loc.line, d.loc.col, d.severity != ERROR, d.message)


MAX_REPORTED = 100  # diagnostics printed in full; the rest are counted


def format_all(diagnostics: Iterable[Diagnostic], sources: Mapping[str, str] | None = None) -> str:
    """The diagnostics, sorted by file and position, one block each: the first
    :data:`MAX_REPORTED` in full, then one line counting the others."""
    ordered = sorted(diagnostics, key=sort_key)
    text = "\n".join(d.format(sources) for d in ordered[:MAX_REPORTED])
    if len(ordered) > MAX_REPORTED:
        rest = ordered[MAX_REPORTED:]
        n_err = sum(d.is_error for d in rest)
        text += (f"\n... and {len(rest)} more ({n_err} error{'s' if n_err != 1 else ''}, "
                 f"{len(rest) - n_err} warning{'s' if len(rest) - n_err != 1 else ''}) "
                 "not shown")
    return text


class CompileError(HptsError):
    """A behaviour program that cannot be compiled: ``.diagnostics`` lists every
    error (and the warnings found on the way); ``str()`` is the full report."""

    def __init__(
        self, diagnostics: list[Diagnostic], sources: Mapping[str, str] | None = None
    ) -> None:
        self.diagnostics = sorted(diagnostics, key=sort_key)
        self.sources = dict(sources or {})
        super().__init__(format_all(self.diagnostics, self.sources))

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.is_error]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if not d.is_error]

    def messages(self) -> list[str]:
        """The headlines (``file:line:col: message``), sorted."""
        return [d.headline() for d in self.diagnostics]
