"""The compiled behaviour model: plain data, no semantics.

This module is the contract between the front end (``hpts.grammar`` /
``hpts.compiler``, which build these objects from ``.hpts`` source) and the
runtime (``hpts.runtime``, ``hpts.scheduler``, which execute them).  Nothing
here evaluates anything; every node carries a :class:`Loc` so any later error
can point at the text (``file:line:col: message``).

Vocabulary (after HPTS, Donikian 2001, and Lamarche & Donikian 2002):

* a **Program** is every machine of a set of files (imports resolved);
* a **Machine** is a behaviour: parameters, inputs, outputs, variables, a
  priority expression, the resources it may use, and a top-level **Region**;
* a **Region** is a sequential sub-machine: an ordered set of states, one
  initial; a composite **State** holds one or more regions running in
  parallel;
* a **Transition** leaves a state towards another state of the same region, or
  towards ``RESUME`` (the history: the state the machine left when a resource
  was taken away from it);
* expressions and actions are small ASTs (below) compiled by the runtime into
  closures -- never Python ``eval``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

RESUME = "resume"  # pseudo-target of a transition: go back to the state that was left


@dataclass(frozen=True)
class Loc:
    """A position in a source file (1-based line and column)."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


# --------------------------------------------------------------------------
# Expressions
# --------------------------------------------------------------------------


@dataclass
class Expr:
    loc: Loc


@dataclass
class Literal(Expr):
    """A number (durations are already seconds), string, boolean or ``none``."""

    value: object


@dataclass
class ListExpr(Expr):
    items: list[Expr]


@dataclass
class Name(Expr):
    """A variable, parameter, input, output, resource or machine name."""

    name: str


@dataclass
class Unary(Expr):
    op: str  # "-" | "not"
    operand: Expr


@dataclass
class Binary(Expr):
    """Arithmetic ``+ - * / %``, comparison ``== != < <= > >=``, ``and`` / ``or``
    (short-circuit), ``in``."""

    op: str
    left: Expr
    right: Expr


@dataclass
class Cond(Expr):
    """``a if test else b``."""

    test: Expr
    then: Expr
    otherwise: Expr


@dataclass
class Index(Expr):
    target: Expr
    index: Expr


@dataclass
class Field(Expr):
    """``x.name``: only on values the runtime owns (records, task handles,
    child-machine handles) -- never on arbitrary Python objects."""

    target: Expr
    name: str


@dataclass
class MapExpr(Expr):
    """``{name: expr, "key": expr}``: a map (a record: ``m.name``, ``m["key"]``)."""

    keys: list[str]
    values: list[Expr]


@dataclass
class InState(Expr):
    """``in(State)``: is the state active in this machine (at any depth)?"""

    state: str


@dataclass
class Call(Expr):
    """A call of a whitelisted built-in, a host primitive or a resource
    predicate (``free(viewpoint)``, ``wanted(viewpoint)``)."""

    func: str
    args: list[Expr]
    kwargs: dict[str, Expr] = field(default_factory=dict)


# --------------------------------------------------------------------------
# Actions
# --------------------------------------------------------------------------


@dataclass
class Action:
    loc: Loc


@dataclass
class Assign(Action):
    """``target = value``; target is a Name, or a Field of a child handle
    (``talk.priority = 2``, ``talk.some_input = x``)."""

    target: Expr
    value: Expr


@dataclass
class Emit(Action):
    """``emit name`` / ``emit name(args)`` -- an event for every machine
    (or only ``to`` a child handle), delivered at the next tick."""

    event: str
    args: list[Expr] = field(default_factory=list)
    to: Expr | None = None


@dataclass
class Start(Action):
    """``var = start Machine(args) [priority expr]``: launch a child behaviour."""

    var: str | None
    machine: str
    args: list[Expr]
    kwargs: dict[str, Expr] = field(default_factory=dict)
    priority: Expr | None = None


@dataclass
class Control(Action):
    """``stop x`` / ``suspend x`` / ``resume x`` on a child handle or a task."""

    verb: str  # "stop" | "suspend" | "resume"
    target: Expr


@dataclass
class Do(Action):
    """An expression evaluated for its effect (a host primitive call)."""

    expr: Expr


# --------------------------------------------------------------------------
# Structure
# --------------------------------------------------------------------------


@dataclass
class Var:
    """A parameter, input, output or local variable."""

    name: str
    type: str | None  # "number" | "string" | "bool" | "list" | "any" | None
    default: Expr | None
    loc: Loc


@dataclass
class Transition:
    """``-> Target [on EVENT] [when GUARD] [after DURATION] [on timeout]
    [prefer P] [do ACTIONS]``.  All given conditions must hold."""

    source: str
    target: str  # the (first) target state's name, or RESUME
    loc: Loc
    event: str | None = None  # a name (dots allowed) or a pattern ending in ".*"
    guard: Expr | None = None
    after: Expr | None = None  # seconds spent in the source state
    timeout: bool = False  # fires when the source's max duration is reached
    preference: Expr | None = None  # default 1.0
    actions: list[Action] = field(default_factory=list)
    # every target (``-> A, B``: states of parallel regions entered together)
    targets: list[str] = field(default_factory=list)
    internal: bool = False  # ``-> internal``: actions only, no exit, no entry
    history: str | None = None  # "deep" | "shallow" for ``-> resume [..]``
    history_of: str | None = None  # ``-> resume X``: the composite X's history
    keep_time: bool = False  # ``-> resume .. keep``: timers keep the elapsed time
    done: str | None = None  # ``on done`` ("") / ``on done(Region)``: completion


@dataclass
class Region:
    name: str
    states: dict[str, State]  # in source order
    initial: str | None
    loc: Loc


@dataclass
class State:
    name: str
    loc: Loc
    initial: bool = False
    final: bool = False
    uninterruptible: bool = False
    adaptation: bool = False
    adaptation_for: list[str] = field(default_factory=list)  # empty = any resource
    uses: list[str] = field(default_factory=list)
    min_duration: Expr | None = None
    max_duration: Expr | None = None
    every: Expr | None = None  # period of the during actions (None = every tick)
    entry: list[Action] = field(default_factory=list)
    during: list[Action] = field(default_factory=list)
    exit: list[Action] = field(default_factory=list)
    regions: list[Region] = field(default_factory=list)  # non-empty = composite
    transitions: list[Transition] = field(default_factory=list)
    # filled by the compiler: resources of this state and of every state it may
    # lead to through resource-using successors (deadlock avoidance)
    inherited: frozenset[str] = frozenset()


@dataclass
class Machine:
    name: str
    loc: Loc
    params: list[Var] = field(default_factory=list)
    inputs: list[Var] = field(default_factory=list)
    outputs: list[Var] = field(default_factory=list)
    vars: list[Var] = field(default_factory=list)
    priority: Expr | None = None  # default 1.0
    resources: list[str] = field(default_factory=list)
    body: Region | None = None
    events: list[str] = field(default_factory=list)  # declared (``events a, b``)
    events_declared: bool = False  # an ``events`` line (machine or file) was written


@dataclass
class Program:
    machines: dict[str, Machine]
    files: list[str]  # every source file read, the root first
    sources: dict[str, str] = field(default_factory=dict)  # file -> text
    # added by the front end: the compiler's warnings (hpts.diagnostics.Diagnostic),
    # e.g. unreachable states; errors never reach a Program (CompileError instead)
    warnings: list = field(default_factory=list)
