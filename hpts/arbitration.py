"""Arbitration (phase 3 of a tick): which proposed transitions fire.

At most one transition per region; resource conflicts are settled by weight
(priority x preference) by :mod:`hpts.scheduler`, possibly sending a holder to
its adaptation state (a :class:`~hpts.steps.Preemption`).  The predicates
``free(r)`` and ``wanted(r)`` ask the same questions.  A part of
:class:`hpts.runtime.Runtime`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, cast

from hpts import scheduler as sched
from hpts.explain import _num
from hpts.expr import HptsRuntimeError, describe
from hpts.instances import Instance, Slot, _inside
from hpts.lowering import Cfg, CTrans, _cfg_inherited, _cfg_states, _cfg_uses
from hpts.steps import Move, Preemption, Proposal

if TYPE_CHECKING:
    from hpts.runtime import Hysteresis

_INF = math.inf
_FOREVER = 1 << 62  # prio_tick of a priority that cannot change until overridden
_NO_WRITES: dict = {}  # the (always empty) overlay while evaluating a priority
_EMPTY: frozenset = frozenset()
_new = object.__new__


class Arbitration:
    # set by Runtime.__init__ (declared for the type checker: annotations, no values)
    tick: int
    hysteresis: Hysteresis
    holders: dict[str, Instance]
    record_explain: bool
    _min_hold_ticks: int
    _wanted: dict[str, float]
    _waiting: list[Instance]
    # per tick: (instance, best proposals, priority) or (participants, component,
    # choice, exact), formatted by Runtime.explanation
    _explain: list[tuple]
    _adapt_cache: dict
    _adapt_tick: int
    # a method of TickPhases (hpts.phases): (configuration, ages or None)
    _history_cfg: Callable[[Instance, Slot, CTrans], tuple[Cfg, dict | None]]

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
        """Per slot the best proposal (weight, then source order); between an inner and
        an outer slot, the larger weight (a tie: the outer one)."""
        if len(plist) == 1:
            return plist
        best: dict[Slot, Proposal] = {}
        for p in plist:
            b = best.get(p.slot)
            if b is None or p.pref > b.pref:
                best[p.slot] = p
        if len(best) == 1:
            return list(best.values())
        # an inner and an outer transition conflict (the outer one exits the inner
        # region): the one with the larger weight wins -- priority x preference, the
        # priority being the machine's, so the preference -- and on a tie the outer
        # one (the documented default; `prefer` below 1 on the outer one overrides it)
        chosen = sorted(best.values(), key=lambda p: (-p.pref, p.slot.region.depth))
        out: list = []
        for p in chosen:
            if not any(_inside(p.slot, q.slot) or _inside(q.slot, p.slot) for q in out):
                out.append(p)
        return out

    def _schedule(self, t: int, props: dict) -> list:
        moves: list = []
        bidders: list = []
        for inst, plist in props.items():
            best = plist if len(plist) == 1 else self._best_moves(plist)
            if not inst.cm.uses_any or all(p.tr.neutral for p in best):
                for p in best:
                    moves.append(p)  # a chosen proposal is its own move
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
                tgt = q.tr.target
                if tgt is not None:
                    needs |= q.tr.enter_res
                elif q.tr.internal:
                    continue
                else:
                    cfg = self._target_cfg(inst, q.slot, q.tr)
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
                moves.append(p)  # a chosen proposal is its own move
            if self.record_explain:
                self._explain.append((inst, best, self._priority(inst)))
        return rest

    def _go_options(self, inst: Instance, plist: list) -> list[sched.Option]:
        p = self._priority(inst)
        if len(plist) == 1:  # the common case: one fireable transition
            holds, admit = self._after(inst, plist)
            # sched.Option("go", weight, holds, admit - holds, plist), without the call
            o = _new(sched.Option)
            o.kind, o.weight, o.holds, o.moves = "go", p * plist[0].pref, holds, plist
            o.admit = admit - holds if admit else admit
            if plist[0].tr.target is None and not plist[0].tr.internal and self.record_explain:
                o.label = self._resume_label(inst, plist[0])
            else:
                o.label = ""
            return [o]
        by_slot: dict[Slot, list] = {}
        for q in plist:
            by_slot.setdefault(q.slot, []).append(q)
        slots = sorted(by_slot, key=lambda s: s.region.depth)
        for s in slots:
            by_slot[s].sort(key=lambda q: (-q.pref, q.tr.order))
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
            if any(_inside(a.slot, b.slot) for a in mv for b in mv if a is not b):
                continue
            holds, admit = self._after(inst, mv)
            w = sum(p * q.pref for q in mv)
            opts.append(sched.Option("go", w, holds, admit - holds, mv))
        opts.sort(key=lambda o: -o.weight)  # stable: source order among equal weights
        return opts

    def _resume_label(self, inst: Instance, q) -> str:
        cfg = self._target_cfg(inst, q.slot, q.tr)
        return f"{q.tr.source.name} -> resume ({cfg[0].name})"

    def _after(self, inst: Instance, moves: list) -> tuple[frozenset, frozenset]:
        cnt = dict(inst.res_count)
        admit: set = set()
        for q in moves:
            slot, tr = q.slot, q.tr
            if tr.internal:  # stays: holds what it holds
                continue
            if slot.subs:
                for s in slot.walk():
                    for r in s.state.uses:
                        cnt[r] -= 1
            else:
                for r in slot.state.uses:
                    cnt[r] -= 1
            tgt = tr.target
            if tgt is not None:
                for r in tr.init_uses:
                    cnt[r] = cnt.get(r, 0) + 1
                admit |= tr.init_inh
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
            return tr.cfg
        if tr.internal:
            return slot.config()
        return self._history_cfg(inst, slot, tr)[0]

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
        if not top.subs:  # one atomic state: the loop below for that one slot
            st, reg = top.state, top.region
            if not reg.adaptations or st.adaptation or st.uninterruptible:
                return None
            cnt = inst.res_count
            uses = st.uses
            released = frozenset(r for r in inst.held if cnt.get(r, 0) - (r in uses) <= 0)
            if not res <= released:
                return None
            target = next((a for a in reg.adaptations if a.adaptation_for and
                           res <= a.adaptation_for), None)
            if target is None:
                target = next((a for a in reg.adaptations if not a.adaptation_for), None)
            if target is None or _cfg_uses(target.init_cfg) & res:
                return None
            return top, target, released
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
        Option, Participant = sched.Option, sched.Participant
        # who asks for each resource in a go option: a participant's index, or -1
        # when two or more do (the holders of those resources, contested, may yield)
        demand: dict[str, int] = {}
        for inst, plist in bidders:
            opts = self._go_options(inst, plist)
            k = len(parts)
            for o in opts:
                for rs in (o.holds, o.admit):
                    for r in rs:
                        j = demand.get(r)
                        if j is None:
                            demand[r] = k
                        elif j != k:
                            demand[r] = -1
            # Option("stay", 0.0, held) and the Participant, without the calls
            o = _new(Option)
            o.kind, o.weight, o.admit, o.moves, o.label = "stay", 0.0, _EMPTY, [], ""
            o.holds = frozenset(inst.held) if inst.held else _EMPTY
            opts.append(o)
            index[inst] = k
            p = _new(Participant)
            p.key, p.name, p.order, p.options, p.yieldable = (inst, inst.name, inst.order,
                                                              opts, _EMPTY)
            p.priority = inst.prio_val if inst.prio_tick >= t else self._priority(inst)
            parts.append(p)
        # holders of the resources wanted become participants
        holders = self.holders
        for r in sorted(demand):
            h = holders.get(r)
            if h is not None and h not in index:
                index[h] = len(parts)
                parts.append(Participant(h, h.name, h.order, self._priority(h), [
                    Option("stay", 0.0, frozenset(h.held))]))
        # preempt options, for the holders of resources another participant asks for
        for k, p in enumerate(parts):
            inst = cast(Instance, p.key)
            if not inst.held:
                continue
            contested = [r for r in inst.held if demand.get(r, k) != k]
            if not contested:
                continue
            res = frozenset(contested)
            mv = self._adaptation_move(inst, res) if self._yield_ok(inst, res, t) else None
            if mv is None:
                continue
            slot, target, released = mv
            released = released - _cfg_uses(target.init_cfg)  # the adaptation state keeps
            p.yieldable = released
            # being preempted costs the holder's priority (+ margin) *over what it would
            # do keeping the resources*: a holder about to move between two states that
            # use them (a dialogue camera cutting on a line) is not harder to preempt
            # than one staying -- else a request needed twice the holder's priority on
            # such a tick (the phone's shot lost its ring when it came with a line)
            keep = max((o.weight for o in p.options if o.kind == "go" and res <= o.holds),
                       default=0.0)
            p.options.append(Option(
                "preempt", max(keep, 0.0) - (p.priority + margin),
                frozenset(inst.held - released), _EMPTY,
                [Preemption(slot, target, slot.state)]))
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
                        moves.append(q)
                elif o.kind == "preempt":
                    pre = o.moves[0]
                    takers = self._takers(parts, comp, choice, i, inst.held - o.holds)
                    pre.why = self._preempt_why(inst.held - o.holds, takers, p.priority)
                    moves.append(Move(inst, pre.slot, None, (), pre))
                # a go option refused for resources: the holders learn they are wanted
                first = p.options[0]
                if first.kind == "go" and o is not first:
                    for r in first.holds - inst.held:
                        new_wanted[r] = max(new_wanted.get(r, -math.inf), p.priority)
            if self.record_explain:  # formatted on demand by explanation()
                self._explain.append((parts, comp, choice, exact))
        self._wanted_next = new_wanted

    def _waiting_wants(self, wanted) -> dict[str, float]:
        """``wanted`` with the resources a waiting launch needs (its initial
        configuration uses them, another machine holds them) at the launch's priority:
        the holder's ``wanted(r)`` is true for it as for a go option refused (a default
        coverage holding the viewpoint gives it to a behaviour launched later)."""
        out = dict(wanted)
        holders = self.holders
        for inst in self._waiting:
            p = self._priority(inst)
            for r in _cfg_uses(inst.cm.top.initial.init_cfg):
                if holders.get(r) not in (None, inst):
                    out[r] = max(out.get(r, -math.inf), p)
        return out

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

