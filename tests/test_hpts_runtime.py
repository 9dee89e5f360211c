"""The runtime's tick, phase by phase, on real .hpts sources."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from helpers import load_tool

from hpts.compiler import compile_files, compile_source
from hpts.expr import HptsRuntimeError, Record
from hpts.host import Host
from hpts.runtime import Runtime
from hpts.stubhost import StubHost, TaskRule
from hpts.trace import TraceMemory, TraceWriter

DATA = Path(__file__).parent / "data" / "runtime"


def program(src: str, name: str = "t.hpts"):
    return compile_source(textwrap.dedent(src), name)


class LogHost(Host):
    """A host whose primitive ``log(x)`` records its calls in order."""

    def __init__(self) -> None:
        super().__init__()
        self.log: list = []
        self.register("log", lambda ctx, *a: self.log.append(a[0] if len(a) == 1 else a))
        self.register("info", lambda ctx, **kw: Record(kw))


def make(src: str, machine: str, args: dict | None = None, host=None, dt=0.04, seed=0,
         **kw):
    mem = TraceMemory()
    host = host if host is not None else LogHost()
    rt = Runtime(program(src), host, dt=dt, seed=seed, listeners=[mem], **kw)
    h = rt.launch(machine, args or {})
    return rt, h, host, mem


# -------------------------------------------------------------------- clock


def test_time_is_tick_times_dt_without_drift() -> None:
    rt, h, _, _ = make("""
        machine Idle
            initial state S
        """, "Idle", dt=0.1)
    rt.run(1000.0)
    assert rt.tick == 10000
    assert rt.time == 10000 * 0.1  # computed, not accumulated (sum would drift)
    acc = 0.0
    for _ in range(10000):
        acc += 0.1
    assert acc != rt.time  # what accumulation would have given


def test_after_fires_on_the_tick_the_delay_elapses() -> None:
    rt, h, _, mem = make("""
        machine M
            initial state A
                -> B after 2s
            state B
        """, "M")
    rt.run(3)
    (rec,) = [r for r in mem.states() if r["to"] == "B"]
    assert rec["t"] == 2.0 and rec["why"] == "after 2s"


def test_min_duration_blocks_and_timeout_fires_at_max() -> None:
    rt, h, _, mem = make("""
        machine M
            var go = true
            initial state A for 1s..3s
                -> B when go
                -> C on timeout
            state B
                -> A on again
            state C
        """, "M")
    rt.run(1.5)
    (rec,) = [r for r in mem.states() if r["to"] == "B"]
    assert rec["t"] == 1.0  # guard true from the start, but not before min duration
    rt.post("again")
    rt.run(5)
    times = [(r["t"], r["to"]) for r in mem.states() if r["from"] is not None]
    assert times[1][1] == "A"
    t_back = times[1][0]
    assert times[2] == (pytest.approx(t_back + 1.0), "B")  # guard still true: after 1 s again


def test_timeout_transition_fires_at_max_duration() -> None:
    rt, h, _, mem = make("""
        machine M
            var x = 0
            initial state A for ..1.2s
                -> B when x > 0
                -> C on timeout
            state B
            state C
        """, "M")
    rt.run(2)
    (rec,) = [r for r in mem.states() if r["to"] == "C"]
    assert rec["t"] == pytest.approx(1.2) and rec["why"] == "timeout"


def test_one_transition_per_region_per_tick() -> None:
    rt, h, _, mem = make("""
        machine M
            initial state A
                -> B
            state B
                -> C
            state C
        """, "M")
    rt.step()
    assert h.state == "B"
    rt.step()
    assert h.state == "C"
    assert [r["t"] for r in mem.states() if r["from"]] == [0.0, 0.04]


# ------------------------------------------------------------------- phases

PHASES = """
machine P
    var n = 0
    initial state Outer
        on enter: log("enter Outer")
        on exit: log("exit Outer")
        region left
            initial state L1
                on enter: log("enter L1")
                on exit: log("exit L1")
        region right
            initial state R1
                on enter: log("enter R1")
                on exit: log("exit R1")
                during: log("during R1")
        -> Next on go do log("transition")
    state Next
        on enter: log("enter Next")
        during: log("during Next")
"""


def test_phase_order_exit_inner_first_then_transition_then_entry_then_during() -> None:
    rt, h, host, _ = make(PHASES, "P")
    assert host.log == ["enter Outer", "enter L1", "enter R1"]  # outermost first
    rt.step()
    assert host.log[-1] == "during R1"
    host.log.clear()
    rt.post("go")
    rt.step()
    assert host.log == ["exit L1", "exit R1", "exit Outer", "transition", "enter Next",
                        "during Next"]


def test_every_period_of_during_actions() -> None:
    rt, h, host, _ = make("""
        machine M
            var k = 0
            initial state A every 0.5s
                during: log(k); k = k + 1
        """, "M", dt=0.05)
    rt.run(2.0)  # ticks at 0, 0.05, ..., 1.95
    assert host.log == [0, 1, 2, 3]


def test_guards_read_one_snapshot_and_region_order_does_not_matter() -> None:
    # each region's guard reads the other's variable: with buffered writes both fire
    src = """
    machine Swap
        var x = 0
        var y = 0
        initial state Both
            region a
                initial state A1
                    -> A2 when y == 0 do x = 1
                state A2
            region b
                initial state B1
                    -> B2 when x == 0 do y = 1
                state B2
    """
    rt, h, _, _ = make(src, "Swap")
    rt.step()
    assert h.configuration() == {"": "Both", "Both.a": "A2", "Both.b": "B2"}
    assert (h.vars["x"], h.vars["y"]) == (1, 1)
    # the same machine with the region blocks written in the other order (the runtime
    # visits regions in source order) gives the same result
    head, rest = src.split("            region a\n")
    block_a, block_b = rest.split("            region b\n")
    src2 = (head + "            region b\n" + block_b.rstrip(" ")
            + "            region a\n" + block_a)
    assert src2.index("region b") < src2.index("region a")
    rt2, h2, _, _ = make(src2, "Swap")
    rt2.step()
    assert (h2.vars["x"], h2.vars["y"]) == (1, 1)


def test_two_regions_writing_one_variable_in_one_tick_is_an_error_naming_both() -> None:
    src = """
    machine Clash
        var x = 0
        initial state Both
            region a
                initial state A1
                    -> A2 do x = 1
                state A2
            region b
                initial state B1
                    -> B2 do x = 2
                state B2
    """
    rt, h, _, _ = make(src, "Clash")
    with pytest.raises(HptsRuntimeError) as e:
        rt.step()
    msg = str(e.value)
    assert "Clash#1.x written by two parallel regions" in msg
    assert "Clash#1/Both.a and Clash#1/Both.b" in msg
    assert "t.hpts:7:" in msg and "t.hpts:11:" in msg


def test_equal_writes_of_two_regions_are_an_error_too() -> None:
    # The rule changed (issue 2, Part 3: "two writes to one variable in one tick are an
    # error"): it used to accept two regions writing the SAME value; now any two
    # regions writing one variable in a tick is an error, whatever the values.
    rt, h, host, _ = make("""
        machine Same
            var x = 0
            var y = 0
            initial state Both
                region a
                    initial state A1
                        -> A2 do x = 5
                    state A2
                region b
                    initial state B1
                        -> B2 do x = 5; y = x + 1
                    state B2
        """, "Same")
    with pytest.raises(HptsRuntimeError, match="Same#1.x written by two parallel regions"):
        rt.step()


def test_a_sequence_sees_its_own_writes() -> None:
    rt, h, host, _ = make("""
        machine Seq
            var x = 0
            var y = 0
            initial state A
                -> B do x = 5; y = x + 1; x = y * 2
            state B
        """, "Seq")
    rt.step()
    assert h.vars == {"x": 12, "y": 6}


def test_lost_update_of_two_regions_incrementing_one_counter_is_an_error() -> None:
    # both regions run x = x + 1 from the same snapshot: x would end at 1, not 2
    rt, h, host, _ = make("""
        machine Count
            var x = 0
            initial state Idle
                -> Both on go
            state Both
                region r1
                    initial state A
                        on enter: x = x + 1
                region r2
                    initial state B
                        on enter: x = x + 1
        """, "Count")
    rt.post("go")
    with pytest.raises(HptsRuntimeError) as e:
        rt.step()
    assert "Count#1.x written by two parallel regions" in str(e.value)
    assert "t.hpts:9:" in str(e.value) and "t.hpts:12:" in str(e.value)


def test_one_region_exit_and_another_region_entry_in_one_tick_is_an_error() -> None:
    # region r1's exit writes x = 1 and region r2's entry writes x = 2 in the same tick:
    # different phases, still two writers
    src = """
    machine Phases
        var x = 0
        initial state P
            region r1
                initial state A1
                    on exit: x = 1
                    -> A2 after 0.2s
                state A2
            region r2
                initial state B1
                    -> B2 after 0.2s
                state B2
                    on enter: x = 2
    """
    rt, h, _, _ = make(src, "Phases")
    with pytest.raises(HptsRuntimeError) as e:
        rt.run(0.4)
    assert "Phases#1.x written by two parallel regions" in str(e.value)
    assert rt.time == pytest.approx(0.2)  # the tick of the two transitions
    assert "t.hpts:7:" in str(e.value) and "t.hpts:14:" in str(e.value)


def test_one_region_may_write_in_exit_transition_entry_and_during_of_one_tick() -> None:
    rt, h, host, _ = make("""
        machine Own
            var x = 0
            var seen = []
            initial state A
                on exit: x = x + 1
                -> B after 0.1s do x = x + 10; seen = seen + [x]
            state B
                on enter: x = x + 100; seen = seen + [x]
                during: x = x + 1000; seen = seen + [x]
        """, "Own")
    rt.run(0.12)  # ticks 0, 0.04, 0.08
    assert h.state == "A"
    rt.step()  # 0.12: after 0.1s is due (rounded up to 3 ticks)
    # each phase reads the writes of the previous phases of the same tick
    assert h.state == "B" and h.vars["seen"] == [11, 111, 1111]
    assert h.vars["x"] == 1111


def test_a_composite_and_its_own_sub_state_may_both_write() -> None:
    # nested, not parallel: the composite's entry runs before its sub-state's
    rt, h, host, _ = make("""
        machine Nest
            var x = 0
            initial state Idle
                -> Outer on go
            state Outer
                on enter: x = 1
                region r
                    initial state Inner
                        during: x = x + 1
        """, "Nest")
    rt.post("go")
    rt.step()
    assert h.vars["x"] == 2


def test_two_machines_writing_one_input_in_one_tick_is_an_error() -> None:
    # Two (the parent) and Other both write Child's input speed in one tick
    rt2, h2, _, _ = make("""
        machine Child
            input speed: number = 0
            initial state Run

        machine Two
            var c = none
            var d = none
            initial state Start
                on enter: c = start Child(); d = start Other()
                -> Go on go do c.speed = 1; d.target = c
            state Go
                -> Again on go do c.speed = 3
            state Again

        machine Other
            input target = none
            initial state Wait
                -> Ready when target != none
            state Ready
                -> Set on go do target.speed = 3  # the same value: still two writers
            state Set
        """, "Two")
    rt2.step()
    rt2.post("go")
    rt2.step()
    rt2.step()
    rt2.post("go")
    with pytest.raises(HptsRuntimeError) as e:
        rt2.step()
    assert "Child#2.speed written by two machines, Two#1 and Other#3" in str(e.value)


def test_outer_transition_wins_over_inner() -> None:
    rt, h, host, _ = make("""
        machine M
            initial state Outer
                region r
                    initial state In1
                        -> In2 on go do log("inner")
                    state In2
                -> Away on go do log("outer")
            state Away
        """, "M")
    rt.post("go")
    rt.step()
    assert h.state == "Away" and host.log == ["outer"]


# ------------------------------------------------------------------- events


def test_emitted_events_arrive_next_tick_with_their_arguments() -> None:
    rt, h, host, mem = make("""
        machine M
            var got = none
            initial state A
                -> B do emit ping(7, "x")
            state B
                -> C on ping do got = event
            state C
        """, "M")
    rt.step()
    assert h.state == "B"
    rt.step()
    assert h.state == "C" and h.vars["got"] == [7, "x"]
    ev = [r for r in mem.records if "event" in r]
    assert ev == [{"t": 0.04, "event": "ping", "args": [7, "x"]}]


def test_external_event_is_delivered_at_its_time() -> None:
    rt, h, _, mem = make("""
        machine M
            initial state A
                -> B on go
            state B
        """, "M")
    rt.post("go", at=1.0)
    rt.run(2)
    (rec,) = [r for r in mem.states() if r["to"] == "B"]
    assert rec["t"] == 1.0


# ----------------------------------------------------------------- children

CHILDREN = """
machine Child(speed: number = 1)
    input boost: number = 0
    output seen: number = 0
    initial state Work
        during: seen = seen + speed + boost
        -> Done when seen >= 10
    final state Done

machine Parent
    var c = none
    var total = 0
    initial state Go
        on enter: c = start Child(2) priority 3
        -> Boost when c.seen >= 4 do c.boost = 10; c.priority = 5
    state Boost
        -> End when c.done do total = c.seen
    final state End
"""


def test_child_outputs_inputs_priority_and_done() -> None:
    rt, h, _, mem = make(CHILDREN, "Parent")
    rt.run(1)
    assert h.state == "End" and h.done
    child = rt.handle("Child#2")
    assert child.done and h.vars["total"] == child.vars["seen"]
    # seen: +2 per tick until >= 4 (ticks 1,2), then +12: 2, 4, 16 -> done
    assert child.vars["seen"] == 2 + 2 + 12
    assert rt.by_name["Child#2"].prio_override == 5.0
    launches = [r for r in mem.records if "launch" in r]
    assert launches[1] == {"t": 0.0, "launch": "Child#2", "machine_type": "Child",
                           "parent": "Parent#1"}


def test_stopping_a_machine_stops_its_children_and_runs_exit_actions() -> None:
    src = """
    machine Leaf
        initial state L
            on exit: log("exit leaf")

    machine Mid
        var l = none
        initial state M
            on enter: l = start Leaf()
            on exit: log("exit mid")

    machine Top
        var m = none
        initial state T
            on enter: m = start Mid()
            -> Halt on halt do stop m
        state Halt
    """
    rt, h, host, mem = make(src, "Top")
    rt.run(0.2)
    rt.post("halt")
    rt.step()
    assert host.log == ["exit leaf", "exit mid"]
    assert [r["stop"] for r in mem.records if "stop" in r] == ["Leaf#3", "Mid#2"]
    assert not rt.handle("Mid#2").running


def test_suspended_child_does_not_move() -> None:
    rt, h, _, _ = make("""
        machine Counter
            output n: number = 0
            initial state C
                during: n = n + 1

        machine Boss
            var c = none
            initial state B
                on enter: c = start Counter()
                -> Pause on hold do suspend c
            state Pause
                -> B2 on go do resume c
            state B2
        """, "Boss")
    rt.run(0.4)
    rt.post("hold")
    rt.run(0.4)
    n = rt.handle("Counter#2").vars["n"]
    rt.run(0.4)
    assert rt.handle("Counter#2").vars["n"] == n
    rt.post("go")
    rt.run(0.4)
    assert rt.handle("Counter#2").vars["n"] > n


# --------------------------------------------------------------- host tasks


def test_stub_host_task_done_after_its_time_and_on_events() -> None:
    src = """
    machine M
        var t1 = none
        initial state A
            on enter: t1 = look_at("p")
            -> B when t1.done
            -> X when t1.impossible
        state B
            on enter: t1 = pan("q")
            -> C when t1.done
        state C
        state X
    """
    host = StubHost(task_time=1.0, rules={"pan": TaskRule("never", float("inf"))})
    rt, h, _, mem = make(src, "M", host=host)
    rt.run(1.5)
    assert [(r["t"], r["to"]) for r in mem.states() if r["from"]] == [(1.0, "B")]
    rt.run(3)
    assert h.state == "B"  # pan never finishes by itself
    rt.post("task_done", ["pan"])
    rt.run(0.2)
    assert h.state == "C"
    assert [c[2] for c in host.calls] == ["look_at", "pan"]


def test_stub_host_impossible_rule_and_stop_cancels() -> None:
    src = """
    machine M
        var t1 = none
        initial state A
            on enter: t1 = look_at("p")
            on exit: stop t1
            -> B when t1.impossible
            -> C when t1.done
        state B
        state C
    """
    host = StubHost(rules={"look_at": TaskRule("impossible", 0.5)})
    rt, h, _, _ = make(src, "M", host=host)
    rt.run(1)
    assert h.state == "B"
    task = host.calls and rt.handle("M#1").vars["t1"]
    assert task.status == "impossible"


def test_records_returned_by_primitives_are_readable_by_field() -> None:
    rt, h, _, _ = make("""
        machine M
            var r = none
            var a = 0
            var b = 0
            initial state A
                on enter: r = info(x=3, name="cam")
                -> B do a = r.x; b = r.name
            state B
        """, "M")
    rt.step()
    assert h.vars["a"] == 3 and h.vars["b"] == "cam"


def test_runtime_error_in_a_guard_points_at_the_source() -> None:
    rt, h, _, _ = make("""
        machine M(d: number = 0)
            var xs = [1, 2]
            initial state A
                -> B when 1 / d > 2
            state B
        """, "M")
    with pytest.raises(HptsRuntimeError) as e:
        rt.step()
    assert str(e.value).startswith("t.hpts:5:") and "division by zero" in str(e.value)


def test_launch_errors_are_clean() -> None:
    p = program("""
        machine M(a: number)
            initial state S
        """)
    rt = Runtime(p, Host())
    with pytest.raises(HptsRuntimeError, match="missing parameter 'a'"):
        rt.launch("M", {})
    with pytest.raises(HptsRuntimeError, match="a is a number, got a string"):
        rt.launch("M", {"a": "x"})
    with pytest.raises(HptsRuntimeError, match="unknown machine 'Nope'"):
        rt.launch("Nope", {})
    # launched by the host (no source location): the error points at the machine
    with pytest.raises(HptsRuntimeError, match=r"^t\.hpts:2:\d+: M has no parameter 'zzz'"):
        rt.launch("M", {"a": 1, "zzz": 2})
    with pytest.raises(HptsRuntimeError, match=r"^t\.hpts:2:\d+: priority must be a number"):
        rt.launch("M", {"a": 1}, priority="high")


def test_host_without_a_primitive_is_refused_at_start() -> None:
    p = program("""
        machine M
            initial state S
                on enter: fly(1)
        """)
    with pytest.raises(HptsRuntimeError, match="the host has no primitive fly"):
        Runtime(p, Host())


# ------------------------------------------------------------------- traces


def test_same_seed_gives_byte_identical_trace_files(tmp_path: Path) -> None:
    src = """
    machine R
        var x = 0
        initial state A
            -> B when random() < 0.2 do x = uniform(0, 10)
        state B
            -> A when random() < 0.3
    """
    outs = []
    for k, seed in enumerate((7, 7, 8)):
        out = tmp_path / f"sub{k}" / "trace.jsonl"
        w = TraceWriter(out)
        rt = Runtime(program(src), Host(), seed=seed, listeners=[w])
        rt.launch("R", {})
        rt.run(10)
        w.close()
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    assert outs[0] != outs[2]
    assert outs[0].count(b"\n") > 20


def test_compete_fixture_trace_shows_preemption_and_resume() -> None:
    p = compile_files([str(DATA / "compete.hpts")])
    mem = TraceMemory()
    rt = Runtime(p, StubHost(task_time=3.0), listeners=[mem])
    rt.launch("Director", {})
    rt.post("dialogue_start", at=5)
    rt.post("dialogue_end", at=15)
    rt.run(20)
    vp = mem.holders("viewpoint")
    assert vp == [(0.04, "Room#2"), (5.0, "Dialogue#3"), (15.0, None), (15.04, "Room#2")]
    room = [(r["t"], r["from"], r["to"], r["why"]) for r in mem.states("Room#2") if r["from"]]
    pre = [x for x in room if x[2] == "Pause"]
    assert pre == [(5.0, "Shoot", "Pause",
                    "preempted: viewpoint taken by Dialogue#3 (2.0 > 1.0)")]
    back = [x for x in room if x[1] == "Pause"]
    assert back[0][:3] == (15.04, "Pause", "Shoot")


@pytest.mark.parametrize("holder_moves", [False, True])
def test_a_stronger_request_preempts_a_holder_even_when_it_moves_that_tick(
        holder_moves) -> None:
    """The night grocery's phone (priority 3) ringing on the tick a dialogue camera
    (priority 2) cuts on a new line (its own transition between two states using the
    viewpoint): the phone takes the viewpoint, as it does on any other tick.  Before,
    the holder's move weighed 2 against its preemption -2 - so the phone needed more
    than twice the camera's priority and its ring was lost."""
    rt, h, _, mem = make("""
        machine Top
            var c = none
            var p = none
            initial state S
                on enter:
                    c = start Cam() priority 2.0
                    p = start Phone() priority 3.0

        machine Cam
            resources viewpoint
            initial state A uses viewpoint
                -> B on line
            state B uses viewpoint
                -> A after 0.04s
            adaptation state Wait
                -> resume when free(viewpoint)

        machine Phone
            resources viewpoint
            initial state Idle
                -> At on phone_ring
            state At uses viewpoint
                -> Idle after 1s
        """, "Top")
    if holder_moves:
        rt.post("line", at=0.4)
    rt.post("phone_ring", at=0.4)
    rt.run(0.6)
    assert (0.4, "Phone#3") in mem.holders("viewpoint")
    cam = [(r["t"], r["to"]) for r in mem.states("Cam#2") if r["from"]]
    assert (0.4, "Wait") in cam


def test_targeted_events_reach_only_their_machine_and_regions_have_paths() -> None:
    rt, h, _, mem = make("""
        machine Ear
            output heard: number = 0
            initial state Listen
                region r
                    initial state Quiet
                        -> Loud on ping do heard = 1
                    state Loud

        machine Boss
            var a = none
            var b = none
            initial state Start
                on enter: a = start Ear(); b = start Ear()
                -> Told after 0.1s do emit ping to b
            state Told
        """, "Boss")
    rt.run(0.4)
    assert rt.handle("Ear#2").vars["heard"] == 0
    assert rt.handle("Ear#3").vars["heard"] == 1
    (rec,) = [r for r in mem.states() if r["to"] == "Loud"]
    assert rec["machine"] == "Ear#3" and rec["path"] == "Ear#3/Listen.r"
    (ev,) = [r for r in mem.records if "event" in r]
    assert ev["to"] == "Ear#3"


def test_the_benchmark_s_three_engines_end_in_the_same_state() -> None:
    """The benchmark's checks without its timings (those: ``-m bench`` below): the same
    number of event steps leaves hpts, Sismic and py_trees in the same state, and of 30
    machines bidding for one resource one of the strongest (level 7) holds it."""
    bench = load_tool("tools/bench/hpts_bench.py")
    states = {bench.bench_hpts_cycle(200)[1], bench.bench_sismic_cycle(200)[1],
              bench.bench_py_trees_cycle(200)[1]}
    assert len(states) == 1, states
    holder = bench.bench_one_resource(30, 5, warmup_s=0.0)["holder"]
    assert holder.startswith("Bidder#") and 1 + (int(holder[7:]) - 1) % 7 == 7


@pytest.mark.bench
def test_benchmark_runs_the_same_chart_in_the_three_engines() -> None:
    bench = load_tool("tools/bench/hpts_bench.py")
    res = bench.run(counts=(8,), ticks=5, steps=200, one=(30,))
    assert set(res) >= {"ms_per_tick", "sismic_ratio", "py_trees_ratio",
                        "ms_per_tick_explain_off", "cpu_ms_per_tick", "one_resource"}
    assert res["ms_per_tick"]["8"] > 0 and res["cpu_ms_per_tick"]["8"] > 0
    # 30 machines bidding for one resource: one of the strongest (level 7) holds it
    holder = res["one_resource"]["holder"]["30"]
    assert holder.startswith("Bidder#") and 1 + (int(holder[7:]) - 1) % 7 == 7
    assert res["one_resource"]["ms_per_tick_explain_off"]["30"] > 0
    # the same number of event steps leaves the three engines in the same state
    assert len(set(res["final_states"].values())) == 1
    # issue 11's targets are reported with what was measured (10 000 machines: not run)
    assert set(res["targets"]) == {"sismic_ratio"}
    assert res["targets"]["sismic_ratio"]["measured"] == res["sismic_ratio"]


def test_host_event_sources_are_polled_each_tick() -> None:
    host = LogHost()
    host.add_event_source(lambda t: [("bell", [round(t, 2)])] if abs(t - 1.0) < 1e-9 else [])
    rt, h, _, mem = make("""
        machine M
            var when = none
            initial state A
                -> B on bell do when = event[0]
            state B
        """, "M", host=host)
    rt.run(2)
    assert h.state == "B" and h.vars["when"] == 1.0
    (rec,) = [r for r in mem.states() if r["to"] == "B"]
    assert rec["t"] == 1.0


def test_a_launch_waits_for_the_resources_of_its_initial_state() -> None:
    rt, h, _, mem = make("""
        machine Hog
            resources R
            initial state Hold uses R
                -> Free on release
            state Free

        machine Later
            resources R
            initial state Use uses R
        """, "Hog")
    later = rt.launch("Later", {})
    assert later.state is None  # not entered: R is held
    rt.run(0.2)
    assert later.state is None
    rt.post("release")
    rt.step()
    assert later.state == "Use" and rt.holders["R"].name == "Later#2"
    (w,) = [r for r in mem.records if "waiting" in r]
    assert w == {"t": 0.0, "waiting": "Later#2", "for": ["R"]}



WAIT_FOR_COVER = """
machine Cover
    resources R
    priority 0.5
    initial state Idle
        -> Hold when free(R)
    state Hold uses R
        -> Idle when wanted(R)

machine Later(p: number)
    resources R
    priority p
    initial state Use uses R
"""


def test_a_waiting_launch_makes_its_resources_wanted_by_their_holder() -> None:
    """A launch waiting for a held resource wants it: the holder's ``wanted(R)`` turns
    true (as for a refused transition), so a low-priority default (the director's
    coverage holding the viewpoint) gives it up and the later machine enters -- at its
    priority only: a weaker launch does not make it wanted."""
    rt, h, _, _mem = make(WAIT_FOR_COVER, "Cover")
    rt.run(0.2)
    assert h.state == "Hold"
    strong = rt.launch("Later", {"p": 2.0})
    rt.run(0.3)
    assert strong.state == "Use" and rt.holders["R"].name == strong.name
    assert h.state == "Idle"


def test_a_weaker_waiting_launch_does_not_make_the_resource_wanted() -> None:
    rt, h, _, _mem = make(WAIT_FOR_COVER, "Cover")
    rt.run(0.2)
    weak = rt.launch("Later", {"p": 0.1})
    rt.run(0.5)
    assert weak.state is None and h.state == "Hold"  # 0.1 < 0.5: not wanted


EVENT_GUARD = """
events call
machine Callee
    var who = ""
    initial state Idle
        -> Mum on call when event[0].from == "mum" do who = event[0].from
        -> Other on call prefer 0.5 if event[0].n > 1 else 0.25
    state Mum
    state Other
machine Phone(from: string)
    var h = none
    initial state Ring
        on enter: h = start Callee()
        -> Done after 0.08s do emit call({from: from, n: 2}) to h
    final state Done
"""


@pytest.mark.parametrize(("caller", "state"), [("mum", "Mum"), ("dad", "Other")])
def test_a_guard_and_a_preference_read_the_event_data(caller: str, state: str) -> None:
    """`on call when event[0].from == "mum"`: the guard (and `prefer`) of an
    `on EVENT` transition see that event's arguments, as its `do` does."""
    rt = Runtime(program(EVENT_GUARD), LogHost(), dt=0.04)
    rt.launch("Phone", {"from": caller})
    rt.run(0.3)
    (callee,) = [i for i in rt.instances if i.cm.name == "Callee"]
    assert callee.handle.state == state
    assert callee.vars["who"] == ("mum" if caller == "mum" else "")


def test_event_dot_field_is_a_compile_error_pointing_at_event_index() -> None:
    from hpts.diagnostics import CompileError

    src = "machine M\n    initial state A\n        -> B on call when event.from == \"mum\"\n" \
          "    state B\n"
    with pytest.raises(CompileError) as err:
        compile_source(src, "e.hpts")
    report = str(err.value).splitlines()
    assert report[0].startswith("e.hpts:3:33: 'event.from': 'event' is the list of the "
                                "triggering event's arguments")
    assert "event[0].from" in report[0]
    assert report[2] == " " * 4 + " " * 32 + "^"
