"""``hpts fmt``: one layout for every ``.hpts`` file, comments kept.

The formatter works on the lines and tokens of the text (not on the model, which
has no comments), and changes only layout:

* block indentation becomes 4 spaces per level (the levels the parser reads
  from the indentation, ``hpts.lalr.HptsIndenter``);
* inside a line, one space between tokens, none inside ``( )`` / ``[ ]``, before
  ``, ; :`` and ``)``, around ``.`` and ``..`` (``for 2s..6s``), after a unary
  ``-``, around a keyword argument's ``=`` (``follow(body, speed=1.2)``), inside
  ``{ }`` (``{who: "bob"}``), and before the ``(`` of a call, of ``in(State)``
  or of a machine's parameters;
* a trailing comment keeps its column when the code still ends before it, else
  sits two spaces after the code; a comment line takes the indentation of the
  code it stands above;
* trailing spaces go; at most one blank line inside a machine, two between
  top-level items; no blank lines at the start or the end; one final newline;
* a statement written over several lines (open brackets, ``\\`` at the end of a
  line) keeps its line breaks; its lines move with its first line.

:func:`format_source` checks its own work: the formatted text must parse to the
same model as the original (every field but the positions), else it raises
:class:`FormatError` (and nothing is written).  A file with syntax errors is not
formatted (its diagnostics are returned).  Formatting twice changes nothing.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from pathlib import Path

from hpts.diagnostics import Diagnostic, format_all
from hpts.errors import HptsInternalError

INDENT = "    "
KEYWORDS = {
    "import", "machine", "resources", "priority", "input", "output", "var", "stop",
    "suspend", "state", "initial", "final", "adaptation", "uninterruptible", "uses",
    "for", "every", "on", "enter", "exit", "during", "region", "timeout", "when",
    "after", "prefer", "do", "emit", "to", "start", "resume", "if", "else", "or",
    "and", "not", "in", "events", "internal", "shallow", "deep", "keep",
}
ATOMS = {"true", "false", "none"}
_TOKEN = re.compile(
    r"(?P<ws>[ \t\f]+)"
    r"|(?P<comment>#[^\n]*)"
    r"|(?P<str>\"(?:[^\"\\\n]|\\.)*\")"
    r"|(?P<num>\d+(?:\.\d+)?(?:ms|min|s)(?![A-Za-z_0-9])|\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)"
    r"|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
    r"|(?P<op>->|\.\.|==|!=|<=|>=|[-+*/%<>=()\[\]{},;:.])"
    r"|(?P<cont>\\[ \t]*$)"
    r"|(?P<other>.)"
)


class FormatError(HptsInternalError):
    """The formatter would have changed the meaning (a bug: please report it)."""


@dataclasses.dataclass
class _Tok:
    kind: str  # str num name op comment cont other
    text: str


def _tokens(line: str) -> list[_Tok]:
    out = []
    for m in _TOKEN.finditer(line):
        kind = m.lastgroup
        if kind != "ws":
            out.append(_Tok(kind, m.group(kind)))
    return out


def _is_name(toks: list[_Tok], i: int) -> bool:
    """Token i is a name (a keyword after '.' or 'emit' is a plain name)."""
    t = toks[i]
    if t.kind != "name":
        return False
    if t.text not in KEYWORDS:
        return True
    return i > 0 and toks[i - 1].text in (".", "emit", "on")


def _operand_end(toks: list[_Tok], i: int) -> bool:
    """Token i ends an operand (so a following '-' is binary, '(' is a call...)."""
    t = toks[i]
    if t.kind in ("str", "num"):
        return True
    if t.text in (")", "]"):
        return True
    if t.kind == "name":
        return _is_name(toks, i) or t.text in ATOMS
    return False


def _space(toks: list[_Tok], i: int, kwarg_eq: set[int]) -> str:
    """The space written before token i (i > 0)."""
    a, b = toks[i - 1], toks[i]
    if b.kind == "comment":
        return "  "
    if b.text in (")", "]", "}", ",", ";", ":"):
        return ""
    if a.text in ("(", "[", "{", "."):
        return ""
    if b.text == ".":
        return ""
    if b.text == ".." or a.text == "..":
        if b.text == ".." and a.kind == "name" and not _is_name(toks, i - 1):
            return " "  # `for ..10s`
        return ""
    if i in kwarg_eq or (i - 1) in kwarg_eq:
        return ""
    if a.text in ("-", "+") and (i < 2 or not _operand_end(toks, i - 2)):
        return ""  # unary sign
    if b.text in ("(", "["):
        if b.text == "(" and a.text == "in" and (i < 2 or not _operand_end(toks, i - 2)):
            return ""  # the predicate in(State), not the operator `x in (..)`
        return "" if _operand_end(toks, i - 1) else " "
    return " "


def _kwarg_equals(toks: list[_Tok]) -> set[int]:
    """Indices of the '=' of keyword arguments: inside the parentheses of a call
    (not of a machine's parameter list), right after a name."""
    out: set[int] = set()
    stack: list[str] = []
    for i, t in enumerate(toks):
        if t.text in ("(", "[", "{"):
            call = t.text == "(" and i > 0 and _operand_end(toks, i - 1)
            params = i > 1 and toks[i - 2].text == "machine"
            stack.append("call" if call and not params else "other")
        elif t.text in (")", "]", "}"):
            if stack:
                stack.pop()
        elif t.text == "=" and stack and stack[-1] == "call" and i > 0 and _is_name(toks, i - 1):
            out.add(i)
    return out


def _format_line(code: str, old_comment_col: int | None, new_indent: int,
                 old_indent: int) -> str:
    toks = _tokens(code)
    comment = None
    if toks and toks[-1].kind == "comment":
        comment = toks.pop().text
    kw = _kwarg_equals(toks)
    text = ""
    for i, t in enumerate(toks):
        text += (_space(toks, i, kw) if i else "") + t.text
    text = INDENT * new_indent + text
    if comment is not None:
        if not toks:
            return INDENT * new_indent + comment
        col = (old_comment_col or 0) + (len(INDENT) * new_indent - old_indent)
        text = text + " " * max(2, col - len(text))
        text += comment
    return text


def _comment_col(line: str) -> int | None:
    """Column (0-based) of a trailing comment of ``line``, outside strings."""
    for m in _TOKEN.finditer(line):
        if m.lastgroup == "comment":
            return m.start()
    return None


def _depth_change(line: str) -> int:
    d = 0
    for t in _tokens(line):
        if t.text in ("(", "[", "{"):
            d += 1
        elif t.text in (")", "]", "}"):
            d -= 1
    return d


def layout(text: str) -> str:
    """The formatted text (no check of the meaning; see :func:`format_source`)."""
    lines = text.replace("\r\n", "\n").split("\n")
    # group physical lines into logical lines: (first index, last index)
    groups: list[tuple[int, int]] = []
    i = 0
    while i < len(lines):
        j, depth = i, _depth_change(lines[i])
        while j + 1 < len(lines) and (depth > 0 or lines[j].rstrip().endswith("\\")
                                      and _tokens(lines[j]) and
                                      _tokens(lines[j])[-1].kind == "cont"):
            j += 1
            depth += _depth_change(lines[j])
        groups.append((i, j))
        i = j + 1
    # indentation levels of the code lines
    kinds = []  # "blank" | "comment" | "code"
    for a, _b in groups:
        s = lines[a].strip()
        kinds.append("blank" if not s else "comment" if s.startswith("#") else "code")
    levels: list[int | None] = [None] * len(groups)
    stack = [0]
    for g, (a, _b) in enumerate(groups):
        if kinds[g] != "code":
            continue
        col = len(lines[a]) - len(lines[a].lstrip())
        if col > stack[-1]:
            stack.append(col)
        else:
            while len(stack) > 1 and col < stack[-1]:
                stack.pop()
        levels[g] = len(stack) - 1
    # comment lines: the level of the code below (or above, when indented deeper)
    code_idx = [g for g in range(len(groups)) if kinds[g] == "code"]
    for g in range(len(groups)):
        if kinds[g] != "comment":
            continue
        nxt = next((k for k in code_idx if k > g), None)
        prv = next((k for k in reversed(code_idx) if k < g), None)
        col = len(lines[groups[g][0]]) - len(lines[groups[g][0]].lstrip())
        nlev = levels[nxt] if nxt is not None else 0
        ncol = (len(lines[groups[nxt][0]]) - len(lines[groups[nxt][0]].lstrip())
                if nxt is not None else 0)
        plev = levels[prv] if prv is not None else 0
        levels[g] = nlev if col <= ncol else max(plev, nlev)
    out: list[str] = []
    blank_run = 0
    for g, (a, b) in enumerate(groups):
        if kinds[g] == "blank":
            blank_run += 1
            continue
        lev = levels[g] or 0
        if out and blank_run:
            out.extend([""] * min(blank_run, 2 if lev == 0 else 1))
        blank_run = 0
        first = lines[a]
        old_indent = len(first) - len(first.lstrip())
        if a == b:
            out.append(_format_line(first.strip(), _comment_col(first), lev, old_indent).rstrip())
        else:
            delta = len(INDENT) * lev - old_indent
            out.append(INDENT * lev + first.strip())
            for k in range(a + 1, b + 1):
                ln = lines[k].rstrip()
                ind = len(ln) - len(ln.lstrip())
                out.append((" " * max(0, ind + delta) + ln.lstrip()) if ln.strip() else "")
    return "\n".join(out) + "\n" if out else ""


def _shape(obj: object) -> object:
    """A model object as nested tuples, without positions."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return (type(obj).__name__,) + tuple(
            (f.name, _shape(getattr(obj, f.name)))
            for f in dataclasses.fields(obj) if f.name != "loc"
        )
    if isinstance(obj, dict):
        return tuple((k, _shape(v)) for k, v in obj.items())
    if isinstance(obj, list | tuple):
        return tuple(_shape(v) for v in obj)
    if isinstance(obj, float) and obj != obj:
        return "nan"
    return obj


def meaning(text: str, filename: str = "<text>") -> tuple[object, list[Diagnostic]]:
    """What ``text`` says (imports and machines, without positions), and its syntax
    diagnostics."""
    from hpts.parser import parse_source

    pf = parse_source(text, filename)
    return (tuple(i for i, _ in pf.imports), _shape(pf.machines)), pf.diagnostics


def format_source(text: str, filename: str = "<text>") -> tuple[str | None, list[Diagnostic]]:
    """(formatted text, []) -- or (None, errors) when ``text`` has syntax errors.
    Raises :class:`FormatError` if the layout would change what the text means."""
    before, diags = meaning(text, filename)
    errors = [d for d in diags if d.is_error]
    if errors:
        return None, errors
    new = layout(text)
    after, diags2 = meaning(new, filename)
    if after != before or any(d.is_error for d in diags2):
        raise FormatError(f"{filename}: formatting would change the meaning of the file; "
                          "left unchanged (please report this)")
    return new, []


# --------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------


def add_parser(sub) -> None:
    """``hpts fmt FILE... [--check]`` (wired by :mod:`hpts.cli`)."""
    p = sub.add_parser("fmt", help="format behaviour files in place (comments kept)")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="files to format in place; '-' formats standard input to standard "
                   "output (for editors)")
    p.add_argument("--check", action="store_true",
                   help="change nothing; exit 1 if a file is not formatted")
    p.set_defaults(func=run)


def run(ns) -> int:
    if ns.files == ["-"]:
        text = sys.stdin.read()
        new, errors = format_source(text, "<stdin>")
        if new is None:
            print(format_all(errors, {"<stdin>": text}), file=sys.stderr)
            sys.stdout.write(text)
            return 1
        if ns.check:
            return 0 if new == text else 1
        sys.stdout.write(new)
        return 0
    missing = [f for f in ns.files if not Path(f).is_file()]
    if missing:
        return _usage(f"no such file: {', '.join(missing)}")
    status, changed = 0, 0
    for f in ns.files:
        try:
            text = Path(f).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            return _usage(f"cannot read {f}: {getattr(e, 'strerror', None) or e}")
        # a FormatError is a bug of ours: it reaches the command line's handler of
        # internal errors (exit 70, contract 3) and nothing is written
        new, errors = format_source(text, f)
        if new is None:
            print(format_all(errors, {f: text}), file=sys.stderr)
            print(f"{f}: not formatted ({len(errors)} syntax error"
                  f"{'s' if len(errors) != 1 else ''})", file=sys.stderr)
            status = 1
            continue
        if new == text:
            continue
        changed += 1
        if ns.check:
            print(f"would reformat {f}")
            status = 1
        else:
            try:
                Path(f).write_text(new, encoding="utf-8")
            except OSError as e:
                return _usage(f"cannot write {f}: {e.strerror or e}")
            print(f"reformatted {f}")
    n = len(ns.files)
    verb = "would be reformatted" if ns.check else "reformatted"
    print(f"{changed} file{'s' if changed != 1 else ''} {verb}, {n - changed} unchanged",
          file=sys.stderr)
    return status


def _usage(message: str) -> int:
    """A command-line mistake: one line on stderr, exit status 2 (contract 3)."""
    import sys

    print(f"hpts: error: {message}", file=sys.stderr)
    return 2
