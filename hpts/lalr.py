"""The Lark LALR parser of ``grammar.lark``: the reference parser of the language.

:mod:`hpts.parser` reads a file with its own hand-written scanner and
recursive-descent parser (:mod:`hpts.fastparse`, fast on the files people
write); whenever that parser meets anything it does not accept, the file is
read again here, and every syntax error's message comes from here:

* :class:`HptsIndenter`, the post-lexer turning indentation into ``_INDENT`` /
  ``_DEDENT`` tokens (tabs are refused before lexing; a dedent to a column no
  enclosing block uses is reported where it happens);
* :class:`OneScanLexer` and :func:`get_lark`, the parser with its tables cached
  on disk;
* the translation of Lark's syntax errors into sentences (``expected a state
  name or 'resume' after '->'``), never raw token names, and the recovery that
  reports several syntax errors per file;
* :func:`parse_with_lark`, the tree built into :mod:`hpts.model` objects by the
  same :class:`hpts.builder.Builder` the fast parser calls.

Importing this module imports Lark (~0.1 s); :mod:`hpts.parser` does it only
for a file its fast parser refuses.
"""

from __future__ import annotations

import re
from collections import deque
from functools import lru_cache
from pathlib import Path
from typing import cast

from lark import Lark, Token
from lark.exceptions import (
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
    VisitError,
)
from lark.indenter import Indenter
from lark.lexer import BasicLexer, Lexer
from lark.visitors import Transformer_NonRecursive

from hpts import builder as _p
from hpts.builder import _NAME_RE, GRAMMAR_PATH, Builder, ParsedFile
from hpts.diagnostics import Diagnostic
from hpts.model import Loc

_p.TOKEN_TYPES.add(Token)  # the builder accepts Lark's tokens as its own

class _IndentProblem(Exception):
    def __init__(self, line: int, col: int, message: str) -> None:
        super().__init__(message)
        self.line, self.col, self.message = line, col, message


class HptsIndenter(Indenter):
    """Python-style indentation: a deeper line opens a block, a shallower one
    closes blocks down to a column some enclosing block uses."""

    NL_type = "_NL"
    OPEN_PAREN_types = ["LPAR", "LSQB", "LBRACE"]
    CLOSE_PAREN_types = ["RPAR", "RSQB", "RBRACE"]
    INDENT_type = "_INDENT"
    DEDENT_type = "_DEDENT"
    tab_len = 8

    def __init__(self) -> None:
        super().__init__()
        self.history: deque[Token] = deque(maxlen=6)

    def handle_NL(self, token: Token):  # noqa: N802 (Lark's name)
        if self.paren_level > 0:
            return
        yield token
        indent_str = token.rsplit("\n", 1)[1]
        indent = len(indent_str)
        line, col = token.end_line, indent + 1
        if indent > self.indent_level[-1]:
            self.indent_level.append(indent)
            yield Token.new_borrow_pos(self.INDENT_type, indent_str, token)
            return
        open_levels = list(self.indent_level)
        while indent < self.indent_level[-1]:
            self.indent_level.pop()
            yield Token.new_borrow_pos(self.DEDENT_type, indent_str, token)
        if indent != self.indent_level[-1]:
            levels = _join([str(n) for n in sorted(set(open_levels))])
            raise _IndentProblem(
                line,
                col,
                f"this line is indented by {indent} spaces, which matches no enclosing "
                f"block (expected {levels})",
            )

    def _process(self, stream):
        first = True
        last = None
        for token in stream:
            if first and token.type != self.NL_type and token.column > 1:
                raise _IndentProblem(token.line, token.column, "unexpected indentation")
            first = False
            last = token
            if token.type == self.NL_type:
                for t in self.handle_NL(token):
                    self.history.append(t)
                    yield t
            else:
                self.history.append(token)
                yield token
            if token.type in self.OPEN_PAREN_types:
                self.paren_level += 1
                self.open_brackets.append(token)
            elif token.type in self.CLOSE_PAREN_types:
                self.paren_level = max(0, self.paren_level - 1)
                if self.open_brackets:
                    self.open_brackets.pop()
        if self.open_brackets:
            b = self.open_brackets[-1]
            raise _IndentProblem(b.line, b.column, f"this '{b}' is never closed")
        while len(self.indent_level) > 1:
            self.indent_level.pop()
            if last is not None:
                yield Token.new_borrow_pos(self.DEDENT_type, "", last)
            else:  # pragma: no cover - an indented block needs at least one token
                yield Token(self.DEDENT_type, "", 0, 1, 1, 1, 1, 0)

    def process(self, stream):
        self.history.clear()
        self.open_brackets: list[Token] = []
        return super().process(stream)


def _cache_file() -> str | None:
    """Where Lark keeps the analysed LALR tables between runs: a per-user cache
    folder (``$XDG_CACHE_HOME/hpts`` or ``~/.cache/hpts``), the file named after
    the grammar's and Lark's versions (a changed grammar never reads stale
    tables).  None (no cache) when no such folder can be made."""
    import hashlib
    import os

    import lark

    seed = GRAMMAR_PATH.read_bytes() + lark.__version__.encode() + b"one-scan-1"
    key = hashlib.sha256(seed).hexdigest()[:16]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(base) / "hpts"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK):
            return None
    except OSError:
        return None
    return str(folder / f"grammar-{key}.lark-cache")



class OneScanLexer(Lexer):
    """Lark's contextual lexer with ONE scanner: every token is matched by a
    single regular expression over all terminals (compiled once per process,
    where the contextual lexer compiles one per parser state, ~0.15 s of every
    start-up), then a keyword the parser cannot take where it stands is read as
    a plain ``NAME`` when a name fits (``child.priority``, ``emit stop``) -- the
    one thing the contextual lexer did for this grammar."""

    __future_interface__ = 2

    def __init__(self, conf) -> None:
        self.scanner = BasicLexer(conf)

    def lex(self, lexer_state, parser_state):
        scanner = self.scanner
        states = parser_state.parse_conf.parse_table.states
        try:
            while True:
                tok = scanner.next_token(lexer_state, parser_state)
                accepts = states[parser_state.position]
                if tok.type not in accepts and "NAME" in accepts and _NAME_RE.match(tok):
                    tok.type = "NAME"
                yield tok
        except EOFError:
            pass


@lru_cache(maxsize=1)
def get_lark() -> Lark:
    """The LALR parser, built once per process; its tables are cached on disk
    (:func:`_cache_file`), so a new process loads them instead of analysing the
    grammar again (``hpts check`` of a small file starts in well under 0.2 s)."""
    options = dict(
        parser="lalr",
        lexer=OneScanLexer,
        postlex=HptsIndenter(),
        propagate_positions=True,
        maybe_placeholders=True,
    )
    text = GRAMMAR_PATH.read_text(encoding="utf-8")
    cache = _cache_file()
    if cache is not None:
        try:
            return Lark(text, cache=cache, **options)
        except Exception:  # a damaged or unwritable cache: analyse the grammar instead
            pass
    return Lark(text, **options)


# --------------------------------------------------------------------------
# Syntax errors in words
# --------------------------------------------------------------------------

_EXPR_START = {
    "NAME",
    "NUMBER",
    "DURATION",
    "STRING",
    "TRUE",
    "FALSE",
    "NONE",
    "LPAR",
    "LSQB",
    "LBRACE",
    "IN",
    "ADD_OP",
    "NOT",
}
_OPERATORS = {"ADD_OP", "MUL_OP", "COMP_OP", "AND", "OR", "IN", "NOT", "_IF", "LSQB", "DOT"}
_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "DURATION": "a duration",
    "STRING": "a string",
    "_NL": "end of line",
    "_INDENT": "an indented block",
    "_DEDENT": "end of block",
    "$END": "end of file",
}
# what a name is, judging by the token before it
_NAME_AFTER = {
    "ARROW": "a state name or 'resume'",
    "_STATE": "a state name",
    "_MACHINE": "a machine name",
    "_REGION": "a region name",
    "_START": "a machine name",
    "_EMIT": "an event name",
    "_ON": "an event name",
    "_USES": "a resource name",
    "_RESOURCES": "a resource name",
    "_FOR": "a resource name",
    "INPUT": "a variable name",
    "OUTPUT": "a variable name",
    "VAR": "a variable name",
    "DOT": "a field name",
    "COLON": "a type (number, string, bool, list, any)",
}


def _token_text(tok: Token) -> str:
    if tok.type in ("_NL", "_INDENT", "_DEDENT", "$END"):
        return _WORDS[tok.type]
    if tok.type == "STRING":
        return "a string"
    return f"'{tok}'"


def _literal_of(name: str) -> str | None:
    for t in get_lark().terminals:
        if t.name == name and t.pattern.type == "str":
            return t.pattern.value
    return None


_STATE_START = {"_STATE", "_INITIAL", "_FINAL", "_ADAPTATION", "_UNINTERRUPTIBLE"}
_STATE_ITEMS = {"ARROW", "_ON", "_DURING", "_REGION"}
_MACHINE_ITEMS = {"_RESOURCES", "_PRIORITY", "INPUT", "OUTPUT", "VAR", "_EVENTS"}
_ACTION_START = {"_EMIT", "_START", "STOP", "SUSPEND", "RESUME"}


def _expected_words(expected: set[str], prev: Token | None) -> list[str]:
    exp = set(expected) - {"_DEDENT", "COMMENT"}
    words: list[str] = []
    if {"_MACHINE", "_IMPORT"} <= exp:  # the top level of a file
        return ["'machine', 'import' or 'events' at the start of a line"]
    if _STATE_ITEMS <= exp:  # the body of a state
        words.append(
            "a transition ('-> ...'), 'on enter:', 'during:', 'on exit:', a sub-state or a region"
        )
        exp -= _STATE_ITEMS | _STATE_START | {"_NL"}
    if _MACHINE_ITEMS <= exp:  # the body of a machine
        words.append("'resources', 'events', 'priority', 'input', 'output', 'var' or a state")
        exp -= _MACHINE_ITEMS | _STATE_START
    if len(exp & _EXPR_START) >= 4:
        words.append("an expression")
        exp -= _EXPR_START
    if len(exp & _OPERATORS) >= 3:
        words.append("an operator")
        exp -= _OPERATORS
    if "NAME" in exp:
        kind = _NAME_AFTER.get(prev.type, "a name") if prev is not None else "a name"
        if kind == "a state name or 'resume'":
            exp.discard("RESUME")
            exp.discard("INTERNAL")
        if kind.startswith("a type"):
            kind = "a type (number, string, bool, list, any)" if prev is not None else kind
        words.append(kind)
        exp.discard("NAME")
    for name in sorted(exp):
        if name in _WORDS:
            words.append(_WORDS[name])
            continue
        lit = _literal_of(name)
        words.append(f"'{lit}'" if lit is not None else name.strip("_").lower())
    return words


def _join(words: list[str]) -> str:
    if len(words) > 6:
        words = words[:6] + ["..."]
    if len(words) <= 1:
        return "".join(words)
    return ", ".join(words[:-1]) + " or " + words[-1]


def _describe_token_error(e: UnexpectedToken, prev: Token | None) -> tuple[int, int, str]:
    tok = e.token
    line = tok.line or 1
    col = tok.column or 1
    if tok.type in ("_INDENT", "_DEDENT") and tok.end_line:
        line, col = tok.end_line, tok.end_column
    try:
        expected = set(e.interactive_parser.accepts())
    except Exception:  # pragma: no cover - accepts() replays the parser; be safe
        expected = set(e.expected or ())
    if tok.type == "$END" and prev is not None:
        line = prev.end_line or prev.line or 1
        col = prev.end_column or prev.column or 1
    if tok.type == "_INDENT":
        return line, col, "unexpected indentation"
    after = ""
    if prev is not None and prev.type not in ("_NL", "_INDENT", "_DEDENT"):
        after = f" after '{prev}'"
    if "_INDENT" in expected and len(expected) == 1:
        if prev is not None and prev.type == "COLON":
            return (
                line,
                col,
                ("expected actions after ':' (on the same line, or in an indented block below)"),
            )
        return line, col, f"expected an indented block{after}"
    if tok.type == "NAME" and prev is not None and prev.type == "NAME":
        return (
            line,
            col,
            (
                f"unexpected '{tok}'{after}: two names in a row (a missing operator, comma or "
                "keyword?)"
            ),
        )
    if tok.type == "EQUAL" and "EQUAL" not in expected and "NAME" not in expected:
        return line, col, "unexpected '=': to compare two values write '=='"
    if tok.type == "COLON" and "COLON" not in expected:
        return (
            line,
            col,
            ("unexpected ':': a block is opened by indenting the lines below, no ':' needed"),
        )
    if tok.type == "_IF" and "_WHEN" in expected:
        return line, col, "unexpected 'if': a transition's guard is written 'when'"
    if tok.type == "_REGION" and "_REGION" not in expected:
        return line, col, "a 'region' belongs inside a composite state: indent it under the state"
    if tok.type == "ARROW" and "ARROW" not in expected and _MACHINE_ITEMS <= expected:
        return line, col, "a transition belongs to a state: indent it under the state"
    if (tok.type in _ACTION_START or tok.type == "NAME") and _STATE_ITEMS <= expected:
        return (
            line,
            col,
            (
                f"unexpected {_token_text(tok)}: actions go after 'on enter:', 'during:', "
                "'on exit:' or a transition's 'do'"
            ),
        )
    if tok.type in _STATE_START | _STATE_ITEMS | {"_MACHINE"} and {"_MACHINE", "_IMPORT"} <= (
        expected
    ):
        return (
            line,
            col,
            (
                f"unexpected {_token_text(tok)}: only 'machine' and 'import' start a line at the "
                "top level (states are indented under their machine)"
            ),
        )
    if tok.type == "COMP_OP" and "COMP_OP" not in expected:
        return (
            line,
            col,
            (f"unexpected '{tok}': comparisons cannot be chained (write 'a < b and b < c')"),
        )
    words = _expected_words(expected, prev)
    found = _token_text(tok)
    if not words:
        return line, col, f"unexpected {found}"
    hint = " (a duration range is written 'for 2s..6s')" if "_DOTDOT" in expected else ""
    return line, col, f"expected {_join(words)}{after}, found {found}{hint}"


_CHAR_HINTS = {
    "'": 'strings are written between double quotes ("...")',
    "{": "blocks are written by indentation, not braces",
    "}": "blocks are written by indentation, not braces",
    "&": "write 'and' instead of '&&'",
    "|": "write 'or' instead of '||'",
    "!": "write 'not' (or '!=' for 'is different from')",
    "\t": "tabs are not allowed: indent with spaces",
}


def _describe_char_error(e: UnexpectedCharacters, text: str) -> tuple[int, int, str]:
    pos = e.pos_in_stream
    ch = text[pos] if 0 <= pos < len(text) else ""
    line, col = e.line, e.column
    if ch == '"':
        return line, col, "unterminated string (a string ends with '\"' on the same line)"
    if ch.isdigit():
        m = re.match(r"\d+(\.\d+)?([A-Za-z_]\w*)", text[pos:])
        if m:
            return (
                line,
                col,
                (
                    f"'{m.group(0)}' is not a number nor a duration "
                    "(durations are written 2s, 500ms, 1.5min)"
                ),
            )
        return line, col, "malformed number"
    if ch in _CHAR_HINTS:
        return line, col, f"unexpected character {ch!r}: {_CHAR_HINTS[ch]}"
    return line, col, f"unexpected character {ch!r}"



# a line starting with one of these is not the continuation of an expression
_STRUCTURE_WORDS = (
    r"(->|(machine|state|initial|final|adaptation|uninterruptible|region|on|during|input|"
    r"output|var|resources|priority|import)\b)"
)



def _syntax(text: str, filename: str):
    """Parse ``text``: ``(tree, None)``, or ``(None, the first syntax error)``."""
    lark = get_lark()
    indenter = cast(HptsIndenter, lark.options.postlex)
    try:
        tree = lark.parse(text)
    except _IndentProblem as p:
        return None, Diagnostic(Loc(filename, p.line, p.col), p.message)
    except UnexpectedToken as e:
        hist = [t for t in indenter.history if t is not e.token]
        layout = ("_NL", "_INDENT", "_DEDENT")
        prev = hist[-1] if hist else None
        if prev is not None and prev.type in layout:
            before = [t for t in hist if t.type not in layout]
            prev = before[-1] if before and before[-1].type == "COLON" else prev
        line, col, msg = _describe_token_error(e, prev)
        line, col = _p._within_text(text, line, col, hist)
        opened = indenter.open_brackets
        if opened and opened[-1].line < line:
            b = opened[-1]
            lines = text.splitlines()
            here = lines[line - 1].lstrip() if 0 < line <= len(lines) else ""
            if re.match(_STRUCTURE_WORDS, here):
                line, col, msg = b.line, b.column, f"this '{b}' is never closed"
            else:
                msg += f" (is the '{b}' at line {b.line} closed?)"
        return None, Diagnostic(Loc(filename, line, col), msg)
    except UnexpectedCharacters as e:
        line, col, msg = _describe_char_error(e, text)
        return None, Diagnostic(Loc(filename, line, col), msg)
    except (UnexpectedEOF, UnexpectedInput) as e:  # pragma: no cover - LALR raises the above
        line = getattr(e, "line", 1) or 1
        col = getattr(e, "column", 1) or 1
        return None, Diagnostic(Loc(filename, line, col), "syntax error")
    return tree, None


def _more_syntax_errors(text: str, filename: str, first: Diagnostic) -> list[Diagnostic]:
    """Every syntax error of a file, not only the first (up to
    :data:`MAX_SYNTAX_ERRORS`): after an error, the line it is on and the lines of
    the block under it are blanked out (line numbers unchanged) and the text is
    parsed again -- re-synchronising at the next line of the same indentation."""
    found = [first]
    lines = text.split("\n")
    while len(found) < MAX_SYNTAX_ERRORS:
        n = found[-1].loc.line - 1
        if not 0 <= n < len(lines) or not lines[n].strip():
            break
        indent = len(lines[n]) - len(lines[n].lstrip(" "))
        lines[n] = ""
        k = n + 1
        while k < len(lines) and (not lines[k].strip() or
                                  len(lines[k]) - len(lines[k].lstrip(" ")) > indent):
            lines[k] = ""
            k += 1
        _tree, diag = _syntax("\n".join(lines), filename)
        if diag is None or (diag.loc.line, diag.loc.col) <= (found[-1].loc.line,
                                                             found[-1].loc.col):
            break
        found.append(diag)
    return found


MAX_SYNTAX_ERRORS = 20  # syntax errors reported per file (then the rest is not read)

class ModelBuilder(Builder, Transformer_NonRecursive):
    """The :class:`~hpts.builder.Builder` applied to a Lark tree, bottom-up and
    without recursion (a long chain of operators cannot overflow Python's
    stack); each rule's method gets ``(meta, children)``."""

    def __init__(self, filename: str) -> None:
        Transformer_NonRecursive.__init__(self, visit_tokens=False)
        Builder.__init__(self, filename)

    def _call_userfunc(self, tree, new_children=None):
        children = new_children if new_children is not None else tree.children
        try:
            return getattr(self, tree.data)(tree.meta, children)
        except Exception as e:
            raise VisitError(tree.data, tree, e) from e


def parse_with_lark(text: str, filename: str, result: ParsedFile) -> None:
    """Parse ``text`` (ending with a line break) with Lark into ``result``:
    its items, or its syntax errors (several, see :func:`_more_syntax_errors`)."""
    tree, diag = _syntax(text, filename)
    if diag is not None:
        result.diagnostics.extend(_more_syntax_errors(text, filename, diag))
        return
    builder = ModelBuilder(filename)
    try:
        items = builder.transform(tree)
    except (VisitError, RecursionError) as e:  # pragma: no cover - a bug, said cleanly
        cause = getattr(e, "orig_exc", e)
        result.diagnostics.append(
            Diagnostic(Loc(filename, 1, 1), f"internal error while reading this file: {cause!r}")
        )
        return
    _p.collect(result, items, builder)
