"""Statechart constructs: transitions leaving a composite (LCA order), nested and
multiple targets, completion (`on done`), history (`-> resume [shallow|deep] X
[keep]`), internal transitions, dotted events and `call.*`, `in(State)`, map
literals, events with data, inner-vs-outer conflicts weighed by preference."""

from __future__ import annotations

import pytest

from hpts.cli import main
from hpts.compiler import compile_source
from hpts.expr import HptsRuntimeError
from hpts.runtime import Runtime


def run(text: str, machine: str = "M", dt: float = 0.1):
    rt = Runtime(compile_source(text, "s.hpts"), dt=dt)
    h = rt.launch(machine)
    return rt, h


def steps(rt, n: int = 1):
    return [rt.step() for _ in range(n)]


LEAVE = """
machine M
    var log = []
    initial state Outer
        on exit: log = log + ["exit Outer"]
        initial state Inner
            on exit: log = log + ["exit Inner"]
            -> Away on go do log = log + ["do"]
    state Away
        on enter: log = log + ["enter Away"]
        -> Deep on back
    state Box
        on enter: log = log + ["enter Box"]
        initial state First
        state Deep
            on enter: log = log + ["enter Deep"]
"""


def test_a_transition_leaves_its_composite_in_lca_order() -> None:
    rt, h = run(LEAVE)
    rt.post("go")
    rec = rt.step()
    assert h.vars["log"] == ["exit Inner", "exit Outer", "do", "enter Away"]
    assert rec.exited == [("M#1", "Inner"), ("M#1", "Outer")]
    assert h.state == "Away"
    rt.post("back")
    rt.step()  # a nested target: Box is entered, then Deep instead of First
    assert h.configuration() == {"": "Box", "Box.Box": "Deep"}
    assert h.vars["log"][-2:] == ["enter Box", "enter Deep"]


PARALLEL = """
machine M
    initial state Idle
        -> Talk.L2, R2 on go
    state Talk
        region Left
            initial state L1
            final state L2
        region Right
            initial state R1
                -> R2 on fin
            final state R2
        -> Over on done
    state Over
        -> Idle after 0.1s
"""


def test_multi_target_entry_and_completion() -> None:
    text = PARALLEL.replace("Talk.L2, R2", "L2, R1")
    rt, h = run(text)
    rt.post("go")
    rt.step()
    assert h.configuration() == {"": "Talk", "Talk.Left": "L2", "Talk.Right": "R1"}
    rt.step()
    assert h.state == "Talk"  # Right not final yet: not done
    rt.post("fin")
    steps(rt, 1)
    assert h.configuration()["Talk.Right"] == "R2"
    rt.step()  # every region final: `on done` fires at the next tick
    assert h.state == "Over"


def test_done_of_one_region() -> None:
    text = PARALLEL.replace("Talk.L2, R2", "Talk").replace("-> Over on done",
                                                           "-> Over on done(Right)")
    text = text.replace("            final state L2", "            state L2")
    rt, h = run(text)
    rt.post("go")
    steps(rt, 2)
    assert h.state == "Talk"
    rt.post("fin")
    steps(rt, 2)
    assert h.state == "Over"


HISTORY = """
machine M
    var entered = 0
    initial state Work
        initial state A
            -> B after 0.2s
        state B
            -> C after 1s
        state C
            initial state C1
                -> C2 on next
            state C2
        -> Call on ring
    state Call
        -> resume Work on hangup
        -> resume shallow Work on shallow
        -> resume deep Work keep on keep
"""


def test_history_deep_shallow_and_kept_timers() -> None:
    rt, h = run(HISTORY)
    steps(rt, 3)
    assert h.configuration()[("Work.Work")] == "B"
    steps(rt, 3)  # 0.3 s in B
    rt.post("ring")
    rt.step()
    assert h.state == "Call"
    rt.post("hangup")
    rt.step()
    assert h.configuration()["Work.Work"] == "B"  # deep history: B again
    steps(rt, 8)  # restarted timers: 1 s more in B
    assert h.configuration()["Work.Work"] == "B"
    steps(rt, 3)
    assert h.configuration()["Work.Work"] == "C"
    rt.post("next")
    rt.step()
    assert h.configuration()["Work.Work/C.C"] == "C2"
    rt.post("ring")
    rt.step()
    rt.post("shallow")
    rt.step()
    cfg = h.configuration()
    assert cfg["Work.Work"] == "C" and cfg["Work.Work/C.C"] == "C1"  # shallow: C's initial state


def test_resume_keep_keeps_the_elapsed_time() -> None:
    rt, h = run(HISTORY)
    steps(rt, 3)  # enters B at tick 2
    steps(rt, 6)  # 0.6 s in B
    rt.post("ring")
    rt.step()
    steps(rt, 5)  # 0.5 s in Call: does not count for B's timer
    rt.post("keep")
    rt.step()
    assert h.configuration()["Work.Work"] == "B"
    # B had ~0.7 s: its `after 1s` fires ~0.3 s later, not 1 s later
    later = steps(rt, 5)
    assert h.configuration()["Work.Work"] == "C"
    assert any(("B", "C") == (f.source, f.target) for r in later for f in r.transitions)


def test_internal_transition_keeps_state_and_timers() -> None:
    text = """
machine M
    var n = 0
    initial state A
        on enter: n = n + 100
        -> internal on tick do n = n + 1
        -> B after 0.3s
    state B
"""
    rt, h = run(text)
    for _ in range(2):
        rt.post("tick")
        rec = rt.step()
        assert rec.exited == []
    assert h.vars["n"] == 102 and h.state == "A"
    rt.step()
    assert h.state == "A"
    rt.step()  # tick 3 = 0.3 s after the entry at tick 0 (restarted at tick 1: tick 4)
    assert h.state == "B"  # the timer was not restarted


def test_dotted_events_and_patterns() -> None:
    text = """
machine M
    events call.ring, call.hangup, call.ring.loud, other
    var got = []
    initial state A
        -> A on call.* do got = got + [event[0]]
        -> A on other do got = got + ["other"]
"""
    rt, h = run(text)
    rt.post("call.ring.loud", ["loud"])
    rt.step()
    rt.post("call", ["bare"])
    rt.step()
    rt.post("callx", ["no"])
    rt.step()
    rt.post("other")
    rt.step()
    assert h.vars["got"] == ["loud", "bare", "other"]


def test_in_state_maps_and_event_data(tmp_path) -> None:
    text = """
machine M
    var seen = none
    initial state Main
        region Phone
            initial state Idle
                -> Ringing on call.ring
            state Ringing
        region Light
            initial state Off
                -> On when in(Ringing) do seen = {who: event, "n": 2}
            state On
"""
    rt, h = run(text.replace("event", "1"))
    rt.post("call.ring")
    steps(rt, 2)
    assert h.configuration()["Main.Light"] == "On"
    assert h.vars["seen"]["who"] == 1 and h.vars["seen"]["n"] == 2
    emitter = """
machine Caller
    events call.ring
    initial state S
        -> T after 0.1s do emit call.ring({who: "bob"})
    state T
machine Callee
    events call.ring
    var who = ""
    initial state W
        -> Got on call.ring do who = event[0].who
    state Got
"""
    rt = Runtime(compile_source(emitter, "e.hpts"), dt=0.1)
    rt.launch("Caller")
    callee = rt.launch("Callee")
    steps(rt, 4)
    assert callee.vars["who"] == "bob" and callee.state == "Got"


CONFLICT = """
machine M
    initial state Outer
        initial state Inner
            -> Inner2 on go prefer {inner}
        state Inner2
        -> Other on go prefer {outer}
    state Other
"""


@pytest.mark.parametrize("inner, outer, winner", [
    (1.0, 1.0, "Other"),  # a tie: the outer transition wins (the documented default)
    (1.0, 0.5, "Outer"),  # the inner transition is preferred: it wins
    (0.4, 0.5, "Other"),
])
def test_inner_vs_outer_is_weighed(inner, outer, winner) -> None:
    rt, h = run(CONFLICT.format(inner=inner, outer=outer))
    rt.post("go")
    rt.step()
    assert h.state == winner
    if winner == "Outer":
        assert h.configuration()["Outer.Outer"] == "Inner2"


def test_non_boolean_guard_is_a_clean_runtime_error() -> None:
    text = 'machine M\n    var s = "no"\n    initial state A\n        -> B when s\n    state B\n'
    rt, h = run(text)
    with pytest.raises(HptsRuntimeError) as info:
        rt.step()
    assert str(info.value).startswith("s.hpts:4:19: a guard must be true or false")


def test_event_option_accepts_dotted_names_and_patterns(tmp_path, capsys) -> None:
    f = tmp_path / "d.hpts"
    f.write_text("machine M\n    initial state A\n        -> B on call.*\n    state B\n")
    assert main(["run", str(f), "-m", "M", "-d", "1", "--event", "call.ring@0.5"]) == 0
    assert "A -> B" in capsys.readouterr().out


def test_a_guard_of_known_non_boolean_type_is_a_compile_error() -> None:
    from hpts.diagnostics import CompileError

    with pytest.raises(CompileError) as info:
        compile_source('machine M\n    initial state A\n        -> B when "no"\n    state B\n',
                       "g.hpts")
    assert info.value.messages()[0].startswith("g.hpts:3:19: a guard must be true or false, "
                                               "not a string")


def test_maps_and_in_state_print_back_as_source() -> None:
    from hpts.parser import parse_source
    from hpts.pretty import format_expr

    pf = parse_source('machine M\n    var m = {a: 1, "b c": [2]}\n    var k = in(A)\n'
                      "    initial state A\n", "p.hpts")
    assert [format_expr(v.default) for v in pf.machines[0].vars] == ['{a: 1, "b c": [2]}',
                                                                     "in(A)"]
