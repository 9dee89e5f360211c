"""Property-based tests of the runtime over generated machines and event streams:

* never two holders of an exclusive resource (checked every tick from the
  machines' active states, not from the runtime's own bookkeeping);
* a preempted machine resumes exactly the state it left;
* the same seed gives the same trace;
* nothing but :class:`HptsRuntimeError` escapes, whatever the input.
"""

from __future__ import annotations

from helpers import holders
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hpts import model as m
from hpts.expr import HptsRuntimeError
from hpts.host import Host
from hpts.runtime import Runtime
from hpts.trace import TraceMemory

L = m.Loc("gen.hpts", 1, 1)
RES = ["r0", "r1", "r2"]
EVENTS = ["e0", "e1", "e2"]


def lit(v):
    return m.Literal(L, v)


def call(f, *args):
    return m.Call(L, f, list(args))


@st.composite
def guards(draw):
    kind = draw(st.sampled_from(["random"] * 4 + ["free"] * 3 + ["wanted", "var", "true"] * 2
                                + ["bad"]))
    if kind == "random":
        return m.Binary(L, "<", call("random"), lit(draw(st.sampled_from([0.05, 0.2, 0.6]))))
    if kind in ("free", "wanted"):
        return call(kind, m.Name(L, draw(st.sampled_from(RES[:2]))))
    if kind == "var":
        return m.Binary(L, ">", m.Name(L, "x"), lit(draw(st.integers(0, 5))))
    if kind == "bad":  # a runtime error waiting to happen (division by zero)
        return m.Binary(L, ">", m.Binary(L, "/", lit(1), m.Binary(L, "-", m.Name(L, "x"),
                                                                     m.Name(L, "x"))), lit(0))
    return lit(True)


@st.composite
def transitions(draw, source: str, n: int):
    target = f"S{draw(st.integers(0, n - 1))}"
    kind = draw(st.sampled_from(["event", "after", "guard", "guard", "after_guard"]))
    t = m.Transition(source, target, L)
    if kind == "event":
        t.event = draw(st.sampled_from(EVENTS))
    if kind in ("after", "after_guard"):
        t.after = lit(draw(st.sampled_from([0.04, 0.12, 0.3, 0.5])))
    if kind in ("guard", "after_guard"):
        t.guard = draw(guards())
    if draw(st.booleans()):
        t.preference = lit(draw(st.sampled_from([0.2, 0.5, 1.0])))
    if draw(st.integers(0, 3)) == 0:
        t.actions = [m.Assign(L, m.Name(L, "x"), m.Binary(L, "+", m.Name(L, "x"), lit(1)))]
    if draw(st.integers(0, 5)) == 0:
        t.actions.append(m.Emit(L, draw(st.sampled_from(EVENTS))))
    return t


@st.composite
def regions(draw, name: str):
    states = {}
    for k in range(2):
        sub = m.State(f"{name}s{k}", L, initial=(k == 0))
        sub.uses = draw(st.lists(st.sampled_from(RES), max_size=1))
        t = m.Transition(sub.name, f"{name}s{1 - k}", L,
                         after=lit(draw(st.sampled_from([0.04, 0.2]))))
        if draw(st.booleans()):
            t.guard = draw(guards())
        sub.transitions = [t]
        states[sub.name] = sub
    return m.Region(name, states, f"{name}s0", L)


@st.composite
def machines(draw, name: str):
    n = draw(st.integers(2, 5))
    states: dict[str, m.State] = {}
    for k in range(n):
        s = m.State(f"S{k}", L, initial=(k == 0))
        if k == 0 and draw(st.integers(0, 5)) == 0:  # a launch may have to wait
            s.uses = [RES[0]]
        if k > 0:
            s.uses = draw(st.lists(st.sampled_from(RES[:2]), min_size=1, max_size=2,
                                   unique=True))
            s.uninterruptible = draw(st.integers(0, 4)) == 0
        s.transitions = draw(st.lists(transitions(s.name, n), min_size=1, max_size=3))
        if k > 0 and draw(st.integers(0, 3)) == 0:  # a composite state: two regions
            s.regions = [draw(regions(f"{s.name}r{j}")) for j in range(2)]
        if k > 0 and draw(st.integers(0, 4)) == 0:
            s.max_duration = lit(draw(st.sampled_from([0.2, 0.5])))
            s.transitions.append(m.Transition(s.name, "S0", L, timeout=True))
        states[s.name] = s
    if draw(st.integers(0, 3)) > 0:
        pause = m.State("Pause", L, adaptation=True)
        pause.transitions = [m.Transition("Pause", m.RESUME, L, guard=draw(st.sampled_from(
            [lit(True), call("free", m.Name(L, r)) if (r := draw(st.sampled_from(RES))) else
             lit(True)])))]
        states["Pause"] = pause
    prio = draw(st.sampled_from([lit(1.0), lit(2.0), lit(0.5), lit(3.0),
                                 m.Binary(L, "+", lit(1.0), call("random"))]))
    return m.Machine(name, L, vars=[m.Var("x", "number", lit(0), L)], priority=prio,
                     resources=list(RES), body=m.Region(name, states, "S0", L))


@st.composite
def scenarios(draw):
    k = draw(st.integers(2, 5))
    defs = [draw(machines(f"M{i}")) for i in range(draw(st.integers(2, 3)))]
    launches = [draw(st.integers(0, len(defs) - 1)) for _ in range(k)]
    events = draw(st.lists(st.tuples(st.sampled_from(EVENTS), st.integers(0, 60)),
                           max_size=8))
    seed = draw(st.integers(0, 2**16))
    return defs, launches, events, seed


def run_scenario(defs, launches, events, seed, ticks=75):
    program = m.Program(machines={d.name: d for d in defs}, files=["gen.hpts"])
    mem = TraceMemory()
    left: dict[str, dict] = {}  # machine -> its whole configuration when preempted
    resumed: list[tuple[dict, dict]] = []

    def watch(rec: dict) -> None:
        if "to" not in rec or rec["from"] is None or "path" in rec:
            return
        h = rt.handle(rec["machine"])
        if rec["why"].startswith("preempted"):
            left[rec["machine"]] = before[rec["machine"]]
        elif rec["why"].startswith("resume") and rec["machine"] in left:
            resumed.append((left.pop(rec["machine"]), h.configuration()))

    rt = Runtime(program, Host(), dt=0.04, seed=seed, listeners=[mem, watch])
    before: dict[str, dict] = {}
    for i in launches:
        rt.launch(defs[i].name, {})
    for name, tick in events:
        rt.post(name, at=tick * 0.04)
    error = None
    try:
        for _ in range(ticks):
            before = {i.name: i.handle.configuration() for i in rt.instances}
            rt.step()
            for r, who in holders(rt).items():
                assert len(who) <= 1, (rt.tick, r, who)
                assert {rt.holders[r].name} == who  # bookkeeping agrees with the states
    except HptsRuntimeError as e:  # the only exception allowed to escape
        error = str(e)
    for was, now in resumed:  # the whole configuration, sub-regions included
        assert {k: v for k, v in was.items()} == now, (was, now)
    return mem.records, error


SETTINGS = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@SETTINGS
@given(scenarios())
def test_exclusive_resources_and_only_clean_errors(scenario) -> None:
    records, error = run_scenario(*scenario)
    if error is not None:
        assert error.startswith("gen.hpts:1:1: ")


@SETTINGS
@given(scenarios())
def test_preempted_machines_resume_the_state_they_left(scenario) -> None:
    records, _ = run_scenario(*scenario)
    left: dict[str, str] = {}
    for r in records:
        if "to" not in r or r["from"] is None:
            continue
        if r["why"].startswith("preempted"):
            assert r["machine"] not in left
            left[r["machine"]] = r["from"]
        elif r["why"].startswith("resume"):
            assert r["to"] == left.pop(r["machine"]), r


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_same_seed_same_trace(scenario) -> None:
    a = run_scenario(*scenario)
    b = run_scenario(*scenario)
    assert a == b


def test_generated_scenarios_do_exercise_preemption() -> None:
    """The generator is not vacuous: a hand-picked scenario preempts and resumes."""
    low = m.Machine("Low", L, priority=lit(1.0), resources=["r0"], body=m.Region("Low", {
        "S0": m.State("S0", L, initial=True, transitions=[m.Transition("S0", "S1", L)]),
        "S1": m.State("S1", L, uses=["r0"]),
        "Pause": m.State("Pause", L, adaptation=True, transitions=[
            m.Transition("Pause", m.RESUME, L, guard=call("free", m.Name(L, "r0")))]),
    }, "S0", L))
    high = m.Machine("High", L, priority=lit(2.0), resources=["r0"], body=m.Region("High", {
        "S0": m.State("S0", L, initial=True, transitions=[
            m.Transition("S0", "S1", L, event="e0")]),
        "S1": m.State("S1", L, uses=["r0"], transitions=[
            m.Transition("S1", "S0", L, event="e1")]),
    }, "S0", L))
    records, error = run_scenario([low, high], [0, 1], [("e0", 10), ("e1", 30)], 0)
    assert error is None
    whys = [(r["machine"], r["from"], r["to"], r["why"][:9]) for r in records
            if "to" in r and r["from"]]
    assert ("Low#1", "S1", "Pause", "preempted") in whys
    assert ("Low#1", "Pause", "S1", "resume (w") in whys
