"""The builder of the parsed model: :class:`Builder` (one method per grammar rule,
building the plain dataclasses of :mod:`hpts.model`), the token type, the parse
result :class:`ParsedFile`, and the helpers both parsers share.

Shared by the two readers of a file -- :mod:`hpts.fastparse` (hand-written) and
:mod:`hpts.lalr` (Lark) -- and by :mod:`hpts.parser`, which chooses between them;
it imports neither, so the three form no import cycle.  See :mod:`hpts.parser` for
the whole picture.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from hpts.budget import MAX_INT, MAX_LITERAL_ITEMS
from hpts.diagnostics import Diagnostic
from hpts.model import (
    RESUME,
    Action,
    Assign,
    Binary,
    Call,
    Cond,
    Control,
    Do,
    Emit,
    Expr,
    Field,
    Index,
    InState,
    ListExpr,
    Literal,
    Loc,
    Machine,
    MapExpr,
    Name,
    Region,
    Start,
    State,
    Transition,
    Unary,
    Var,
)

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
TYPES = ("number", "string", "bool", "list", "map", "any")
MAX_NESTING = 64  # brackets deeper than this are refused (keeps every pass shallow)
MAX_EXPR_DEPTH = 100  # operators nested deeper than this are refused (idem)
UNITS = {"ms": 0.001, "s": 1.0, "min": 60.0}


@dataclass
class ParsedFile:
    """What one file says, before name resolution."""

    filename: str
    imports: list[tuple[str, Loc]] = field(default_factory=list)
    machines: list[Machine] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    events: list[str] = field(default_factory=list)  # file-level ``events`` lines
    events_declared: bool = False



_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z_0-9]*\Z")


class Tok(str):
    """A token as :class:`Builder` reads it: its text, ``type`` (the terminal's
    name in ``grammar.lark``), ``line`` and ``column`` (1-based); the
    attributes of Lark's ``Token`` (which :mod:`hpts.lalr` adds to
    :data:`TOKEN_TYPES`), so the builder takes either."""

    __slots__ = ("type", "line", "column", "end_line", "end_column", "start_pos", "end_pos",
                 "value")
    type: str
    line: int
    column: int
    end_line: int | None
    end_column: int | None
    start_pos: int | None
    end_pos: int | None
    value: str


TOKEN_TYPES: set[type] = {Tok}  # the classes the builder takes as tokens


class _EventText(str):
    """An event name or pattern, remembering its first token (for messages)."""

    tok: Tok | None = None



# --------------------------------------------------------------------------
# Parse tree -> model
# --------------------------------------------------------------------------

_PUNCT = {"LPAR", "RPAR", "LSQB", "RSQB", "LBRACE", "RBRACE", "ARROW"}
_STRING_ESCAPES = {"n": "\n", "t": "\t", '"': '"', "\\": "\\"}


def _unescape(body: str) -> str | None:
    out, i = [], 0
    while i < len(body):
        ch = body[i]
        if ch == "\\":
            nxt = body[i + 1] if i + 1 < len(body) else ""
            if nxt not in _STRING_ESCAPES:
                return None
            out.append(_STRING_ESCAPES[nxt])
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


def _items(children) -> list:
    """Children without placeholders and bracket tokens."""
    return [
        c for c in children if c is not None and not (type(c) in TOKEN_TYPES and c.type in _PUNCT)
    ]


_new = object.__new__
_DURATION = re.compile(r"(\d+(?:\.\d+)?)(ms|min|s)")
_LOCATED = (Expr, Action, Machine, State, Transition, Var, Region)  # nodes with a ``loc``


class Builder:
    """Builds :mod:`hpts.model` objects, one method per rule of ``grammar.lark``
    called with ``(meta, children)`` as Lark gives them (the fast parser calls
    them the same way); problems go to ``self.diagnostics``.

    Expressions deeper than :data:`MAX_EXPR_DEPTH` are refused here, so every
    later pass (checks, pretty-printing, the runtime's compiler) may recurse.
    """

    def __init__(self, filename: str) -> None:
        self.filename = filename
        self.diagnostics: list[Diagnostic] = []

    # ---------------------------------------------------------------- helpers
    def loc(self, node) -> Loc:
        if type(node) in TOKEN_TYPES:  # Loc(file, line, col), without the frozen __init__
            loc = _new(Loc)
            d = loc.__dict__
            d["file"], d["line"], d["col"] = self.filename, node.line or 1, node.column or 1
            return loc
        if isinstance(node, _LOCATED):
            return node.loc
        if getattr(node, "empty", True):
            return Loc(self.filename, 1, 1)
        return Loc(self.filename, node.line, node.column)

    def error(self, where, message: str) -> None:
        self.diagnostics.append(Diagnostic(self.loc(where), message))

    def deep(self, e: Expr, *children) -> Expr:
        """Record the depth of a new expression node; refuse absurd nesting."""
        d = 0
        for c in children:
            if isinstance(c, Expr):
                cd = c.__dict__.get("_depth", 1)
                if cd > d:
                    d = cd
        d += 1
        e.__dict__["_depth"] = d
        if d == MAX_EXPR_DEPTH + 1:
            self.error(e, f"expression nested too deeply (more than {MAX_EXPR_DEPTH} levels)")
        return e

    # ---------------------------------------------------------------- file
    def start(self, meta, children):
        return [c for c in children if c is not None]

    def events_decl(self, meta, children):
        return ("events", [str(c) for c in children], meta)

    def event_name(self, meta, children):
        return ".".join(str(c) for c in children)

    def event_pattern(self, meta, children):
        parts = [str(c) for c in children if c is not None]
        if parts[-1] != "*" and any(not _NAME_RE.match(p) for p in parts):
            self.error(children[-1], "an event pattern ends with '.*'")
        if parts[-1] not in ("*",) and not _NAME_RE.match(parts[-1]):
            self.error(children[-1], "an event pattern ends with '.*' (call.*)")
            parts[-1] = "*"
        out = _EventText(".".join(parts))
        out.tok = children[0]
        return out

    def import_stmt(self, meta, children):
        (tok,) = children
        text = self.string(meta, [tok]).value
        return ("import", text, self.loc(tok))

    # ---------------------------------------------------------------- machines
    def machine(self, meta, children):
        name, params, *items = children
        m = Machine(name=str(name), loc=self.loc(name), params=params or [])
        states: dict[str, State] = {}
        seen_priority = None
        for item in items:
            if isinstance(item, State):
                if item.name in states:
                    continue  # duplicate state names: reported by the compiler
                states[item.name] = item
            elif isinstance(item, Var):
                kind = item.__dict__.pop("_kind")
                {"input": m.inputs, "output": m.outputs, "var": m.vars}[kind].append(item)
            elif item[0] == "resources":
                m.resources.extend(item[1])
            elif item[0] == "events":
                m.events.extend(item[1])
                m.events_declared = True
            elif item[0] == "priority":
                if seen_priority is not None:
                    self.error(item[1], f"machine '{m.name}' has two 'priority' lines")
                seen_priority = m.priority = item[1]
        m.body = self._region(m.name, m.loc, states, [s for s in items if isinstance(s, State)])
        self._check_unique_states(m)
        return m

    def _check_unique_states(self, m: Machine) -> None:
        """State names are unique within a machine (traces and hot reload name
        states); the regions' ``_all`` lists keep the duplicates until here."""
        every: list[State] = []
        todo = [m.body]
        while todo:
            region = todo.pop()
            for st in region.__dict__.pop("_all"):
                every.append(st)
                todo.extend(st.regions)
        first: dict[str, State] = {}
        for st in sorted(every, key=lambda s: (s.loc.line, s.loc.col)):  # source order
            if st.name in first:
                self.error(
                    st,
                    f"state '{st.name}' is already defined at {first[st.name].loc} "
                    "(state names are unique within a machine)",
                )
            else:
                first[st.name] = st

    def _region(self, name: str, loc: Loc, states: dict, all_states: list[State]) -> Region:
        """A region; keeps every state (duplicates too) in ``_all`` until the
        machine's uniqueness check."""
        initials = [s.name for s in all_states if s.initial]
        first = initials[0] if initials else None
        region = Region(name=name, states=states, initial=first, loc=loc)
        region.__dict__["_all"] = all_states
        return region

    def params(self, meta, children):
        return _items(children)

    def param(self, meta, children):
        name, typ, default = children
        return Var(name=str(name), type=typ, default=default, loc=self.loc(name))

    def type_name(self, meta, children):
        (tok,) = children
        if str(tok) not in TYPES:
            self.error(tok, f"unknown type '{tok}' (types are {', '.join(TYPES)})")
            return "any"
        return str(tok)

    def resources_decl(self, meta, children):
        return ("resources", children[0])

    def priority_decl(self, meta, children):
        return ("priority", children[0])

    def var_decl(self, meta, children):
        kind, name, typ, default = children
        v = Var(name=str(name), type=typ, default=default, loc=self.loc(name))
        v.__dict__["_kind"] = str(kind)
        return v

    def name_list(self, meta, children):
        out = [str(t) for t in children]
        locs = [self.loc(t) for t in children]
        return _NameList(out, locs)

    # ---------------------------------------------------------------- states
    def mod_initial(self, meta, children):
        return ("mod", "initial", None, meta)

    def mod_final(self, meta, children):
        return ("mod", "final", None, meta)

    def mod_uninterruptible(self, meta, children):
        return ("mod", "uninterruptible", None, meta)

    def mod_adaptation(self, meta, children):
        return ("mod", "adaptation", children[0], meta)

    def clause_uses(self, meta, children):
        return ("clause", "uses", children[0], meta)

    def clause_for(self, meta, children):
        lo, hi = children
        if lo is None and hi is None:
            self.error(meta, "'for ..' needs a minimum, a maximum or both (for 2s..6s)")
        return ("clause", "for", (lo, hi), meta)

    def clause_every(self, meta, children):
        return ("clause", "every", children[0], meta)

    def state(self, meta, children):
        name_i = 0
        while type(children[name_i]) not in TOKEN_TYPES:  # the modifiers come first
            name_i += 1
        name = children[name_i]
        s = State(name=str(name), loc=self.loc(name))
        s.__dict__["_uses_locs"] = []
        for mod in children[:name_i]:
            _, kind, data, m = mod
            if getattr(s, kind):
                self.error(m, f"'{kind}' is written twice for state '{s.name}'")
            setattr(s, kind, True)
            if kind == "adaptation" and data is not None:
                s.adaptation_for = list(data)
                s.__dict__["_adapt_locs"] = data.locs
        seen_clauses: set[str] = set()
        substates: list[State] = []
        regions: list[Region] = []
        seen_actions: set[str] = set()
        for item in children[name_i + 1 :]:
            if isinstance(item, State):
                substates.append(item)
            elif isinstance(item, Transition):
                item.source = s.name
                s.transitions.append(item)
            elif isinstance(item, Region):
                regions.append(item)
            elif item[0] == "clause":
                _, kind, data, m = item
                if kind in seen_clauses:
                    self.error(m, f"'{kind}' is written twice for state '{s.name}'")
                seen_clauses.add(kind)
                if kind == "uses":
                    s.uses = list(data)
                    s.__dict__["_uses_locs"] = data.locs
                elif kind == "for":
                    s.min_duration, s.max_duration = data
                else:
                    s.every = data
            elif item[0] == "actions":
                _, kind, actions, m = item
                if kind in seen_actions:
                    words = {"entry": "on enter", "during": "during", "exit": "on exit"}[kind]
                    self.error(m, f"state '{s.name}' has two '{words}:' blocks")
                seen_actions.add(kind)
                getattr(s, kind).extend(actions)
        if regions and substates:
            self.error(
                substates[0],
                f"state '{s.name}' has both 'region' blocks and states written directly in it: "
                "put every sub-state inside a region",
            )
        if regions:
            s.regions = regions
        elif substates:
            states = {}
            for sub in substates:
                states.setdefault(sub.name, sub)
            s.regions = [self._region(s.name, s.loc, states, substates)]
        return s

    def on_enter(self, meta, children):
        return ("actions", "entry", children[0], meta)

    def on_during(self, meta, children):
        return ("actions", "during", children[0], meta)

    def on_exit(self, meta, children):
        return ("actions", "exit", children[0], meta)

    def action_body(self, meta, children):
        return [a for line in children for a in line]

    def action_line(self, meta, children):
        return [a for a in children if a is not None]

    def region(self, meta, children):
        name, *states = children
        by_name: dict[str, State] = {}
        for st in states:
            by_name.setdefault(st.name, st)
        return self._region(str(name), self.loc(name), by_name, list(states))

    # ---------------------------------------------------------------- transitions
    def transition(self, meta, children):
        arrow, targets, *rest = children
        actions = rest.pop() if rest and isinstance(rest[-1], list) else []
        first = targets[0]
        t = Transition(source="", target="", loc=self.loc(arrow), actions=actions)
        t.__dict__["_target_loc"] = self.loc(first[2])
        t.__dict__["_target_locs"] = [self.loc(x[2]) for x in targets]
        for kind, value, where in targets:
            if kind == "state":
                t.targets.append(value)
            elif kind == "internal":
                t.internal = True
            else:
                if len(targets) > 1:
                    self.error(where, "'resume' cannot be combined with other targets")
                t.history, t.history_of, t.keep_time = value
                t.history = t.history or "deep"
                t.targets.append(RESUME)
        t.target = t.targets[0] if t.targets else ""
        seen: set[str] = set()
        for kind, value, where in rest:
            once = ("event", "timeout", "done")
            if kind in seen or (kind in once and set(once) & seen):
                words = {
                    "event": "on",
                    "timeout": "on timeout",
                    "done": "on done",
                    "when": "when",
                    "after": "after",
                    "prefer": "prefer",
                }[kind]
                if kind in seen:
                    self.error(where, f"'{words}' is written twice in this transition")
                else:
                    self.error(where, "a transition has at most one 'on' (an event, 'timeout' "
                               "or 'done')")
            seen.add(kind)
            if kind == "event":
                t.event = value
                t.__dict__["_event_loc"] = self.loc(where)
            elif kind == "done":
                t.done = value
            elif kind == "timeout":
                t.timeout = True
            elif kind == "when":
                t.guard = value
            elif kind == "after":
                t.after = value
            else:
                t.preference = value
        return t

    def targets(self, meta, children):
        return [c for c in children]

    def target(self, meta, children):
        return ("state", str(children[0]), children[0])

    def internal_target(self, meta, children):
        return [("internal", None, children[0])]

    def resume_target(self, meta, children):
        tok, kind, name, keep = children
        return ("resume", (str(kind) if kind is not None else None,
                           str(name) if name is not None else None, keep is not None), tok)

    def tr_done(self, meta, children):
        region = next((c for c in children if type(c) in TOKEN_TYPES and c.type == "NAME"), None)
        return ("done", str(region) if region is not None else "", meta)

    def tr_timeout(self, meta, children):
        return ("timeout", True, meta)

    def tr_event(self, meta, children):
        name = children[0]
        return ("event", str(name), getattr(name, "tok", meta))

    def tr_when(self, meta, children):
        return ("when", children[0], meta)

    def tr_after(self, meta, children):
        return ("after", children[0], meta)

    def tr_prefer(self, meta, children):
        return ("prefer", children[0], meta)

    def transition_end(self, meta, children):
        out: list[Action] = []
        for c in children:
            if isinstance(c, list):
                out.extend(c)
            elif c is not None:
                out.append(c)
        return out

    # ---------------------------------------------------------------- actions
    def assign(self, meta, children):
        target, value = children
        if isinstance(target, Name) or (
            isinstance(target, Field) and isinstance(target.target, Name)
        ):
            return Assign(loc=target.loc, target=target, value=value)
        self.error(
            target,
            "only a variable (x = ...) or a child's field (child.name = ...) can be assigned",
        )
        return None

    def assign_start(self, meta, children):
        target, start = children
        if not isinstance(target, Name):
            self.error(target, "the handle of 'start' must be a variable name (h = start M())")
            return start
        start.var = target.name
        start.loc = target.loc
        return start

    def start_expr(self, meta, children):
        name, arguments, priority = children
        args, kwargs = arguments if arguments is not None else ([], {})
        return Start(
            loc=self.loc(meta),
            var=None,
            machine=str(name),
            args=args,
            kwargs=kwargs,
            priority=priority,
        )

    def emit(self, meta, children):
        name, args, to = children
        return Emit(loc=self.loc(meta), event=str(name), args=args or [], to=to)

    def emit_args(self, meta, children):
        return _items(children)

    def emit_to(self, meta, children):
        return children[0]

    def control(self, meta, children):
        verb, target = children
        return Control(loc=self.loc(verb), verb=str(verb), target=target)

    def do_expr(self, meta, children):
        (expr,) = children
        if isinstance(expr, Call):
            return Do(loc=expr.loc, expr=expr)
        self.error(
            expr,
            "this line does nothing: an action is an assignment, 'emit', 'start', "
            "'stop'/'suspend'/'resume' or a call",
        )
        return None

    # ---------------------------------------------------------------- expressions
    def cond(self, meta, children):
        then, test, otherwise = children
        return self.deep(
            Cond(loc=then.loc, test=test, then=then, otherwise=otherwise), test, then, otherwise
        )

    def binary(self, meta, children):
        left, op, right = children
        return self.deep(Binary(loc=self.loc(op), op=str(op), left=left, right=right), left, right)

    def not_in(self, meta, children):
        left, op, _in, right = children
        inner = self.deep(Binary(loc=self.loc(_in), op="in", left=left, right=right), left, right)
        return self.deep(Unary(loc=self.loc(op), op="not", operand=inner), inner)

    def unary(self, meta, children):
        op, operand = children
        if str(op) == "+":
            return operand
        if (  # fold `-2` into a literal (not `- -2`: the tree keeps what was written)
            str(op) == "-"
            and isinstance(operand, Literal)
            and isinstance(operand.value, int | float)
            and not isinstance(operand.value, bool)
            and operand.value >= 0
        ):
            return Literal(loc=self.loc(op), value=-operand.value)
        return self.deep(Unary(loc=self.loc(op), op=str(op), operand=operand), operand)

    def index(self, meta, children):
        target, lsqb, idx, _ = children
        return self.deep(Index(loc=self.loc(lsqb), target=target, index=idx), target, idx)

    def field(self, meta, children):
        target, name = children
        return self.deep(Field(loc=self.loc(name), target=target, name=str(name)), target)

    def call(self, meta, children):
        name, (args, kwargs) = children
        call = Call(loc=self.loc(name), func=str(name), args=args, kwargs=kwargs)
        return self.deep(call, *args, *kwargs.values())

    def arguments(self, meta, children):
        args: list[Expr] = []
        kwargs: dict[str, Expr] = {}
        for item in _items(children):
            if isinstance(item, tuple):
                key, value, tok = item
                if key in kwargs:
                    self.error(tok, f"argument '{key}' is given twice")
                kwargs[key] = value
            else:
                if kwargs:
                    self.error(item, "a positional argument cannot follow a named one (x=...)")
                args.append(item)
        return args, kwargs

    def kwarg(self, meta, children):
        name, value = children
        return (str(name), value, name)

    def number(self, meta, children):
        (tok,) = children
        text = str(tok)
        value: object
        if "." in text or "e" in text or "E" in text:
            value = float(text)
            if not math.isfinite(value):
                self.error(tok, f"number too large: {text[:20]} overflows a float (the "
                           "resource budget)")
                value = 0.0
        elif len(text) > 19 or int(text) > MAX_INT:
            self.error(tok, f"integer too large: {text[:20]}{'...' if len(text) > 20 else ''} "
                       "is beyond 64 bits (the resource budget)")
            value = 0
        else:
            value = int(text)
        return Literal(loc=self.loc(tok), value=value)

    def duration(self, meta, children):
        (tok,) = children
        m = _DURATION.fullmatch(tok)
        assert m is not None  # the terminal's pattern guarantees it
        value = float(m.group(1)) * UNITS[m.group(2)]
        if not math.isfinite(value) or value > 1e12:
            self.error(tok, f"duration too large: {str(tok)[:20]} (the resource budget: at most "
                       "1e12 s)")
            value = 0.0
        return Literal(loc=self.loc(tok), value=value)

    def string(self, meta, children):
        (tok,) = children
        value = _unescape(str(tok)[1:-1])
        if value is None:
            self.error(tok, 'unknown escape in string (use \\n, \\t, \\" or \\\\)')
            value = str(tok)[1:-1]
        return Literal(loc=self.loc(tok), value=value)

    def true(self, meta, children):
        return Literal(loc=self.loc(children[0]), value=True)

    def false(self, meta, children):
        return Literal(loc=self.loc(children[0]), value=False)

    def none(self, meta, children):
        return Literal(loc=self.loc(children[0]), value=None)

    def name(self, meta, children):
        (tok,) = children
        return Name(loc=self.loc(tok), name=str(tok))

    def map(self, meta, children):
        keys, values, seen = [], [], set()
        for k, v in (c for c in children if isinstance(c, tuple)):
            if k in seen:
                self.error(v, f"key '{k}' is written twice in this map")
            seen.add(k)
            keys.append(k)
            values.append(v)
        self._literal_items(children[0], len(keys))
        return self.deep(MapExpr(loc=self.loc(children[0]), keys=keys, values=values), *values)

    def map_item(self, meta, children):
        key, value = children
        text = str(key)
        if key.type == "STRING":
            text = _unescape(text[1:-1]) or text[1:-1]
        return (text, value)

    def in_state(self, meta, children):
        name = next(c for c in children if type(c) in TOKEN_TYPES and c.type == "NAME")
        return InState(loc=self.loc(children[0]), state=str(name))

    def _literal_items(self, where, n: int) -> None:
        if n > MAX_LITERAL_ITEMS:
            self.error(where, f"a literal of {n} items: at most {MAX_LITERAL_ITEMS} (the resource "
                       "budget)")

    def list(self, meta, children):
        items = _items(children)
        self._literal_items(children[0], len(items))
        return self.deep(ListExpr(loc=self.loc(children[0]), items=items), *items)

    def atom(self, meta, children):  # ( expr )
        return _items(children)[0]


class _NameList(list):
    """A list of names that remembers where each was written."""

    def __init__(self, names: list[str], locs: list[Loc]) -> None:
        super().__init__(names)
        self.locs = locs


def _within_text(text: str, line: int, col: int, hist: list) -> tuple[int, int]:
    """An error found at the end of the file (past its last line) is placed just
    after the last real token, where the source line and caret can show it."""
    if line <= text.count("\n", 0, len(text.rstrip("\n"))) + 1:
        return line, col
    for t in reversed(hist):
        if t.type not in ("_NL", "_INDENT", "_DEDENT") and t.end_line:
            return t.end_line, t.end_column or 1
    return line, col


def collect(result: ParsedFile, items: list, builder: Builder) -> None:
    """Put the file's items (what :meth:`Builder.start` returns) into ``result``."""
    result.diagnostics.extend(builder.diagnostics)
    for item in items:
        if isinstance(item, Machine):
            result.machines.append(item)
        elif isinstance(item, tuple) and item[0] == "import":
            result.imports.append((item[1], item[2]))
        elif isinstance(item, tuple) and item[0] == "events":
            result.events.extend(item[1])
            result.events_declared = True
