"""Machine instances: a running machine (:class:`Instance`), its active regions
(:class:`Slot`) and the handle behaviours hold on it (:class:`MachineHandle`);
:class:`Lifecycle`, the runtime's part that creates, enters, starts and stops
instances."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, cast

from hpts import model as m
from hpts.budget import MAX_EVENTS_PER_TICK, MAX_INSTANCES, MAX_STARTS_PER_TICK, check_value
from hpts.expr import HptsRuntimeError, RuntimeValue, describe
from hpts.host import TaskHandle
from hpts.lowering import TYPES, Cfg, CMachine, CRegion, CState, _cfg_uses
from hpts.steps import Fired, Launched, Stopped, Waiting

if TYPE_CHECKING:
    from hpts.runtime import Runtime


_SMALL = (float, bool, type(None))  # values that always fit the budget


def _budget(value: object, loc: m.Loc, what: str) -> None:
    why = check_value(value)
    if why is not None:
        raise HptsRuntimeError(f"{what} would hold {why} (the resource budget)", loc)


class Slot:
    """An active region of a machine instance and its current state."""

    __slots__ = ("inst", "region", "state", "entered", "min_t", "max_t", "after", "next_during",
                 "every_t", "subs", "parent", "alive", "polled", "ev_tick", "park",
                 "park_res", "recheck")
    # set on entering a state (TickPhases._enter; declared for the type checker)
    entered: int  # the tick the state was entered (its timers count from it)
    min_t: int
    max_t: int | None
    every_t: int
    next_during: int

    def __init__(self, inst: Instance, region: CRegion, parent: Slot | None):
        self.inst, self.region, self.parent = inst, region, parent
        self.state: CState | None = None
        self.subs: list[Slot] = []
        self.alive = True
        self.polled = False
        self.ev_tick = -1
        self.after: list[int] | None = None
        # a polled region waiting on free(r) (TickPhases._park): not evaluated before
        # tick ``park`` unless ``free`` of one of ``park_res`` can have changed
        self.park = 0
        self.park_res: tuple = ()
        self.recheck: str | None = None  # woken: its one guard free(recheck) asked first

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
                 "prio_val", "prio_tick", "res_count", "held", "hold_since", "history", "ages",
                 "pending",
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
        self.prio_override: float | None = None  # a finite float once set (checked)
        self.prio_val, self.prio_tick = 1.0, -1
        self.res_count: dict[str, int] = {}
        self.held: set[str] = set()
        self.hold_since: dict[str, int] = {}
        self.history: dict[str, tuple] = {}
        self.ages: dict[str, dict] = {}  # ticks spent in remembered states (resume keep)
        # this phase's writes not yet applied, with the region that wrote them: the
        # later sequences of the same lineage read them (exit inner -> outer, entry
        # outer -> inner: ``x = x + 1`` at two levels gives 2)
        self.pending: dict[str, tuple] = {}
        self.targeted: dict | None = None
        self.top: Slot | None = None
        self.entered_yet = False
        self.seq = 0

    # -- the expression context (hpts.expr) ----------------------------------
    def write(self, name: str, value: object, loc: m.Loc) -> None:
        t = self.cm.types.get(name)
        if t is not None and value is not None and not TYPES[t](value):
            raise HptsRuntimeError(f"{name} is a {t}, cannot hold a {describe(value)}", loc)
        if value.__class__ not in _SMALL:
            _budget(value, loc, name)
        self.local[name] = value
        self.rt._write(self, name, value, loc)

    def write_field(self, target: object, name: str, value: object, loc: m.Loc,
                    text: str) -> None:
        if not isinstance(target, MachineHandle):
            raise HptsRuntimeError(f"cannot set {text}.{name}: {text} is a {describe(target)}, "
                                   "not a child machine", loc)
        child = target._inst
        if name == "priority":
            if not TYPES["number"](value) or not math.isfinite(cast(float, value)):
                raise HptsRuntimeError(f"priority must be a number, got a {describe(value)}",
                                       loc)
            self.rt._write(child, "@priority", float(cast(float, value)), loc)
        elif name in child.cm.inputs:
            child.write_checked(name, value, loc)
        else:
            raise HptsRuntimeError(f"{child.cm.name} has no input {name!r}", loc)

    def write_checked(self, name: str, value: object, loc: m.Loc) -> None:
        t = self.cm.types.get(name)
        if t is not None and value is not None and not TYPES[t](value):
            raise HptsRuntimeError(f"{name} is a {t}, cannot hold a {describe(value)}", loc)
        if value.__class__ not in _SMALL:
            _budget(value, loc, name)
        self.rt._write(self, name, value, loc)

    def in_state(self, name: str) -> bool:
        """``in(State)``: ``State`` is active in this machine, at any depth."""
        top = self.top
        if top is None:
            return False
        if top.state.name == name:
            return True
        return any(s.state.name == name for s in top.walk())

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
        t = rt.tick  # Arbitration._free, its first test inlined (the common answer)
        ph = h.prio_val if h.prio_tick >= t else rt._priority(h)
        pi = self.prio_val if self.prio_tick >= t else rt._priority(self)
        if ph + rt.hysteresis.margin >= pi:
            return False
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
        if args:
            _budget(args, loc, f"the arguments of {event}")
        rt = self.rt
        if len(rt._emitted) >= MAX_EVENTS_PER_TICK:
            raise HptsRuntimeError(
                f"{self.name} emits more than {MAX_EVENTS_PER_TICK} events in one tick "
                "(an event storm; the resource budget)", loc)
        rt._emitted.append((event, args, to._inst if to is not None else None))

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



class Lifecycle:
    """Creating, entering, starting and stopping instances (a part of
    :class:`hpts.runtime.Runtime`)."""

    # set by Runtime.__init__ (declared for the type checker: annotations, no values)
    program: m.Program
    tick: int
    dt: float
    machines: dict[str, CMachine]
    instances: list[Instance]
    by_name: dict[str, Instance]
    holders: dict[str, Instance]
    _items: list
    _count: int
    _stopped_count: int
    _started_tick: int
    _controls: list[tuple[str, Instance]]
    _starts: list[Instance]
    _waiting: list[Instance]
    _bound_cms: dict[tuple, CMachine]
    _in_step: bool
    # methods of TickPhases (hpts.phases) and Runtime (hpts.runtime)
    _enter: Callable[[Instance, Slot, Cfg, int], None]
    _exit_subtree: Callable[[Instance, Slot, int], None]
    _flush: Callable[[], None]
    _emit_resources: Callable[[], None]
    _hand_over: Callable[[], None]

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
        inst = Instance(cast("Runtime", self), cm, self._count, parent)  # a Runtime mixin
        params = cm.params
        if len(args) > len(params):
            raise HptsRuntimeError(f"{machine} takes {len(params)} parameters, "
                                   f"{len(args)} given", loc or cm.model.loc)
        given = dict(zip((p.name for p in params), args))
        for k, v in kwargs.items():
            if k in given:
                raise HptsRuntimeError(f"{machine}: parameter {k!r} given twice",
                                       loc or cm.model.loc)
            if k not in {p.name for p in params} and k not in cm.inputs:
                raise HptsRuntimeError(f"{machine} has no parameter {k!r}", loc or cm.model.loc)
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
                                       loc or cm.model.loc)
            inst.prio_override = float(priority)
        self.instances.append(inst)
        self.by_name[inst.name] = inst
        if parent is not None:
            parent.children.append(inst)
        self._items.append((Launched, self.tick * self.dt, inst.name, cm.name,
                                    parent.name if parent else None,
                                    dict(sorted(cm.bind.items())) if cm.bind else None))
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
                self._items.append((Waiting, self.tick * self.dt, inst.name, busy))
            return False
        if inst in self._waiting:
            self._waiting.remove(inst)
        inst.top = Slot(inst, inst.cm.top, None)
        now = self.tick * self.dt
        self._items.append((Fired, now, inst.name, None, cfg[0].name, "launch"))
        self._enter(inst, inst.top, cfg, self.tick)
        inst.entered_yet = True
        if inst.top.subs:
            for s in inst.top.walk():
                if s is not inst.top:
                    self._items.append((Fired, now, inst.name, None, s.state.name, "launch",
                                             s.label()))
        if inst.top.state.final:
            inst.finished = True
        return True

    def _start_child(self, parent: Instance, machine: str, args: list, kwargs: dict,
                     priority, loc) -> MachineHandle:
        if self._started_tick != self.tick:
            self._started_tick, self._started_count = self.tick, 0
        self._started_count += 1
        if self._started_count > MAX_STARTS_PER_TICK:
            raise HptsRuntimeError(
                f"{parent.name} starts {machine}: more than {MAX_STARTS_PER_TICK} machines "
                "started in one tick (a machine starting itself? the resource budget)", loc)
        alive = len(self.instances) - self._stopped_count
        if alive >= MAX_INSTANCES:
            raise HptsRuntimeError(
                f"{parent.name} starts {machine}: {MAX_INSTANCES} machines are alive (the "
                "resource budget)", loc)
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
        self._stopped_count += 1
        self._items.append((Stopped, self.tick * self.dt, inst.name))

    def stop(self, handle: MachineHandle) -> None:
        """Stop a machine (and its children) from outside, at once."""
        self._stop(handle._inst)
        self._flush()
        self._emit_resources()
        if not self._in_step:
            self._hand_over()

    # -- trace ------------------------------------------------------------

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


