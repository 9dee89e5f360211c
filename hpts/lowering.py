"""Lowering: a checked :class:`~hpts.model.Machine` -> the runtime's compiled form.

:class:`CMachine` holds one machine definition compiled for the runtime: its
regions (:class:`CRegion`), states (:class:`CState`) and transitions
(:class:`CTrans`) with their expressions compiled to closures
(:mod:`hpts.expr`), constant durations turned into ticks, each transition's
target configuration and the resources it enters with precomputed (one
computation of each fact; the compiler has already checked names, targets and
durations, so nothing here re-checks them except values only known at run
time).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeAlias

from hpts import model as m
from hpts.expr import (
    HptsRuntimeError,
    Record,
    Scope,
    compile_actions,
    compile_expr,
    constant,
    describe,
    expr_text,
    primitive_names,
)

# a configuration: ``(state, (the configuration of each of its regions, ...))``
Cfg: TypeAlias = "tuple[CState, tuple[Cfg, ...]]"

TYPES = {
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "bool": lambda v: isinstance(v, bool),
    "list": lambda v: isinstance(v, list),
    "map": lambda v: isinstance(v, Record),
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



class CTrans:
    """A transition, lowered.  ``target`` is the state entered in the region of
    the exited slot -- the source's region, or for a transition leaving its
    composite the region of the least common ancestor (``up`` levels above the
    source's region) -- and ``cfg`` the whole configuration entered there
    (nested and multiple targets included); ``target`` None: ``resume``
    (``hist`` "deep" | "shallow", ``hist_of`` a composite state or None for the
    region's adaptation history).  ``internal``: runs its actions only."""

    __slots__ = ("source", "target", "loc", "event", "guard", "after_c", "after_f", "timeout",
                 "index", "prefix", "up", "cfg", "enter_res", "init_uses", "init_inh",
                 "internal", "hist", "hist_of", "keep", "done", "free_res",
                 "free_only",
                 "pref_c", "pref_f", "actions", "order", "why", "neutral", "model")
    # set by CMachine (slots: declared for the type checker, no class values)
    source: CState
    target: CState | None
    loc: m.Loc
    event: str | None
    guard: Callable | None
    after_c: int | None  # a constant delay in ticks, or after_f evaluated at entry
    after_f: Callable | None
    timeout: bool
    index: int
    prefix: str | None  # ``on call.*``: "call"
    up: int
    cfg: Cfg | None
    enter_res: frozenset[str]
    init_uses: tuple[str, ...]
    init_inh: frozenset[str]
    internal: bool
    hist: str | None
    hist_of: CState | None
    keep: bool
    done: str | None
    free_res: tuple[str, ...] | None
    free_only: bool
    pref_c: float | None
    pref_f: Callable | None
    actions: Callable | None
    order: int
    why: str
    neutral: bool
    model: m.Transition


class CState:
    __slots__ = ("name", "loc", "region", "depth", "final", "uninterruptible", "adaptation",
                 "adaptation_for", "uses", "inherited", "min_c", "min_f", "max_c", "max_f",
                 "every_c", "every_f", "entry", "during", "exit", "regions", "transitions",
                 "by_event", "polled", "sub_uses", "init_cfg", "enter_res", "init_uses",
                 "init_inh", "static", "model", "keeps_history", "parkable",
                 "n_polled")
    # set by CMachine (slots: declared for the type checker, no class values)
    name: str
    loc: m.Loc
    region: CRegion
    depth: int
    final: bool
    uninterruptible: bool
    adaptation: bool
    adaptation_for: frozenset[str]
    uses: frozenset[str]
    inherited: frozenset[str]
    min_c: int | None  # durations: a constant in ticks (_c) or an expression (_f)
    min_f: Callable | None
    max_c: int | None
    max_f: Callable | None
    every_c: int | None
    every_f: Callable | None
    entry: Callable | None
    during: Callable | None
    exit: Callable | None
    regions: list[CRegion]
    transitions: list[CTrans]
    by_event: dict[str, list[CTrans]]
    polled: bool
    sub_uses: frozenset[str]
    init_cfg: Cfg | None
    enter_res: frozenset[str]
    init_uses: tuple[str, ...]
    init_inh: frozenset[str]
    # constant timers: (min ticks, max ticks, every ticks, due ticks); None: evaluated
    static: tuple[int, int | None, int, int | None] | None
    model: m.State
    keeps_history: bool
    parkable: bool
    n_polled: int

    def __repr__(self) -> str:
        return f"<state {self.name}>"


class CRegion:
    __slots__ = ("name", "states", "initial", "parent", "path", "adaptations", "depth")
    # set by CMachine (slots: declared for the type checker, no class values)
    name: str | None
    states: dict[str, CState]
    initial: CState
    parent: CState | None
    path: str
    adaptations: list[CState]
    depth: int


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
        # durations that are not a whole number of ticks: (where, what, written, run)
        self.rounded: list[tuple[m.Loc, str, float, float]] = []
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
        self.by_state = {s.name: s for s in self.states}
        self.uses_any = any(s.uses for s in self.states)
        for s in self.states:
            _init_cfg(s)
        for s in self.states:
            for tr in s.transitions:
                self._resolve(tr)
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
                if tr.cfg is not None:
                    tr.enter_res = _cfg_uses(tr.cfg) | _cfg_inherited(tr.cfg)
                    tr.init_uses = tuple(r for st in _cfg_states(tr.cfg) for r in st.uses)
                    tr.init_inh = _cfg_inherited(tr.cfg)
                exits_uses = bool(s.sub_uses) or (tr.up > 0 and bool(
                    _ancestor(s, tr.up).sub_uses))
                tr.neutral = tr.internal or (
                    tr.target is not None and not exits_uses and not tr.enter_res
                    and not tr.target.inherited)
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
        n = max(0, math.ceil(val / self.dt - 1e-9))
        if val and abs(n * self.dt - val) > 1e-9 * max(1.0, val):
            self.rounded.append((loc, what, float(val), n * self.dt))
        return n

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
                tr.target = tr.cfg = None  # resolved when every state is known
                tr.up, tr.internal, tr.keep = 0, bool(t.internal), bool(t.keep_time)
                tr.hist, tr.hist_of = t.history, None
                tr.enter_res, tr.init_uses, tr.init_inh = frozenset(), (), frozenset()
                tr.prefix = t.event[:-2] if t.event and t.event.endswith(".*") else None
                tr.done = None if t.done is None else t.done
                # `event` (the triggering event's arguments) in the guard and prefer
                # of an `on EVENT` transition, as in its `do` (LANGUAGE.md)
                escope = self.tscope if t.event else self.scope
                tr.guard = compile_expr(t.guard, escope) if t.guard is not None else None
                tr.free_res = _free_prefix(t.guard)
                tr.free_only = isinstance(t.guard, m.Call)  # the guard is free(r) alone
                tr.after_c, tr.after_f = self._duration(t.after, "after delay")
                ok, val = constant(t.preference)
                if t.preference is None:
                    tr.pref_c, tr.pref_f = 1.0, None
                elif ok:
                    tr.pref_c, tr.pref_f = self._pref(val, t.preference.loc), None
                else:
                    tr.pref_c, tr.pref_f = None, compile_expr(t.preference, escope)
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
            cs.keeps_history = False
            # a polled region in this state may wait for free(r) without being evaluated
            # every tick (hpts.phases, TickPhases._park)
            cs.parkable = any(tr.free_res for tr in cs.transitions if tr.event is None)
            cs.n_polled = sum(tr.event is None for tr in cs.transitions)
        return cr

    def _resolve(self, tr: CTrans) -> None:
        """Where a transition goes: the least common ancestor region of its source and
        targets (``up``), the state entered there and the configuration below it."""
        t, src = tr.model, tr.source
        if tr.internal:
            return
        if t.target == m.RESUME and not t.history_of:
            return  # the region's adaptation history, resolved at run time
        names = [t.history_of] if t.target == m.RESUME else (t.targets or [t.target])
        targets = []
        for n in names:
            st = self.by_state.get(n)
            if st is None:
                raise HptsRuntimeError(f"transition to unknown state {n!r}", t.loc)
            targets.append(st)
        ps = _chain(src)
        chains = [_chain(x) for x in targets]
        j = len(ps) - 1
        for c in chains:
            k = 0
            while k < len(c) and k < len(ps) and c[k][0] is ps[k][0]:
                if c[k][1] is not ps[k][1]:
                    k += 1
                    break
                k += 1
            j = min(j, k - 1)
        roots = {id(c[j][1]) for c in chains}
        if len(roots) != 1:
            raise HptsRuntimeError("the targets of one transition are states of one region "
                                   "(they must be in parallel regions)", t.loc)
        root = chains[0][j][1]
        tr.up = len(ps) - 1 - j
        if t.target == m.RESUME:  # -> resume X: X's history, X in the exited region
            if root is not targets[0]:
                raise HptsRuntimeError(
                    f"'-> resume {t.history_of}': {t.history_of} must be in the source's "
                    "region or an enclosing one", t.loc)
            if not root.regions:
                raise HptsRuntimeError(f"'-> resume {t.history_of}': {t.history_of} is not a "
                                       "composite state (it has no history)", t.loc)
            tr.hist_of = root
            root.keeps_history = True
            return
        tr.target = root
        tr.cfg = _build_cfg(root, [c[j + 1:] for c in chains if len(c) > j + 1], t.loc)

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

        def init_cfg(s: CState) -> Cfg:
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


def _init_cfg(s: CState) -> Cfg:
    """The configuration entering ``s`` enters: ``(s, (sub-configs...))``, every
    region's initial state, recursively (computed once per state)."""
    if s.init_cfg is None:
        s.init_cfg = (s, tuple(_init_cfg(r.initial) for r in s.regions))
    return s.init_cfg


def _chain(s: CState) -> list:
    """``[(region, state), ...]`` from the machine's top region down to ``s``."""
    out = []
    while s is not None:
        out.append((s.region, s))
        s = s.region.parent
    out.reverse()
    return out


def _ancestor(s: CState, up: int) -> CState:
    for _ in range(up):
        s = s.region.parent
    return s


def _build_cfg(root: CState, below: list, loc: m.Loc) -> Cfg:
    """The configuration entering ``root`` with the states of ``below`` (chains
    under ``root``) active: a region with no target enters its initial state."""
    if not below:
        return root.init_cfg
    subs = []
    for r in root.regions:
        here = [c for c in below if c[0][0] is r]
        if not here:
            subs.append(r.initial.init_cfg)
            continue
        states = {id(c[0][1]) for c in here}
        if len(states) > 1:
            raise HptsRuntimeError(f"two targets in region {r.name} of {root.name}: a region "
                                   "has one active state", loc)
        subs.append(_build_cfg(here[0][0][1], [c[1:] for c in here if len(c) > 1], loc))
    return (root, tuple(subs))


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


def _free_prefix(g: m.Expr | None) -> tuple[str, ...] | None:
    """The resources of the leading ``free(r)`` conjuncts of a guard (``free(a) and
    free(b) and x > 1`` -> ``("a", "b")``; None: the guard does not start with one).
    When one of them is false the guard is false whatever follows: a region waiting
    on it needs no evaluation until ``free`` of one of them can change."""
    if g is None:
        return None
    conj: list[m.Expr] = []
    while isinstance(g, m.Binary) and g.op == "and":
        conj.append(g.right)
        g = g.left
    conj.append(g)
    conj.reverse()
    out = []
    for c in conj:
        if not (isinstance(c, m.Call) and c.func == "free" and len(c.args) == 1 and
                not c.kwargs and isinstance(c.args[0], m.Name)):
            break
        out.append(c.args[0].name)
    return tuple(out) or None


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


def _cfg_states(cfg: Cfg) -> list[CState]:
    if not cfg[1]:
        return [cfg[0]]
    out = [cfg[0]]
    for sub in cfg[1]:
        out.extend(_cfg_states(sub))
    return out


def _cfg_uses(cfg: Cfg) -> frozenset[str]:
    if not cfg[1]:  # one atomic state: its own (frozen) set
        return cfg[0].uses
    acc = set(cfg[0].uses)
    for sub in cfg[1]:
        acc |= _cfg_uses(sub)
    return frozenset(acc)


def _cfg_inherited(cfg: Cfg) -> frozenset[str]:
    if not cfg[1]:
        return cfg[0].inherited
    acc = set(cfg[0].inherited)
    for sub in cfg[1]:
        acc |= _cfg_inherited(sub)
    return frozenset(acc)

