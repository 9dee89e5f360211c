"""The tick phases of the runtime: deliver events (1), propose transitions
(2), execute the chosen moves -- exit, transition and entry actions (4) -- and
the during actions; the buffered writes and the one-writer rule; host calls.
Phase 3 is :mod:`hpts.arbitration`.  A part of :class:`hpts.runtime.Runtime`.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from typing import cast

import numpy as np

from hpts import model as m
from hpts.expr import HptsRuntimeError, Record, RuntimeValue, describe
from hpts.host import CallContext, Host
from hpts.instances import Instance, Slot, _inside, _nested, _region_label
from hpts.lowering import CMachine, CRegion, CState, _due
from hpts.steps import EventDelivered, Exited, Fired, Proposal, ResourceChange, Write

_NO_WRITES: dict = {}
_new = object.__new__
_FOREVER = 1 << 62  # (= hpts.arbitration._FOREVER) a priority that cannot change


class TickPhases:
    # set by Runtime.__init__ (declared for the type checker: annotations, no values)
    tick: int
    dt: float
    parking: bool
    host: Host
    rng: np.random.Generator
    holders: dict[str, Instance]
    _items: list
    _waiters: dict[str, dict[Slot, None]]
    _listen: dict[str, dict[Slot, None]]
    _polled: dict[Slot, None]
    _wake: dict[int, list[Slot]]
    _during: dict[Slot, None]
    _targeted: list[Instance]
    _emitted: list[tuple[str, list, Instance | None]]
    _external: list[tuple[int, int, str, list]]
    _res_before: dict[str, Instance | None]
    _buf: dict[tuple[Instance, str], tuple[object, m.Loc, int]]
    _seq: int
    _tick_writes: dict[tuple[Instance, str], tuple[Instance, CRegion, m.Loc]]
    _released_since: dict[tuple[Instance, str], int]
    _patterns: bool
    _host_hooks: bool
    _in_step: bool
    _ticking: bool
    _min_hold_ticks: int
    # a method of Runtime (hpts.runtime)
    _note_rounded: Callable[[CMachine], None]

    # -- phase 1 ----------------------------------------------------------
    def _deliver(self, t: int, now: float) -> None:
        events: dict[str, list] = {}
        if self._targeted:
            for inst in self._targeted:
                inst.targeted = None
            self._targeted = []
        ext = self._external
        if not self._emitted and not self._host_hooks:  # external events only
            items = self._items
            while ext and ext[0][0] <= t:
                _, _, name, args = heapq.heappop(ext)
                if name not in events:
                    events[name] = args
                items.append((EventDelivered, now, name, args, None))
            self._events = events
            return
        queued = self._emitted
        self._emitted = []
        if self._host_hooks or self.host.sources:  # (else poll() returns nothing)
            for name, args in self.host.poll(now):
                queued.append((name, args, None))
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
            self._items.append((EventDelivered, now, name, args,
                                              target.name if target is not None else None))
        self._events = events

    # -- phase 2 ----------------------------------------------------------
    def _propose(self, t: int) -> dict:
        props: dict[Instance, list] = {}
        ev = self._evaluate
        if self._polled:
            # a parked region (waiting on free(r), see _park) is skipped until tick
            # ``park`` or until free(r) can have changed -- unless an event it listens
            # to may have come (evaluated here, in its place, as before)
            has_ev = self._events or self._targeted
            for slot in list(self._polled):
                if slot.park > t and not (has_ev and slot.state.by_event):
                    continue
                if slot.recheck is not None and not (has_ev and slot.state.by_event) and \
                        self._recheck(slot, t):
                    continue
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
            patterns = self._patterns
            for name in self._events:
                if not patterns:
                    d = listen.get(name)
                    if d:
                        for slot in list(d):
                            ev(slot, t, props)
                    continue
                for key in _listen_keys(name):
                    d = listen.get(key)
                    if d:
                        for slot in list(d):
                            ev(slot, t, props)
        for inst in self._targeted:
            if inst.targeted:
                for name in inst.targeted:
                    for key in (_listen_keys(name) if self._patterns else (name,)):
                        for slot in list(self._listen.get(key, ())):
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
                    if tr.prefix is not None:  # on call.*: the first matching event
                        args = _match(tr.prefix, self._events, inst.targeted)
                        if args is None:
                            continue
                    else:
                        events = self._events
                        if e in events:
                            args = events[e]
                        else:
                            targeted = inst.targeted
                            if targeted and e in targeted:
                                args = targeted[e]
                            else:
                                continue
                elif tr.done is not None and not _done(slot, tr.done):
                    continue
                a = tr.after_c
                if a is not None:
                    if age < a:
                        continue
                elif tr.after_f is not None and age < slot.after[tr.index]:
                    continue
            if args:  # `event` in the guard / prefer: this event's arguments
                inst.event_args = args
            g = tr.guard
            if g is not None:
                ok = g(inst)
                if ok is not True:
                    if ok is False:
                        continue
                    raise HptsRuntimeError(
                        f"a guard must be true or false, got {describe(ok)} "
                        f"({_show(ok)[:40]})", tr.model.guard.loc)
            pref = tr.pref_c
            if pref is None:
                pref = CMachine._pref(tr.pref_f(inst), tr.loc)
            if found is None:
                found = props.get(inst)
                if found is None:
                    found = props[inst] = []
            # Proposal(slot, tr, pref, args) without the call of __init__ (the hot path)
            p = _new(Proposal)
            p.inst, p.tr, p.pref, p.args = inst, tr, pref, args
            if tr.up:  # leaves its composite: competes in the region it exits
                target_slot = slot
                for _ in range(tr.up):
                    target_slot = target_slot.parent
                p.slot = target_slot
            else:
                p.slot = slot
            found.append(p)
        if found is None and slot.polled and slot.state.parkable and self.parking:
            self._park(slot, t)

    def _park(self, slot: Slot, t: int) -> None:
        """``slot`` (polled) proposed nothing at tick ``t``: when every transition
        evaluated by polling is waiting for a later tick (``after``, minimum
        duration, timeout) or has a guard made false by a leading ``free(r)`` that
        is false, the region need not be evaluated again before that tick, unless
        ``free(r)`` can change first.  ``free(r)`` (:meth:`Instance.free`) reads
        the holder of r, its priority and this machine's, the holder's hold time
        (``min_hold``) and the holder's configuration (its adaptation move); so the
        region is parked only when both priorities cannot change by themselves
        (constant, precompiled or set), and woken (:meth:`_unpark`) when r's holder
        changes, the holder exits or enters a state, or either priority is set.
        Parking never changes a result: a parked region, evaluated, would
        propose nothing."""
        inst = slot.inst
        age = t - slot.entered
        until = _FOREVER
        waits = []
        for tr in slot.state.transitions:
            if tr.event is not None:
                continue  # evaluated when its event comes (see _propose)
            if tr.timeout:
                if slot.max_t is None:
                    continue
                if age < slot.max_t:
                    until = min(until, slot.entered + slot.max_t)
                    continue
                return
            if tr.done is not None:
                return
            gate = slot.min_t
            a = tr.after_c
            if a is None and tr.after_f is not None:
                a = slot.after[tr.index]
            if a is not None and a > gate:
                gate = a
            if age < gate:
                until = min(until, slot.entered + gate)
                continue
            fr = tr.free_res
            if fr is None:
                return
            if tr.free_only:  # the guard is free(r), and it was false
                r = fr[0]
            else:
                for r in fr:
                    if not inst.free(r):
                        break
                else:
                    return  # its free() conjuncts hold: the rest of the guard is false
            b = inst.cm.bind.get(r, r) if inst.cm.bind else r
            h = self.holders.get(b)
            if h is None or h is inst or h.prio_tick != _FOREVER or inst.prio_tick != _FOREVER:
                return  # a priority evaluated every tick: poll
            mh = self._min_hold_ticks
            if mh:
                since = h.hold_since.get(b, t)
                if t - since < mh:
                    until = min(until, since + mh)
            waits.append(b)
            wtr = tr
        slot.park = until
        slot.park_res = tuple(waits)
        # one transition without an event, guarded by free(r) alone, no time to wait:
        # woken, the region first asks free(r) again (_recheck)
        slot.recheck = r if (until == _FOREVER and len(waits) == 1 and not mh and
                             slot.state.n_polled == 1 and wtr.free_only) else None
        for b in waits:
            d = self._waiters.get(b)
            if d is None:
                d = self._waiters[b] = {}
            d[slot] = None

    def _recheck(self, slot: Slot, t: int) -> bool:
        """A woken region whose only transition without an event is guarded by
        ``free(r)`` alone (``slot.recheck``): when ``free(r)`` is still false,
        parked again at once (True) -- what :meth:`_evaluate` then :meth:`_park`
        would do, without their loops; else (False) it is evaluated."""
        inst = slot.inst
        if inst.suspended or inst.stopped:
            return False
        r = slot.recheck
        if inst.free(r):
            return False
        b = inst.cm.bind.get(r, r) if inst.cm.bind else r
        h = self.holders.get(b)
        if h is None or h is inst or h.prio_tick != _FOREVER or inst.prio_tick != _FOREVER:
            return False
        slot.ev_tick = t
        slot.park = _FOREVER
        slot.park_res = (b,)
        d = self._waiters.get(b)
        if d is None:
            d = self._waiters[b] = {}
        d[slot] = None
        return True

    def _unpark(self, r: str) -> None:
        """free(r) may have changed: the regions waiting on it are evaluated again."""
        d = self._waiters.pop(r, None)
        if d:
            for s in d:
                s.park = 0

    def _unpark_machine(self, inst: Instance) -> None:
        """``inst``'s priority was set: free() of what it holds and of what it waits for
        may have changed."""
        if self._waiters:
            for r in inst.held:
                if r in self._waiters:
                    self._unpark(r)
        if inst.top is not None:
            for s in inst.top.walk():
                s.park = 0

    def _unpark_all(self) -> None:
        for d in self._waiters.values():
            for s in d:
                s.park = 0
        self._waiters.clear()

    # -- phase 4 ----------------------------------------------------------
    def _execute(self, t: int, now: float, moves: list) -> None:
        self._adapt_tick = -1  # configurations change: forget the adaptation cache
        if len(moves) == 1:  # the common case: one transition to a state
            mv = moves[0]
            tr = mv.tr
            if mv.forced is None and tr.target is not None and not tr.internal:
                self._execute_one(t, now, mv, tr)
                return
        # order: launch order, outer slots first; drop moves inside an exited subtree
        if len(moves) > 1:
            moves.sort(key=lambda mv: (mv.inst.order, mv.slot.region.depth))
            kept: list = []
            last, mine = None, []  # slots moved for the current instance
            for mv in moves:
                if mv.inst is not last:
                    last, mine = mv.inst, []
                if not mv.slot.alive or any(_inside(mv.slot, k) for k in mine):
                    continue
                if mv.tr is None or not mv.tr.internal:  # an internal one exits nothing
                    mine.append(mv.slot)
                kept.append(mv)
        else:
            kept = moves
        plans = []
        # exit phase
        for mv in kept:
            inst, slot, tr, forced = mv.inst, mv.slot, mv.tr, mv.forced
            st = slot.state
            ages = None
            if forced is not None:
                cfg = forced.target.init_cfg
            elif tr.internal:
                plans.append((mv, st.name, None, None))
                continue
            elif tr.target is not None:
                cfg = tr.cfg
            else:  # resume: the remembered configuration, or the initial state
                cfg, ages = self._history_cfg(inst, slot, tr, pop=True)
            saved = slot.config() if cfg[0].adaptation and not st.adaptation else None
            if saved is not None:
                inst.ages[slot.region.path] = _ages(slot, t)
            self._exit_subtree(inst, slot, t)
            if saved is not None:
                inst.history[slot.region.path] = saved
            plans.append((mv, st.name, cfg, ages))
        if self._buf:
            self._flush()
        # transition actions
        for mv, _b, _c, _a in plans:
            tr = mv.tr
            if tr is not None and tr.actions is not None:
                inst = mv.inst
                inst.event_args = mv.args
                self._run(inst, tr.actions, mv.slot.region)
        if self._buf:
            self._flush()
        # entry phase
        items = self._items
        for mv, before, cfg, ages in plans:
            if cfg is None:  # internal: no exit, no entry
                continue
            inst, slot, tr, forced = mv.inst, mv.slot, mv.tr, mv.forced
            self._enter(inst, slot, cfg, t, ages)
            if forced is not None:
                why = forced.why
            elif tr.target is None:
                why = "resume" + (f" ({tr.why})" if tr.why != "immediately" else "")
            else:
                why = tr.why
            items.append((Fired, now, inst.name, before, cfg[0].name, why,
                               slot.label() if slot.region.path else None))
            if slot.subs:
                for s in slot.walk():
                    if s is not slot:
                        items.append((Fired, now, inst.name, None, s.state.name,
                                           f"enter {s.parent.state.name}", s.label()))
            if slot.parent is None and slot.state.final:
                inst.finished = True
        if self._buf:
            self._flush()

    def _execute_one(self, t: int, now: float, mv, tr) -> None:
        """:meth:`_execute` of one chosen transition to a state (not internal, not
        a resume, not a preemption): the same steps without the bookkeeping of
        several moves (the hot path of a small chart)."""
        inst, slot = mv.inst, mv.slot
        st = slot.state
        cfg = tr.cfg
        saved = slot.config() if cfg[0].adaptation and not st.adaptation else None
        if saved is not None:
            inst.ages[slot.region.path] = _ages(slot, t)
        if (not slot.subs and st.exit is None and not st.uses and st.during is None and
                not slot.polled and not slot.park and not slot.park_res and
                not (inst.held and self._waiters)):
            # _exit_subtree of an atomic state with nothing to undo but its listeners
            self._items.append((Exited, now, inst.name, st.name))
            if st.by_event:
                listen = self._listen
                for e in st.by_event:
                    d = listen.get(e)
                    if d is not None:
                        d.pop(slot, None)
            slot.ev_tick = -1
        else:
            self._exit_subtree(inst, slot, t)
        if saved is not None:
            inst.history[slot.region.path] = saved
        if self._buf:
            self._flush()
        if tr.actions is not None:
            inst.event_args = mv.args
            self._run(inst, tr.actions, slot.region)
            if self._buf:
                self._flush()
        nst = cfg[0]
        if (nst.static is not None and not nst.regions and not nst.uses and
                nst.entry is None and nst.during is None and nst.static[3] is None):
            # _enter of an atomic state that only listens to events, inlined
            slot.state, slot.entered, slot.ev_tick = nst, t, -1
            slot.min_t, slot.max_t, slot.every_t, _due = nst.static
            slot.after = None
            slot.next_during = t
            slot.polled = False
            slot.subs = []
            listen = self._listen
            for e in nst.by_event:
                d = listen.get(e)
                if d is None:
                    d = listen[e] = {}
                d[slot] = None
        else:
            self._enter(inst, slot, cfg, t, None)
        items = self._items
        items.append((Fired, now, inst.name, st.name, nst.name, tr.why,
                      slot.label() if slot.region.path else None))
        if slot.subs:
            for s in slot.walk():
                if s is not slot:
                    items.append((Fired, now, inst.name, None, s.state.name,
                                  f"enter {s.parent.state.name}", s.label()))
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
        if inst.pending:  # earlier sequences of this lineage in this phase: seen, in order
            for name, (value, reg) in inst.pending.items():
                if _nested(reg, region):
                    inst.local[name] = value
        try:
            fn(inst)
        finally:
            inst.local.clear()
            self._writer = None

    def _exit_subtree(self, inst: Instance, slot: Slot, t: int) -> None:
        if inst.held and self._waiters:  # its adaptation move may change: see _park
            for r in inst.held:
                if r in self._waiters:
                    self._unpark(r)
        if not slot.subs:  # atomic state: the common case (_unregister inlined)
            st = slot.state
            self._items.append((Exited, t * self.dt, inst.name, st.name))
            if st.exit is not None:
                self._run(inst, st.exit, slot.region)
            if st.by_event:
                listen = self._listen
                for e in st.by_event:
                    d = listen.get(e)
                    if d is not None:
                        d.pop(slot, None)
            if st.during is not None:
                self._during.pop(slot, None)
            if slot.polled:
                self._polled.pop(slot, None)
                slot.polled = False
            slot.ev_tick = -1
            if slot.park or slot.park_res:
                self._unpark_slot(slot)
            for r in st.uses:
                self._release(inst, r)
            return
        now = t * self.dt
        for s in slot.post_order():  # remember the history of the composites left
            if s.state.keeps_history and s.subs:
                key = "@" + s.state.name
                inst.history[key] = tuple(c.config() for c in s.subs)
                ages: dict = {}
                for c in s.subs:
                    ages.update(_ages(c, t))
                inst.ages[key] = ages
        for s in slot.post_order():  # innermost first, regions in source order
            st = s.state
            self._items.append((Exited, now, inst.name, st.name))
            if st.exit is not None:
                self._run(inst, st.exit, s.region)
            self._unregister(s)
            for r in st.uses:
                self._release(inst, r)
            if s is not slot:
                s.alive = False
        slot.subs = []

    def _enter(self, inst: Instance, slot: Slot, cfg, t: int, ages: dict | None = None) -> None:
        """Enter configuration ``cfg`` (nested (state, subconfigs)) in ``slot``,
        entry actions outermost first.  ``ages`` (``-> resume .. keep``): ticks
        already spent in each state, by name -- its timers keep that time."""
        st, subs = cfg
        if ages:
            t0 = t
            t = t - ages.get(st.name, 0)
            self._enter_kept(inst, slot, cfg, t, t0, ages)
            return
        slot.state = st
        slot.entered = t
        slot.ev_tick = -1
        if st.static is not None:  # every duration a constant: precompiled
            slot.min_t, slot.max_t, slot.every_t, due = st.static
            slot.after = None
            slot.next_during = t
            for r in st.uses:
                self._acquire(inst, r, t)
            # self._register(slot, t, due), inlined
            if st.by_event:
                listen = self._listen
                for e in st.by_event:
                    d = listen.get(e)
                    if d is None:
                        d = listen[e] = {}
                    d[slot] = None
            if st.during is not None:
                self._during[slot] = None
            slot.polled = False
            if due is not None:
                wt = t + due
                if self._ticking and wt <= self.tick:  # entered during this tick: next one
                    wt = self.tick + 1
                wake = self._wake.get(wt)
                if wake is None:
                    self._wake[wt] = [slot]
                else:
                    wake.append(slot)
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

    def _enter_regions(self, inst: Instance, slot: Slot, st: CState, subs, t: int,
                       ages: dict | None = None) -> None:
        slot.subs = []
        for reg, sub in zip(st.regions, subs):
            child = Slot(inst, reg, slot)
            slot.subs.append(child)
            self._enter(inst, child, sub, t, ages)

    def _enter_kept(self, inst: Instance, slot: Slot, cfg, since: int, now: int,
                    ages: dict) -> None:
        """Enter ``cfg`` as if entered at tick ``since`` (timers keep their elapsed
        time): the entry actions run now, the resources are taken now."""
        st, subs = cfg
        slot.state, slot.entered, slot.ev_tick = st, since, -1
        slot.min_t = st.min_c if st.min_c is not None else (
            self._dyn_ticks(inst, st.min_f, st.loc, "minimum duration") if st.min_f else 0)
        slot.max_t = st.max_c if st.max_c is not None else (
            self._dyn_ticks(inst, st.max_f, st.loc, "maximum duration") if st.max_f else None)
        slot.after = [self._dyn_ticks(inst, tr.after_f, tr.loc, "after delay")
                      if tr.after_f is not None else 0 for tr in st.transitions] if any(
            tr.after_f is not None for tr in st.transitions) else None
        slot.every_t = st.every_c if st.every_c is not None else (
            self._dyn_ticks(inst, st.every_f, st.loc, "period") if st.every_f else 0)
        slot.next_during = now
        for r in st.uses:
            self._acquire(inst, r, now)
        self._register(slot, since)
        if st.entry is not None:
            self._run(inst, st.entry, slot.region)
        self._enter_regions(inst, slot, st, subs, now, ages)

    def _history_cfg(self, inst: Instance, slot: Slot, tr, pop: bool = False):
        """The configuration ``-> resume`` enters in ``slot`` and, with ``keep``, the
        ticks already spent in its states: the region's adaptation history, or
        ``-> resume X`` the history of composite X (its initial configuration when
        it has none); ``shallow`` keeps only the remembered states of the first
        level, their sub-regions entering their initial states."""
        if tr.hist_of is not None:
            x = tr.hist_of
            key = "@" + x.name
            subs = inst.history.get(key)
            if subs is None:
                return x.init_cfg, None
            if tr.hist == "shallow":
                subs = tuple(c[0].init_cfg for c in subs)
            return (x, subs), (inst.ages.get(key) if tr.keep else None)
        key = slot.region.path
        cfg = inst.history.pop(key, None) if pop else inst.history.get(key)
        ages = inst.ages.pop(key, None) if pop else inst.ages.get(key)
        if cfg is None:
            return slot.region.initial.init_cfg, None
        if tr.hist == "shallow":
            cfg = cfg[0].init_cfg
        return cfg, (ages if tr.keep else None)

    def _dyn_ticks(self, inst: Instance, f, loc, what) -> int:
        local, inst.local = inst.local, _NO_WRITES
        try:
            n = inst.cm._ticks(f(inst), loc, what)
        finally:
            inst.local = local
        if inst.cm.rounded:
            self._note_rounded(inst.cm)
        return n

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
        if slot.park or slot.park_res:
            self._unpark_slot(slot)

    def _unpark_slot(self, slot: Slot) -> None:
        """``slot`` leaves its state: it waits for nothing any more."""
        slot.park = 0
        slot.recheck = None
        for r in slot.park_res:
            d = self._waiters.get(r)
            if d is not None:
                d.pop(slot, None)
        slot.park_res = ()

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
            if r in self._waiters:
                self._unpark(r)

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
                if r in self._waiters:
                    self._unpark(r)

    def _emit_resources(self) -> None:
        if not self._res_before:
            return
        changed = self._res_before
        self._res_before = {}
        now = self.tick * self.dt
        items = self._items
        for r in sorted(changed):
            h = self.holders.get(r)
            b = changed[r]
            if h is not b:
                items.append((ResourceChange, now, r, h.name if h else None,
                                            b.name if b else None))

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
                inst.prio_override = cast(float, value)  # write_field checked it
                self._unpark_machine(inst)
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
        if w is not None and w[0] is inst:
            inst.pending[name] = (value, w[1])
        old = self._buf.get(key)
        if w is None and old is not None and old[2] != self._seq and not _same(old[0], value):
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
        now = self.tick * self.dt
        items = self._items
        for (inst, name), (value, _loc, _s) in buf.items():
            if inst.pending:
                inst.pending.clear()
            if name == "@priority":
                inst.prio_override = cast(float, value)  # write_field checked it
                inst.prio_tick = -1
                self._unpark_machine(inst)
            else:
                inst.vars[name] = value
            items.append((Write, now, inst.name, name if name != "@priority" else "priority",
                               value))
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
            # a host's user-facing error (its class says ``user_facing = True``: a bad
            # argument, an unknown name) reads as its message alone; any other exception
            # keeps its class name (a host bug is told apart)
            what = (f"{exc}" if getattr(exc, "user_facing", False) and str(exc)
                    else f"{type(exc).__name__}: {exc}")
            raise HptsRuntimeError(f"primitive {name}() failed: {what}", loc) from None
        return _behaviour_value(out, name, loc)

    # -- lifecycle ----------------------------------------------------------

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




_KEYS: dict[str, tuple[str, ...]] = {}


def _listen_keys(name: str) -> tuple[str, ...]:
    """The listener keys an event reaches: its name and every pattern matching it
    (``call.ring`` -> ``call.ring``, ``call.*``, ``call.ring.*``)."""
    keys = _KEYS.get(name)
    if keys is None:
        parts = name.split(".")
        keys = (name, *(".".join(parts[:k]) + ".*" for k in range(1, len(parts) + 1)))
        if len(_KEYS) < 10_000:
            _KEYS[name] = keys
    return keys


def _match(prefix: str, events: dict, targeted: dict | None):
    """The arguments of the first delivered event matching ``prefix.*`` (None: none)."""
    dotted = prefix + "."
    for src in (events, targeted or {}):
        for name, args in src.items():
            if name == prefix or name.startswith(dotted):
                return args
    return None


def _done(slot: Slot, which) -> bool:
    """``on done`` (``which`` "": every region) / ``on done(R)``: the composite's
    regions are in final states (the completion of SCXML's ``done.state``)."""
    if not slot.subs:
        return False
    if which == "":
        return all(s.state.final for s in slot.subs)
    for s in slot.subs:
        if s.region.name == which:
            return s.state.final
    return False


def _ages(slot: Slot, t: int) -> dict:
    """Ticks spent so far in the states of ``slot``'s subtree, by state name."""
    return {s.state.name: t - s.entered for s in slot.walk()}
