"""Regions waiting on ``free(r)`` are parked (not evaluated every tick) until
``free(r)`` can change: the same traces as evaluating them every tick, and a
quiet tick of many waiting machines evaluates none of their guards."""

from __future__ import annotations

import json

import pytest

from hpts.compiler import compile_source
from hpts.instances import Instance
from hpts.runtime import Hysteresis, Runtime
from hpts.trace import TraceMemory

WORKERS = """
machine W(level: number)
    resources R, S
    priority level
    initial state Idle for 0s..0.9s
        -> Work after 0.12s when free(R) and free(S)
        -> Alt after 0.3s when free(S) and level > 2
        -> Idle on timeout
    state Work uses R, S for 0.1s..0.5s
        -> Idle after 0.32s when level > 1.5
        -> Idle on poke
        -> Pause on timeout
    adaptation state Pause
        -> resume when free(R)
        -> Idle on poke
    state Alt uses S
        -> Idle after 0.2s
"""

# priorities set by a parent while children wait (the waiters must wake)
BOSS = """
machine Child(level: number)
    resources R
    priority level
    initial state Idle
        -> Work when free(R)
    state Work uses R
        -> Idle after 0.4s
    adaptation state Pause
        -> resume when free(R)

machine Boss
    var c = none
    var d = none
    initial state A
        on enter: c = start Child(1)
        -> B after 0.2s do d = start Child(2)
    state B
        -> C after 0.5s do c.priority = 5
    state C
        -> D after 0.5s do c.priority = 0.5
    state D
        -> B after 0.3s do d.priority = 7
"""


def _run(src: str, launches, seconds: float, hysteresis=None, poke_every=0,
         park: bool = True) -> str:
    mem = TraceMemory()
    rt = Runtime(compile_source(src, "w.hpts"), None, dt=0.04, listeners=[mem],
                 hysteresis=hysteresis, parking=park)
    for name, args in launches:
        rt.launch(name, args)
    explained = []
    waited = 0  # region-ticks spent parked
    for k in range(round(seconds / rt.dt)):
        if poke_every and k % poke_every == 3:
            rt.post("poke")
        rt.step()
        explained.append(rt.explain())
        waited += rt.parked_regions()
    if not park:
        assert waited == 0
    else:
        assert waited > 20  # the scenario does wait on free(r)
    return json.dumps(mem.records, sort_keys=True, default=str) + "\n".join(explained)


@pytest.mark.parametrize("hysteresis", [None, Hysteresis(0.2, 0.5)])
def test_parked_regions_give_the_traces_of_regions_evaluated_every_tick(
        hysteresis) -> None:
    workers = [("W", {"level": 1.0 + k % 5}) for k in range(23)]
    kw = dict(hysteresis=hysteresis, poke_every=7)
    parked = _run(WORKERS, workers, 8.0, **kw)
    polled = _run(WORKERS, workers, 8.0, park=False, **kw)
    assert parked == polled
    boss = [("Boss", {}), ("Child", {"level": 3})]
    parked = _run(BOSS, boss, 6.0, hysteresis=hysteresis)
    polled = _run(BOSS, boss, 6.0, hysteresis=hysteresis, park=False)
    assert parked == polled
    assert "preempted" in parked  # the priorities set did change who holds R


def test_a_quiet_tick_evaluates_no_guard_of_machines_waiting_for_a_resource() -> None:
    src = """
machine Holder
    resources R
    priority 9
    initial state Use uses R
        -> Done on finish
    final state Done

machine Waiter(level: number)
    resources R
    priority level
    initial state Idle
        -> Work when free(R)
    state Work uses R
    adaptation state Pause
        -> resume when free(R)
"""
    rt = Runtime(compile_source(src, "q.hpts"), None, dt=0.04)
    rt.launch("Holder")
    waiters = [rt.launch("Waiter", {"level": 1.0 + k % 3}) for k in range(200)]
    rt.run(0.2)
    calls = []
    free = Instance.free  # every machine's free(r) (hpts.instances.Instance)
    Instance.free = lambda self, r: calls.append(self) or free(self, r)
    try:
        rt.run(1.0)  # nothing changes: R stays held by the stronger Holder
        assert calls == []
        rt.post("finish")  # R released: every waiter asks again, one of them takes it
        rt.run(0.08)
    finally:
        Instance.free = free
    assert len(set(calls)) == 200
    assert sum(h.state == "Work" for h in waiters) == 1


def test_a_waiter_wakes_when_the_holder_leaves_an_uninterruptible_inner_state() -> None:
    # the holder keeps R throughout; free(R) turns true for the stronger machine
    # when the holder's inner region leaves its uninterruptible state (no release)
    src = """
machine Holder
    resources R
    initial state Busy uses R
        region inner
            initial uninterruptible state Locked
                -> Open after 0.4s
            state Open
                -> Locked after 0.6s
    adaptation state Pause
        -> resume when free(R)

machine Strong
    resources R
    priority 5
    initial state Idle
        -> Work after 0.1s when free(R)
    state Work uses R
        -> Idle after 0.3s
"""
    runs = [("Holder", {}), ("Strong", {})]
    parked = _run(src, runs, 4.0)
    assert parked == _run(src, runs, 4.0, park=False)
    assert "preempted" in parked
