"""The fast reader of ``.hpts`` files: a hand-written scanner and
recursive-descent parser of ``grammar.lark``, calling the same
:class:`hpts.builder.Builder` methods, with the same children, in the same
order, as Lark's parser followed by the builder's transformer would.

It reads the files people write about 15 times faster than Lark (no parse
tree, no per-rule wrappers, one regular expression for every token) and
imports nothing of Lark.  It decides nothing about bad text: at its first
doubt (a character, token or indentation it does not expect, a too-deep
recursion) it raises :class:`Refused` and :mod:`hpts.parser` reads the file
again with Lark (:mod:`hpts.lalr`), whose messages say what is wrong.  So it
must accept no file Lark refuses and build exactly what Lark's path builds;
``tests/test_hpts_fastparse.py`` compares both on every behaviour file of the
repository and on thousands of mutated ones.

What it reproduces of Lark's path:

* tokens: the terminals of ``grammar.lark`` tried in Lark's order (durations
  first, keywords as names that match a keyword exactly);
* indentation: :class:`hpts.lalr.HptsIndenter`'s ``_NL`` / ``_INDENT`` /
  ``_DEDENT`` tokens (line breaks inside brackets ignored);
* Lark's contextual names: a keyword where the grammar cannot take that
  keyword but takes a name is a name (``child.priority``, ``emit stop``,
  ``-> resume deep done``); each place that reads a name says which keywords
  it takes instead;
* ``maybe_placeholders``: an absent ``[item]`` is ``None`` among the children.
"""

from __future__ import annotations

import re

from hpts.builder import Builder, Tok

__all__ = ["Refused", "parse"]


class Refused(Exception):
    """The fast parser does not accept this text (Lark will say why, or read it)."""


KEYWORDS = {
    "import": "_IMPORT", "machine": "_MACHINE", "resources": "_RESOURCES",
    "events": "_EVENTS", "internal": "INTERNAL", "shallow": "SHALLOW", "deep": "DEEP",
    "keep": "KEEP", "done": "_DONE", "priority": "_PRIORITY", "input": "INPUT",
    "output": "OUTPUT", "var": "VAR", "stop": "STOP", "suspend": "SUSPEND",
    "state": "_STATE", "initial": "_INITIAL", "final": "_FINAL",
    "adaptation": "_ADAPTATION", "uninterruptible": "_UNINTERRUPTIBLE", "uses": "_USES",
    "for": "_FOR", "every": "_EVERY", "on": "_ON", "enter": "_ENTER", "exit": "_EXIT",
    "during": "_DURING", "region": "_REGION", "timeout": "_TIMEOUT", "when": "_WHEN",
    "after": "_AFTER", "prefer": "_PREFER", "do": "_DO", "emit": "_EMIT", "to": "_TO",
    "start": "_START", "resume": "RESUME", "if": "_IF", "else": "_ELSE", "or": "OR",
    "and": "AND", "not": "NOT", "in": "IN", "true": "TRUE", "false": "FALSE", "none": "NONE",
}
KW_TYPES = frozenset(KEYWORDS.values())
NAMEISH = KW_TYPES | {"NAME"}
OPERATORS = {
    "==": "COMP_OP", "!=": "COMP_OP", "<=": "COMP_OP", ">=": "COMP_OP", "<": "COMP_OP",
    ">": "COMP_OP", "->": "ARROW", "..": "_DOTDOT", "*": "MUL_OP", "/": "MUL_OP",
    "%": "MUL_OP", "+": "ADD_OP", "-": "ADD_OP", ":": "COLON", ",": "COMMA", ".": "DOT",
    "=": "EQUAL", "{": "LBRACE", "(": "LPAR", "[": "LSQB", "}": "RBRACE", ")": "RPAR",
    "]": "RSQB", ";": "SEMICOLON",
}
# grammar.lark's terminals; Lark tries them in its order (durations before
# numbers, the line break before a comment), the only order that matters here,
# as the other terminals begin with different characters.  Blanks before a
# token are part of its match; an "ign" match (comment, line continuation,
# blanks at the end of the text) is no token; "pun" is punctuation the parse
# tree drops (``:`` ``,`` ``.`` ``=`` ``;``); "bad" is any other character
_SCAN = re.compile(
    r"[ \t\f]*(?:"
    r"(?P<NAME>[A-Za-z_][A-Za-z_0-9]*)"
    r"|(?P<OP>==|!=|<=|>=|->|\.\.|[<>*/%+\-{(\[})\]])"
    r"|(?P<pun>[:,.=;])"
    r"|(?P<_NL>(?:#[^\n]*)?(?:\r?\n[ \t\f]*(?:#[^\n]*)?)+)"
    r"|(?P<DURATION>\d+(?:\.\d+)?(?:ms|min|s)(?![A-Za-z_0-9]))"
    r"|(?P<NUMBER>\d+(?:\.\d+)?(?:[eE][+-]?\d+)?(?![A-Za-z_]))"
    r'|(?P<STRING>"(?:[^"\\\n]|\\.)*")'
    r"|(?P<ign>\\[ \t]*\r?\n|#[^\n]*|\Z)"
    r"|(?P<bad>[\s\S])"
    r")"
)
_OPEN = {"LPAR", "LSQB", "LBRACE"}
_CLOSE = {"RPAR", "RSQB", "RBRACE"}


def tokenize(text: str) -> tuple[list[str], list[Tok | None]]:
    """Token types and tokens after the indentation post-lexer, ending with
    ``$END``; :class:`Refused` for any character or indentation Lark would
    refuse.  Tokens the parse tree drops (line breaks, indentation,
    punctuation) are ``None``: only their type is kept."""
    types: list[str] = []
    toks: list[Tok | None] = []
    add_type, add_tok = types.append, toks.append
    levels = [0]
    paren = 0
    line, line_start = 1, 0
    pos = 0
    new = str.__new__
    keywords, operators = KEYWORDS, OPERATORS
    for m in _SCAN.finditer(text):
        kind = m.lastgroup
        start, pos = m.span(kind)
        if kind == "NAME":
            value = text[start:pos]
            kind = keywords.get(value, "NAME")
            t = new(Tok, value)
            t.type, t.line, t.column = kind, line, start - line_start + 1
            add_type(kind)
            add_tok(t)
        elif kind == "pun":
            add_type(operators[text[start]])
            add_tok(None)
        elif kind == "_NL":
            value = text[start:pos]
            line += value.count("\n")
            line_start = start + value.rindex("\n") + 1
            if paren:
                continue
            add_type("_NL")
            add_tok(None)
            indent = pos - line_start
            if indent > levels[-1]:
                levels.append(indent)
                add_type("_INDENT")
                add_tok(None)
            elif indent < levels[-1]:
                while indent < levels[-1]:
                    levels.pop()
                    add_type("_DEDENT")
                    add_tok(None)
                if indent != levels[-1]:
                    raise Refused
        elif kind == "ign":
            if text[pos - 1 : pos] == "\n":
                line += 1
                line_start = pos
        elif kind == "bad":  # a character no terminal takes
            raise Refused
        else:
            value = text[start:pos]
            if kind == "OP":
                kind = operators[value]
                if kind in _OPEN:
                    paren += 1
                elif kind in _CLOSE:
                    paren = max(0, paren - 1)
            t = new(Tok, value)
            t.type, t.line, t.column = kind, line, start - line_start + 1
            add_type(kind)
            add_tok(t)
    if types and types[0] != "_NL" and (toks[0] is None or toks[0].column > 1):
        raise Refused  # the first token is indented (Lark's "unexpected indentation")
    if paren:
        raise Refused
    t = new(Tok, "")
    t.type, t.line, t.column = "$END", line, 1
    for _ in levels[1:]:
        add_type("_DEDENT")
        add_tok(None)
    add_type("$END")
    add_tok(t)
    return types, toks


class _Meta:
    """The position of a rule's first token, as Lark's ``propagate_positions``."""

    __slots__ = ("line", "column")
    empty = False

    def __init__(self, tok: Tok) -> None:
        self.line, self.column = tok.line, tok.column


def _name(tok: Tok) -> Tok:
    """The token read as a plain ``NAME`` (a keyword where only a name fits)."""
    if tok.type == "NAME":
        return tok
    t = str.__new__(Tok, tok)
    t.type, t.line, t.column = "NAME", tok.line, tok.column
    return t


# keywords an expression may start with (anything else that looks like a name is a name)
_ATOM_KW = frozenset({"TRUE", "FALSE", "NONE", "IN"})
_EXPR_KW = _ATOM_KW | {"NOT"}
_ACTION_KW = frozenset({"_EMIT", "_START", "STOP", "SUSPEND", "RESUME"})
_CLAUSE_KW = frozenset({"_USES", "_FOR", "_EVERY"})
_TR_CLAUSE = frozenset({"_ON", "_WHEN", "_AFTER", "_PREFER"})
_STATE_START = frozenset({"_STATE", "_INITIAL", "_FINAL", "_ADAPTATION", "_UNINTERRUPTIBLE"})
# after `resume` (and its optional kind), these keywords keep their meaning
_AFTER_RESUME = frozenset({"KEEP", "_DO"}) | _TR_CLAUSE
# binary operators by level (see _Parser.climb); NOT here is `not in`
_BINARY = {"OR": 1, "AND": 2, "COMP_OP": 4, "IN": 4, "NOT": 4, "ADD_OP": 5, "MUL_OP": 6}


class _Parser:
    def __init__(self, types: list[str], toks: list[Tok], b: Builder) -> None:
        self.ty = types
        self.tk = toks
        self.i = 0
        self.b = b

    # ---------------------------------------------------------------- helpers
    def expect(self, kind: str) -> Tok:
        i = self.i
        if self.ty[i] != kind:
            raise Refused
        self.i = i + 1
        return self.tk[i]

    def name(self) -> Tok:
        """A name where the grammar takes only a name (any keyword is one)."""
        i = self.i
        if self.ty[i] not in NAMEISH:
            raise Refused
        self.i = i + 1
        return _name(self.tk[i])

    def name_list(self) -> object:
        names = [self.name()]
        while self.ty[self.i] == "COMMA":
            self.i += 1
            names.append(self.name())
        return self.b.name_list(None, names)

    # ---------------------------------------------------------------- file
    def start(self) -> list:
        b, ty = self.b, self.ty
        items: list = []
        while True:
            k = ty[self.i]
            if k == "_NL":
                self.i += 1
            elif k == "_MACHINE":
                items.append(self.machine())
            elif k == "_IMPORT":
                kw = self.tk[self.i]
                self.i += 1
                s = self.expect("STRING")
                self.expect("_NL")
                items.append(b.import_stmt(_Meta(kw), [s]))
            elif k == "_EVENTS":
                items.append(self.events_decl())
            elif k == "$END":
                return b.start(None, items)
            else:
                raise Refused

    def events_decl(self) -> object:
        kw = self.tk[self.i]
        self.i += 1
        names = [self.event_name()]
        while self.ty[self.i] == "COMMA":
            self.i += 1
            names.append(self.event_name())
        self.expect("_NL")
        return self.b.events_decl(_Meta(kw), names)

    def event_name(self) -> object:
        parts = [self.name()]
        while self.ty[self.i] == "DOT":
            self.i += 1
            parts.append(self.name())
        return self.b.event_name(None, parts)

    # ---------------------------------------------------------------- machines
    def machine(self) -> object:
        b, ty = self.b, self.ty
        self.i += 1
        children: list = [self.name(), self.params() if ty[self.i] == "LPAR" else None]
        self.expect("_NL")
        if ty[self.i] == "_INDENT":
            self.i += 1
            while True:
                k = ty[self.i]
                if k == "_DEDENT":
                    if len(children) == 2:
                        raise Refused
                    self.i += 1
                    break
                if k in _STATE_START:
                    children.append(self.state())
                elif k == "_RESOURCES":
                    self.i += 1
                    nl = self.name_list()
                    self.expect("_NL")
                    children.append(b.resources_decl(None, [nl]))
                elif k == "_EVENTS":
                    children.append(self.events_decl())
                elif k == "_PRIORITY":
                    self.i += 1
                    e = self.expr()
                    self.expect("_NL")
                    children.append(b.priority_decl(None, [e]))
                elif k in ("INPUT", "OUTPUT", "VAR"):
                    kind = self.tk[self.i]
                    self.i += 1
                    name = self.name()
                    typ, default = self.typed_default()
                    self.expect("_NL")
                    children.append(b.var_decl(None, [kind, name, typ, default]))
                else:
                    raise Refused
        return b.machine(None, children)

    def typed_default(self) -> tuple:
        ty = self.ty
        typ = default = None
        if ty[self.i] == "COLON":
            self.i += 1
            t = self.name()
            typ = self.b.type_name(None, [t])
        if ty[self.i] == "EQUAL":
            self.i += 1
            default = self.expr()
        return typ, default

    def params(self) -> object:
        ty = self.ty
        lpar = self.tk[self.i]
        self.i += 1
        children: list = [lpar]
        if ty[self.i] == "RPAR":
            children.append(None)
        else:
            while True:
                name = self.name()
                typ, default = self.typed_default()
                children.append(self.b.param(None, [name, typ, default]))
                if ty[self.i] != "COMMA":
                    break
                self.i += 1
                if ty[self.i] == "RPAR":
                    break
        children.append(self.expect("RPAR"))
        return self.b.params(None, children)

    # ---------------------------------------------------------------- states
    def state(self) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        children: list = []
        while True:
            k = ty[self.i]
            t = tk[self.i]
            if k == "_STATE":
                self.i += 1
                break
            self.i += 1
            if k == "_INITIAL":
                children.append(b.mod_initial(_Meta(t), []))
            elif k == "_FINAL":
                children.append(b.mod_final(_Meta(t), []))
            elif k == "_UNINTERRUPTIBLE":
                children.append(b.mod_uninterruptible(_Meta(t), []))
            elif k == "_ADAPTATION":
                names = None
                if ty[self.i] == "_FOR":
                    self.i += 1
                    names = self.name_list()
                children.append(b.mod_adaptation(_Meta(t), [names]))
            else:
                raise Refused
        children.append(self.name())
        while True:  # clauses
            k = ty[self.i]
            if k == "_NL":
                self.i += 1
                break
            t = tk[self.i]
            self.i += 1
            if k == "_USES":
                children.append(b.clause_uses(_Meta(t), [self.name_list()]))
            elif k == "_FOR":
                lo = hi = None
                if ty[self.i] != "_DOTDOT":
                    lo = self.expr()
                self.expect("_DOTDOT")
                if ty[self.i] not in _CLAUSE_KW and ty[self.i] != "_NL":
                    hi = self.expr()
                children.append(b.clause_for(_Meta(t), [lo, hi]))
            elif k == "_EVERY":
                children.append(b.clause_every(_Meta(t), [self.expr()]))
            else:
                raise Refused
        if ty[self.i] == "_INDENT":
            self.i += 1
            n = len(children)
            while ty[self.i] != "_DEDENT":
                children.append(self.state_item())
            if len(children) == n:
                raise Refused
            self.i += 1
        return b.state(None, children)

    def state_item(self) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        k = ty[self.i]
        t = tk[self.i]
        if k == "ARROW":
            return self.transition()
        if k in _STATE_START:
            return self.state()
        if k == "_ON":
            self.i += 1
            k2 = ty[self.i]
            self.i += 1
            if k2 == "_ENTER":
                self.expect("COLON")
                return b.on_enter(_Meta(t), [self.action_body()])
            if k2 == "_EXIT":
                self.expect("COLON")
                return b.on_exit(_Meta(t), [self.action_body()])
            raise Refused
        if k == "_DURING":
            self.i += 1
            self.expect("COLON")
            return b.on_during(_Meta(t), [self.action_body()])
        if k == "_REGION":
            self.i += 1
            children: list = [self.name()]
            self.expect("_NL")
            if ty[self.i] == "_INDENT":
                self.i += 1
                while ty[self.i] != "_DEDENT":
                    if ty[self.i] not in _STATE_START:
                        raise Refused
                    children.append(self.state())
                if len(children) == 1:
                    raise Refused
                self.i += 1
            return b.region(None, children)
        raise Refused

    def action_body(self) -> object:
        if self.ty[self.i] == "_NL":
            self.i += 1
            lines = self.block_lines()
        else:
            lines = [self.action_line()]
        return self.b.action_body(None, lines)

    def block_lines(self) -> list:
        """``_INDENT action_line+ _DEDENT`` (the ``_NL`` before is read)."""
        ty = self.ty
        self.expect("_INDENT")
        lines = [self.action_line()]
        while ty[self.i] != "_DEDENT":
            lines.append(self.action_line())
        self.i += 1
        return lines

    def action_line(self) -> object:
        actions = self.actions()
        self.expect("_NL")
        return self.b.action_line(None, actions)

    def actions(self) -> list:
        """``action (";" action)* [";"]``, before a ``_NL``."""
        ty = self.ty
        actions = [self.action()]
        while ty[self.i] == "SEMICOLON":
            self.i += 1
            if ty[self.i] == "_NL":
                break
            actions.append(self.action())
        return actions

    # ---------------------------------------------------------------- transitions
    def transition(self) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        arrow = tk[self.i]
        self.i += 1
        children: list = [arrow]
        t = tk[self.i]
        if ty[self.i] == "INTERNAL":
            self.i += 1
            children.append(b.internal_target(None, [t]))
        else:
            targets = [self.target(first=True)]
            while ty[self.i] == "COMMA":
                self.i += 1
                targets.append(self.target(first=False))
            children.append(b.targets(None, targets))
        while True:  # clauses
            k = ty[self.i]
            t = tk[self.i]
            if k == "_ON":
                self.i += 1
                k2 = ty[self.i]
                if k2 == "_TIMEOUT":
                    self.i += 1
                    children.append(b.tr_timeout(_Meta(t), []))
                elif k2 == "_DONE":
                    self.i += 1
                    if ty[self.i] == "LPAR":
                        lpar = tk[self.i]
                        self.i += 1
                        region = self.name()
                        parts = [lpar, region, self.expect("RPAR")]
                    else:
                        parts = [None, None, None]
                    children.append(b.tr_done(_Meta(t), parts))
                else:
                    children.append(b.tr_event(_Meta(t), [self.event_pattern()]))
            elif k == "_WHEN":
                self.i += 1
                children.append(b.tr_when(_Meta(t), [self.expr()]))
            elif k == "_AFTER":
                self.i += 1
                children.append(b.tr_after(_Meta(t), [self.expr()]))
            elif k == "_PREFER":
                self.i += 1
                children.append(b.tr_prefer(_Meta(t), [self.expr()]))
            else:
                break
        # transition_end
        if ty[self.i] == "_NL":
            self.i += 1
            end: list = []
        elif ty[self.i] == "_DO":
            self.i += 1
            if ty[self.i] == "COLON":
                self.i += 1
                self.expect("_NL")
                end = self.block_lines()
            elif ty[self.i] == "_NL":
                self.i += 1
                end = self.block_lines()
            else:
                end = self.actions()
                self.expect("_NL")
        else:
            raise Refused
        children.append(b.transition_end(None, end))
        return b.transition(None, children)

    def target(self, first: bool) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        k = ty[self.i]
        t = tk[self.i]
        if k == "RESUME":
            self.i += 1
            kind = name = keep = None
            if ty[self.i] in ("SHALLOW", "DEEP"):
                kind = tk[self.i]
                self.i += 1
            k = ty[self.i]
            if k == "NAME" or (k in KW_TYPES and k not in _AFTER_RESUME
                               and (kind is not None or k not in ("SHALLOW", "DEEP"))):
                name = _name(tk[self.i])
                self.i += 1
            if ty[self.i] == "KEEP":
                keep = tk[self.i]
                self.i += 1
            return b.resume_target(None, [t, kind, name, keep])
        if k not in NAMEISH or (first and k == "INTERNAL"):
            raise Refused
        self.i += 1
        t = _name(t)
        return b.target(None, [t])

    def event_pattern(self) -> object:
        ty, tk = self.ty, self.tk
        parts: list = [self.name()]
        star = None
        while ty[self.i] == "DOT":
            self.i += 1
            if ty[self.i] == "MUL_OP":
                star = tk[self.i]
                self.i += 1
                break
            parts.append(self.name())
        parts.append(star)
        return self.b.event_pattern(None, parts)

    # ---------------------------------------------------------------- actions
    def action(self) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        k = ty[self.i]
        t = tk[self.i]
        if k == "_EMIT":
            self.i += 1
            name = self.event_name()
            args = to = None
            if ty[self.i] == "LPAR":
                lpar = tk[self.i]
                self.i += 1
                items = self.expr_items("RPAR")
                args = b.emit_args(None, [lpar, *items, self.expect("RPAR")])
            if ty[self.i] == "_TO":
                self.i += 1
                to = b.emit_to(None, [self.expr()])
            return b.emit(_Meta(t), [name, args, to])
        if k in ("STOP", "SUSPEND", "RESUME"):
            self.i += 1
            return b.control(None, [t, self.expr()])
        if k == "_START":
            return self.start_expr()
        e = self.expr()
        if ty[self.i] == "EQUAL":
            self.i += 1
            if ty[self.i] == "_START":
                return b.assign_start(None, [e, self.start_expr()])
            return b.assign(None, [e, self.expr()])
        return b.do_expr(None, [e])

    def start_expr(self) -> object:
        ty, tk = self.ty, self.tk
        t = tk[self.i]
        self.i += 1
        name = self.name()
        args = prio = None
        if ty[self.i] == "LPAR":
            args = self.arguments()
        if ty[self.i] == "_PRIORITY":
            self.i += 1
            prio = self.expr()
        return self.b.start_expr(_Meta(t), [name, args, prio])

    # ---------------------------------------------------------------- expressions
    def expr_items(self, close: str) -> list:
        """``[expr ("," expr)* [","]]`` before ``close``: the items, or ``[None]``."""
        ty = self.ty
        if ty[self.i] == close:
            return [None]
        items = [self.expr()]
        while ty[self.i] == "COMMA":
            self.i += 1
            if ty[self.i] == close:
                break
            items.append(self.expr())
        return items

    def expr(self) -> object:
        """``?expr: or_expr | or_expr _IF or_expr _ELSE expr``."""
        e = self.climb(1)
        if self.ty[self.i] == "_IF":
            self.i += 1
            test = self.climb(1)
            self.expect("_ELSE")
            return self.b.cond(None, [e, test, self.expr()])
        return e

    def climb(self, level: int) -> object:
        """The grammar's operator levels (or_expr 1, and_expr 2, not_expr 3,
        comparison 4, sum 5, product 6, unary 7) read by precedence climbing:
        an expression of ``level`` or tighter, the same trees as the rules."""
        ty, tk, b = self.ty, self.tk, self.b
        i = self.i
        k = ty[i]
        if k == "NOT" and level <= 3:  # NOT not_expr (below not_expr, 'not' is a name)
            self.i = i + 1
            left = b.unary(None, [tk[i], self.climb(3)])
        elif k == "ADD_OP":  # ADD_OP unary
            self.i = i + 1
            left = b.unary(None, [tk[i], self.climb(7)])
        else:
            left = self.postfix()
        binary = _BINARY
        while True:
            i = self.i
            k = ty[i]
            op_level = binary.get(k, 0)
            if op_level < level:
                return left
            op = tk[i]
            self.i = i + 1
            if op_level == 4:  # comparison: sum (COMP_OP | IN | NOT IN) sum, never chained
                if k == "NOT":
                    in_ = self.expect("IN")
                    left = b.not_in(None, [left, op, in_, self.climb(5)])
                else:
                    left = b.binary(None, [left, op, self.climb(5)])
                if binary.get(ty[self.i]) == 4:
                    raise Refused
            else:  # left-associative
                left = b.binary(None, [left, op, self.climb(op_level + 1)])

    def postfix(self) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        i = self.i
        k = ty[i]
        t = tk[i]
        if k in NAMEISH and k not in _ATOM_KW:  # a name (NOT here is a name: Lark's)
            t = _name(t)
            self.i = i + 1
            if ty[i + 1] == "LPAR":
                e = b.call(None, [t, self.arguments()])
            else:
                e = b.name(None, [t])
        else:
            e = self.atom(k, t)
        while True:
            k = ty[self.i]
            if k == "LSQB":
                lsqb = tk[self.i]
                self.i += 1
                idx = self.expr()
                e = b.index(None, [e, lsqb, idx, self.expect("RSQB")])
            elif k == "DOT":
                self.i += 1
                e = b.field(None, [e, self.name()])
            else:
                return e

    def atom(self, k: str, t: Tok) -> object:
        b, ty = self.b, self.ty
        self.i += 1
        if k == "NUMBER":
            return b.number(None, [t])
        if k == "STRING":
            return b.string(None, [t])
        if k == "DURATION":
            return b.duration(None, [t])
        if k == "TRUE":
            return b.true(None, [t])
        if k == "FALSE":
            return b.false(None, [t])
        if k == "NONE":
            return b.none(None, [t])
        if k == "LPAR":
            e = self.expr()
            self.expect("RPAR")
            return e
        if k == "LSQB":
            items = self.expr_items("RSQB")
            return b.list(None, [t, *items, self.expect("RSQB")])
        if k == "LBRACE":
            children: list = [t]
            if ty[self.i] == "RBRACE":
                children.append(None)
            else:
                while True:
                    key = self.tk[self.i]
                    if ty[self.i] == "STRING":
                        self.i += 1
                    else:
                        key = self.name()
                    self.expect("COLON")
                    children.append(b.map_item(None, [key, self.expr()]))
                    if ty[self.i] != "COMMA":
                        break
                    self.i += 1
                    if ty[self.i] == "RBRACE":
                        break
            children.append(self.expect("RBRACE"))
            return b.map(None, children)
        if k == "IN":
            lpar = self.expect("LPAR")
            name = self.name()
            return b.in_state(None, [t, lpar, name, self.expect("RPAR")])
        raise Refused

    def arguments(self) -> object:
        b, ty, tk = self.b, self.ty, self.tk
        lpar = self.expect("LPAR")
        children: list = [lpar]
        if ty[self.i] == "RPAR":
            children.append(None)
        else:
            while True:
                k = ty[self.i]
                if k in NAMEISH and k not in _EXPR_KW and ty[self.i + 1] == "EQUAL":
                    name = _name(tk[self.i])
                    self.i += 2
                    children.append(b.kwarg(None, [name, self.expr()]))
                else:
                    children.append(self.expr())
                if ty[self.i] != "COMMA":
                    break
                self.i += 1
                if ty[self.i] == "RPAR":
                    break
        children.append(self.expect("RPAR"))
        return b.arguments(None, children)


def parse(text: str, builder: Builder) -> list:
    """The file's items as :meth:`Builder.start` returns them (``text`` ends
    with a line break and passed :func:`hpts.parser._check_text`), or
    :class:`Refused`."""
    types, toks = tokenize(text)
    return _Parser(types, toks, builder).start()
