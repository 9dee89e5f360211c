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
3. **schedule** (:mod:`hpts.arbitration`, :mod:`hpts.scheduler`): at most one
   transition per region; between an inner and an outer transition the larger
   weight (priority x preference; a tie: the outer one); resource conflicts are settled by
   weight, possibly sending a holder to its adaptation state (a forced
   transition, remembered for ``-> resume``);
4. **exit** actions (innermost first), **transition** actions, **entry** actions
   (outermost first; entering a composite enters every region's initial state),
   **during** actions of the active states whose ``every`` period is due.

The runtime's parts: :mod:`hpts.lowering` (machines compiled for the runtime),
:mod:`hpts.instances` (instances, regions, handles, lifecycle), :mod:`hpts.phases`
(phases 1, 2 and 4, writes), :mod:`hpts.arbitration` (phase 3),
:mod:`hpts.explain`, :mod:`hpts.steps` (the named payloads and the
:class:`~hpts.steps.StepRecord` :meth:`Runtime.step` returns), :mod:`hpts.reload`
and :mod:`hpts.budget` (the resource budget).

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
* a polled region waiting on a false ``free(r)`` (or a later time) is *parked*
  (:meth:`~hpts.phases.TickPhases._park`): skipped by phase 2 until that time or
  until ``free(r)`` can change (r's holder changes, the holder exits or enters a
  state, a priority is set -- the runtime's ``_waiters``); evaluated, it would
  propose nothing, so the traces are those of evaluating it every tick.  The
  hysteresis is fixed when the runtime is made;
* ``start``/``stop``/``suspend``/``resume`` of a child machine take effect at the
  end of the tick (a started child enters its initial states then); stopping a
  machine runs its exit actions and stops its children; a suspended machine
  keeps its state and resources but neither proposes nor runs during actions;
* a machine launched into an initial configuration whose resources another
  machine holds waits, not yet entered (``h.state`` is none; trace record
  ``{"waiting": name, "for": [...]}``), makes them wanted by their holder
  (``wanted(r)``, at the launch's priority, as a refused transition does), and
  enters at the end of the first tick they are free;
* the cyclic garbage collector is paused during a tick (``pause_gc=True``) once
  there are :data:`GC_PAUSE_MIN` machines: the objects a tick throws away are
  acyclic and freed by reference counting, and a full collection over 10 000
  machines in the middle of a tick would cost more than the tick itself (with a
  few machines, switching it off and on would cost more than it saves);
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
from hpts.arbitration import Arbitration
from hpts.explain import _move_label, _option_label, format_explain
from hpts.expr import HptsRuntimeError
from hpts.host import Host
from hpts.instances import Instance, Lifecycle, MachineHandle, Slot, _check_bindings
from hpts.lowering import CMachine, CRegion
from hpts.phases import TickPhases
from hpts.steps import StepRecord

_NO_WRITES: dict = {}  # the (always empty) overlay while evaluating a priority
_new = object.__new__
GC_PAUSE_MIN = 64  # machines from which a tick pauses the cyclic garbage collector

__all__ = ["Runtime", "MachineHandle", "HptsRuntimeError", "Hysteresis", "Instance", "Slot",
           "CMachine", "CRegion", "format_explain"]


class Hysteresis:
    """Scheduler hysteresis: a resource held for less than ``min_hold`` seconds
    cannot be taken away; a request must beat the holder's priority by more than
    ``margin``."""

    __slots__ = ("min_hold", "margin")

    def __init__(self, min_hold: float = 0.0, margin: float = 0.0):
        if not (min_hold >= 0 and margin >= 0 and math.isfinite(min_hold + margin)):
            raise ValueError("hysteresis min_hold and margin must be finite and >= 0")
        self.min_hold, self.margin = float(min_hold), float(margin)

class Runtime(TickPhases, Arbitration, Lifecycle):
    """Runs a compiled :class:`~hpts.model.Program` (see the module docstring)."""

    def __init__(self, program: m.Program, host: Host | None = None, dt: float = 0.04,
                 seed: int = 0, hysteresis: Hysteresis | None = None,
                 listeners: Iterable[Callable[[dict], None]] = (), keep_explain: bool = False,
                 pause_gc: bool = True, trace_vars: bool = False, parking: bool = True):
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
        #: park a polled region that proposes nothing until its next possible tick
        #: (:meth:`TickPhases._park`); False: every polled region is evaluated every
        #: tick (the same behaviour, slower: tests compare the two)
        self.parking = bool(parking)
        self.trace_vars = trace_vars  # variable writes in the listeners' records too
        self._items: list = []  # what happened since the last hand-over (hpts.steps)
        self.last_step: StepRecord | None = None
        self.explain_log: list[list[dict]] = []
        self.tick = 0
        self.machines: dict[str, CMachine] = {}
        for name, mach in program.machines.items():
            self.machines[name] = CMachine(mach, program, self.dt)
        # some transition listens to a pattern (``on call.*``): deliveries look up
        # every prefix of an event's name too
        self._patterns = any(tr.prefix is not None for cm in self.machines.values()
                             for st in cm.states for tr in st.transitions)
        self._warned: set = set()
        self.warnings: list[str] = []  # durations rounded to whole ticks (see rounding())
        for cm in self.machines.values():
            self._note_rounded(cm)
        missing = sorted({p for cm in self.machines.values() for p in cm.primitives
                          if not self.host.has(p)})
        if missing:
            raise HptsRuntimeError(f"the host has no primitive {', '.join(missing)}")
        self.instances: list[Instance] = []
        self.by_name: dict[str, Instance] = {}
        self.holders: dict[str, Instance] = {}
        self._count = 0
        self._polled: dict[Slot, None] = {}
        self._waiters: dict[str, dict[Slot, None]] = {}  # resource -> parked regions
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
        self._explain: list[tuple] = []  # (see Arbitration._explain)
        self._in_step = False
        self._targeted: list[Instance] = []
        self._waiting: list[Instance] = []
        self._ticking = False
        self._adapt_cache: dict = {}
        self._adapt_tick = -1
        self._bound_cms: dict[tuple, CMachine] = {}  # (machine, bindings) -> compiled
        self._started_tick, self._started_count = -1, 0  # the budget's starts per tick
        self._stopped_count = 0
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
                for _i, _n in self._buf:
                    _i.pending.clear()
                self._buf.clear()
                self._tick_writes.clear()
            self._emit_resources()
            self._hand_over()
        return inst.handle

    def post(self, event: str, args: Iterable = (), at: float | None = None) -> None:
        """Queue an external event for the tick at time ``at`` (default: the next tick)."""
        if event.__class__ is not str and not isinstance(event, str) or not event:
            raise ValueError("an event needs a name")
        if at is None:
            tick = self.tick
        elif not (isinstance(at, (int, float)) and math.isfinite(at / self.dt)):
            raise ValueError(f"event time must be a finite number of seconds, got {at!r}")
        else:
            tick = max(self.tick, math.ceil(at / self.dt - 1e-9))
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
                                "weight": w * p.pref, "result": "fires"})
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

    def parked_regions(self) -> int:
        """How many polled regions are parked now (skipped by phase 2 until a later
        tick: a false ``free(r)`` or a later time, see the module docstring)."""
        return sum(s.park > self.tick for s in self._polled)

    def handle(self, name: str) -> MachineHandle:
        return self.by_name[name].handle

    # -- tick -------------------------------------------------------------
    def step(self) -> StepRecord:
        """One tick (phases in the module docstring); returns what happened in it
        (:class:`~hpts.steps.StepRecord`), also kept as ``last_step``.  The
        listeners receive the trace records written from it."""
        t = self.tick
        now = t * self.dt
        # StepRecord(t, now, self._items) -- with what happened between ticks -- without
        # the call of __init__ (the hot path)
        record = _new(StepRecord)
        record.tick, record.time, record.raw, record._items = t, now, self._items, None
        self._in_step = self._ticking = True
        if self._explain:
            self._explain = []
        if self._tick_writes:
            self._tick_writes.clear()
        if self._released_since:
            self._released_since.clear()
        gc_was = self.pause_gc and len(self.by_name) >= GC_PAUSE_MIN and gc.isenabled()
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
            if not props:
                moves = None
            elif len(props) == 1 and not self.record_explain:
                # one machine, resource-free: its best proposals are the moves
                # (_schedule's first case, without the call)
                for inst, plist in props.items():
                    if inst.cm.uses_any:
                        moves = self._schedule(t, props)
                    elif len(plist) == 1:
                        moves = plist
                    else:
                        moves = self._best_moves(plist)
            else:
                moves = self._schedule(t, props)
            self._wanted = self._wanted_next
            if self._waiting:  # a launch waiting for a held resource wants it too
                self._wanted = self._waiting_wants(self._wanted)
            if moves:
                mv = moves[0]
                if len(moves) == 1 and mv.forced is None and mv.tr.target is not None and \
                        not mv.tr.internal:  # one transition to a state: the hot path
                    self._adapt_tick = -1
                    self._execute_one(t, now, mv, mv.tr)
                else:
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
                for _i, _n in self._buf:
                    _i.pending.clear()
                self._buf.clear()
            if gc_was:
                gc.enable()
            if self.listeners:
                self._hand_over()
            else:
                self._items = []
        if self.keep_explain:
            self.explain_log.append(self.explanation())
        self.tick = t + 1
        self.last_step = record
        return record

    def _note_rounded(self, cm: CMachine) -> None:
        """Warnings for the durations of ``cm`` that are not a multiple of the tick
        (each place once): they run rounded up to whole ticks."""
        for loc, what, val, run in cm.rounded:
            key = (str(loc), what)
            if key in self._warned:
                continue
            self._warned.add(key)
            self.warnings.append(f"{loc}: warning: {what} {val:g} s is not a multiple of the "
                                 f"tick ({self.dt:g} s): it runs as {run:g} s")
        cm.rounded.clear()

    def _hand_over(self) -> None:
        """Give the listeners the trace records of what happened since the last
        hand-over (end of a tick, or a launch / stop between ticks)."""
        items, self._items = self._items, []
        if items and self.listeners:
            for rec in StepRecord(self.tick, self.tick * self.dt, items).trace_records(
                    self.trace_vars):
                for f in self.listeners:
                    f(rec)

    def _record(self, rec: dict) -> None:
        """A record that is not part of a tick (hot reload): to the listeners now."""
        for f in self.listeners:
            f(rec)

    # -- hot reload ---------------------------------------------------------
    def swap_program(self, program: m.Program) -> list[str]:
        """Swap in new machine definitions at a tick boundary (see
        :func:`hpts.reload.swap_program`); returns notes about what could not be kept."""
        from hpts.reload import swap_program

        return swap_program(self, program)
