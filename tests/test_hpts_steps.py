"""``Runtime.step()`` returns what happened in the tick (a StepRecord); the
trace is written from it, with variable writes on request, size-bounded."""

from __future__ import annotations

import json
from pathlib import Path

from hpts.cli import main
from hpts.compiler import compile_source
from hpts.runtime import Runtime
from hpts.steps import Move, Preemption, Proposal, StepRecord
from hpts.trace import TraceMemory, clean, clean_bounded

TWO = """
machine Low
    resources r
    var n = 0
    initial state Work uses r
        during: n = n + 1
        -> Done on finish
    adaptation state Wait
        -> resume when free(r)
    final state Done

machine High
    resources r
    initial state Idle
        -> Take on grab
    state Take uses r
        -> Idle after 0.2s
"""


def test_step_returns_its_record() -> None:
    rt = Runtime(compile_source(TWO, "two.hpts"), dt=0.1)
    rt.launch("Low")
    rt.launch("High", priority=2.0)
    first = rt.step()
    assert isinstance(first, StepRecord) and first.tick == 0 and rt.last_step is first
    assert [(w.machine, w.name, w.value) for w in first.writes] == [("Low#1", "n", 1)]
    assert first.transitions == [] and first.events == []
    rt.post("grab")
    rec = rt.step()
    assert [e.name for e in rec.events] == ["grab"]
    fired = {(f.machine, f.source, f.target) for f in rec.transitions}
    assert ("High#2", "Idle", "Take") in fired and ("Low#1", "Work", "Wait") in fired
    assert [p.machine for p in rec.preempted] == ["Low#1"]
    assert "taken by High#2" in rec.preempted[0].why
    assert ("Low#1", "Work") in rec.exited and ("High#2", "Take") in rec.entered
    assert {(g.resource, g.holder, g.before) for g in rec.granted} == {("r", "High#2", "Low#1")}
    rt.step()
    back = rt.step()  # Take left after 0.2 s: Low resumes
    later = [back] + [rt.step() for _ in range(2)]
    assert any(("Low#1", "Wait", "Work") == (f.machine, f.source, f.target)
               for r in later for f in r.transitions)


def test_trace_is_written_from_the_record_with_writes_on_request() -> None:
    mem = TraceMemory()
    rt = Runtime(compile_source(TWO, "two.hpts"), dt=0.1, listeners=[mem], trace_vars=True)
    rt.launch("Low")
    rt.step()
    rt.step()
    writes = [r for r in mem.records if "write" in r]
    assert writes == [{"t": 0.0, "write": "Low#1", "var": "n", "value": 1},
                      {"t": 0.1, "write": "Low#1", "var": "n", "value": 2}]
    mem2 = TraceMemory()
    rt2 = Runtime(compile_source(TWO, "two.hpts"), dt=0.1, listeners=[mem2])
    rt2.launch("Low")
    rt2.step()
    assert not [r for r in mem2.records if "write" in r]  # off by default


def test_trace_values_are_bounded_and_json() -> None:
    big = list(range(100_000))
    out = clean_bounded(big, 200)
    assert isinstance(out, str) and len(out) == 203 and out.endswith("...")
    assert clean_bounded([1, 2.5, "a"], 200) == [1, 2.5, "a"]
    deep: list = []
    for _ in range(3000):
        deep = [deep]
    assert len(clean_bounded(deep, 200)) <= 203
    assert json.dumps(clean({"x": float("inf"), "y": float("nan")}), allow_nan=False)


def test_hpts_run_trace_vars(tmp_path: Path, capsys) -> None:
    f = tmp_path / "c.hpts"
    f.write_text("machine C\n    var k = 0\n    initial state S\n"
                 "        -> S after 1s do k = k + 1\n")
    trace = tmp_path / "t.jsonl"
    assert main(["run", str(f), "-m", "C", "-d", "2", "--trace", str(trace), "--trace-vars"]) == 0
    assert "C#1.k = 1" in capsys.readouterr().out
    recs = [json.loads(x) for x in trace.read_text().splitlines()]
    assert [r["value"] for r in recs if r.get("var") == "k"] == [1, 2]


def test_payloads_are_named() -> None:
    class FakeSlot:
        inst = "inst"

    slot = FakeSlot()
    p = Proposal(slot, None, 0.5, [1])
    assert (p.inst, p.slot, p.pref, p.args, p.forced) == ("inst", slot, 0.5, [1], None)
    pre = Preemption("slot", "Pause", "Work", "preempted: r")
    mv = Move("inst", "slot", None, (), pre)
    assert mv.forced.target == "Pause" and mv.tr is None
