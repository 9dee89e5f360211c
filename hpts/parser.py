"""Parser: ``.hpts`` text -> :mod:`hpts.model` objects, one file at a time.

The grammar is ``grammar.lark`` (read it as the syntax reference).  A file is
read in two ways that give the same result:

* :mod:`hpts.fastparse`, a hand-written scanner and recursive-descent parser
  of the same grammar (about 15 times faster than Lark, and no Lark import),
  reads every file it accepts;
* :mod:`hpts.lalr`, the Lark LALR parser, reads any file the fast parser
  refuses (at its first doubt); every syntax error's message, and the
  recovery reporting several per file, comes from there.

Both call :class:`Builder`, one method per grammar rule, which builds the
plain dataclasses of :mod:`hpts.model`, a :class:`~hpts.model.Loc` on every
node; durations (``2s``, ``500ms``, ``1.5min``) become seconds; shape errors
that the grammar accepts on purpose (``a + b = 1``, a clause given twice)
become diagnostics, so one file reports all of them.

:func:`parse_source` is the entry point; it never raises for bad text: it
returns a :class:`ParsedFile` whose ``diagnostics`` say what is wrong.
Name resolution and every other check belong to :mod:`hpts.compiler`.

Besides the model's fields, a few nodes carry private positions for the
compiler's messages (never part of the contract): ``State._uses_locs`` and
``State._adapt_locs`` (where each resource name was written),
``Transition._target_loc`` (the target's name) and ``Expr._depth``.
"""

from __future__ import annotations

import gc
import re
from collections.abc import Iterator
from contextlib import contextmanager

from hpts import fastparse
from hpts.budget import MAX_FILE, MAX_LINE, MAX_STATES, MAX_TOKENS
from hpts.builder import MAX_NESTING, Builder, ParsedFile, collect
from hpts.diagnostics import Diagnostic
from hpts.model import Loc

_STATE_LINE = re.compile(r"^[ ]*(?:(?:initial|final|adaptation|uninterruptible)\b[^\n]*?)?"
                         r"\bstate[ ]+[A-Za-z_]", re.M)


# a token as the lexer sees it, near enough to count them (a comment counts as one)
_TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"?|#[^\n]*|[A-Za-z_][A-Za-z0-9_]*|[0-9][0-9.eE_]*'
                    r'|->|[<>=!]=|\S')


# the last text counted and its counts: the compiler's program budget and the
# parser's file budget count the same text (the same object) one after the other
_COUNTED: list = [None, None, None]  # text, tokens, states


def count_tokens(text: str) -> int:
    """How many tokens ``text`` holds, counted by one regular-expression scan
    (a tenth of the parser's time): a file is refused from this count before it is
    parsed (the parser's time is proportional to it)."""
    c = _COUNTED
    if c[0] is text and c[1] is not None:
        return c[1]
    n = _TOKEN.subn("", text)[1]
    if c[0] is not text:
        c[2] = None
    c[0], c[1] = text, n
    return n


def count_states(text: str) -> int:
    """How many ``state`` lines ``text`` holds (a cheap scan before parsing)."""
    c = _COUNTED
    if c[0] is text and c[2] is not None:
        return c[2]
    n = len(_STATE_LINE.findall(text))
    if c[0] is not text:
        c[1] = None
    c[0], c[2] = text, n
    return n


def _token_budget(text: str, filename: str) -> list[Diagnostic]:
    """A file of more than :data:`MAX_TOKENS` tokens, refused at the first token
    past the limit before the parser spends its time on them."""
    n_tokens = count_tokens(text)
    if n_tokens <= MAX_TOKENS:
        return []
    where = next(m for k, m in enumerate(_TOKEN.finditer(text)) if k == MAX_TOKENS)
    line = text.count("\n", 0, where.start()) + 1
    col = where.start() - (text.rfind("\n", 0, where.start()) + 1) + 1
    return [Diagnostic(Loc(filename, line, col), f"too many tokens: {n_tokens} words, numbers "
                       f"and operators, at most {MAX_TOKENS} per file (the resource budget)")]


def _check_text(text: str, filename: str) -> list[Diagnostic]:
    """Problems that are clearer found before lexing: tabs in indentation,
    brackets nested too deep."""
    out: list[Diagnostic] = []
    if len(text) > MAX_FILE:
        return [Diagnostic(Loc(filename, 1, 1), f"file too large: {len(text)} characters, at "
                           f"most {MAX_FILE} (the resource budget)")]
    n_states = count_states(text)
    if n_states > MAX_STATES:
        return [Diagnostic(Loc(filename, 1, 1), f"too many states: {n_states}, at most "
                           f"{MAX_STATES} per file (the resource budget)")]
    lines = text.split("\n")
    if "\t" in text or max(map(len, lines)) > MAX_LINE:
        for n, line in enumerate(lines, start=1):
            if len(line) > MAX_LINE:
                out.append(Diagnostic(Loc(filename, n, MAX_LINE + 1), f"line too long: "
                                      f"{len(line)} characters, at most {MAX_LINE} (the "
                                      "resource budget)"))
                continue
            stripped = line.lstrip(" \t")
            lead = line[: len(line) - len(stripped)]
            if "\t" in lead and stripped and not stripped.startswith("#"):
                out.append(
                    Diagnostic(
                        Loc(filename, n, lead.index("\t") + 1),
                        "tab in indentation: indent with spaces (4 per level)",
                    )
                )
    if text.count("(") + text.count("[") > MAX_NESTING:
        depth = 0
        for m in _BRACKET_SCAN.finditer(text):  # strings and comments skipped whole
            ch = m.group()
            if ch in "([":
                depth += 1
                if depth > MAX_NESTING:
                    pos = m.start()
                    line = text.count("\n", 0, pos) + 1
                    out.append(
                        Diagnostic(
                            Loc(filename, line, pos - text.rfind("\n", 0, pos)),
                            f"brackets nested too deeply (more than {MAX_NESTING} levels)",
                        )
                    )
                    break
            elif ch in ")]":
                depth = max(0, depth - 1)
    return out or _token_budget(text, filename)


# a string runs to its closing quote or the end of its line; a comment to the end of its line
_BRACKET_SCAN = re.compile(r'"[^"\n]*"?|#[^\n]*|[()\[\]]')


_IMPORT_LINE = re.compile(r'^import[ \t]+"((?:[^"\\\n]|\\.)*)"', re.M)


@contextmanager
def gc_paused() -> Iterator[None]:
    """Python's cyclic garbage collector paused (then restored as it was):
    reading a file allocates tens of thousands of objects and frees none, and
    the collector would scan them again and again (13 % of a large file's
    compile time).  They are long-lived (the program), so on the way out they
    join the oldest generation at once (:func:`promote_young`) instead of being
    scanned as young objects by the first collection after (8 % more)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            promote_young()
            gc.enable()


def promote_young() -> None:
    """Move every object the collector tracks into its oldest generation and
    reset the young generation's count: ``gc.freeze()`` then ``gc.unfreeze()``
    (two list splices, whatever the number of objects).  Nothing is freed or
    kept alive by it; cyclic garbage among those objects waits for the next full
    collection.  Skipped when the process has frozen objects of its own (which
    ``unfreeze`` would release)."""
    if not gc.get_freeze_count():
        gc.freeze()
        gc.unfreeze()


def parse_source(text: str, filename: str) -> ParsedFile:
    """Parse one file's text; syntax errors and shape errors are returned as
    diagnostics (several syntax errors: see :func:`hpts.lalr._more_syntax_errors`).
    When the file does not parse, its ``import "..."`` lines are still found
    (so errors in the imported files are reported too)."""
    with gc_paused():
        result = _parse(text, filename)
    if any(d.is_error for d in result.diagnostics) and not result.machines:
        result.imports = [
            (m.group(1), Loc(filename, text.count("\n", 0, m.start()) + 1, 8))
            for m in _IMPORT_LINE.finditer(text)
        ]
    return result


def _parse(text: str, filename: str) -> ParsedFile:
    result = ParsedFile(filename)
    if text.startswith("\ufeff"):  # a byte-order mark some editors write
        text = text[1:]
    pre = _check_text(text, filename)
    if pre:
        result.diagnostics.extend(pre)
        return result
    if not text.endswith("\n"):
        text += "\n"
    builder = Builder(filename)
    try:
        items = fastparse.parse(text, builder)
    except (fastparse.Refused, RecursionError):  # not for the fast parser: Lark decides
        from hpts import lalr  # Lark is imported only for files the fast parser refuses

        lalr.parse_with_lark(text, filename, result)
        return result
    collect(result, items, builder)
    return result
