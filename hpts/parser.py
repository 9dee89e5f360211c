"""Parser: ``.hpts`` text -> :mod:`hpts.model` objects, one file at a time.

The grammar is ``grammar.lark`` (read it as the syntax reference).  This module
holds the three pieces around it:

* :class:`HptsIndenter`, the post-lexer turning indentation into ``_INDENT`` /
  ``_DEDENT`` tokens (tabs are refused before lexing; a dedent to a column no
  enclosing block uses is reported where it happens);
* :class:`ModelBuilder`, a Lark ``Transformer`` building the plain dataclasses
  of :mod:`hpts.model`, a :class:`~hpts.model.Loc` on every node; durations
  (``2s``, ``500ms``, ``1.5min``) become seconds; shape errors that the
  grammar accepts on purpose (``a + b = 1``, a clause given twice) become
  diagnostics, so one file reports all of them;
* the translation of Lark's syntax errors into sentences (``expected a state
  name or 'resume' after '->'``), never raw token names.

:func:`parse_source` is the entry point; it never raises for bad text: it
returns a :class:`ParsedFile` whose ``diagnostics`` say what is wrong.
Name resolution and every other check belong to :mod:`hpts.compiler`.

Besides the model's fields, a few nodes carry private positions for the
compiler's messages (never part of the contract): ``State._uses_locs`` and
``State._adapt_locs`` (where each resource name was written),
``Transition._target_loc`` (the target's name) and ``Expr._depth``.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from lark import Lark, Token, v_args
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

from hpts.budget import MAX_FILE, MAX_INT, MAX_LINE, MAX_LITERAL_ITEMS, MAX_STATES, MAX_TOKENS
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


_NAME_RE = re.compile(r"[A-Za-z_][A-Za-z_0-9]*\Z")


class _EventText(str):
    """An event name or pattern, remembering its first token (for messages)."""

    tok: Token | None = None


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
        c for c in children if c is not None and not (isinstance(c, Token) and c.type in _PUNCT)
    ]


@v_args(meta=True)
class ModelBuilder(Transformer_NonRecursive):
    """Builds :mod:`hpts.model` objects; problems go to ``self.diagnostics``.

    Non-recursive (a long chain of operators cannot overflow Python's stack);
    expressions deeper than :data:`MAX_EXPR_DEPTH` are refused here, so every
    later pass (checks, pretty-printing, the runtime's compiler) may recurse.
    """

    def __init__(self, filename: str) -> None:
        super().__init__()
        self.filename = filename
        self.diagnostics: list[Diagnostic] = []

    # ---------------------------------------------------------------- helpers
    def loc(self, node) -> Loc:
        if isinstance(node, Token):
            return Loc(self.filename, node.line or 1, node.column or 1)
        if isinstance(node, Expr | Action | Machine | State | Transition | Var | Region):
            return node.loc
        if getattr(node, "empty", True):
            return Loc(self.filename, 1, 1)
        return Loc(self.filename, node.line, node.column)

    def error(self, where, message: str) -> None:
        self.diagnostics.append(Diagnostic(self.loc(where), message))

    def deep(self, e: Expr, *children) -> Expr:
        """Record the depth of a new expression node; refuse absurd nesting."""
        d = 1 + max(
            (c.__dict__.get("_depth", 1) for c in children if isinstance(c, Expr)), default=0
        )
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
        name_i = next(i for i, c in enumerate(children) if isinstance(c, Token))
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
        region = next((c for c in children if isinstance(c, Token) and c.type == "NAME"), None)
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
        if any(c in text for c in ".eE"):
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
        m = re.fullmatch(r"(\d+(?:\.\d+)?)(ms|min|s)", str(tok))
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
        name = next(c for c in children if isinstance(c, Token) and c.type == "NAME")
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


_STATE_LINE = re.compile(r"^[ ]*(?:(?:initial|final|adaptation|uninterruptible)\b[^\n]*?)?"
                         r"\bstate[ ]+[A-Za-z_]", re.M)


# a token as the lexer sees it, near enough to count them (a comment counts as one)
_TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"?|#[^\n]*|[A-Za-z_][A-Za-z0-9_]*|[0-9][0-9.eE_]*'
                    r'|->|[<>=!]=|\S')


def count_tokens(text: str) -> int:
    """How many tokens ``text`` holds, counted by one regular-expression scan
    (a tenth of the parser's time): a file is refused from this count before it is
    parsed (the parser's time is proportional to it)."""
    return _TOKEN.subn("", text)[1]


def count_states(text: str) -> int:
    """How many ``state`` lines ``text`` holds (a cheap scan before parsing)."""
    return len(_STATE_LINE.findall(text))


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
    n_states = len(_STATE_LINE.findall(text))
    if n_states > MAX_STATES:
        return [Diagnostic(Loc(filename, 1, 1), f"too many states: {n_states}, at most "
                           f"{MAX_STATES} per file (the resource budget)")]
    for n, line in enumerate(text.split("\n"), start=1):
        if len(line) > MAX_LINE:
            out.append(Diagnostic(Loc(filename, n, MAX_LINE + 1), f"line too long: {len(line)} "
                                  f"characters, at most {MAX_LINE} (the resource budget)"))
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
    depth = 0
    line, col = 1, 0
    in_string = in_comment = False
    for ch in text:
        col += 1
        if ch == "\n":
            line, col, in_string, in_comment = line + 1, 0, False, False
            continue
        if in_comment:
            continue
        if in_string:
            if ch == '"':
                in_string = False
            continue
        if ch == "#":
            in_comment = True
        elif ch == '"':
            in_string = True
        elif ch in "([":
            depth += 1
            if depth > MAX_NESTING:
                out.append(
                    Diagnostic(
                        Loc(filename, line, col),
                        f"brackets nested too deeply (more than {MAX_NESTING} levels)",
                    )
                )
                break
        elif ch in ")]":
            depth = max(0, depth - 1)
    return out or _token_budget(text, filename)


# a line starting with one of these is not the continuation of an expression
_STRUCTURE_WORDS = (
    r"(->|(machine|state|initial|final|adaptation|uninterruptible|region|on|during|input|"
    r"output|var|resources|priority|import)\b)"
)


_IMPORT_LINE = re.compile(r'^import[ \t]+"((?:[^"\\\n]|\\.)*)"', re.M)


def parse_source(text: str, filename: str) -> ParsedFile:
    """Parse one file's text; syntax errors and shape errors are returned as
    diagnostics (at most one syntax error: the parser stops at the first).
    When the file does not parse, its ``import "..."`` lines are still found
    (so errors in the imported files are reported too)."""
    result = _parse(text, filename)
    if any(d.is_error for d in result.diagnostics) and not result.machines:
        result.imports = [
            (m.group(1), Loc(filename, text.count("\n", 0, m.start()) + 1, 8))
            for m in _IMPORT_LINE.finditer(text)
        ]
    return result


def _within_text(text: str, line: int, col: int, hist: list) -> tuple[int, int]:
    """An error found at the end of the file (past its last line) is placed just
    after the last real token, where the source line and caret can show it."""
    if line <= text.count("\n", 0, len(text.rstrip("\n"))) + 1:
        return line, col
    for t in reversed(hist):
        if t.type not in ("_NL", "_INDENT", "_DEDENT") and t.end_line:
            return t.end_line, t.end_column or 1
    return line, col


def _syntax(text: str, filename: str):
    """Parse ``text``: ``(tree, None)``, or ``(None, the first syntax error)``."""
    lark = get_lark()
    indenter: HptsIndenter = lark.options.postlex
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
        line, col = _within_text(text, line, col, hist)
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
    tree, diag = _syntax(text, filename)
    if diag is not None:
        result.diagnostics.extend(_more_syntax_errors(text, filename, diag))
        return result
    builder = ModelBuilder(filename)
    try:
        items = builder.transform(tree)
    except (VisitError, RecursionError) as e:  # pragma: no cover - a bug, said cleanly
        cause = getattr(e, "orig_exc", e)
        result.diagnostics.append(
            Diagnostic(Loc(filename, 1, 1), f"internal error while reading this file: {cause!r}")
        )
        return result
    result.diagnostics.extend(builder.diagnostics)
    for item in items:
        if isinstance(item, Machine):
            result.machines.append(item)
        elif isinstance(item, tuple) and item[0] == "import":
            result.imports.append((item[1], item[2]))
        elif isinstance(item, tuple) and item[0] == "events":
            result.events.extend(item[1])
            result.events_declared = True
    return result
