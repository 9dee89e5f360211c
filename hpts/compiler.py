"""Compiler: ``.hpts`` files -> a checked :class:`~hpts.model.Program`.

:func:`compile_files` reads the root files and their imports (each file once,
paths relative to the importing file, never outside the root file's folder),
parses each with :mod:`hpts.parser`, then checks the whole program and raises
one :class:`~hpts.diagnostics.CompileError` listing **every** error found
(warnings ride along).  It never raises anything else for bad input.

What is checked (each message names the thing and points at it):

* names: machines, states (unique within a machine), variables (parameters,
  inputs, outputs, vars share one namespace with the resources), names read in
  expressions, resources given to ``free()`` / ``wanted()``, machines given to
  ``start`` and their arguments, fields of child handles when the child's
  machine is known;
* functions: built-ins have a fixed arity; any other call is a host primitive:
  with ``primitives=None`` every unknown call is assumed to be one, with a set
  an unknown call is an error with a "did you mean" suggestion;
* types where literals make them known (``"a" - 1``, ``len(3)``, a ``list``
  parameter whose default is a number, a ``number`` variable assigned a string);
* structure: one initial state per region, transitions to states of the same
  region, final states without outgoing transitions, ``uses`` / ``adaptation
  for`` naming declared resources, a maximum duration with its ``on timeout``
  transition (and no ``on timeout`` without one), ``-> resume`` only from
  adaptation states, positive ``after`` / ``every`` / maximum durations,
  preferences in [0, 1]; an adaptation state does not ``use`` a resource it is
  entered to give up; ``emit e to X`` needs a child handle; composite states
  nest at most :data:`MAX_STATE_DEPTH` levels deep; states no transition enters
  are warned about.

It also fills :attr:`State.inherited` (see :func:`compute_inherited`).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from hpts.budget import MAX_FILE, MAX_STATES, MAX_TOKENS
from hpts.diagnostics import ERROR, WARNING, CompileError, Diagnostic, format_all
from hpts.errors import did_you_mean
from hpts.files import file_problem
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
    Program,
    Region,
    Start,
    State,
    Transition,
    Unary,
    Var,
)
from hpts.parser import ParsedFile, count_states, count_tokens, gc_paused, parse_source
from hpts.signatures import check_call

# name -> (min args, max args or None, result type or None); see LANGUAGE.md
BUILTINS: dict[str, tuple[int, int | None, str | None]] = {
    "len": (1, 1, "number"),
    "min": (1, None, None),
    "max": (1, None, None),
    "abs": (1, 1, "number"),
    "round": (1, 2, "number"),
    "floor": (1, 1, "number"),
    "ceil": (1, 1, "number"),
    "sqrt": (1, 1, "number"),
    "clamp": (3, 3, "number"),
    "random": (0, 0, "number"),
    "uniform": (2, 2, "number"),
    "choice": (1, 1, None),
    "str": (1, 1, "string"),
    "num": (1, 1, "number"),
    "contains": (2, 2, "bool"),
}
RESOURCE_PREDICATES = ("free", "wanted")
# what a child handle (h = start M(..)) shows, besides M's inputs and outputs
# (hpts.runtime's child handle answers exactly these)
CHILD_FIELDS = ("done", "state", "priority", "name", "running")
_NUMERIC_ARGS = {"abs", "round", "floor", "ceil", "sqrt", "clamp", "uniform"}
_ARITH = ("-", "*", "/", "%")
_ORDER = ("<", "<=", ">", ">=")
# regions nested inside regions deeper than this are refused (like the parser's 64
# levels of brackets): every later pass -- checks, runtime compilation, entry of a
# configuration -- may then recurse once per level without nearing Python's limit
MAX_STATE_DEPTH = 64


def _type_of_value(value: object) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    return "any"  # pragma: no cover - literals are only the above


def _a(t: str) -> str:
    return {
        "number": "a number",
        "string": "a string",
        "bool": "a boolean",
        "list": "a list",
        "none": "none",
    }.get(t, t)


# --------------------------------------------------------------------------
# Loading files
# --------------------------------------------------------------------------


@dataclass
class _Loader:
    files: list[str] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)
    parsed: list[ParsedFile] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    seen: dict[Path, str] = field(default_factory=dict)  # resolved path -> display name
    total_chars: int = 0  # across the program's files (the resource budget)
    total_states: int = 0
    total_tokens: int = 0

    def error(self, loc: Loc, message: str) -> None:
        self.diagnostics.append(Diagnostic(loc, message))

    def read(self, path: Path, display: str, where: Loc) -> str | None:
        problem = file_problem(path)
        if problem is not None:
            self.error(where, f"cannot read '{display}': {problem}")
            return None
        try:
            with open(path, "rb") as f:  # a regular file: opening it cannot block
                data = f.read(MAX_FILE * 4 + 1)
        except OSError as e:
            reason = e.strerror or type(e).__name__
            self.error(where, f"cannot read '{display}': {reason}")
            return None
        if len(data) > MAX_FILE * 4:
            self.error(where, f"cannot read '{display}': larger than {MAX_FILE * 4} bytes (the "
                       "resource budget)")
            return None
        try:
            return data.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            line = data.count(b"\n", 0, e.start) + 1
            line_start = data.rfind(b"\n", 0, e.start) + 1
            col = len(data[line_start : e.start].decode("utf-8", "replace")) + 1  # characters
            self.error(
                Loc(display, line, col),
                f"'{display}' is not UTF-8 text (byte 0x{data[e.start]:02x} at line {line})",
            )
            return None

    def load_root(self, path: Path, text: str | None = None, display: str | None = None) -> None:
        display = display or os.path.normpath(str(path))
        try:
            resolved = path.resolve()
        except (OSError, RuntimeError, ValueError) as e:
            self.error(Loc(display, 1, 1), f"cannot read '{display}': {e}")
            return
        root = resolved.parent
        if text is None:
            text = self.read(path, display, Loc(display, 1, 1))
            if text is None:
                return
        self._add(resolved, display, text, root, [resolved])

    def _over_budget(self, text: str, display: str, where: Loc) -> bool:
        """A file that would take the program (the root files and every import)
        past :data:`MAX_FILE` characters, :data:`MAX_STATES` states or
        :data:`MAX_TOKENS` tokens in all: an error at ``where`` naming it, found
        before the file is parsed (so compiling a program stays a few seconds)."""
        chars, states = self.total_chars + len(text), self.total_states + count_states(text)
        tokens = self.total_tokens + count_tokens(text)
        for what, n, limit in (("characters", chars, MAX_FILE), ("states", states, MAX_STATES),
                               ("tokens", tokens, MAX_TOKENS)):
            if self.files and n > limit:
                self.error(where, f"'{display}' takes the program to {n} {what}, at most "
                           f"{limit} across its files and imports (the resource budget)")
                return True
        self.total_chars, self.total_states, self.total_tokens = chars, states, tokens
        return False

    def _add(self, resolved: Path, display: str, text: str, root: Path, stack: list[Path],
             where: Loc | None = None) -> None:
        if resolved in self.seen:
            return
        if self._over_budget(text, display, where or Loc(display, 1, 1)):
            return
        self.seen[resolved] = display
        self.files.append(display)
        self.sources[display] = text
        pf = parse_source(text, display)
        self.parsed.append(pf)
        base = Path(display).parent
        for rel, loc in pf.imports:
            self._import(rel, loc, base, root, stack)

    def _import(self, rel: str, loc: Loc, base: Path, root: Path, stack: list[Path]) -> None:
        if not rel:
            self.error(loc, "empty import path")
            return
        problem = file_problem(rel) if ("\x00" in rel or len(rel) > 4096) else None
        if problem is not None or len(rel) > 4096:
            self.error(loc, f"cannot import: {problem or 'the path is too long'}")
            return
        target = base / rel
        display = os.path.normpath(str(target))
        try:
            resolved = target.resolve()
        except (OSError, RuntimeError, ValueError) as e:
            self.error(loc, f"cannot import '{rel}': {e}")
            return
        if not resolved.is_relative_to(root):
            self.error(loc, f"import '{rel}' leaves the folder of the root file ({root})")
            return
        if resolved in stack:
            names = [self.seen.get(p, str(p)) for p in stack[stack.index(resolved) :]]
            self.error(loc, "import cycle: " + " -> ".join(names + [display]))
            return
        if resolved in self.seen:
            return
        text = self.read(target, display, loc)
        if text is None:
            return
        self._add(resolved, display, text, root, stack + [resolved], loc)


# --------------------------------------------------------------------------
# Checking one machine
# --------------------------------------------------------------------------


class _Checker:
    """Checks every machine of a program; diagnostics go to ``self.out``."""

    def __init__(self, machines: dict[str, Machine], primitives: set[str] | None,
                 host: dict | None = None) -> None:
        self.machines = machines
        self.primitives = primitives
        self.host = host  # contract 1: {"host", "primitives": [...], "events": [...]}
        self.host_events = [e["name"] for e in (host or {}).get("events", [])]
        self.signatures = {p["name"]: p for p in (host or {}).get("primitives", [])}
        if host is not None and primitives is None:
            self.primitives = set(self.signatures)
        self.out: list[Diagnostic] = []

    def error(self, loc: Loc, message: str) -> None:
        self.out.append(Diagnostic(loc, message, ERROR))

    def warn(self, loc: Loc, message: str) -> None:
        self.out.append(Diagnostic(loc, message, WARNING))

    # ------------------------------------------------------------ machine
    def check_machine(self, m: Machine) -> None:
        self.m = m
        self.vars: dict[str, Var] = {}
        self.kinds: dict[str, str] = {}
        seen_res: dict[str, int] = {}
        for r in m.resources:
            if r in seen_res:
                self.error(m.loc, f"resource '{r}' is declared twice in machine '{m.name}'")
            seen_res[r] = 1
        self.resources = set(m.resources)
        for kind, group in (
            ("parameter", m.params),
            ("input", m.inputs),
            ("output", m.outputs),
            ("variable", m.vars),
        ):
            for v in group:
                if v.name in self.vars:
                    first = self.vars[v.name]
                    self.error(
                        v.loc,
                        f"'{v.name}' is already declared at {first.loc} (as {self.kinds[v.name]})",
                    )
                    continue
                if v.name in self.resources:
                    self.error(v.loc, f"'{v.name}' is both a resource and a {kind}")
                if v.name in BUILTINS or v.name in RESOURCE_PREDICATES or v.name == "event":
                    self.error(v.loc, f"'{v.name}' is a built-in name; choose another name")
                self.vars[v.name] = v
                self.kinds[v.name] = kind
        # which machine each handle variable holds: known when the variable is
        # only ever given `start M(..)` of one machine M (or none)
        self.handles: dict[str, set[str]] = {}
        other: set[str] = set()
        for action in _all_actions(m):
            if isinstance(action, Start) and action.var is not None:
                self.handles.setdefault(action.var, set()).add(action.machine)
            elif isinstance(action, Assign) and isinstance(action.target, Name):
                if not (isinstance(action.value, Literal) and action.value.value is None):
                    other.add(action.target.name)
        for name in other:
            self.handles.pop(name, None)
        for v in [*m.params, *m.inputs, *m.outputs, *m.vars]:
            if v.default is not None:
                t = self.expr(v.default, event_ok=False)
                self.check_declared_type(v, t, v.default.loc, "its default is")
        if m.priority is not None:
            self.expect(m.priority, "number", "a priority")
        if m.body is None or not m.body.states:
            self.error(m.loc, f"machine '{m.name}' has no states (it needs an initial state)")
            return
        self.all_states = {st.name for st in _all_states(m.body)}
        # states entered from another region (a transition leaving its composite, a
        # nested target, ``-> resume X``): reachable from there
        self.cross_targets: set[str] = set()
        for reg in _all_regions(m.body):
            for st in reg.states.values():
                for t in st.transitions:
                    for n in [*(t.targets or [t.target]), t.history_of]:
                        if n and n not in reg.states:
                            self.cross_targets.add(n)
        self.paths = {}
        _state_paths(m.body, (), self.paths)
        self.state_index = _state_index(m.body)
        self.check_region(m.body, f"machine '{m.name}'", top=True)

    def check_event(self, name: str, loc: Loc, listening: bool) -> None:
        """An event must be declared (``events a, b`` in the machine or its file, or
        raised by the declared host) once the machine or its file declares any."""
        if not self.m.events_declared:
            return
        known = set(self.m.events) | set(self.host_events)
        if name.endswith(".*"):
            prefix = name[:-2]
            if any(k == prefix or k.startswith(prefix + ".") for k in known):
                return
        elif name in known:
            return
        what = "listened to" if listening else "emitted"
        self.error(loc, f"event '{name}' is {what} but not declared (declare it with "
                   f"'events {name}')" + did_you_mean(name, known))

    def check_declared_type(self, v: Var, t: str | None, loc: Loc, what: str) -> None:
        if v.type in (None, "any") or t in (None, "any", "none"):
            return
        if t != v.type:
            self.error(loc, f"'{v.name}' is declared {v.type} but {what} {_a(t)}")

    # ------------------------------------------------------------ regions and states
    def check_region(self, region: Region, where: str, top: bool = False) -> None:
        initials = [s for s in region.states.values() if s.initial]
        if not initials:
            self.error(region.loc, f"{where} has no initial state (write 'initial state NAME')")
        for extra in initials[1:]:
            self.error(
                extra.loc,
                f"{where} has two initial states: '{initials[0].name}' and '{extra.name}'",
            )
        for s in region.states.values():
            self.check_state(s, region)
        self.check_adaptations(region)
        # reachability: from the initial state, and from adaptation states (the
        # scheduler enters those when it takes a resource away)
        roots = [s.name for s in region.states.values() if s.initial or s.adaptation or
                 s.name in self.cross_targets]
        reached = set(roots)
        todo = list(roots)
        while todo:
            for t in region.states[todo.pop()].transitions:
                for n in t.targets or [t.target]:
                    if n in region.states and n not in reached:
                        reached.add(n)
                        todo.append(n)
        if initials:
            for s in region.states.values():
                if s.name not in reached:
                    self.warn(s.loc, f"state '{s.name}' is unreachable: no transition leads to it")

    def check_adaptations(self, region: Region) -> None:
        """An adaptation state is entered to give resources up: one that uses them
        itself could never be entered for them (its machine would never be preempted).
        ``adaptation for r``: it gives up r; a generic one: the resources the other
        states of its region use, except those an ``adaptation for`` of the region
        takes care of."""
        states = list(region.states.values())
        covered: set[str] = set()
        for s in states:
            if s.adaptation:
                covered |= set(s.adaptation_for)
        others: set[str] = set()
        for s in states:
            if not s.adaptation:
                others |= own_resources(s)
        for s in states:
            if not s.adaptation:
                continue
            keeps = _initial_uses(s)
            if s.adaptation_for:
                bad = keeps & set(s.adaptation_for)
            else:
                bad = (keeps & others) - covered
            if bad:
                names = ", ".join(sorted(bad))
                self.error(
                    s.loc,
                    f"adaptation state '{s.name}' uses {names}, the resource"
                    f"{'s' if len(bad) > 1 else ''} it is entered to give up: a machine "
                    f"holding {names} could never be preempted (remove '{names}' from its "
                    "'uses', or write 'adaptation for OTHER')",
                )

    def check_state(self, s: State, region: Region) -> None:
        for names, locs, what in (
            (s.uses, s.__dict__.get("_uses_locs", []), "uses"),
            (s.adaptation_for, s.__dict__.get("_adapt_locs", []), "adaptation for"),
        ):
            for i, r in enumerate(names):
                if r not in self.resources:
                    loc = locs[i] if i < len(locs) else s.loc
                    declared = ", ".join(self.m.resources) or "none"
                    self.error(
                        loc,
                        f"'{what} {r}': '{r}' is not a resource of machine "
                        f"'{self.m.name}' (its resources: {declared})"
                        + did_you_mean(r, self.resources),
                    )
        self.check_durations(s)
        for actions in (s.entry, s.during, s.exit):
            for a in actions:
                self.action(a, event_ok=False)
        if s.final and s.transitions:
            self.error(
                s.transitions[0].loc, f"final state '{s.name}' cannot have outgoing transitions"
            )
        if s.final and s.regions:
            self.error(s.loc, f"final state '{s.name}' cannot have sub-states")
        has_timeout = False
        for t in s.transitions:
            self.check_transition(t, s, region)
            has_timeout = has_timeout or t.timeout
        if s.max_duration is not None and not has_timeout and not s.final:
            self.error(
                s.loc,
                f"state '{s.name}' has a maximum duration but no '-> STATE on timeout' transition",
            )
        seen_regions: dict[str, Region] = {}
        for r in s.regions:
            if r.name in seen_regions and r is not seen_regions[r.name]:
                self.error(r.loc, f"state '{s.name}' has two regions named '{r.name}'")
            seen_regions[r.name] = r
            implicit = len(s.regions) == 1 and r.name == s.name
            label = f"state '{s.name}'" if implicit else f"region '{r.name}' of state '{s.name}'"
            self.check_region(r, label)

    def check_durations(self, s: State) -> None:
        lo, hi = s.min_duration, s.max_duration
        lo_v = self.duration(lo, "a minimum duration", allow_zero=True)
        hi_v = self.duration(hi, "a maximum duration", allow_zero=False)
        if lo_v is not None and hi_v is not None and lo_v > hi_v:
            self.error(
                lo.loc,
                f"state '{s.name}': the minimum duration ({lo_v:g} s) is larger "
                f"than the maximum ({hi_v:g} s)",
            )
        self.duration(s.every, "a period ('every')", allow_zero=False)

    def duration(self, e: Expr | None, what: str, allow_zero: bool) -> float | None:
        """Check a duration expression; return its value when it is a literal."""
        if e is None:
            return None
        self.expect(e, "number", what)
        value = _number(e)
        if value is None:
            return None
        if value < 0 or (value == 0 and not allow_zero):
            bound = "negative" if allow_zero else "positive"
            self.error(
                e.loc,
                f"{what} must be {'non-' if allow_zero else ''}"
                f"{'negative' if allow_zero else bound} (got {value:g})",
            )
        return value

    def check_transition(self, t: Transition, s: State, region: Region) -> None:
        target_loc = t.__dict__.get("_target_loc", t.loc)
        target_locs = t.__dict__.get("_target_locs", [target_loc])
        if t.internal:
            pass
        elif t.target == RESUME:
            if t.history_of:
                x = self.state_index.get(t.history_of)
                if x is None:
                    self.error(target_loc, f"unknown state '{t.history_of}'"
                               + did_you_mean(t.history_of, self.all_states))
                elif not x.regions:
                    self.error(target_loc, f"'-> resume {t.history_of}': '{t.history_of}' is "
                               "not a composite state (only composites have a history)")
            elif not s.adaptation:
                self.error(
                    target_loc,
                    f"'-> resume' is only allowed in an adaptation state ('{s.name}' is not one; "
                    "'-> resume X' returns to the history of a composite X)",
                )
        else:
            found = []
            for k, name in enumerate(t.targets or [t.target]):
                where = target_locs[k] if k < len(target_locs) else target_loc
                st = self.state_index.get(name)
                if st is None:
                    self.error(where, f"unknown state '{name}'"
                               + did_you_mean(name, set(region.states) | self.all_states))
                else:
                    found.append((name, where))
            if len(found) > 1:
                paths = {n: self.paths.get(n, ()) for n, _ in found}
                for i, (a, _wa) in enumerate(found):
                    for b, wb in found[i + 1:]:
                        pa, pb = paths[a], paths[b]
                        k = 0
                        while k < min(len(pa), len(pb)) and pa[k] == pb[k]:
                            k += 1
                        if k == len(pa) or k == len(pb):
                            self.error(wb, f"targets '{a}' and '{b}': one is inside the other")
                        elif pa[k][0] == pb[k][0]:
                            self.error(wb, f"targets '{a}' and '{b}' are in the same region "
                                       "(a region has one active state: several targets must "
                                       "be in parallel regions)")
        if t.keep_time and t.target != RESUME:
            self.error(t.loc, "'keep' (timers keep their elapsed time) goes with '-> resume'")
        if t.done is not None:
            if not s.regions:
                self.error(t.loc, f"'on done': state '{s.name}' is not a composite state")
            elif t.done and t.done not in {r.name for r in s.regions}:
                self.error(t.loc, f"'on done({t.done})': state '{s.name}' has no region "
                           f"'{t.done}'" + did_you_mean(t.done, {r.name for r in s.regions}))
        if t.event is not None:
            self.check_event(t.event, t.__dict__.get("_event_loc", t.loc), listening=True)
        if t.timeout and s.max_duration is None:
            self.error(
                t.loc,
                f"'on timeout' but state '{s.name}' has no maximum duration "
                "(write 'for ..MAX' on the state)",
            )
        event_ok = t.event is not None
        if t.guard is not None:
            self.expect(t.guard, "bool", "a guard", event_ok=event_ok)
        if t.after is not None:
            self.duration(t.after, "'after'", allow_zero=False)
        if t.preference is not None:
            self.expect(t.preference, "number", "a preference", event_ok=event_ok)
            p = _number(t.preference)
            if p is not None and not 0.0 <= p <= 1.0:
                self.error(t.preference.loc, f"a preference is between 0 and 1 (got {p:g})")
        for a in t.actions:
            self.action(a, event_ok=event_ok)

    # ------------------------------------------------------------ actions
    def action(self, a: Action, event_ok: bool) -> None:
        if isinstance(a, Assign):
            t = self.expr(a.value, event_ok)
            self.assign_target(a.target, t, a.value.loc)
        elif isinstance(a, Start):
            self.start(a, event_ok)
        elif isinstance(a, Emit):
            self.check_event(a.event, a.loc, listening=False)
            for e in a.args:
                self.expr(e, event_ok)
            if a.to is not None:
                t = self.expr(a.to, event_ok)
                if t not in (None, "any"):
                    self.error(
                        a.to.loc, f"'emit {a.event} to' needs a child machine handle, not {_a(t)}"
                    )
        elif isinstance(a, Control):
            t = self.expr(a.target, event_ok)
            if t not in (None, "any"):
                self.error(a.target.loc, f"'{a.verb}' needs a child or task handle, not {_a(t)}")
        elif isinstance(a, Do):
            self.expr(a.expr, event_ok)

    def assign_target(self, target: Expr, value_type: str | None, value_loc: Loc) -> None:
        if isinstance(target, Name):
            v = self.vars.get(target.name)
            if v is None:
                self.unknown_variable(target)
                return
            self.check_declared_type(v, value_type, value_loc, "this assigns")
            return
        assert isinstance(target, Field) and isinstance(target.target, Name)
        handle = target.target
        if self.expr(handle, event_ok=False) is None and handle.name not in self.vars:
            return
        child = self.child_machine(handle.name)
        if child is not None and target.name != "priority":
            inputs = [v.name for v in child.inputs]
            if target.name not in inputs:
                self.error(
                    target.loc,
                    f"machine '{child.name}' has no input '{target.name}' "
                    "(a parent may set a child's inputs and its priority)"
                    + did_you_mean(target.name, inputs),
                )

    def unknown_variable(self, target: Name) -> None:
        if target.name in self.resources:
            self.error(target.loc, f"'{target.name}' is a resource, not a variable")
            return
        self.error(
            target.loc,
            f"unknown variable '{target.name}' (declare it with "
            f"'var {target.name}')" + did_you_mean(target.name, self.vars),
        )

    def start(self, a: Start, event_ok: bool) -> None:
        if a.var is not None and a.var not in self.vars:
            self.unknown_variable(Name(loc=a.loc, name=a.var))
        for e in [*a.args, *a.kwargs.values()]:
            self.expr(e, event_ok)
        if a.priority is not None:
            self.expect(a.priority, "number", "a priority", event_ok=event_ok)
        child = self.machines.get(a.machine)
        if child is None:
            self.error(a.loc, f"unknown machine '{a.machine}'"
                       + did_you_mean(a.machine, self.machines))
            return
        params = [p.name for p in child.params]
        if len(a.args) > len(params):
            self.error(
                a.args[len(params)].loc,
                f"machine '{child.name}' takes {len(params)} argument"
                f"{'' if len(params) == 1 else 's'} ({len(a.args)} given)",
            )
        given = set(params[: len(a.args)])
        for key, e in a.kwargs.items():
            if key not in params:
                self.error(
                    e.loc,
                    f"machine '{child.name}' has no parameter '{key}'" + did_you_mean(key, params),
                )
            elif key in given:
                self.error(e.loc, f"parameter '{key}' of '{child.name}' is given twice")
            given.add(key)
        missing = [p.name for p in child.params if p.default is None and p.name not in given]
        if missing:
            self.error(
                a.loc,
                f"missing argument{'s' if len(missing) > 1 else ''} "
                f"{', '.join(repr(n) for n in missing)} for machine '{child.name}'",
            )
        for p, e in zip(child.params, a.args):
            self.check_declared_type(p, self.expr_type_only(e), e.loc, "the argument is")

    def child_machine(self, var: str) -> Machine | None:
        kinds = self.handles.get(var)
        if kinds and len(kinds) == 1:
            return self.machines.get(next(iter(kinds)))
        return None

    # ------------------------------------------------------------ expressions
    def expect(self, e: Expr, want: str, what: str, event_ok: bool = False) -> None:
        t = self.expr(e, event_ok)
        if t in (None, "any") or t == want:
            return
        if want == "bool":  # a guard is true or false, never a truthy value
            self.error(e.loc, f"{what} must be true or false, not {_a(t)} (compare it: "
                       "x != 0, s != \"\", len(l) > 0)")
            return
        self.error(e.loc, f"{what} must be {_a(want)}, not {_a(t)}")

    def expr_type_only(self, e: Expr) -> str | None:
        saved = self.out
        self.out = []
        try:
            return self.expr(e, event_ok=True)
        finally:
            self.out = saved

    def expr(self, e: Expr, event_ok: bool) -> str | None:  # noqa: C901 - one case per node
        """Check an expression; return its type when it is known."""
        kind = type(e)  # the frequent nodes first (a large file has thousands)
        if kind is Name:
            return self.name(e, event_ok)  # type: ignore[arg-type]
        if kind is Literal:
            return _type_of_value(e.value)  # type: ignore[attr-defined]
        if kind is Binary:
            return self.binary(e, event_ok)  # type: ignore[arg-type]
        if isinstance(e, Literal):
            return _type_of_value(e.value)
        if isinstance(e, ListExpr):
            for item in e.items:
                self.expr(item, event_ok)
            return "list"
        if isinstance(e, MapExpr):
            for item in e.values:
                self.expr(item, event_ok)
            return "map"
        if isinstance(e, InState):
            if e.state not in self.all_states:
                self.error(e.loc, f"in({e.state}): unknown state '{e.state}'"
                           + did_you_mean(e.state, self.all_states))
            return "bool"
        if isinstance(e, Name):
            return self.name(e, event_ok)
        if isinstance(e, Unary):
            t = self.expr(e.operand, event_ok)
            if e.op == "not":
                return "bool"
            if t not in (None, "any", "number"):
                self.error(e.loc, f"'-' needs a number, not {_a(t)}")
            return "number"
        if isinstance(e, Binary):
            return self.binary(e, event_ok)
        if isinstance(e, Cond):
            self.expr(e.test, event_ok)
            a, b = self.expr(e.then, event_ok), self.expr(e.otherwise, event_ok)
            return a if a == b else None
        if isinstance(e, Index):
            t = self.expr(e.target, event_ok)
            i = self.expr(e.index, event_ok)
            if t not in (None, "any", "list", "string"):
                self.error(e.loc, f"cannot index {_a(t)} (only lists and strings)")
            elif i not in (None, "any", "number"):
                self.error(e.index.loc, f"an index must be a number, not {_a(i)}")
            return "string" if t == "string" else None
        if isinstance(e, Field):
            return self.field(e, event_ok)
        if isinstance(e, Call):
            return self.call(e, event_ok)
        return None  # pragma: no cover - the parser builds only the nodes above

    def name(self, e: Name, event_ok: bool) -> str | None:
        v = self.vars.get(e.name)
        if v is not None:
            return None if v.type in (None, "any") else v.type
        if e.name == "event":
            if not event_ok:
                self.error(
                    e.loc,
                    "'event' (the triggering event's arguments) is only defined in "
                    "a transition with 'on EVENT'",
                )
            return "list"
        if e.name in self.resources:
            self.error(
                e.loc, f"'{e.name}' is a resource: test it with free({e.name}) or wanted({e.name})"
            )
            return None
        if e.name in self.machines:
            self.error(e.loc, f"'{e.name}' is a machine: launch it with 'h = start {e.name}(...)'")
            return None
        self.error(e.loc, f"unknown name '{e.name}'" + did_you_mean(e.name, self.vars))
        return None

    def binary(self, e: Binary, event_ok: bool) -> str | None:
        a = self.expr(e.left, event_ok)
        b = self.expr(e.right, event_ok)
        known = a not in (None, "any") and b not in (None, "any")
        if e.op in ("and", "or"):
            return "bool" if a == b == "bool" else None
        if e.op in ("==", "!="):
            return "bool"
        if e.op == "in":
            if b not in (None, "any", "list", "string"):
                self.error(e.loc, f"'in' needs a list or a string on its right, not {_a(b)}")
            elif b == "string" and a not in (None, "any", "string"):
                self.error(e.loc, f"'in' a string needs a string on its left, not {_a(a)}")
            return "bool"
        if e.op in _ORDER:
            if known and not (a == b and a in ("number", "string")):
                self.error(e.loc, f"cannot compare {_a(a)} and {_a(b)} with '{e.op}'")
            return "bool"
        if e.op == "+":
            if known and not (a == b and a in ("number", "string", "list")):
                self.error(e.loc, f"cannot add {_a(a)} and {_a(b)}")
                return None
            return a if a == b and a not in (None, "any") else None
        if e.op in _ARITH:
            for t in (a, b):
                if t not in (None, "any", "number"):
                    self.error(e.loc, f"'{e.op}' needs numbers, not {_a(t)}")
                    return None
            return "number"
        return None  # pragma: no cover

    def field(self, e: Field, event_ok: bool) -> str | None:
        t = self.expr(e.target, event_ok)
        if isinstance(e.target, Name) and e.target.name == "event" and event_ok:
            self.error(
                e.loc,
                f"'event.{e.name}': 'event' is the list of the triggering event's "
                f"arguments; the field of its first argument is event[0].{e.name} "
                f"(emit call({{{e.name}: ...}}))",
            )
            return None
        if t not in (None, "any"):
            self.error(
                e.loc,
                f"'.{e.name}': {_a(t)} has no fields (fields are for task and "
                "child handles and records)",
            )
            return None
        if isinstance(e.target, Name):
            child = self.child_machine(e.target.name)
            if child is not None:
                known = [
                    *CHILD_FIELDS,
                    *(v.name for v in child.outputs),
                    *(v.name for v in child.inputs),
                ]
                if e.name not in known:
                    self.error(
                        e.loc,
                        f"machine '{child.name}' has no output '{e.name}'"
                        + did_you_mean(e.name, known),
                    )
        return None

    def call(self, e: Call, event_ok: bool) -> str | None:
        if e.func in RESOURCE_PREDICATES:
            if e.kwargs or len(e.args) != 1 or not isinstance(e.args[0], Name):
                self.error(e.loc, f"{e.func}() takes one resource name, e.g. {e.func}(viewpoint)")
                for a in [*e.args, *e.kwargs.values()]:
                    if not isinstance(a, Name):
                        self.expr(a, event_ok)
                return "bool"
            r = e.args[0].name
            if r not in self.resources:
                declared = ", ".join(self.m.resources) or "none"
                self.error(
                    e.args[0].loc,
                    f"'{r}' is not a resource of machine '{self.m.name}' "
                    f"(its resources: {declared})" + did_you_mean(r, self.resources),
                )
            return "bool"
        types = [self.expr(a, event_ok) for a in e.args]
        for a in e.kwargs.values():
            self.expr(a, event_ok)
        if e.func in BUILTINS:
            lo, hi, result = BUILTINS[e.func]
            n = len(e.args)
            if e.kwargs:
                self.error(e.loc, f"{e.func}() takes no named arguments")
            if n < lo or (hi is not None and n > hi):
                if hi is None:
                    want = f"at least {lo} argument{'s' if lo > 1 else ''}"
                elif lo == hi:
                    want = f"{lo} argument{'' if lo == 1 else 's'}"
                else:
                    want = f"{lo} to {hi} arguments"
                self.error(e.loc, f"{e.func}() takes {want} ({n} given)")
                return result
            self.builtin_types(e, types)
            return result
        if e.func in self.vars:
            self.error(e.loc, f"'{e.func}' is a variable, not a function")
            return None
        if e.func in self.machines:
            self.error(e.loc, f"'{e.func}' is a machine: launch it with 'h = start {e.func}(...)'")
            return None
        if self.primitives is not None and e.func not in self.primitives:
            known = [*BUILTINS, *RESOURCE_PREDICATES, *self.primitives]
            self.error(e.loc, f"unknown function '{e.func}'" + did_you_mean(e.func, known))
        elif self.signatures and e.func in self.signatures:
            kw_types = {k: self.expr_type_only(v) for k, v in e.kwargs.items()}
            for msg in check_call(self.signatures[e.func], len(e.args), list(e.kwargs), types,
                                  kw_types):
                self.error(e.loc, msg)
            self.check_choices(self.signatures[e.func], e)
        return None

    def check_choices(self, sig: dict, e: Call) -> None:
        """A string literal given to a parameter with ``choices`` (an enumerated
        string of the host's) must be one of them: reported at the literal."""
        params = sig.get("params", [])
        given = list(zip(params, e.args)) + [
            (q, e.kwargs[q["name"]]) for q in params if q["name"] in e.kwargs]
        for q, a in given:
            choices = q.get("choices")
            if choices and isinstance(a, Literal) and isinstance(a.value, str) \
                    and a.value not in choices:
                self.error(a.loc, f"{e.func}(): unknown {q['name']} '{a.value}'"
                           + did_you_mean(a.value, choices)
                           + f"; one of {', '.join(map(str, choices))}")

    def builtin_types(self, e: Call, types: list[str | None]) -> None:
        def bad(i: int, want: str) -> None:
            self.error(e.args[i].loc, f"{e.func}() needs {want}, not {_a(types[i])}")

        def known(i: int) -> bool:
            return types[i] not in (None, "any")

        if e.func == "len" and known(0) and types[0] not in ("list", "string"):
            bad(0, "a list or a string")
        elif e.func == "choice" and known(0) and types[0] != "list":
            bad(0, "a list")
        elif e.func == "contains" and known(0) and types[0] not in ("list", "string"):
            bad(0, "a list or a string")
        elif e.func in _NUMERIC_ARGS:
            for i in range(len(types)):
                if known(i) and types[i] != "number":
                    bad(i, "numbers")
                    break
        elif e.func in ("min", "max") and len(types) > 1:
            for i in range(len(types)):
                if known(i) and types[i] != "number":
                    bad(i, "numbers (or one list)")
                    break


def _number(e: Expr | None) -> float | None:
    if (
        isinstance(e, Literal)
        and isinstance(e.value, int | float)
        and not isinstance(e.value, bool)
    ):
        return float(e.value)
    return None


def _find_state(region: Region, name: str) -> State | None:
    for s in region.states.values():
        if s.name == name:
            return s
        for r in s.regions:
            found = _find_state(r, name)
            if found is not None:
                return found
    return None


def _state_index(region: Region) -> dict[str, State]:
    """``{name: state}`` of every state under ``region``, the first in the order
    :func:`_find_state` searches (a state, then its regions, then the next state):
    one dict lookup per transition target instead of a walk of the machine."""
    out: dict[str, State] = {}
    stack: list = [iter(region.states.values())]
    while stack:
        st = next(stack[-1], None)
        if st is None:
            stack.pop()
            continue
        out.setdefault(st.name, st)
        stack.extend(iter(r.states.values()) for r in reversed(st.regions))
    return out


def _state_paths(region: Region | None, prefix: tuple, out: dict) -> None:
    """``{state: ((region id, state), ...)}`` from the top region down to it."""
    if region is None:
        return
    for st in region.states.values():
        path = prefix + ((id(region), st.name),)
        out.setdefault(st.name, path)
        for r in st.regions:
            _state_paths(r, path, out)


def _all_regions(region: Region | None) -> Iterable[Region]:
    if region is None:
        return
    yield region
    for s in region.states.values():
        for r in s.regions:
            yield from _all_regions(r)


def _all_states(region: Region | None) -> Iterable[State]:
    if region is None:
        return
    for s in region.states.values():
        yield s
        for r in s.regions:
            yield from _all_states(r)


def _all_actions(m: Machine) -> Iterable[Action]:
    for s in _all_states(m.body):
        yield from s.entry
        yield from s.during
        yield from s.exit
        for t in s.transitions:
            yield from t.actions


# --------------------------------------------------------------------------
# Inherited resources
# --------------------------------------------------------------------------


def _initial_uses(s: State) -> frozenset[str]:
    """The resources held right after entering ``s``: its ``uses`` and those of the
    initial states of its regions, recursively."""
    out = set(s.uses)
    todo = [s]
    while todo:
        for r in todo.pop().regions:
            for sub in r.states.values():
                if sub.initial:
                    out |= set(sub.uses)
                    todo.append(sub)
    return frozenset(out)


def too_deep(m: Machine) -> Loc | None:
    """Where ``m``'s composite states first nest more than :data:`MAX_STATE_DEPTH`
    regions deep (the region's location), or None.  A loop, not a recursion."""
    if m.body is None:
        return None
    todo = [(m.body, 0)]
    while todo:
        region, depth = todo.pop()
        for s in region.states.values():
            for r in s.regions:
                if depth + 1 > MAX_STATE_DEPTH:
                    return r.loc
                todo.append((r, depth + 1))
    return None


def own_resources(s: State) -> frozenset[str]:
    """The resources a state holds while active: its ``uses`` and, for a
    composite, those of every sub-state of every region."""
    out = set(s.uses)
    for r in s.regions:
        for sub in r.states.values():
            out |= own_resources(sub)
    return frozenset(out)


def compute_inherited(region: Region) -> None:
    """Fill ``State.inherited`` for every state of ``region`` (and nested ones).

    After Lamarche & Donikian 2002 (thesis §4.2, digest §2.1): to avoid a
    deadlock, a machine entering a chain of resource-using states must be able
    to take every resource of the chain.  The fixed point over the region's
    transition graph (``-> resume`` excluded: history is not a static edge) is

        inherited(s) = own(s) ∪ ⋃ { inherited(t) : s -> t }   if own(s) ≠ ∅
        inherited(s) = ∅                                       if own(s) = ∅

    ``own(s)`` being :func:`own_resources`.  A state that uses no resource
    ends the chain: the machine can wait there holding nothing.
    """
    own = {name: own_resources(s) for name, s in region.states.items()}
    inherited = dict(own)
    changed = True
    while changed:
        changed = False
        for name, s in region.states.items():
            if not own[name]:
                continue
            acc = set(inherited[name])
            for t in s.transitions:
                if t.target in inherited:
                    acc |= inherited[t.target]
            if len(acc) > len(inherited[name]):
                inherited[name] = frozenset(acc)
                changed = True
    for name, s in region.states.items():
        s.inherited = inherited[name]
        for r in s.regions:
            compute_inherited(r)


# --------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------


def _build(loader: _Loader, primitives: set[str] | None, host: dict | None = None) -> Program:
    diagnostics = list(loader.diagnostics)
    machines: dict[str, Machine] = {}
    syntax_ok = True
    for pf in loader.parsed:
        diagnostics.extend(pf.diagnostics)
        if not pf.machines and not pf.imports and not pf.diagnostics:
            diagnostics.append(Diagnostic(Loc(pf.filename, 1, 1),
                                          "this file defines no machine (is it empty?)",
                                          WARNING))
        syntax_ok = syntax_ok and not any(d.is_error for d in pf.diagnostics)
        for m in pf.machines:
            if pf.events_declared:  # file-level ``events`` lines: every machine of the file
                m.events = list(dict.fromkeys([*pf.events, *m.events]))
                m.events_declared = True
            if m.name in machines:
                diagnostics.append(
                    Diagnostic(
                        m.loc, f"machine '{m.name}' is already defined at {machines[m.name].loc}"
                    )
                )
                continue
            machines[m.name] = m
    if syntax_ok:
        checker = _Checker(machines, primitives, host)
        for m in machines.values():
            deep = too_deep(m)
            if deep is not None:
                checker.error(
                    deep,
                    f"machine '{m.name}': states nested too deeply (more than "
                    f"{MAX_STATE_DEPTH} levels of regions)",
                )
                continue
            try:
                checker.check_machine(m)
            except RecursionError:
                checker.error(m.loc, f"machine '{m.name}' is nested too deeply to check")
        diagnostics.extend(checker.out)
    if any(d.is_error for d in diagnostics):
        raise CompileError(diagnostics, loader.sources)
    for m in machines.values():
        if m.body is not None:
            compute_inherited(m.body)
    return Program(
        machines=machines,
        files=loader.files,
        sources=loader.sources,
        warnings=sorted(diagnostics, key=lambda d: (d.loc.file, d.loc.line, d.loc.col)),
    )


def compile_files(paths: Iterable[str | Path], primitives: set[str] | None = None,
                  host: dict | None = None) -> Program:
    """Compile root files and everything they import into one checked Program.

    Raises :class:`CompileError` (and nothing else) when anything is wrong.
    ``primitives``: the host's primitive names; ``None`` accepts any unknown call.
    """
    loader = _Loader()
    try:
        with gc_paused():
            for p in paths:
                loader.load_root(Path(p))
            return _build(loader, primitives, host)
    except CompileError:
        raise
    except RecursionError:
        loc = Loc(loader.files[-1] if loader.files else "<input>", 1, 1)
        raise CompileError(
            [Diagnostic(loc, "input nested too deeply to compile")], loader.sources
        ) from None


def compile_source(
    text: str, filename: str = "<string>", primitives: set[str] | None = None,
    host: dict | None = None,
) -> Program:
    """Compile one file given as text (its imports are read from disk, relative
    to ``filename``'s folder)."""
    loader = _Loader()
    try:
        with gc_paused():
            loader.load_root(Path(filename), text=text, display=filename)
            return _build(loader, primitives, host)
    except CompileError:
        raise
    except RecursionError:
        raise CompileError(
            [Diagnostic(Loc(filename, 1, 1), "input nested too deeply to compile")], loader.sources
        ) from None


def check_files(
    paths: Iterable[str | Path], stream: TextIO | None = None, primitives: set[str] | None = None,
    host: dict | None = None,
) -> int:
    """``hpts check``: compile each file as the root of its own program (with
    its imports), print every diagnostic once (source line and caret) and a
    one-line summary; return the exit status (1 if any error, else 0)."""
    stream = stream if stream is not None else sys.stdout
    found: dict[tuple, Diagnostic] = {}
    sources: dict[str, str] = {}
    files: set[str] = set()
    machines: set[tuple[str, str]] = set()  # (file, name): each counted once
    for path in paths:
        try:
            program = compile_files([path], primitives, host)
        except CompileError as e:
            diagnostics, more = e.diagnostics, e.sources
        else:
            diagnostics, more = program.warnings, program.sources
            machines.update((m.loc.file, m.name) for m in program.machines.values())
            files.update(program.files)
        sources.update(more)
        for d in diagnostics:
            found.setdefault((d.loc, d.message, d.severity), d)
    diagnostics = list(found.values())
    if diagnostics:
        print(format_all(diagnostics, sources), file=stream)
    n_err = sum(d.is_error for d in diagnostics)
    n_warn = len(diagnostics) - n_err
    warn = f"{n_warn} warning{'s' if n_warn != 1 else ''}"
    if n_err:
        print(f"{n_err} error{'s' if n_err != 1 else ''}, {warn}", file=stream)
        return 1
    print(
        f"ok: {len(machines)} machine{'s' if len(machines) != 1 else ''} in {len(files)} "
        f"file{'s' if len(files) != 1 else ''}" + (f", {warn}" if n_warn else ""),
        file=stream,
    )
    return 0
