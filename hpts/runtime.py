"""The hpts runtime: a fixed-step, deterministic, synchronous tick (HPTS, thesis
§4.2, digest §2.1; the tick's phases are those of the HPTS++ runtime).

``Runtime(program, host, dt=0.04, seed=0)`` runs machine instances
(``rt.launch("Room", {...})``).  Time is ``tick * dt`` computed from the integer
tick (never accumulated); all randomness comes from one
``numpy.random.Generator(PCG64(seed))``.  One call of :meth:`Runtime.step` is
one tick, in the phases of the HPTS++ runtime:

0. the host updates its tasks and is polled for events (:mod:`hpts.host`);
1. **deliver** the events emitted during the previous tick and the external
   ones stamped at or before now;
2. **propose**: every active region of every running machine proposes its
   fireable transitions.  Guards read one snapshot of the variables (nothing
   is written in this phase).  A transition is fireable when its event (if
   any) was delivered, its guard holds, its ``after`` delay has elapsed and the
   source state's minimum duration has elapsed -- except ``on timeout``, which
   fires when the maximum duration is reached;
3. **schedule** (:mod:`hpts.scheduler`): at most one transition per region; an
   outer transition wins over the inner ones; resource conflicts are settled by
   weight, possibly sending a holder to its adaptation state (a forced
   transition, remembered for ``-> resume``);
4. **exit** actions (innermost first), **transition** actions, **entry** actions
   (outermost first; entering a composite enters every region's initial state),
   **during** actions of the active states whose ``every`` period is due.

Writes are buffered and applied at the end of each phase, so the order of
regions and machines never changes the result.  A variable (a child's input, a
child's priority) is written in a tick by **one writer**: one region of one
machine, with the regions nested in it -- two parallel regions or two machines
writing it in one tick (any values, any phases) raise :class:`HptsRuntimeError`
naming both places (:meth:`Runtime._write`); the one writer may write it in its
exit, transition, entry and during phases, but two different values from two of
its sequences in one phase are an error too.  Inside one action sequence, later
actions read the earlier writes of the same sequence (``h = start M();
h.priority = 2`` works).

The hysteresis ``min_hold`` counts from when the machine took the resource: a
transition between two states using it (released and taken again in one tick)
does not restart it.

Further conventions, written once here:

* durations (``for``, ``after``, ``every``) are evaluated when the state is
  entered and rounded up to whole ticks;
* ``-> resume`` returns to the configuration the machine left when it entered
  its adaptation state (forced or not), re-running the entry actions of the
  re-entered states (HPTS re-enters) but *not* the regions' initial states; the
  state timers restart.  Without a remembered configuration, ``resume`` enters
  the region's initial state;
* the machine priority is evaluated at most once per tick, when the scheduler
  or a ``free``/``wanted`` predicate needs it;
* ``start``/``stop``/``suspend``/``resume`` of a child machine take effect at the
  end of the tick (a started child enters its initial states then); stopping a
  machine runs its exit actions and stops its children; a suspended machine
  keeps its state and resources but neither proposes nor runs during actions;
* a machine launched into an initial configuration whose resources another
  machine holds waits, not yet entered (``h.state`` is none; trace record
  ``{"waiting": name, "for": [...]}``), and enters at the end of the first tick
  they are free;
* the cyclic garbage collector is paused during a tick (``pause_gc=True``): the
  objects a tick throws away are acyclic and freed by reference counting, and a
  full collection over 10 000 machines in the middle of a tick would cost more
  than the tick itself;
* an event reaches every machine (``emit e to h``: only ``h``) at the next tick;
  ``event`` in a transition's ``do`` is the list of its arguments;
* **resource bindings** (``launch(..., resources={"vision": "sara.vision"})``): the
  instance's states hold the bound names, ``free``/``wanted`` ask about them, the
  machines it starts inherit them; a resource name read as a value stays as
  written.  A host running one machine per agent thus gives each agent its own
  resource without renaming anything in the behaviour files.
"""

from __future__ import annotations

import gc
import heapq
import math
from collections.abc import Callable, Iterable

import numpy as np

from hpts import model as m
from hpts import scheduler as sched
from hpts.expr import (
    HptsRuntimeError,
    Record,
    RuntimeValue,
    Scope,
    compile_actions,
    compile_expr,
    constant,
    describe,
    expr_text,
    primitive_names,
)
from hpts.host import CallContext, Host, TaskHandle

_INF = math.inf
_FOREVER = 1 << 62  # prio_tick of a priority that cannot change until overridden
_NO_WRITES: dict = {}  # the (always empty) overlay while evaluating a priority

__all__ = ["Runtime", "MachineHandle", "HptsRuntimeError", "Hysteresis"]

TYPES = {
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "bool": lambda v: isinstance(v, bool),
    "list": lambda v: isinstance(v, list),
}


class Hysteresis:
    """Scheduler hysteresis: a resource held for less than ``min_hold`` seconds
    cannot be taken away; a request must beat the holder's priority by more than
    ``margin``."""

    __slots__ = ("min_hold", "margin")

    def __init__(self, min_hold: float = 0.0, margin: float = 0.0):
        if not (min_hold >= 0 and margin >= 0 and math.isfinite(min_hold + margin)):
            raise ValueError("hysteresis min_hold and margin must be finite and >= 0")
        self.min_hold, self.margin = float(min_hold), float(margin)


# --------------------------------------------------------------------------
# compiled structure
# --------------------------------------------------------------------------


class CTrans:
    __slots__ = ("source", "target", "loc", "event", "guard", "after_c", "after_f", "timeout",
                 "index",
                 "pref_c", "pref_f", "actions", "order", "why", "neutral", "model")


class CState:
    __slots__ = ("name", "loc", "region", "depth", "final", "uninterruptible", "adaptation",
                 "adaptation_for", "uses", "inherited", "min_c", "min_f", "max_c", "max_f",
                 "every_c", "every_f", "entry", "during", "exit", "regions", "transitions",
                 "by_event", "polled", "sub_uses", "init_cfg", "enter_res", "init_uses",
                 "init_inh", "static", "model")

    def __repr__(self) -> str:
        return f"<state {self.name}>"


class CRegion:
    __slots__ = ("name", "states", "initial", "parent", "path", "adaptations", "depth")


class CMachine:
    """One machine definition compiled for the runtime."""

    def __init__(self, mach: m.Machine, program: m.Program, dt: float,
                 bind: dict[str, str] | None = None):
        self.name = mach.name
        # resource bindings of the instances running this compilation (Runtime.launch
        # ``resources=``): a resource written ``r`` in the machine is ``bind[r]`` in the
        # scheduler; expressions keep the written names (free(r) maps them)
        self.bind: dict[str, str] = dict(bind) if bind else {}
        self.model = mach
        self.dt = dt
        self.params = list(mach.params)
        self.inputs = {v.name for v in mach.inputs}
        self.outputs = {v.name for v in mach.outputs}
        self.var_specs = list(mach.params) + list(mach.inputs) + list(mach.outputs) + list(
            mach.vars)
        self.types = {v.name: v.type for v in self.var_specs if v.type in TYPES}
        names = {v.name for v in self.var_specs}
        resources = set(mach.resources)
        self._collect_uses(mach.body, resources)
        self.resources = resources
        self.scope = Scope(names, resources, set(program.machines))
        self.tscope = Scope(names, resources, set(program.machines), allow_event=True)
        self.defaults = [(v, compile_expr(v.default, self.scope) if v.default is not None
                          else None) for v in self.var_specs]
        ok, val = constant(mach.priority)
        self.prio_c = float(val) if ok and isinstance(val, (int, float)) else (
            1.0 if mach.priority is None else None)
        self.prio_f = None if self.prio_c is not None else compile_expr(mach.priority,
                                                                        self.scope)
        # a priority reading only never-assigned names and calling nothing keeps its value:
        # evaluated once per instance (precompiled), not every tick
        self.prio_static = self.prio_f is not None and _static_expr(
            mach.priority, _assigned_names(mach), set(self.inputs))
        if mach.body is None:
            raise HptsRuntimeError(f"machine {mach.name} has no states", mach.loc)
        self.regions: list[CRegion] = []
        self.states: list[CState] = []
        self.top = self._region(mach.body, None, "", 0)
        self.uses_any = any(s.uses for s in self.states)
        self._inherit()
        for s in self.states:
            s.sub_uses = self._sub_uses(s)
            s.enter_res = _cfg_uses(s.init_cfg) | _cfg_inherited(s.init_cfg)
            s.init_uses = tuple(r for st in _cfg_states(s.init_cfg) for r in st.uses)
            s.init_inh = _cfg_inherited(s.init_cfg)
            if s.min_f is None and s.max_f is None and s.every_f is None and not any(
                    tr.after_f is not None for tr in s.transitions):
                mn, mx = s.min_c or 0, s.max_c
                s.static = (mn, mx, s.every_c or 0, _due(s, mn, mx, None))
            else:
                s.static = None
        for s in self.states:
            for tr in s.transitions:
                tr.neutral = (tr.target is not None and not s.sub_uses and not
                              _cfg_uses(tr.target.init_cfg) and not tr.target.inherited)
        self.primitives = primitive_names(mach)

    # -- building ----------------------------------------------------------
    def _collect_uses(self, region: m.Region | None, acc: set) -> None:
        if region is None:
            return
        for st in region.states.values():
            acc.update(st.uses)
            for r in st.regions:
                self._collect_uses(r, acc)

    def _duration(self, e: m.Expr | None, what: str):
        if e is None:
            return None, None
        ok, val = constant(e)
        if ok:
            return self._ticks(val, e.loc, what), None
        return None, compile_expr(e, self.scope)

    def _ticks(self, val: object, loc: m.Loc, what: str) -> int:
        if not isinstance(val, (int, float)) or isinstance(val, bool) or not math.isfinite(val):
            raise HptsRuntimeError(f"{what} must be a number of seconds, got a {describe(val)}",
                                   loc)
        if val < 0:
            raise HptsRuntimeError(f"{what} must not be negative ({val})", loc)
        return max(0, math.ceil(val / self.dt - 1e-9))

    def _region(self, reg: m.Region, parent: CState | None, prefix: str, depth: int) -> CRegion:
        cr = CRegion()
        cr.name, cr.parent, cr.depth = reg.name, parent, depth
        cr.path = prefix
        cr.states = {}
        cr.adaptations = []
        self.regions.append(cr)
        for st in reg.states.values():
            cs = CState()
            cs.model, cs.name, cs.loc, cs.region, cs.depth = st, st.name, st.loc, cr, depth
            cs.final, cs.uninterruptible, cs.adaptation = st.final, st.uninterruptible, \
                st.adaptation
            cs.adaptation_for = frozenset(self._bound(st.adaptation_for))
            cs.uses = frozenset(self._bound(st.uses))
            cs.inherited = frozenset(self._bound(st.inherited)) | cs.uses
            cs.min_c, cs.min_f = self._duration(st.min_duration, "minimum duration")
            cs.max_c, cs.max_f = self._duration(st.max_duration, "maximum duration")
            cs.every_c, cs.every_f = self._duration(st.every, "period")
            cs.entry = compile_actions(st.entry, self.scope)
            cs.during = compile_actions(st.during, self.scope)
            cs.exit = compile_actions(st.exit, self.scope)
            cr.states[st.name] = cs
            self.states.append(cs)
            if cs.adaptation:
                cr.adaptations.append(cs)
            cs.regions = []
            for sub in st.regions:
                sub_prefix = f"{prefix}/{st.name}.{sub.name}" if prefix else f"{st.name}.{sub.name}"
                cs.regions.append(self._region(sub, cs, sub_prefix, depth + 1))
        init = reg.initial or next((n for n, s in reg.states.items() if s.initial), None)
        if init is None or init not in cr.states:
            raise HptsRuntimeError(f"region {reg.name or self.name} has no initial state",
                                   reg.loc)
        cr.initial = cr.states[init]
        for order, (st, cs) in enumerate(zip(reg.states.values(), cr.states.values())):
            cs.transitions, cs.by_event, cs.polled = [], {}, False
            for k, t in enumerate(st.transitions):
                tr = CTrans()
                tr.model, tr.source, tr.loc, tr.event, tr.timeout = t, cs, t.loc, t.event, \
                    t.timeout
                tr.order = order * 10000 + k
                tr.index = k
                if t.target == m.RESUME:
                    tr.target = None
                elif t.target in cr.states:
                    tr.target = cr.states[t.target]
                else:
                    raise HptsRuntimeError(f"transition to unknown state {t.target!r}", t.loc)
                tr.guard = compile_expr(t.guard, self.scope) if t.guard is not None else None
                tr.after_c, tr.after_f = self._duration(t.after, "after delay")
                ok, val = constant(t.preference)
                if t.preference is None:
                    tr.pref_c, tr.pref_f = 1.0, None
                elif ok:
                    tr.pref_c, tr.pref_f = self._pref(val, t.preference.loc), None
                else:
                    tr.pref_c, tr.pref_f = None, compile_expr(t.preference, self.scope)
                tr.actions = compile_actions(t.actions, self.tscope)
                tr.why = _why(t)
                if t.timeout and cs.max_c is None and cs.max_f is None:
                    raise HptsRuntimeError(
                        f"'on timeout' in state {cs.name} which has no maximum duration", t.loc)
                cs.transitions.append(tr)
                if t.event is not None:
                    cs.by_event.setdefault(t.event, []).append(tr)
                elif t.guard is not None and not t.timeout:
                    cs.polled = True
        for cs in cr.states.values():
            cs.init_cfg = None
        return cr

    def _bound(self, names):
        """Resource names as the scheduler sees them (``bind`` applied)."""
        b = self.bind
        return [b.get(r, r) for r in names] if b else names

    @staticmethod
    def _pref(val: object, loc: m.Loc) -> float:
        if not isinstance(val, (int, float)) or isinstance(val, bool) or not math.isfinite(val):
            raise HptsRuntimeError(f"preference must be a number, got a {describe(val)}", loc)
        if not 0.0 <= val <= 1.0:
            raise HptsRuntimeError(f"preference must be in [0, 1], got {val}", loc)
        return float(val)

    def _sub_uses(self, s: CState) -> frozenset:
        acc = set(s.uses)
        for r in s.regions:
            for c in r.states.values():
                acc |= self._sub_uses(c)
        return frozenset(acc)

    def _inherit(self) -> None:
        """inherited(S) = uses(S) + inherited of its resource-using successors and of the
        initial states of its regions (fixed point), unless the compiler gave it."""

        def init_cfg(s: CState):
            if s.init_cfg is None:
                s.init_cfg = (s, tuple(init_cfg(r.initial) for r in s.regions))
            return s.init_cfg

        for s in self.states:
            init_cfg(s)
        given = {s: bool(s.model.inherited) for s in self.states}
        changed = True
        while changed:
            changed = False
            for s in self.states:
                if given[s] or not (s.uses or s.regions):
                    continue
                acc = set(s.inherited)
                for tr in s.transitions:
                    t = tr.target
                    if t is not None and t is not s and t.inherited and (t.uses or t.regions):
                        acc |= t.inherited
                for r in s.regions:
                    acc |= r.initial.inherited
                if len(acc) != len(s.inherited):
                    s.inherited = frozenset(acc)
                    changed = True


def _model_nodes(x: object):
    if isinstance(x, (m.Expr, m.Action, m.Machine, m.Region, m.State, m.Transition, m.Var)):
        yield x
        for v in vars(x).values():
            yield from _model_nodes(v)
    elif isinstance(x, list):
        for v in x:
            yield from _model_nodes(v)
    elif isinstance(x, dict):
        for v in x.values():
            yield from _model_nodes(v)


def _assigned_names(mach: m.Machine) -> set[str]:
    out = set()
    for n in _model_nodes(mach):
        if isinstance(n, m.Assign) and isinstance(n.target, m.Name):
            out.add(n.target.name)
        elif isinstance(n, m.Start) and n.var:
            out.add(n.var)
    return out


def _static_expr(e: m.Expr, assigned: set[str], inputs: set[str]) -> bool:
    for n in _model_nodes(e):
        if isinstance(n, m.Call):
            return False
        if isinstance(n, m.Name) and (n.name in assigned or n.name in inputs or
                                      n.name == "event"):
            return False
    return True


def _why(t: m.Transition) -> str:
    parts = []
    if t.event:
        parts.append(f"on {t.event}")
    if t.timeout:
        parts.append("timeout")
    if t.after is not None:
        ok, v = constant(t.after)
        parts.append(f"after {v:g}s" if ok and isinstance(v, (int, float)) else
                     f"after {expr_text(t.after)}")
    if t.guard is not None:
        parts.append(f"when {expr_text(t.guard)}")
    return " ".join(parts) or "immediately"


def _due(st: CState, min_t: int, max_t: int | None, after: list | None) -> int | None:
    """Ticks after entry when the first non-event transition may fire (None: never;
    until then the state's region is not evaluated unless an event arrives)."""
    due = None
    for i, tr in enumerate(st.transitions):
        if tr.event is not None:
            continue
        if tr.timeout:
            d = max_t
        else:
            a = tr.after_c if tr.after_c is not None else (after[i] if after is not None
                                                            else 0)
            d = max(a or 0, min_t)
        if d is not None and (due is None or d < due):
            due = d
    return due


def _cfg_states(cfg) -> list[CState]:
    out = [cfg[0]]
    for sub in cfg[1]:
        out.extend(_cfg_states(sub))
    return out


def _cfg_uses(cfg) -> frozenset:
    acc = set(cfg[0].uses)
    for sub in cfg[1]:
        acc |= _cfg_uses(sub)
    return frozenset(acc)


def _cfg_inherited(cfg) -> frozenset:
    acc = set(cfg[0].inherited)
    for sub in cfg[1]:
        acc |= _cfg_inherited(sub)
    return frozenset(acc)


# --------------------------------------------------------------------------
# instances
# --------------------------------------------------------------------------


class Slot:
    """An active region of a machine instance and its current state."""

    __slots__ = ("inst", "region", "state", "entered", "min_t", "max_t", "after", "next_during",
                 "every_t", "subs", "parent", "alive", "polled", "ev_tick")

    def __init__(self, inst: Instance, region: CRegion, parent: Slot | None):
        self.inst, self.region, self.parent = inst, region, parent
        self.state: CState | None = None
        self.subs: list[Slot] = []
        self.alive = True
        self.polled = False
        self.ev_tick = -1
        self.after = None

    def walk(self):
        """This slot and every active sub-slot, pre-order (outermost first)."""
        yield self
        for s in self.subs:
            yield from s.walk()

    def post_order(self):
        """Every active sub-slot before its parent (the order of exit actions)."""
        for s in self.subs:
            yield from s.post_order()
        yield self

    def config(self):
        return (self.state, tuple(s.config() for s in self.subs))

    def label(self) -> str:
        return self.inst.name + ("/" + self.region.path if self.region.path else "")


class MachineHandle(RuntimeValue):
    """A behaviour's handle on a machine instance: ``.done .state .priority
    .name`` and its inputs/outputs; ``h.input = v`` and ``h.priority = p`` write."""

    __slots__ = ("_inst",)
    kind = "machine handle"

    def __init__(self, inst: Instance):
        self._inst = inst

    @property
    def name(self) -> str:
        return self._inst.name

    @property
    def done(self) -> bool:
        return self._inst.finished

    @property
    def state(self) -> str | None:
        top = self._inst.top
        return top.state.name if top is not None and top.state is not None else None

    @property
    def running(self) -> bool:
        return not self._inst.stopped

    def configuration(self) -> dict[str, str]:
        """``{region path: state name}`` of every active region ("" = top)."""
        if self._inst.top is None:
            return {}
        return {s.region.path: s.state.name for s in self._inst.top.walk()}

    @property
    def vars(self) -> dict:
        return dict(self._inst.vars)

    def hpts_field(self, name: str) -> object:
        inst = self._inst
        if name == "done":
            return inst.finished
        if name == "state":
            return self.state
        if name == "priority":
            return inst.rt._priority(inst)
        if name == "name":
            return inst.name
        if name == "running":
            return not inst.stopped and not inst.suspended
        if name in inst.cm.outputs or name in inst.cm.inputs:
            return inst.vars[name]
        raise KeyError(name)

    def __repr__(self) -> str:
        return f"<machine {self._inst.name} {self.state}>"


class Instance:
    """A running machine; also the context its expressions are evaluated in."""

    __slots__ = ("rt", "cm", "name", "order", "vars", "local", "event_args", "rng", "parent",
                 "children", "handle", "suspended", "stopped", "finished", "prio_override",
                 "prio_val", "prio_tick", "res_count", "held", "hold_since", "history",
                 "targeted", "top", "entered_yet", "seq")

    def __init__(self, rt: Runtime, cm: CMachine, order: int, parent: Instance | None):
        self.rt, self.cm, self.order, self.parent = rt, cm, order, parent
        self.name = f"{cm.name}#{order}"
        self.vars: dict = {}
        self.local: dict = {}
        self.event_args: list = []
        self.rng = rt.rng
        self.children: list[Instance] = []
        self.handle = MachineHandle(self)
        self.suspended = self.stopped = self.finished = False
        self.prio_override = None
        self.prio_val, self.prio_tick = 1.0, -1
        self.res_count: dict[str, int] = {}
        self.held: set[str] = set()
        self.hold_since: dict[str, int] = {}
        self.history: dict[str, tuple] = {}
        self.targeted: dict | None = None
        self.top: Slot | None = None
        self.entered_yet = False
        self.seq = 0

    # -- the expression context (hpts.expr) ----------------------------------
    def write(self, name: str, value: object, loc: m.Loc) -> None:
        t = self.cm.types.get(name)
        if t is not None and value is not None and not TYPES[t](value):
            raise HptsRuntimeError(f"{name} is a {t}, cannot hold a {describe(value)}", loc)
        self.local[name] = value
        self.rt._write(self, name, value, loc)

    def write_field(self, target: object, name: str, value: object, loc: m.Loc,
                    text: str) -> None:
        if not isinstance(target, MachineHandle):
            raise HptsRuntimeError(f"cannot set {text}.{name}: {text} is a {describe(target)}, "
                                   "not a child machine", loc)
        child = target._inst
        if name == "priority":
            if not TYPES["number"](value) or not math.isfinite(value):
                raise HptsRuntimeError(f"priority must be a number, got a {describe(value)}",
                                       loc)
            self.rt._write(child, "@priority", float(value), loc)
        elif name in child.cm.inputs:
            child.write_checked(name, value, loc)
        else:
            raise HptsRuntimeError(f"{child.cm.name} has no input {name!r}", loc)

    def write_checked(self, name: str, value: object, loc: m.Loc) -> None:
        t = self.cm.types.get(name)
        if t is not None and value is not None and not TYPES[t](value):
            raise HptsRuntimeError(f"{name} is a {t}, cannot hold a {describe(value)}", loc)
        self.rt._write(self, name, value, loc)

    def call(self, name: str, args: list, kwargs: dict, loc: m.Loc) -> object:
        return self.rt._call(self, name, args, kwargs, loc)

    def free(self, r: str) -> bool:
        """``free(r)``: r could be taken now by this machine -- nobody holds it, or
        this machine does, or a weaker machine that can be sent to adaptation."""
        rt = self.rt
        if self.cm.bind:
            r = self.cm.bind.get(r, r)
        h = rt.holders.get(r)
        if h is None or h is self:
            return True
        return rt._free(self, r, h)

    def wanted(self, r: str) -> bool:
        if self.cm.bind:
            r = self.cm.bind.get(r, r)
        return self.rt._wanted_pred(self, r)

    def emit(self, event: str, args: list, to: object, loc: m.Loc, targeted: bool = False
             ) -> None:
        if targeted and to is None:
            return  # ``emit e to h`` before ``h`` was started: nobody to tell
        if to is not None and not isinstance(to, MachineHandle):
            raise HptsRuntimeError(f"emit {event} to a {describe(to)}: not a machine", loc)
        self.rt._emitted.append((event, args, to._inst if to is not None else None))

    def start(self, machine: str, args: list, kwargs: dict, priority: object,
              loc: m.Loc) -> MachineHandle:
        return self.rt._start_child(self, machine, args, kwargs, priority, loc)

    def control(self, verb: str, target: object, loc: m.Loc, text: str) -> None:
        if target is None:
            return  # nothing started yet: stopping it is a no-op
        if isinstance(target, TaskHandle):
            if verb == "stop":
                target.cancel()
            else:
                target.suspend(verb == "suspend")
            return
        if isinstance(target, MachineHandle):
            self.rt._controls.append((verb, target._inst))
            return
        raise HptsRuntimeError(f"cannot {verb} {text}: it is a {describe(target)}", loc)


# --------------------------------------------------------------------------
# the runtime
# --------------------------------------------------------------------------


class Runtime:
    """Runs a compiled :class:`~hpts.model.Program` (see the module docstring)."""

    def __init__(self, program: m.Program, host: Host | None = None, dt: float = 0.04,
                 seed: int = 0, hysteresis: Hysteresis | None = None,
                 listeners: Iterable[Callable[[dict], None]] = (), keep_explain: bool = False,
                 pause_gc: bool = True):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        self.program = program
        self.host = host if host is not None else Host()
        self.dt = float(dt)
        self.seed = seed
        self.rng = np.random.Generator(np.random.PCG64(seed))
        self.hysteresis = hysteresis or Hysteresis()
        self._min_hold_ticks = math.ceil(self.hysteresis.min_hold / self.dt - 1e-9)
        self.listeners: list[Callable[[dict], None]] = list(listeners)
        self.keep_explain = keep_explain
        self.pause_gc = pause_gc
        self.explain_log: list[list[dict]] = []
        self.tick = 0
        self.machines: dict[str, CMachine] = {}
        for name, mach in program.machines.items():
            self.machines[name] = CMachine(mach, program, self.dt)
        missing = sorted({p for cm in self.machines.values() for p in cm.primitives
                          if not self.host.has(p)})
        if missing:
            raise HptsRuntimeError(f"the host has no primitive {', '.join(missing)}")
        self.instances: list[Instance] = []
        self.by_name: dict[str, Instance] = {}
        self.holders: dict[str, Instance] = {}
        self._count = 0
        self._polled: dict[Slot, None] = {}
        self._wake: dict[int, list[Slot]] = {}
        self._listen: dict[str, dict[Slot, None]] = {}
        self._during: dict[Slot, None] = {}
        self._emitted: list[tuple[str, list, Instance | None]] = []
        self._external: list[tuple[int, int, str, list]] = []
        self._ext_seq = 0
        self._events: dict[str, list] = {}
        self._buf: dict[tuple[Instance, str], tuple[object, m.Loc, int]] = {}
        self._seq = 0
        # who wrote each variable this tick: (instance, name) -> (writing instance, its
        # region, location); one region (with its ancestors) of one machine per tick
        self._tick_writes: dict[tuple[Instance, str], tuple[Instance, CRegion, m.Loc]] = {}
        self._writer: tuple[Instance, CRegion] | None = None
        self._released_since: dict[tuple[Instance, str], int] = {}  # see _release
        self._controls: list[tuple[str, Instance]] = []
        self._starts: list[Instance] = []
        self._wanted: dict[str, float] = {}
        self._res_before: dict[str, Instance | None] = {}
        self._explain: list[dict] = []
        self._in_step = False
        self._targeted: list[Instance] = []
        self._waiting: list[Instance] = []
        self._ticking = False
        self._adapt_cache: dict = {}
        self._adapt_tick = -1
        self._bound_cms: dict[tuple, CMachine] = {}  # (machine, bindings) -> compiled
        self.record_explain = True
        h = type(self.host)
        self._host_hooks = bool(self.host.sources) or any(
            getattr(h, k) is not getattr(Host, k) for k in ("begin_tick", "poll", "on_event"))

    # -- public API -------------------------------------------------------
    @property
    def time(self) -> float:
        """Time of the next tick, ``tick * dt`` seconds."""
        return self.tick * self.dt

    def launch(self, machine: str, args: dict | None = None, priority: float | None = None,
               parent: Instance | None = None,
               resources: dict[str, str] | None = None) -> MachineHandle:
        """Create an instance of ``machine`` and enter its initial configuration.

        ``resources`` binds the resource names written in the machine to the names
        the scheduler uses for this instance: ``{"vision": "sara.vision"}`` makes its
        states ``uses vision`` hold ``sara.vision`` (and ``free(vision)`` ask about
        it), so two instances bound to different names never compete while two
        bound to the same name do.  The machines it starts inherit its bindings.
        Unbound names are used as written; a binding names any resource (one the
        machine does not use is harmless: its children may)."""
        bind = _check_bindings(resources)
        inst = self._create(machine, list(), dict(args or {}), priority, None, parent,
                            bind=bind)
        if self._in_step:
            self._starts.append(inst)
        else:
            self._in_step = True  # entry actions are a phase: buffered writes
            self._tick_writes.clear()
            try:
                self._enter_initial(inst)
                self._flush()
            finally:
                self._in_step = False
                self._buf.clear()
                self._tick_writes.clear()
            self._emit_resources()
        return inst.handle

    def post(self, event: str, args: Iterable = (), at: float | None = None) -> None:
        """Queue an external event for the tick at time ``at`` (default: the next tick)."""
        if not isinstance(event, str) or not event:
            raise ValueError("an event needs a name")
        tick = self.tick if at is None else max(self.tick, math.ceil(at / self.dt - 1e-9))
        if at is not None and not math.isfinite(at):
            raise ValueError(f"event time must be finite, got {at}")
        self._ext_seq += 1
        heapq.heappush(self._external, (tick, self._ext_seq, event, list(args)))

    def run(self, duration: float, on_tick: Callable[[Runtime], None] | None = None) -> None:
        """Run ``duration`` seconds (rounded to whole ticks)."""
        n = max(0, round(duration / self.dt))
        for _ in range(n):
            if on_tick is not None:
                on_tick(self)
            self.step()

    def explain(self) -> str:
        """Who bid for what at the last tick, with which weights, who won."""
        return format_explain(self.explanation(), self.tick - 1, self.dt)

    def explanation(self) -> list[dict]:
        """The last tick's decisions as dicts: uncontested transitions
        ``{"machine", "bid", "weight", "result"}`` and resource decisions
        ``{"component": [{"machine", "priority", "options", "chosen", "kind"}],
        "exact"}``."""
        out = []
        for r in self._explain:
            if len(r) == 3:
                inst, best, w = r
                for p in best:
                    out.append({"machine": inst.name, "bid": _move_label(p),
                                "weight": w * p[2], "result": "fires"})
                continue
            parts, comp, choice, exact = r
            rec = []
            for i in comp:
                p = parts[i]
                o = p.options[choice[i]]
                rec.append({"machine": p.name, "priority": p.priority,
                            "options": [(_option_label(x), x.weight, sorted(x.holds))
                                        for x in p.options],
                            "chosen": _option_label(o), "kind": o.kind})
            out.append({"component": rec, "exact": exact})
        return out

    def handle(self, name: str) -> MachineHandle:
        return self.by_name[name].handle

    # -- tick -------------------------------------------------------------
    def step(self) -> None:
        """One tick (phases in the module docstring)."""
        t = self.tick
        now = t * self.dt
        self._in_step = self._ticking = True
        self._explain = []
        if self._tick_writes:
            self._tick_writes.clear()
        if self._released_since:
            self._released_since.clear()
        gc_was = self.pause_gc and gc.isenabled()
        if gc_was:
            gc.disable()
        try:
            if self._host_hooks:
                self.host.begin_tick(now, self.dt)
            if self._emitted or self._host_hooks or (self._external and
                                                     self._external[0][0] <= t):
                self._deliver(t, now)
            elif self._events or self._targeted:
                self._events = {}
                for inst in self._targeted:
                    inst.targeted = None
                self._targeted = []
            props = self._propose(t)
            self._wanted_next = _NO_WRITES  # _resolve puts a new dict here
            moves = self._schedule(t, props) if props else None
            self._wanted = self._wanted_next
            if moves:
                self._execute(t, now, moves)
            if self._during:
                self._run_during(t)
            if self._controls or self._starts or self._waiting:
                self._end_of_tick()
            if self._res_before:
                self._emit_resources()
        finally:
            self._in_step = self._ticking = False
            if self._buf:
                self._buf.clear()
            if gc_was:
                gc.enable()
        if self.keep_explain:
            self.explain_log.append(self.explanation())
        self.tick = t + 1

    # -- phase 1 ----------------------------------------------------------
    def _deliver(self, t: int, now: float) -> None:
        events: dict[str, list] = {}
        for inst in self._targeted:
            inst.targeted = None
        self._targeted = []
        queued = self._emitted
        self._emitted = []
        for name, args in self.host.poll(now):
            queued.append((name, args, None))
        ext = self._external
        while ext and ext[0][0] <= t:
            _, _, name, args = heapq.heappop(ext)
            queued.append((name, args, None))
        for name, args, target in queued:
            if target is None:
                events.setdefault(name, args)
            else:
                if target.targeted is None:
                    target.targeted = {}
                    self._targeted.append(target)
                target.targeted.setdefault(name, args)
            if self._host_hooks:
                self.host.on_event(name, args)
            if self.listeners:
                rec = {"t": now, "event": name, "args": args}
                if target is not None:
                    rec["to"] = target.name
                self._record(rec)
        self._events = events

    # -- phase 2 ----------------------------------------------------------
    def _propose(self, t: int) -> dict:
        props: dict[Instance, list] = {}
        ev = self._evaluate
        if self._polled:
            for slot in list(self._polled):
                ev(slot, t, props)
        wake = self._wake.pop(t, None)
        if wake:
            for slot in wake:
                if slot.alive and not slot.polled:
                    slot.polled = True
                    self._polled[slot] = None
                    ev(slot, t, props)
        if self._events:
            listen = self._listen
            for name in self._events:
                d = listen.get(name)
                if d:
                    for slot in list(d):
                        ev(slot, t, props)
        for inst in self._targeted:
            if inst.targeted:
                for name in inst.targeted:
                    for slot in list(self._listen.get(name, ())):
                        if slot.inst is inst:
                            ev(slot, t, props)
        return props

    def _evaluate(self, slot: Slot, t: int, props: dict) -> None:
        if slot.ev_tick == t or not slot.alive:
            return
        slot.ev_tick = t
        inst = slot.inst
        if inst.suspended or inst.stopped:
            return
        age = t - slot.entered
        found = None
        for tr in slot.state.transitions:
            args = ()
            if tr.timeout:
                if slot.max_t is None or age < slot.max_t:
                    continue
            else:
                if age < slot.min_t:
                    continue
                e = tr.event
                if e is not None:
                    events = self._events
                    if e in events:
                        args = events[e]
                    else:
                        targeted = inst.targeted
                        if targeted and e in targeted:
                            args = targeted[e]
                        else:
                            continue
                a = tr.after_c
                if a is not None:
                    if age < a:
                        continue
                elif tr.after_f is not None and age < slot.after[tr.index]:
                    continue
            g = tr.guard
            if g is not None and not g(inst):
                continue
            pref = tr.pref_c
            if pref is None:
                pref = CMachine._pref(tr.pref_f(inst), tr.loc)
            if found is None:
                found = props.get(inst)
                if found is None:
                    found = props[inst] = []
            found.append((slot, tr, pref, args))

    # -- phase 3 ----------------------------------------------------------
    def _priority(self, inst: Instance) -> float:
        t = self.tick
        if inst.prio_tick >= t:
            return inst.prio_val
        if inst.prio_override is not None:
            v = inst.prio_override
        elif inst.cm.prio_c is not None:
            v = inst.cm.prio_c
        else:
            local, inst.local = inst.local, _NO_WRITES  # may run inside an action sequence
            try:
                v = inst.cm.prio_f(inst)
            finally:
                inst.local = local
            cls = v.__class__
            if (cls is not float and cls is not int) or v != v or v == _INF or v == -_INF:
                raise HptsRuntimeError(f"priority of {inst.name} must be a number, got a "
                                       f"{describe(v)}", inst.cm.model.priority.loc)
        inst.prio_val = float(v)
        inst.prio_tick = _FOREVER if (inst.cm.prio_static or inst.prio_override is not None or
                                      inst.cm.prio_c is not None) else t
        return inst.prio_val

    def _best_moves(self, plist: list) -> list:
        """Per slot the best proposal (weight, then source order); outer wins."""
        if len(plist) == 1:
            return plist
        best: dict[Slot, tuple] = {}
        for p in plist:
            b = best.get(p[0])
            if b is None or p[2] > b[2]:
                best[p[0]] = p
        if len(best) == 1:
            return list(best.values())
        chosen = sorted(best.values(), key=lambda p: p[0].region.depth)
        out: list = []
        for p in chosen:
            if not any(_inside(p[0], q[0]) for q in out):
                out.append(p)
        return out

    def _schedule(self, t: int, props: dict) -> list:
        moves: list = []
        bidders: list = []
        for inst, plist in props.items():
            best = self._best_moves(plist)
            if not inst.cm.uses_any or all(p[1].neutral for p in best):
                for p in best:
                    moves.append((inst, p[0], p[1], p[3], None))
                if self.record_explain:  # formatted later, by explanation()
                    self._explain.append((inst, best, inst.prio_val if inst.prio_tick >= t
                                          else self._priority(inst)))
                continue
            bidders.append((inst, plist))
        if bidders:
            bidders = self._uncontested(bidders, moves)
        if bidders:
            self._resolve(t, bidders, moves)
        return moves

    def _uncontested(self, bidders: list, moves: list) -> list:
        """Accept at once the bidders alone on every resource they touch (nobody
        else asks for it, nobody else holds it); return the others."""
        demand: dict[str, int] = {}
        needs_of = []
        for inst, plist in bidders:
            needs: set = set()
            for q in plist:
                tgt = q[1].target
                if tgt is not None:
                    needs |= tgt.enter_res
                else:
                    cfg = self._target_cfg(inst, q[0], q[1])
                    needs |= _cfg_uses(cfg) | _cfg_inherited(cfg)
            for r in needs:
                demand[r] = demand.get(r, 0) + 1
            needs_of.append(needs)
        rest = []
        holders = self.holders
        for (inst, plist), needs in zip(bidders, needs_of):
            alone = True
            for r in needs:
                h = holders.get(r)
                if demand[r] != 1 or (h is not None and h is not inst):
                    alone = False
                    break
            if alone:
                for r in inst.held:
                    if demand.get(r, 0) != (1 if r in needs else 0):
                        alone = False
                        break
            if not alone:
                rest.append((inst, plist))
                continue
            best = self._best_moves(plist)
            for p in best:
                moves.append((inst, p[0], p[1], p[3], None))
            if self.record_explain:
                self._explain.append((inst, best, self._priority(inst)))
        return rest

    def _go_options(self, inst: Instance, plist: list) -> list[sched.Option]:
        p = self._priority(inst)
        if len(plist) == 1:  # the common case: one fireable transition
            holds, admit = self._after(inst, plist)
            o = sched.Option("go", p * plist[0][2], holds, admit - holds, plist)
            if plist[0][1].target is None and self.record_explain:
                o.label = self._resume_label(inst, plist[0])
            return [o]
        by_slot: dict[Slot, list] = {}
        for q in plist:
            by_slot.setdefault(q[0], []).append(q)
        slots = sorted(by_slot, key=lambda s: s.region.depth)
        for s in slots:
            by_slot[s].sort(key=lambda q: (-q[2], q[1].order))
        combos: list[list] = [[]]
        for s in slots:
            nxt = []
            for c in combos:
                for q in by_slot[s][:4] + [None]:
                    nxt.append(c + [q])
                    if len(nxt) >= 64:
                        break
            combos = nxt
        opts = []
        for c in combos:
            mv = [q for q in c if q is not None]
            if not mv:
                continue
            if any(_inside(a[0], b[0]) for a in mv for b in mv if a is not b):
                continue
            holds, admit = self._after(inst, mv)
            w = sum(p * q[2] for q in mv)
            opts.append(sched.Option("go", w, holds, admit - holds, mv))
        opts.sort(key=lambda o: -o.weight)  # stable: source order among equal weights
        return opts

    def _resume_label(self, inst: Instance, q) -> str:
        cfg = self._target_cfg(inst, q[0], q[1])
        return f"{q[1].source.name} -> resume ({cfg[0].name})"

    def _after(self, inst: Instance, moves: list) -> tuple[frozenset, frozenset]:
        cnt = dict(inst.res_count)
        admit: set = set()
        for slot, tr, _pref, _args in moves:
            if slot.subs:
                for s in slot.walk():
                    for r in s.state.uses:
                        cnt[r] -= 1
            else:
                for r in slot.state.uses:
                    cnt[r] -= 1
            tgt = tr.target
            if tgt is not None:
                for r in tgt.init_uses:
                    cnt[r] = cnt.get(r, 0) + 1
                admit |= tgt.init_inh
                continue
            cfg = self._target_cfg(inst, slot, tr)
            for st in _cfg_states(cfg):
                for r in st.uses:
                    cnt[r] = cnt.get(r, 0) + 1
            admit |= _cfg_inherited(cfg)
        return frozenset(r for r, c in cnt.items() if c > 0), frozenset(admit)

    def _target_cfg(self, inst: Instance, slot: Slot, tr: CTrans):
        """The configuration a transition enters (``resume``: the remembered one)."""
        if tr.target is not None:
            return tr.target.init_cfg
        h = inst.history.get(slot.region.path)
        return h if h is not None else slot.region.initial.init_cfg

    def _adaptation_move(self, inst: Instance, res: frozenset):
        """The forced transition sending ``inst`` to an adaptation state that releases
        ``res``: ``(slot, adaptation state, released)`` or None (cached per tick)."""
        key = (inst, res)
        cache = self._adapt_cache
        if self._adapt_tick != self.tick:
            cache.clear()
            self._adapt_tick = self.tick
        elif key in cache:
            return cache[key]
        out = cache[key] = self._find_adaptation(inst, res)
        return out

    def _find_adaptation(self, inst: Instance, res: frozenset):
        top = inst.top
        if top is None or inst.stopped:
            return None
        slots = list(top.walk())
        for slot in reversed(slots):  # innermost first
            reg = slot.region
            if not reg.adaptations or slot.state.adaptation:
                continue
            sub = list(slot.walk())
            if any(s.state.uninterruptible for s in sub):
                continue
            anc, blocked = slot.parent, False
            while anc is not None:
                if anc.state.uninterruptible:
                    blocked = True
                    break
                anc = anc.parent
            if blocked:
                continue
            cnt = dict(inst.res_count)
            for s in sub:
                for r in s.state.uses:
                    cnt[r] -= 1
            released = frozenset(r for r in inst.held if cnt.get(r, 0) <= 0)
            if not res <= released:
                continue
            target = next((a for a in reg.adaptations if a.adaptation_for and
                           res <= a.adaptation_for), None)
            if target is None:
                target = next((a for a in reg.adaptations if not a.adaptation_for), None)
            if target is None:
                continue
            if _cfg_uses(target.init_cfg) & res:
                continue
            return slot, target, released | frozenset()
        return None

    def _yield_ok(self, inst: Instance, res: frozenset, t: int) -> bool:
        mh = self._min_hold_ticks
        if mh and any(t - inst.hold_since.get(r, t) < mh for r in res):
            return False
        return True

    def _resolve(self, t: int, bidders: list, moves: list) -> None:
        margin = self.hysteresis.margin
        parts: list[sched.Participant] = []
        index: dict[Instance, int] = {}
        for inst, plist in bidders:
            opts = self._go_options(inst, plist)
            opts.append(sched.Option("stay", 0.0, frozenset(inst.held)))
            index[inst] = len(parts)
            parts.append(sched.Participant(inst, inst.name, inst.order, self._priority(inst),
                                           opts))
        # holders of the resources wanted become participants
        wanted: set = set()
        for p in parts:
            for o in p.options:
                wanted |= o.holds | o.admit
        for r in sorted(wanted):
            h = self.holders.get(r)
            if h is not None and h not in index:
                index[h] = len(parts)
                parts.append(sched.Participant(h, h.name, h.order, self._priority(h), [
                    sched.Option("stay", 0.0, frozenset(h.held))]))
        # preempt options, for the holders of resources another participant asks for
        demand: dict[str, set] = {}
        for k, p in enumerate(parts):
            for o in p.options:
                if o.kind == "go":
                    for r in o.holds | o.admit:
                        demand.setdefault(r, set()).add(k)
        for k, p in enumerate(parts):
            inst = p.key
            contested = {r for r in inst.held if demand.get(r, ()) and demand[r] != {k}}
            if not contested:
                continue
            res = frozenset(contested)
            mv = self._adaptation_move(inst, res) if self._yield_ok(inst, res, t) else None
            if mv is None:
                continue
            slot, target, released = mv
            released = released - _cfg_uses(target.init_cfg)  # the adaptation state keeps
            p.yieldable = released
            p.options.append(sched.Option(
                "preempt", -(p.priority + margin), frozenset(inst.held - released), frozenset(),
                [(slot, None, 1.0, (), target, slot.state)]))
        parts.sort(key=lambda p: p.order)
        new_wanted: dict[str, float] = {}
        for comp in sched.components(parts):
            if len(comp) == 1:  # alone on its resources: its best option
                choice, exact = {comp[0]: 0}, True
            else:
                choice, exact = sched.solve_component(parts, comp, margin)
            for i in comp:
                p = parts[i]
                o = p.options[choice[i]]
                inst = p.key
                if o.kind == "go":
                    for q in o.moves:
                        moves.append((inst, q[0], q[1], q[3], None))
                elif o.kind == "preempt":
                    slot, target = o.moves[0][0], o.moves[0][4]
                    takers = self._takers(parts, comp, choice, i, inst.held - o.holds)
                    why = self._preempt_why(inst.held - o.holds, takers, p.priority)
                    moves.append((inst, slot, None, (), (target, why)))
                # a go option refused for resources: the holders learn they are wanted
                first = p.options[0]
                if first.kind == "go" and o is not first:
                    for r in first.holds - inst.held:
                        new_wanted[r] = max(new_wanted.get(r, -math.inf), p.priority)
            if self.record_explain:  # formatted on demand by explanation()
                self._explain.append((parts, comp, choice, exact))
        self._wanted_next = new_wanted

    def _takers(self, parts, comp, choice, i, released) -> list[tuple[str, float, frozenset]]:
        """Who takes what of ``released``: (machine, its weight, the resources it takes)."""
        out = []
        for j in comp:
            if j == i:
                continue
            o = parts[j].options[choice[j]]
            if o.kind == "go" and o.holds & released:
                out.append((parts[j].name, o.weight, o.holds & released))
        return out

    def _preempt_why(self, released, takers, prio) -> str:
        """``preempted: b taken by High#3 (2.0 > 1.0)`` -- only the resources taken (a
        resource released with them but wanted by nobody is not named)."""
        if not takers:
            return f"preempted: {', '.join(sorted(released))} released"
        margin = self.hysteresis.margin
        hold = _num(prio) + (f" + {_num(margin)}" if margin else "")
        return "preempted: " + "; ".join(
            f"{', '.join(sorted(res))} taken by {name} ({_num(w)} > {hold})"
            for name, w, res in takers)

    # -- predicates ---------------------------------------------------------
    def _free(self, inst: Instance, r: str, h: Instance) -> bool:
        t = self.tick
        ph = h.prio_val if h.prio_tick >= t else self._priority(h)
        pi = inst.prio_val if inst.prio_tick >= t else self._priority(inst)
        if ph + self.hysteresis.margin >= pi:
            return False
        res = frozenset((r,))
        return self._yield_ok(h, res, self.tick) and self._adaptation_move(h, res) is not None

    def _wanted_pred(self, inst: Instance, r: str) -> bool:
        return r in inst.held and self._wanted.get(r, -math.inf) > self._priority(inst)

    # -- phase 4 ----------------------------------------------------------
    def _execute(self, t: int, now: float, moves: list) -> None:
        self._adapt_tick = -1  # configurations change: forget the adaptation cache
        # order: launch order, outer slots first; drop moves inside an exited subtree
        if len(moves) > 1:
            moves.sort(key=lambda mv: (mv[0].order, mv[1].region.depth))
            kept: list = []
            last, mine = None, []  # slots moved for the current instance
            for mv in moves:
                if mv[0] is not last:
                    last, mine = mv[0], []
                if not mv[1].alive or any(_inside(mv[1], k) for k in mine):
                    continue
                mine.append(mv[1])
                kept.append(mv)
        else:
            kept = moves
        plans = []
        # exit phase
        for mv in kept:
            inst, slot, tr, _args, forced = mv
            st = slot.state
            if forced is not None:
                cfg = forced[0].init_cfg
            elif tr.target is not None:
                cfg = tr.target.init_cfg
            else:  # resume: the remembered configuration, or the initial state
                cfg = inst.history.pop(slot.region.path, None) or slot.region.initial.init_cfg
            saved = slot.config() if cfg[0].adaptation and not st.adaptation else None
            self._exit_subtree(inst, slot, t)
            if saved is not None:
                inst.history[slot.region.path] = saved
            plans.append((mv, st.name, cfg))
        if self._buf:
            self._flush()
        # transition actions
        for mv, _b, _c in plans:
            tr = mv[2]
            if tr is not None and tr.actions is not None:
                inst = mv[0]
                inst.event_args = mv[3]
                self._run(inst, tr.actions, mv[1].region)
        if self._buf:
            self._flush()
        # entry phase
        listeners = self.listeners
        for mv, before, cfg in plans:
            inst, slot, tr, _args, forced = mv
            self._enter(inst, slot, cfg, t)
            if listeners:
                if forced is not None:
                    why = forced[1]
                elif tr.target is None:
                    why = "resume" + (f" ({tr.why})" if tr.why != "immediately" else "")
                else:
                    why = tr.why
                rec = {"t": now, "machine": inst.name, "from": before, "to": cfg[0].name,
                       "why": why}
                if slot.region.path:
                    rec["path"] = slot.label()
                self._record(rec)
                for s in slot.walk():
                    if s is not slot:
                        self._record({"t": now, "machine": inst.name, "from": None,
                                      "to": s.state.name, "why": f"enter {s.parent.state.name}",
                                      "path": s.label()})
            if slot.parent is None and slot.state.final:
                inst.finished = True
        if self._buf:
            self._flush()

    def _run(self, inst: Instance, fn, region: CRegion) -> None:
        """Run one action sequence of ``inst`` written in ``region`` (the writer of the
        variables it assigns: see :meth:`_write`)."""
        self._seq += 1
        inst.seq = self._seq
        self._writer = (inst, region)
        inst.local.clear()
        try:
            fn(inst)
        finally:
            inst.local.clear()
            self._writer = None

    def _exit_subtree(self, inst: Instance, slot: Slot, t: int) -> None:
        if not slot.subs:  # atomic state: the common case
            st = slot.state
            if st.exit is not None:
                self._run(inst, st.exit, slot.region)
            self._unregister(slot)
            for r in st.uses:
                self._release(inst, r)
            return
        for s in slot.post_order():  # innermost first, regions in source order
            st = s.state
            if st.exit is not None:
                self._run(inst, st.exit, s.region)
            self._unregister(s)
            for r in st.uses:
                self._release(inst, r)
            if s is not slot:
                s.alive = False
        slot.subs = []

    def _enter(self, inst: Instance, slot: Slot, cfg, t: int) -> None:
        """Enter configuration ``cfg`` (nested (state, subconfigs)) in ``slot``,
        entry actions outermost first."""
        st, subs = cfg
        slot.state = st
        slot.entered = t
        slot.ev_tick = -1
        if st.static is not None:  # every duration a constant: precompiled
            slot.min_t, slot.max_t, slot.every_t, due = st.static
            slot.after = None
            slot.next_during = t
            for r in st.uses:
                self._acquire(inst, r, t)
            self._register(slot, t, due)
            if st.entry is not None:
                self._run(inst, st.entry, slot.region)
            if st.regions:
                self._enter_regions(inst, slot, st, subs, t)
            else:
                slot.subs = []
            return
        slot.min_t = st.min_c if st.min_c is not None else (
            self._dyn_ticks(inst, st.min_f, st.loc, "minimum duration") if st.min_f else 0)
        slot.max_t = st.max_c if st.max_c is not None else (
            self._dyn_ticks(inst, st.max_f, st.loc, "maximum duration") if st.max_f else None)
        if any(tr.after_f is not None for tr in st.transitions):
            slot.after = [self._dyn_ticks(inst, tr.after_f, tr.loc, "after delay")
                          if tr.after_f is not None else 0 for tr in st.transitions]
        else:
            slot.after = None
        slot.every_t = st.every_c if st.every_c is not None else (
            self._dyn_ticks(inst, st.every_f, st.loc, "period") if st.every_f else 0)
        slot.next_during = t
        for r in st.uses:
            self._acquire(inst, r, t)
        self._register(slot, t)
        if st.entry is not None:
            self._run(inst, st.entry, slot.region)
        self._enter_regions(inst, slot, st, subs, t)

    def _enter_regions(self, inst: Instance, slot: Slot, st: CState, subs, t: int) -> None:
        slot.subs = []
        for reg, sub in zip(st.regions, subs):
            child = Slot(inst, reg, slot)
            slot.subs.append(child)
            self._enter(inst, child, sub, t)

    def _dyn_ticks(self, inst: Instance, f, loc, what) -> int:
        local, inst.local = inst.local, _NO_WRITES
        try:
            return inst.cm._ticks(f(inst), loc, what)
        finally:
            inst.local = local

    def _register(self, slot: Slot, t: int, due: int | None | bool = False) -> None:
        st = slot.state
        for e in st.by_event:
            d = self._listen.get(e)
            if d is None:
                d = self._listen[e] = {}
            d[slot] = None
        if st.during is not None:
            self._during[slot] = None
        # polling starts when the earliest non-event transition can fire (its
        # ``after`` and the minimum duration elapsed): until then, nothing to evaluate
        slot.polled = False
        if due is False:
            due = _due(st, slot.min_t, slot.max_t, slot.after)
        if due is not None:
            wt = t + due
            if self._ticking and wt <= self.tick:  # entered during this tick: next one
                wt = self.tick + 1
            self._wake.setdefault(wt, []).append(slot)

    def _unregister(self, slot: Slot) -> None:
        st = slot.state
        for e in st.by_event:
            d = self._listen.get(e)
            if d is not None:
                d.pop(slot, None)
        self._during.pop(slot, None)
        if slot.polled:
            self._polled.pop(slot, None)
            slot.polled = False
        slot.ev_tick = -1

    def _acquire(self, inst: Instance, r: str, t: int) -> None:
        c = inst.res_count.get(r, 0)
        inst.res_count[r] = c + 1
        if c == 0:
            h = self.holders.get(r)
            if h is not None and h is not inst:
                raise HptsRuntimeError(f"internal: {r} would be held by {h.name} and {inst.name}")
            inst.held.add(r)
            # released and taken again by the same machine in this tick (Travelling ->
            # Follow, both using r): it never let go, the hold time keeps counting
            since = self._released_since.pop((inst, r), None) if self._ticking else None
            inst.hold_since[r] = t if since is None else since
            if r not in self._res_before:
                self._res_before[r] = self.holders.get(r)
            self.holders[r] = inst

    def _release(self, inst: Instance, r: str) -> None:
        c = inst.res_count.get(r, 0) - 1
        inst.res_count[r] = c
        if c <= 0:
            inst.res_count.pop(r, None)
            inst.held.discard(r)
            since = inst.hold_since.pop(r, None)
            if since is not None and self._ticking:
                self._released_since[(inst, r)] = since
            if self.holders.get(r) is inst:
                if r not in self._res_before:
                    self._res_before[r] = inst
                del self.holders[r]

    def _emit_resources(self) -> None:
        if not self._res_before:
            return
        changed = self._res_before
        self._res_before = {}
        if not self.listeners:
            return
        now = self.tick * self.dt
        for r in sorted(changed):
            h = self.holders.get(r)
            if h is not changed[r]:
                self._record({"t": now, "resource": r, "holder": h.name if h else None})

    def _run_during(self, t: int) -> None:
        for slot in list(self._during):
            inst = slot.inst
            if not slot.alive or inst.suspended or inst.stopped or t < slot.next_during:
                continue
            slot.next_during = t + max(1, slot.every_t)
            self._run(inst, slot.state.during, slot.region)
        self._flush()

    # -- writes -----------------------------------------------------------
    def _write(self, inst: Instance, name: str, value: object, loc: m.Loc) -> None:
        if not self._in_step:  # outside a tick (hot reload, defaults): immediate
            if name == "@priority":
                inst.prio_override = value
            else:
                inst.vars[name] = value
            return
        key = (inst, name)
        w = self._writer
        if w is not None:
            prev = self._tick_writes.get(key)
            if prev is None:
                self._tick_writes[key] = (w[0], w[1], loc)
            elif (prev[0] is not w[0] or (prev[1] is not w[1] and
                                          not _nested(prev[1], w[1]))):
                self._two_writers(inst, name, prev, w, loc)
        old = self._buf.get(key)
        if old is not None and old[2] != self._seq and not _same(old[0], value):
            shown = name if name != "@priority" else "priority"
            raise HptsRuntimeError(
                f"two different values written to {inst.name}.{shown} in one phase "
                f"({_show(old[0])} and {_show(value)})", loc, other=old[1])
        self._buf[key] = (value, loc, self._seq)

    def _two_writers(self, inst: Instance, name: str, prev: tuple, w: tuple,
                     loc: m.Loc) -> None:
        shown = name if name != "@priority" else "priority"
        if prev[0] is not w[0]:
            who = f"two machines, {prev[0].name} and {w[0].name}"
        else:
            who = (f"two parallel regions, {_region_label(inst, prev[1])} and "
                   f"{_region_label(inst, w[1])}")
        raise HptsRuntimeError(
            f"{inst.name}.{shown} written by {who}, in one tick (one region of one machine "
            "may write a variable per tick: otherwise their order would decide)", loc,
            other=prev[2])

    def _flush(self) -> None:
        buf = self._buf
        if not buf:
            return
        for (inst, name), (value, _loc, _s) in buf.items():
            if name == "@priority":
                inst.prio_override = value
                inst.prio_tick = -1
            else:
                inst.vars[name] = value
        buf.clear()

    # -- host calls -------------------------------------------------------
    def _call(self, inst: Instance, name: str, args: list, kwargs: dict, loc: m.Loc) -> object:
        fn = self.host.lookup(name)
        if fn is None:
            raise HptsRuntimeError(f"the host has no primitive {name!r}", loc)
        try:
            out = fn(CallContext(self.tick * self.dt, inst.name, self.rng), *args, **kwargs)
        except HptsRuntimeError:
            raise
        except Exception as exc:  # the host's failure, reported at the call site
            raise HptsRuntimeError(f"primitive {name}() failed: {type(exc).__name__}: {exc}",
                                   loc) from None
        return _behaviour_value(out, name, loc)

    # -- lifecycle ----------------------------------------------------------
    def _create(self, machine: str, args: list, kwargs: dict, priority, loc, parent,
                bind: dict[str, str] | None = None):
        cm = self.machines.get(machine)
        if cm is None:
            known = ", ".join(sorted(self.machines)) or "none"
            raise HptsRuntimeError(f"unknown machine {machine!r} (known: {known})", loc)
        if parent is not None and parent.cm.bind:  # a child inherits its parent's bindings
            bind = {**parent.cm.bind, **(bind or {})}
        if bind:
            cm = self._bound_machine(cm.model, self.program, bind, self._bound_cms, loc)
        self._count += 1
        inst = Instance(self, cm, self._count, parent)
        params = cm.params
        if len(args) > len(params):
            raise HptsRuntimeError(f"{machine} takes {len(params)} parameters, "
                                   f"{len(args)} given", loc or cm.loc)
        given = dict(zip((p.name for p in params), args))
        for k, v in kwargs.items():
            if k in given:
                raise HptsRuntimeError(f"{machine}: parameter {k!r} given twice", loc or cm.loc)
            if k not in {p.name for p in params} and k not in cm.inputs:
                raise HptsRuntimeError(f"{machine} has no parameter {k!r}", loc or cm.loc)
            given[k] = v
        for spec, f in cm.defaults:
            if spec.name in given:
                v = given[spec.name]
            elif f is not None:
                inst.local.clear()
                v = f(inst)
            elif any(spec is p for p in params):
                raise HptsRuntimeError(f"{machine}: missing parameter {spec.name!r}",
                                       loc or spec.loc)
            else:
                v = None
            t = cm.types.get(spec.name)
            if t is not None and v is not None and not TYPES[t](v):
                raise HptsRuntimeError(f"{machine}: {spec.name} is a {t}, got a {describe(v)}",
                                       loc or spec.loc)
            inst.vars[spec.name] = v
        if priority is not None:
            if not TYPES["number"](priority) or not math.isfinite(priority):
                raise HptsRuntimeError(f"priority must be a number, got a {describe(priority)}",
                                       loc or cm.loc)
            inst.prio_override = float(priority)
        self.instances.append(inst)
        self.by_name[inst.name] = inst
        if parent is not None:
            parent.children.append(inst)
        if self.listeners:
            rec = {"t": self.tick * self.dt, "launch": inst.name,
                   "machine_type": cm.name, "parent": parent.name if parent else None}
            if cm.bind:
                rec["resources"] = dict(sorted(cm.bind.items()))
            self._record(rec)
        return inst

    def _bound_machine(self, mach: m.Machine, program: m.Program, bind: dict[str, str],
                       cache: dict, loc=None) -> CMachine:
        """``mach`` compiled with resource bindings (cached per machine and bindings);
        two of its resources bound to one name are an error."""
        key = (mach.name, tuple(sorted(bind.items())))
        cm = cache.get(key)
        if cm is None:
            cm = CMachine(mach, program, self.dt, bind)
            seen: dict[str, str] = {}
            for r in sorted(cm.resources):
                g = bind.get(r, r)
                if g in seen:
                    raise HptsRuntimeError(
                        f"{mach.name}: resources {seen[g]} and {r} are both bound to {g!r}; "
                        "a machine's resources must stay distinct", loc or mach.loc)
                seen[g] = r
            cache[key] = cm
        return cm

    def _enter_initial(self, inst: Instance) -> bool:
        """Enter the initial configuration; False (and the launch waits) when one of its
        resources is held by another machine."""
        cfg = inst.cm.top.initial.init_cfg
        busy = sorted(r for r in _cfg_uses(cfg) if self.holders.get(r) not in (None, inst))
        if busy:
            if inst not in self._waiting:
                self._waiting.append(inst)
                if self.listeners:
                    self._record({"t": self.tick * self.dt, "waiting": inst.name, "for": busy})
            return False
        if inst in self._waiting:
            self._waiting.remove(inst)
        inst.top = Slot(inst, inst.cm.top, None)
        if self.listeners:
            self._record({"t": self.tick * self.dt, "machine": inst.name, "from": None,
                          "to": cfg[0].name, "why": "launch"})
        self._enter(inst, inst.top, cfg, self.tick)
        inst.entered_yet = True
        if self.listeners:
            for s in inst.top.walk():
                if s is not inst.top:
                    self._record({"t": self.tick * self.dt, "machine": inst.name,
                                  "from": None, "to": s.state.name, "why": "launch",
                                  "path": s.label()})
        if inst.top.state.final:
            inst.finished = True
        return True

    def _start_child(self, parent: Instance, machine: str, args: list, kwargs: dict,
                     priority, loc) -> MachineHandle:
        inst = self._create(machine, args, kwargs, priority, loc, parent)
        self._starts.append(inst)
        return inst.handle

    def _end_of_tick(self) -> None:
        for inst in list(self._waiting):  # launches waiting for their initial resources
            if inst.stopped:
                self._waiting.remove(inst)
            else:
                self._enter_initial(inst)
        self._flush()
        while self._controls or self._starts:
            controls, self._controls = self._controls, []
            for verb, inst in controls:
                if verb == "stop":
                    self._stop(inst)
                elif not inst.stopped:
                    inst.suspended = verb == "suspend"
            self._flush()
            starts, self._starts = self._starts, []
            for inst in starts:
                if not inst.stopped and not inst.entered_yet:
                    self._enter_initial(inst)
            self._flush()

    def _stop(self, inst: Instance) -> None:
        if inst.stopped:
            return
        for c in list(inst.children):
            self._stop(c)
        if inst.top is not None:
            self._exit_subtree(inst, inst.top, self.tick)
            inst.top.alive = False
        inst.stopped = True
        if self.listeners:
            self._record({"t": self.tick * self.dt, "stop": inst.name})

    def stop(self, handle: MachineHandle) -> None:
        """Stop a machine (and its children) from outside, at once."""
        self._stop(handle._inst)
        self._flush()
        self._emit_resources()

    # -- trace ------------------------------------------------------------
    def _record(self, rec: dict) -> None:
        for f in self.listeners:
            f(rec)

    # -- hot reload ---------------------------------------------------------
    def swap_program(self, program: m.Program) -> list[str]:
        """Swap in new machine definitions at a tick boundary (see :mod:`hpts.reload`).

        Each instance keeps its current states by name where they still exist
        (else the region's initial state) and its variables by name (new ones
        get their defaults).  Returns notes about what could not be kept.
        """
        if self._in_step:
            raise RuntimeError("swap_program is only allowed between ticks")
        new = {name: CMachine(mach, program, self.dt) for name, mach in program.machines.items()}
        missing = sorted({p for cm in new.values() for p in cm.primitives if not self.host.has(p)})
        if missing:
            raise HptsRuntimeError(f"the host has no primitive {', '.join(missing)}")
        notes: list[str] = []
        t = self.tick
        bound: dict[tuple, CMachine] = {}
        for inst in self.instances:  # bound compilations first: a clash changes nothing
            if inst.cm.bind and inst.cm.name in new:
                self._bound_machine(new[inst.cm.name].model, program, inst.cm.bind, bound)
        for inst in self.instances:
            cm = new.get(inst.cm.name)
            if cm is None:
                notes.append(f"{inst.name}: machine {inst.cm.name} is gone; kept the old one")
                continue
            if inst.cm.bind:  # a bound instance keeps its bindings
                cm = self._bound_machine(cm.model, program, inst.cm.bind, bound)
            if inst.stopped or inst.top is None:
                inst.cm = cm
                continue
            old_cfg = _names_cfg(inst.top.config())
            old_history = {path: _names_cfg(cfg) for path, cfg in inst.history.items()}
            for s in list(inst.top.walk()):
                self._unregister(s)
                for r in s.state.uses:
                    self._release(inst, r)
                s.alive = False
            inst.cm = cm
            inst.prio_tick = -1
            for spec, f in cm.defaults:
                if spec.name not in inst.vars:
                    inst.local.clear()
                    inst.vars[spec.name] = f(inst) if f is not None else None
            for name in [k for k in inst.vars if k not in cm.scope.variables]:
                del inst.vars[name]
            cfg = _resolve_cfg(cm.top, old_cfg, notes, inst.name)
            entered = {id(s): s for s in _cfg_states(cfg)}
            inst.top = Slot(inst, cm.top, None)
            self._rebuild(inst, inst.top, cfg, t, entered)
            inst.history = {}
            regions = {r.path: r for r in cm.regions}
            for path, named in old_history.items():  # remembered states, by name too
                if path in regions and named[0] in regions[path].states:
                    inst.history[path] = _resolve_cfg(regions[path], named, [], inst.name)
            inst.finished = inst.top.state.final
        self.machines.update(new)
        self._bound_cms = bound
        self.program = program
        self._buf.clear()
        self._emit_resources()
        return notes

    def _rebuild(self, inst: Instance, slot: Slot, cfg, t: int, entered) -> None:
        """Re-create a slot tree without running entry actions (hot reload)."""
        st, subs = cfg
        slot.state, slot.entered, slot.ev_tick = st, t, -1
        slot.min_t = st.min_c or 0
        slot.max_t = st.max_c
        slot.after = [0] * len(st.transitions) if any(
            tr.after_f is not None for tr in st.transitions) else None
        slot.every_t = st.every_c or 0
        slot.next_during = t
        for r in st.uses:
            h = self.holders.get(r)
            if h is not None and h is not inst:
                continue  # cannot take it: the state runs without it until it changes
            self._acquire(inst, r, t)
        self._register(slot, t)
        slot.subs = []
        for reg, sub in zip(st.regions, subs):
            child = Slot(inst, reg, slot)
            slot.subs.append(child)
            self._rebuild(inst, child, sub, t, entered)


def _check_bindings(resources) -> dict[str, str]:
    """``Runtime.launch(resources=...)``: a mapping of resource name -> name."""
    if resources is None:
        return {}
    if not isinstance(resources, dict) or not all(
            isinstance(k, str) and k and isinstance(v, str) and v
            for k, v in resources.items()):
        raise HptsRuntimeError("resources must map resource names to resource names "
                               f"(non-empty strings), got {resources!r}")
    return dict(resources)


def _names_cfg(cfg):
    st, subs = cfg
    return (st.name, {s[0].region.name: _names_cfg(s) for s in subs})


def _resolve_cfg(region: CRegion, named, notes: list, who: str):
    name, subs = named
    st = region.states.get(name)
    if st is None:
        notes.append(f"{who}: state {name} is gone; entered {region.initial.name}")
        return region.initial.init_cfg
    out = []
    for reg in st.regions:
        if reg.name in subs:
            out.append(_resolve_cfg(reg, subs[reg.name], notes, who))
        else:
            out.append(reg.initial.init_cfg)
    return (st, tuple(out))


def _nested(a: CRegion, b: CRegion) -> bool:
    """One region is inside the other (or they are the same)."""
    if a.depth > b.depth:
        a, b = b, a
    while b is not None and b.depth > a.depth:
        b = b.parent.region if b.parent is not None else None
    return b is a


def _region_label(inst: Instance, r: CRegion) -> str:
    return inst.name + ("/" + r.path if r.path else "")


def _inside(a: Slot, b: Slot) -> bool:
    """Is slot ``a`` strictly inside slot ``b``'s subtree?"""
    p = a.parent
    while p is not None:
        if p is b:
            return True
        p = p.parent
    return False


def _option_label(o: sched.Option) -> str:
    if o.label:
        return o.label
    if o.kind == "stay":
        return "stay"
    if o.kind == "preempt":
        source, target = o.moves[0][5], o.moves[0][4]
        return f"{source.name} -> {target.name} (forced)"
    return " + ".join(_move_label(q) for q in o.moves)


def _move_label(p) -> str:
    tr = p[1]
    to = tr.target.name if tr.target is not None else "resume"
    return f"{tr.source.name} -> {to}"


def _behaviour_value(v: object, name: str, loc: m.Loc) -> object:
    """A primitive's result as a behaviour value: numpy scalars and arrays become
    numbers and lists, tuples lists, dicts records; NaN is refused (degenerate cases
    are statuses, not numbers)."""
    if v is None or isinstance(v, (bool, str, RuntimeValue)):
        return v
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise HptsRuntimeError(f"primitive {name}() returned {v}", loc)
        return v
    if isinstance(v, np.generic):
        return _behaviour_value(v.item(), name, loc)
    if isinstance(v, (np.ndarray, tuple, list)):
        return [_behaviour_value(x, name, loc) for x in (v.tolist() if isinstance(
            v, np.ndarray) else v)]
    if isinstance(v, dict):
        return Record({str(k): _behaviour_value(x, name, loc) for k, x in v.items()})
    return v  # an opaque host value: behaviours may pass it around, never read into it


def _num(x: float) -> str:
    """A weight for people: one decimal (``2.0``) unless that would hide a difference."""
    text = f"{x:.1f}"
    return text if abs(float(text) - x) < 1e-9 else f"{x:.4g}"


def _same(a: object, b: object) -> bool:
    if a is b:
        return True
    if isinstance(a, (RuntimeValue,)) or isinstance(b, RuntimeValue):
        return False
    return type(a) is type(b) and a == b


def _show(v: object) -> str:
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, RuntimeValue):
        return repr(v)
    return str(v)


def format_explain(records: list[dict], tick: int, dt: float) -> str:
    """Human-readable form of one tick's scheduling decisions."""
    t = max(tick, 0) * dt
    if not records:
        return f"t={t:.2f}s: no transition proposed"
    lines = [f"t={t:.2f}s:"]
    for r in records:
        if "component" in r:
            mode = "exact search" if r["exact"] else "greedy (large component)"
            lines.append(f"  resource decision ({mode}):")
            for p in r["component"]:
                lines.append(f"    {p['machine']} (priority {p['priority']:.3g}) -> "
                             f"{p['chosen']}")
                for label, w, holds in p["options"]:
                    mark = "*" if label == p["chosen"] else " "
                    res = f" holds {{{', '.join(holds)}}}" if holds else ""
                    lines.append(f"      {mark} {label}: weight {w:.3g}{res}")
                kinds = {label for label, _w, _h in p["options"]}
                if not any(k.endswith("(forced)") for k in kinds) and any(
                        h for _l, _w, h in p["options"] if _l == "stay"):
                    lines.append("        (cannot be sent to an adaptation state: keeps what "
                                 "it holds)")
        else:
            lines.append(f"  {r['machine']}: {r['bid']} (weight {r['weight']:.3g}) "
                         f"{r['result']}")
    return "\n".join(lines)
