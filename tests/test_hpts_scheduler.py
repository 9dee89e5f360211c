"""The resource scheduler (Lamarche & Donikian): preemption, adaptation and
resume, uninterruptible states, preferences, tie-breaks, deadlock avoidance,
hysteresis, explanations."""

from __future__ import annotations

import textwrap

import pytest
from helpers import holders

from hpts import scheduler as sched
from hpts.compiler import compile_source
from hpts.host import Host
from hpts.runtime import Hysteresis, Runtime
from hpts.trace import TraceMemory

WORKERS = """
machine Worker(level: number = 1, pref: number = 1)
    resources R
    priority level
    initial state Idle
        -> Work on go prefer pref
    state Work uses R
        -> Idle on finished
    adaptation state Pause
        -> resume when free(R)
"""

# Holder (priority 1.0, the default) takes R at once; Challenger (priority p) wants it
# from 0.1 s.
HOLDER_CHALLENGER = """
machine Holder
    resources R
    initial state Start
        -> Use
    state Use uses R
    adaptation state Pause
        -> resume when free(R)

machine Challenger(p: number)
    resources R
    priority p
    initial state Wait
        -> Take after 0.1s
    state Take uses R
"""


def setup(src: str, *launches, hysteresis=None, dt=0.04):
    mem = TraceMemory()
    rt = Runtime(compile_source(textwrap.dedent(src), "s.hpts"), Host(), dt=dt,
                 listeners=[mem], hysteresis=hysteresis)
    hs = [rt.launch(name, args) for name, args in launches]
    return rt, hs, mem


def test_the_stronger_bid_takes_a_free_resource_the_weaker_waits() -> None:
    rt, (a, b), mem = setup(WORKERS, ("Worker", {"level": 1}), ("Worker", {"level": 2}))
    rt.post("go")
    rt.step()
    assert (a.state, b.state) == ("Idle", "Work")
    assert holders(rt) == {"R": {"Worker#2"}}


def test_equal_weights_break_ties_by_launch_order() -> None:
    rt, (a, b), _ = setup(WORKERS, ("Worker", {"level": 1}), ("Worker", {"level": 1}))
    rt.post("go")
    rt.step()
    assert (a.state, b.state) == ("Work", "Idle")


def test_preference_degrees_weigh_the_bids() -> None:
    rt, (a, b), _ = setup(WORKERS, ("Worker", {"level": 1, "pref": 0.3}),
                          ("Worker", {"level": 1, "pref": 0.9}))
    rt.post("go")
    rt.step()
    assert (a.state, b.state) == ("Idle", "Work")


def test_preemption_sends_the_holder_to_pause_and_it_resumes_the_state_it_left() -> None:
    src = """
    machine Film
        resources R
        priority 1
        initial state Start
            -> Shot1
        state Shot1 uses R
            -> Shot2 after 1s
        state Shot2 uses R
            -> Shot1 after 1s
        adaptation state Pause
            -> resume when free(R)

    machine Intruder
        resources R
        priority 3
        initial state Wait
            -> Take on take
        state Take uses R
            -> Wait on leave
    """
    rt, (f, i), mem = setup(src, ("Film", {}), ("Intruder", {}))
    rt.run(1.5)  # Film: Start -> Shot1 (t=0) -> Shot2 (t=1.0)
    assert f.state == "Shot2"
    rt.post("take")
    rt.step()
    assert (f.state, i.state) == ("Pause", "Take")
    rt.run(2)
    assert f.state == "Pause"  # free(R) is false while the intruder holds it
    rt.post("leave")
    rt.run(0.12)
    assert f.state == "Shot2"  # the very state it left, not the initial one
    moves = [(r["from"], r["to"], r["why"]) for r in mem.states("Film#1") if r["from"]]
    assert moves[-2] == ("Shot2", "Pause", "preempted: R taken by Intruder#2 (3.0 > 1.0)")
    assert moves[-1][:2] == ("Pause", "Shot2") and moves[-1][2].startswith("resume")


def test_resume_restores_the_whole_configuration_of_a_composite() -> None:
    src = """
    machine Dual
        resources R
        var entries = 0
        initial state Start
            -> Busy
        state Busy uses R
            on enter: entries = entries + 1
            region a
                initial state A1
                    -> A2 after 0.2s
                state A2
            region b
                initial state B1
                    -> B2 after 0.4s
                state B2
                    -> B3 after 0.2s
                state B3
        adaptation state Hold
            -> resume when free(R)

    machine Boss
        resources R
        priority 5
        initial state Off
            -> On on take
        state On uses R
            -> Off on leave
    """
    rt, (d, b), _ = setup(src, ("Dual", {}), ("Boss", {}))
    rt.run(0.52)  # Busy entered at 0.04: A2 at 0.24, B2 at 0.44
    before = d.configuration()
    assert before == {"": "Busy", "Busy.a": "A2", "Busy.b": "B2"}
    rt.post("take")
    rt.step()
    assert d.configuration() == {"": "Hold"}
    rt.post("leave")
    rt.run(0.08)
    assert d.configuration() == before  # not A1/B1: the regions' initial states are skipped
    assert d.vars["entries"] == 2  # entry actions re-run on resume (HPTS re-enters)


def test_uninterruptible_holder_keeps_the_resource_until_it_leaves() -> None:
    src = """
    machine Slow
        resources R
        priority 1
        initial state Start
            -> Travel
        uninterruptible state Travel uses R
            -> Done after 1s
        final state Done
        adaptation state Pause
            -> resume when free(R)

    machine Strong
        resources R
        priority 9
        initial state Wait
            -> Take on take
        state Take uses R
    """
    rt, (s, g), mem = setup(src, ("Slow", {}), ("Strong", {}))
    rt.step()
    rt.post("take")  # the event is lost while blocked; use a guard instead below
    rt.step()
    assert (s.state, g.state) == ("Travel", "Wait")
    assert rt.explanation()[0]["component"][1]["chosen"] == "stay"


def test_blocked_stronger_request_waits_then_gets_the_resource_on_release() -> None:
    src = """
    machine Slow
        resources R
        priority 1
        var yielded = false
        initial state Start
            -> Travel
        uninterruptible state Travel uses R
            -> Done after 1s
            -> Done when wanted(R) do yielded = true
        final state Done

    machine Strong
        resources R
        priority 9
        var ready = false
        initial state Wait
            -> Take when ready
        state Take uses R
    """
    rt, (s, g), mem = setup(src, ("Slow", {}), ("Strong", {}))
    rt.run(0.2)
    assert s.state == "Travel"
    rt.by_name["Strong#2"].vars["ready"] = True
    rt.step()  # Strong bids, is refused: Slow is uninterruptible
    assert (s.state, g.state) == ("Travel", "Wait")
    rt.step()  # Slow sees wanted(R) and leaves; Strong takes R in the same tick
    assert (s.state, g.state) == ("Done", "Take")
    assert s.vars["yielded"] is True
    assert holders(rt) == {"R": {"Strong#2"}}


def test_a_machine_without_adaptation_state_is_not_preempted() -> None:
    src = """
    machine Plain
        resources R
        initial state Start
            -> Use
        state Use uses R

    machine Strong
        resources R
        priority 9
        initial state Wait
            -> Take on take
        state Take uses R
    """
    rt, (p, g), _ = setup(src, ("Plain", {}), ("Strong", {}))
    rt.step()
    rt.post("take")
    rt.step()
    assert (p.state, g.state) == ("Use", "Wait")


def test_deadlock_is_avoided_by_inherited_resources() -> None:
    # A takes r1 then needs r1+r2; B takes r2 then needs r1+r2.  Without the
    # inherited-set admission each grabs one resource and both wait forever.
    src = """
    machine A
        resources r1, r2
        initial state Idle
            -> One
        state One uses r1
            -> Both after 0.2s
        state Both uses r1, r2
            -> End after 0.2s
        final state End

    machine B
        resources r1, r2
        initial state Idle
            -> Two
        state Two uses r2
            -> Both after 0.2s
        state Both uses r1, r2
            -> End after 0.2s
        final state End
    """
    rt, (a, b), _ = setup(src, ("A", {}), ("B", {}))
    prog = rt.machines["A"]
    assert prog.top.states["One"].inherited == {"r1", "r2"}
    rt.run(3)
    assert a.done and b.done


def test_hysteresis_margin_keeps_close_competitors_from_flickering() -> None:
    for margin, expected in ((0.0, "Pause"), (0.2, "Use")):
        rt, (h, c), _ = setup(HOLDER_CHALLENGER, ("Holder", {}), ("Challenger", {"p": 1.1}),
                              hysteresis=Hysteresis(margin=margin))
        rt.run(0.2)
        assert h.state == expected, margin


def test_hysteresis_min_hold_protects_a_fresh_holder() -> None:
    rt, (h, c), mem = setup(HOLDER_CHALLENGER, ("Holder", {}), ("Challenger", {"p": 5}),
                            hysteresis=Hysteresis(min_hold=0.5), dt=0.05)
    rt.run(1)
    (pre,) = [r for r in mem.states("Holder#1") if r["to"] == "Pause"]
    assert pre["t"] == pytest.approx(0.5)  # held from t=0 (initial tick), protected 0.5 s


def test_free_predicate_semantics() -> None:
    src = """
    machine Weak
        resources R
        priority 1
        initial state Start
            -> Use
        state Use uses R
        adaptation state Pause
            -> resume when free(R)

    machine Probe(p: number)
        resources R
        priority p
        var saw = none
        initial state Look
            during: saw = free(R)
    """
    rt, (w, lo, hi), _ = setup(src, ("Weak", {}), ("Probe", {"p": 0.5}), ("Probe", {"p": 2}))
    rt.run(0.2)
    assert lo.vars["saw"] is False  # held by a stronger machine
    assert hi.vars["saw"] is True  # held by a weaker interruptible machine


def test_explain_lists_bids_weights_and_winners() -> None:
    rt, (a, b), _ = setup(WORKERS, ("Worker", {"level": 1}), ("Worker", {"level": 2}))
    rt.post("go")
    rt.step()
    text = rt.explain()
    assert "Worker#1 (priority 1) -> stay" in text
    assert "Worker#2 (priority 2) -> Idle -> Work" in text
    assert "* Idle -> Work: weight 2 holds {R}" in text


# --------------------------------------------------------------- the solver


def _p(i, prio, *opts, yieldable=()):
    return sched.Participant(i, f"M{i}", i, prio, [sched.Option(*o) for o in opts],
                             frozenset(yieldable))


def test_exact_search_maximises_total_weight() -> None:
    # M0 can take R (3) or S (2); M1 can only take R (2.5): best is M0->S, M1->R
    parts = [
        _p(0, 3, ("go", 3.0, frozenset("R")), ("go", 2.0, frozenset("S")),
           ("stay", 0.0, frozenset())),
        _p(1, 2.5, ("go", 2.5, frozenset("R")), ("stay", 0.0, frozenset())),
    ]
    (comp,) = sched.components(parts)
    choice, exact = sched.solve_component(parts, comp, 0.0)
    assert exact and choice == {0: 1, 1: 0}


def test_greedy_for_big_components_never_double_books(monkeypatch) -> None:
    monkeypatch.setattr(sched, "NODE_BUDGET", 4)
    parts = [_p(i, 1 + i, ("go", 1.0 + i, frozenset("R")), ("stay", 0.0, frozenset()))
             for i in range(6)]
    (comp,) = sched.components(parts)
    choice, exact = sched.solve_component(parts, comp, 0.0)
    assert not exact
    takers = [i for i in comp if parts[i].options[choice[i]].kind == "go"]
    assert takers == [5]  # the strongest


def test_components_split_by_resource() -> None:
    parts = [_p(0, 1, ("go", 1.0, frozenset("A")), ("stay", 0.0, frozenset())),
             _p(1, 1, ("go", 1.0, frozenset("B")), ("stay", 0.0, frozenset())),
             _p(2, 1, ("go", 1.0, frozenset("A")), ("stay", 0.0, frozenset()))]
    assert sched.components(parts) == [[0, 2], [1]]


def test_preemption_reason_shows_close_weights_without_rounding_them_away() -> None:
    rt, (h, c), mem = setup(HOLDER_CHALLENGER, ("Holder", {}), ("Challenger", {"p": 1.05}))
    rt.run(0.2)
    (pre,) = [r for r in mem.states("Holder#1") if r["to"] == "Pause"]
    assert pre["why"] == "preempted: R taken by Challenger#2 (1.05 > 1.0)"


def test_many_machines_on_one_resource_are_still_solved_exactly() -> None:
    parts = [_p(i, 1 + (i * 7) % 11, ("go", 1.0 + (i * 7) % 11, frozenset("R")),
                ("stay", 0.0, frozenset())) for i in range(40)]
    (comp,) = sched.components(parts)
    choice, exact = sched.solve_component(parts, comp, 0.0)
    assert exact
    takers = [i for i in comp if parts[i].options[choice[i]].kind == "go"]
    assert len(takers) == 1 and parts[takers[0]].priority == 11  # the strongest (first one)
    assert takers[0] == min(i for i in range(40) if (i * 7) % 11 == 10)


def test_fifteen_hundred_machines_bidding_for_one_resource_in_one_tick() -> None:
    # every machine bids for R in the same tick: one component of 1 500 participants.
    # The exact search used to recurse one Python frame per participant and raised
    # RecursionError out of step(); now big components are solved greedily (and the
    # search is a loop), the strongest machine (first launched among level 7) wins.
    import time

    t0 = time.process_time()
    rt = Runtime(compile_source(textwrap.dedent(WORKERS), "w.hpts"), Host())
    hs = [rt.launch("Worker", {"level": 1 + (k * 5) % 7}) for k in range(1500)]
    rt.post("go")
    rt.step()
    rt.post("go")
    rt.step()  # the same again, now against a holder
    cpu = time.process_time() - t0
    workers = [h for h in hs if h.state == "Work"]
    assert len(workers) == 1 and holders(rt) == {"R": {workers[0].name}}
    first_strongest = min(k for k in range(1500) if 1 + (k * 5) % 7 == 7)
    assert workers[0] is hs[first_strongest]
    assert "greedy" in rt.explain()
    assert cpu < 5.0, cpu


def test_the_exact_search_does_not_recurse_per_participant() -> None:
    # 80 machines in one component, solved exactly under a recursion limit below 80
    # frames: the search is a loop, its depth costs no Python stack
    import inspect
    import sys

    parts = [_p(i, 1 + (i * 7) % 11, ("go", 1.0 + (i * 7) % 11, frozenset("R")),
                ("stay", 0.0, frozenset())) for i in range(80)]
    (comp,) = sched.components(parts)
    depth, f = 0, inspect.currentframe()
    while f is not None:
        depth, f = depth + 1, f.f_back
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(depth + 40)  # 40 frames to spare: half the participants
    try:
        choice, exact = sched.solve_component(parts, comp, 0.0)
    finally:
        sys.setrecursionlimit(old)
    assert exact
    takers = [i for i in comp if parts[i].options[choice[i]].kind == "go"]
    assert takers == [min(i for i in range(80) if (i * 7) % 11 == 10)]


def test_min_hold_counts_from_when_the_resource_was_taken_not_from_each_state() -> None:
    # Travelling -> Follow at 0.3 s, both using viewpoint: the camera never lets the
    # viewpoint go, so its 0.5 s of protection end at 0.5 s (they used to restart at 0.3 s)
    src = """
    machine Camera
        resources viewpoint
        initial state Travelling uses viewpoint
            -> Follow after 0.3s
        state Follow uses viewpoint
        adaptation state Pause
            -> resume when free(viewpoint)

    machine Rival
        resources viewpoint
        priority 5
        initial state Wait
            -> Take after 0.35s
        state Take uses viewpoint
    """
    rt, (cam, rival), mem = setup(src, ("Camera", {}), ("Rival", {}),
                                  hysteresis=Hysteresis(min_hold=0.5), dt=0.05)
    rt.run(1.0)
    assert [r["to"] for r in mem.states("Camera#1")] == ["Travelling", "Follow", "Pause"]
    (follow,) = [r for r in mem.states("Camera#1") if r["to"] == "Follow"]
    assert follow["t"] == pytest.approx(0.3)
    (pre,) = [r for r in mem.states("Camera#1") if r["to"] == "Pause"]
    assert pre["t"] == pytest.approx(0.5)
    # the viewpoint went from the camera to the rival once, never released in between
    assert mem.holders("viewpoint") == [(0.0, "Camera#1"), (0.5, "Rival#2")]


PAIR = """
machine Low
    resources a, b
    priority 1
    initial state W uses a, b
    {adaptation}

machine High
    resources b
    priority 2
    initial state I
        -> U after 1s
    state U uses b
"""


@pytest.mark.parametrize("adaptation", [
    "adaptation state Pause\n        -> resume when free(a) and free(b)",
    "adaptation for b state Pause uses a\n        -> resume when free(b)",
], ids=["generic", "for-b-keeping-a"])
def test_the_preemption_reason_names_only_the_resources_taken(adaptation) -> None:
    rt, (low, high), mem = setup(PAIR.format(adaptation=adaptation), ("Low", {}), ("High", {}))
    rt.run(1.2)
    (pre,) = [r for r in mem.states("Low#1") if r["to"] == "Pause"]
    assert pre["t"] == pytest.approx(1.0)
    assert pre["why"] == "preempted: b taken by High#2 (2.0 > 1.0)"  # not "a, b taken"
    keeps_a = "uses a" in adaptation
    assert holders(rt) == ({"a": {"Low#1"}, "b": {"High#2"}} if keeps_a else
                           {"b": {"High#2"}})


def test_crowd_on_one_free_resource_same_answer_as_the_exact_search() -> None:
    # the shortcut for a crowd on one free resource (sched.one_resource) must give
    # what the exact search gives: the first of the strongest, its first best option
    cases = [
        [(1.0,), (3.0,), (3.0,), (2.0,)],        # a tie: the first of the two 3.0
        [(2.0, 1.0), (2.0,)],                    # M0 first: its first option
        [(1.0,), (1.0, 0.5), (4.0, 4.0)],        # M2, its first 4.0
    ]
    for weights in cases:
        parts = [_p(i, 1, *[("go", w, frozenset("R")) for w in ws],
                    ("stay", 0.0, frozenset())) for i, ws in enumerate(weights)]
        (comp,) = sched.components(parts)
        fast = sched.one_resource(parts, comp)
        assert fast is not None
        assert fast == sched.exact_search(parts, comp, 0.0, sched.NODE_BUDGET)
        assert sched.solve_component(parts, comp, 0.0) == (fast, True)
    # a holder in the crowd (it stays holding R): not the shortcut's case
    held = [_p(0, 1, ("go", 2.0, frozenset("R")), ("stay", 0.0, frozenset())),
            _p(1, 1, ("stay", 0.0, frozenset("R")))]
    assert sched.one_resource(held, [0, 1]) is None


def test_crowd_on_a_held_resource_same_answer_as_the_exact_search() -> None:
    # the shortcut for a crowd asking for a resource one machine holds
    # (sched.one_holder) must give what the exact search gives, ties included:
    # everybody stays, or the holder is preempted and the first of the strongest goes
    import random

    rng = random.Random(7)
    weights = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
    seen = {"stays": 0, "preempts": 0, "ties": 0}
    for _ in range(600):
        n = rng.randint(1, 5)
        pos = rng.randint(0, n)  # where the holder is in launch order
        margin = rng.choice([0.0, 0.5])
        prio = rng.choice([0.5, 1.0, 2.0])
        specs = []
        for _k in range(n):
            ws = [rng.choice(weights) for _ in range(rng.randint(1, 2))]
            specs.append([("go", w, frozenset("R")) for w in ws] + [("stay", 0.0, frozenset())])
        specs.insert(pos, [("stay", 0.0, frozenset("R")), ("preempt", -(prio + margin),
                                                            frozenset())])
        parts = [_p(i, prio if i == pos else 1, *o, yieldable="R" if i == pos else ())
                 for i, o in enumerate(specs)]
        (comp,) = sched.components(parts)
        fast = sched.one_holder(parts, comp, margin)
        assert fast is not None
        assert fast == sched.exact_search(parts, comp, margin, sched.NODE_BUDGET), specs
        best = max(w for i, o in enumerate(specs) if i != pos for _k, w, _h in o)
        seen["ties" if best == prio + margin else
             "preempts" if fast[pos] == 1 else "stays"] += 1
    assert min(seen.values()) > 20  # every case met, ties too
    # not its case: the holder's preempt keeps a resource, or two holders
    keep = [_p(0, 1, ("stay", 0.0, frozenset("RS")), ("preempt", -1.0, frozenset("S"))),
            _p(1, 2, ("go", 2.0, frozenset("R")), ("stay", 0.0, frozenset()))]
    assert sched.one_holder(keep, [0, 1], 0.0) is None
