"""hpts runtime benchmark: tick cost under resource contention, and the same
small statechart run by hpts, sismic and py_trees side by side.

    .venv/bin/python tools/bench/hpts_bench.py [--counts 10 100 1000 10000]
                                               [--one 100 1500] [--ticks 50]
                                               [--steps 5000] [--json]

Every cost is measured twice: on the wall clock (``time.perf_counter``) and in
CPU time of this process (``time.process_time``; on a shared machine the wall
clock also counts the other processes' turns, the CPU time does not).  Each
runtime case runs with the scheduler's explanation recording ON (the default,
``Runtime.record_explain = True``: every decision kept for ``rt.explain()``) and
OFF.

1. **Contention**: ``N`` machines in groups of four share one exclusive
   resource per group (priorities 1, 2, 3, 4 in a group).  Each machine idles
   0.2 s, then polls ``free(R)`` every tick to enter ``Work`` (which uses R) for
   0.4 s; a stronger machine preempts a weaker worker (sent to its ``Pause``
   adaptation state, which resumes when R is free again).  Reported: ms per tick
   and µs per machine per tick, after a warm-up of 1 s of simulated time, with
   the trace off (no listener) -- the runtime's own cost.
2. **One resource**: ``N`` machines (priorities 1..7) all competing for ONE
   resource, the worst case of the scheduler: the event ``go`` is posted every
   tick and every idle machine bids on it, so each tick is one scheduler
   component of about ``N`` participants (solved greedily above
   ``hpts.scheduler.EXACT_MAX``); the holder works 0.2 s, then bids again.
   Same measure.
3. **Statechart**: the 3-state cycle ``A -next-> B -next-> C -next-> A``; one
   *event step* = queue ``next`` and run one step.  hpts: ``rt.post("next");
   rt.step()`` (a whole tick, every phase); sismic: ``queue("next");
   execute_once()``; py_trees: a selector of three guarded sequences ticked once
   with the event on the blackboard.  The best of five repeats is kept for each,
   in the same process, and printed as ratios (how many times faster hpts is).
   The ratios use hpts with explanation recording off (the other engines record
   nothing); hpts with it on is printed too.

With ``--json`` the last line is one JSON object: ``ms_per_tick`` (keyed by
machine count; explanation on, wall clock), ``us_per_machine_tick``,
``ms_per_tick_explain_off``, ``cpu_ms_per_tick`` and ``cpu_ms_per_tick_explain_off``
(CPU time), ``ms_per_tick_gc_running``, ``one_resource`` (the same keys, keyed by
machine count), ``us_per_step`` (per engine; ``hpts_explain_on`` too),
``cpu_us_per_step``, ``sismic_ratio``, ``py_trees_ratio``, and ``targets``: the
targets of issue 11 (``sismic_ratio`` at least :data:`TARGET_SISMIC_RATIO`;
``ms_per_tick`` of 10 000 machines below :data:`TARGET_MS_10000`) with, for
each, the value measured and whether it is met (printed too).  The tick's target
is judged on both clocks: ``measured`` (wall, ``ms_per_tick``) and
``cpu_measured`` (``cpu_ms_per_tick``), ``met`` / ``cpu_met``; on a shared machine
the wall clock also counts the other processes' turns.
"""

from __future__ import annotations

import copy
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bench_common import parse, parser, report  # noqa: E402

from hpts import model as m  # noqa: E402
from hpts.compiler import compile_source  # noqa: E402
from hpts.runtime import Runtime  # noqa: E402

TARGET_SISMIC_RATIO = 10.0  # issue 11: an event step at least 10x faster than sismic's
TARGET_MS_10000 = 50.0  # issue 11: 10 000 machines in less than 50 ms per tick

WORKER = """
machine Worker(level: number)
    resources R
    priority level

    initial state Idle
        -> Work after 0.2s when free(R)

    state Work uses R
        -> Idle after 0.4s

    adaptation state Pause
        -> resume when free(R)
"""

BIDDER = """
machine Bidder(level: number)
    resources R
    priority level

    initial state Idle
        -> Work on go

    state Work uses R
        -> Idle after 0.2s

    adaptation state Pause
        -> resume when free(R)
"""

CYCLE = """
machine Cycle
    initial state A
        -> B on next
    state B
        -> C on next
    state C
        -> A on next
"""

SISMIC_YAML = """
statechart:
  name: cycle
  root state:
    name: root
    initial: A
    states:
    - name: A
      transitions:
      - {target: B, event: next}
    - name: B
      transitions:
      - {target: C, event: next}
    - name: C
      transitions:
      - {target: A, event: next}
"""


def _rename_resource(node: object, old: str, new: str) -> None:
    """Rename resource ``old`` to ``new`` everywhere in a copied model tree."""
    if isinstance(node, m.Name) and node.name == old:
        node.name = new
        return
    if isinstance(node, list):
        for i, v in enumerate(node):
            if v == old:
                node[i] = new
            else:
                _rename_resource(v, old, new)
        return
    if isinstance(node, dict):
        for v in node.values():
            _rename_resource(v, old, new)
        return
    if hasattr(node, "__dataclass_fields__"):
        for k in node.__dataclass_fields__:
            v = getattr(node, k)
            if isinstance(v, frozenset) and old in v:
                setattr(node, k, frozenset(new if x == old else x for x in v))
            else:
                _rename_resource(v, old, new)


def contention_program(groups: int) -> m.Program:
    """One Worker definition per resource group (resources are static names)."""
    base = compile_source(WORKER, "worker.hpts").machines["Worker"]
    machines = {}
    for g in range(groups):
        mach = copy.deepcopy(base)
        mach.name = f"Worker{g}"
        _rename_resource(mach, "R", f"r{g}")
        machines[mach.name] = mach
    return m.Program(machines=machines, files=["worker.hpts"])


def _time_ticks(rt: Runtime, ticks: int, repeats: int = 3,
                post: str | None = None) -> tuple[float, float]:
    """Best seconds per tick over ``repeats`` runs of ``ticks`` ticks: (wall, CPU);
    ``post``: an event posted before every tick."""
    best_w = best_c = float("inf")
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(ticks):
            if post is not None:
                rt.post(post)
            rt.step()
        best_w = min(best_w, (time.perf_counter() - w0) / ticks)
        best_c = min(best_c, (time.process_time() - c0) / ticks)
    return best_w, best_c


def bench_contention(n: int, ticks: int = 50, warmup_s: float = 1.0,
                     pause_gc: bool = True, explain: bool = True) -> dict:
    groups = max(1, n // 4)
    program = contention_program(groups)
    rt = Runtime(program, None, dt=0.04, seed=0, pause_gc=pause_gc)
    rt.record_explain = explain
    for k in range(n):
        rt.launch(f"Worker{k % groups}", {"level": 1.0 + (k // groups) % 4})
    rt.run(warmup_s)
    wall, cpu = _time_ticks(rt, ticks)
    holders = len(rt.holders)
    return {"ms_per_tick": wall * 1e3, "cpu_ms_per_tick": cpu * 1e3,
            "us_per_machine_tick": wall * 1e6 / n, "holders": holders, "resources": groups}


def bench_one_resource(n: int, ticks: int = 50, warmup_s: float = 1.0,
                       explain: bool = True) -> dict:
    """``n`` machines bidding every tick for ONE resource (priorities 1..7)."""
    rt = Runtime(compile_source(BIDDER, "bidder.hpts"), None, dt=0.04, seed=0)
    rt.record_explain = explain
    for k in range(n):
        rt.launch("Bidder", {"level": 1.0 + k % 7})
    rt.run(warmup_s, on_tick=lambda r: r.post("go"))
    wall, cpu = _time_ticks(rt, ticks, post="go")
    holder = rt.holders.get("R")
    return {"ms_per_tick": wall * 1e3, "cpu_ms_per_tick": cpu * 1e3,
            "us_per_machine_tick": wall * 1e6 / n, "holder": holder.name if holder else None}


def contention_stats(n: int = 400, seconds: float = 6.0) -> dict:
    """Evidence that the benchmark contends: preemptions and resumes per second."""
    from hpts.trace import TraceMemory

    groups = max(1, n // 4)
    mem = TraceMemory()
    rt = Runtime(contention_program(groups), None, dt=0.04, seed=0, listeners=[mem])
    for k in range(n):
        rt.launch(f"Worker{k % groups}", {"level": 1.0 + (k // groups) % 4})
    rt.run(seconds)
    changes = [r for r in mem.records if "to" in r and r["from"] is not None]
    pre = sum(r["why"].startswith("preempted") for r in changes)
    res = sum(r["why"].startswith("resume") for r in changes)
    return {"machines": n, "preemptions_per_s": round(pre / seconds, 2),
            "resumes_per_s": round(res / seconds, 2),
            "transitions_per_s": round(len(changes) / seconds, 2)}


_CPU: dict[str, float] = {}  # µs of CPU per step of the last _best_of, by engine


def _best_of(fn, steps: int, repeats: int = 5, engine: str = "") -> float:
    """Best µs per step (wall clock); the best CPU µs goes to ``_CPU[engine]``."""
    best = best_c = float("inf")
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn(steps)
        best = min(best, (time.perf_counter() - t0) / steps)
        best_c = min(best_c, (time.process_time() - c0) / steps)
    _CPU[engine] = best_c * 1e6
    return best * 1e6


def bench_hpts_cycle(steps: int, explain: bool = False) -> tuple[float, str]:
    rt = Runtime(compile_source(CYCLE, "cycle.hpts"), None)
    rt.record_explain = explain
    h = rt.launch("Cycle")

    def run(k: int) -> None:
        post, step = rt.post, rt.step
        for _ in range(k):
            post("next")
            step()

    us = _best_of(run, steps, engine="hpts_explain_on" if explain else "hpts")
    return us, h.state


def bench_sismic_cycle(steps: int) -> tuple[float, str]:
    from sismic.interpreter import Interpreter
    from sismic.io import import_from_yaml

    it = Interpreter(import_from_yaml(SISMIC_YAML))
    it.execute_once()

    def run(k: int) -> None:
        for _ in range(k):
            it.queue("next")
            it.execute_once()

    us = _best_of(run, max(200, steps // 10), engine="sismic")
    return us, it.configuration[-1]


def bench_py_trees_cycle(steps: int) -> tuple[float, str]:
    import py_trees
    from py_trees.common import Status

    state = {"s": "A", "event": None}

    class Guard(py_trees.behaviour.Behaviour):
        def __init__(self, src: str):
            super().__init__(f"in {src} and next")
            self.src = src

        def update(self) -> Status:
            ok = state["s"] == self.src and state["event"] == "next"
            return Status.SUCCESS if ok else Status.FAILURE

    class Go(py_trees.behaviour.Behaviour):
        def __init__(self, dst: str):
            super().__init__(f"go {dst}")
            self.dst = dst

        def update(self) -> Status:
            state["s"] = self.dst
            state["event"] = None
            return Status.SUCCESS

    root = py_trees.composites.Selector("cycle", memory=False)
    for a, b in (("A", "B"), ("B", "C"), ("C", "A")):
        seq = py_trees.composites.Sequence(f"{a}->{b}", memory=False)
        seq.add_children([Guard(a), Go(b)])
        root.add_child(seq)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()

    def run(k: int) -> None:
        for _ in range(k):
            state["event"] = "next"
            tree.tick()

    us = _best_of(run, max(200, steps // 10), engine="py_trees")
    return us, state["s"]


def _r(x: float, nd: int = 4) -> float:
    return round(x, nd)


def run(counts=(10, 100, 1000, 10000), ticks: int = 50, steps: int = 5000,
        one=(100, 1500)) -> dict:
    ms, per, ms_gc, ms_off, cpu, cpu_off = {}, {}, {}, {}, {}, {}
    for n in counts:
        k = str(n)
        r = bench_contention(n, ticks)
        off = bench_contention(n, ticks, explain=False)
        ms[k], per[k] = _r(r["ms_per_tick"]), _r(r["us_per_machine_tick"], 3)
        cpu[k] = _r(r["cpu_ms_per_tick"])
        ms_off[k], cpu_off[k] = _r(off["ms_per_tick"]), _r(off["cpu_ms_per_tick"])
        ms_gc[k] = _r(bench_contention(n, ticks, pause_gc=False)["ms_per_tick"])
    one_res: dict[str, dict] = {"ms_per_tick": {}, "us_per_machine_tick": {},
                                "ms_per_tick_explain_off": {}, "cpu_ms_per_tick": {},
                                "cpu_ms_per_tick_explain_off": {}, "holder": {}}
    for n in one:
        k = str(n)
        r = bench_one_resource(n, ticks)
        off = bench_one_resource(n, ticks, explain=False)
        one_res["ms_per_tick"][k] = _r(r["ms_per_tick"])
        one_res["us_per_machine_tick"][k] = _r(r["us_per_machine_tick"], 3)
        one_res["cpu_ms_per_tick"][k] = _r(r["cpu_ms_per_tick"])
        one_res["ms_per_tick_explain_off"][k] = _r(off["ms_per_tick"])
        one_res["cpu_ms_per_tick_explain_off"][k] = _r(off["cpu_ms_per_tick"])
        one_res["holder"][k] = r["holder"]
    stats = contention_stats()
    h_us, h_state = bench_hpts_cycle(steps)
    he_us, _ = bench_hpts_cycle(steps, explain=True)
    s_us, s_state = bench_sismic_cycle(steps)
    p_us, p_state = bench_py_trees_cycle(steps)
    return {
        "ms_per_tick": ms,
        "us_per_machine_tick": per,
        "ms_per_tick_explain_off": ms_off,
        "cpu_ms_per_tick": cpu,
        "cpu_ms_per_tick_explain_off": cpu_off,
        "ms_per_tick_gc_running": ms_gc,
        "one_resource": one_res,
        "us_per_step": {"hpts": _r(h_us, 3), "hpts_explain_on": _r(he_us, 3),
                        "sismic": _r(s_us, 3), "py_trees": _r(p_us, 3)},
        "cpu_us_per_step": {e: _r(_CPU[e], 3) for e in
                            ("hpts", "hpts_explain_on", "sismic", "py_trees")},
        "sismic_ratio": round(s_us / h_us, 2),
        "py_trees_ratio": round(p_us / h_us, 2),
        "final_states": {"hpts": h_state, "sismic": s_state, "py_trees": p_state},
        "contention": stats,
        "targets": _targets(s_us / h_us, ms.get("10000"), cpu.get("10000")),
    }


def _targets(sismic_ratio: float, ms_10000: float | None, cpu_10000: float | None) -> dict:
    """Issue 11's targets, the values measured and whether each is met (the 10 000
    machines one only when that count was run)."""
    out = {"sismic_ratio": {"target": f">= {TARGET_SISMIC_RATIO:g}",
                            "measured": round(sismic_ratio, 2),
                            "met": sismic_ratio >= TARGET_SISMIC_RATIO}}
    if ms_10000 is not None and cpu_10000 is not None:
        out["ms_per_tick_10000"] = {"target": f"< {TARGET_MS_10000:g}", "measured": ms_10000,
                                    "met": ms_10000 < TARGET_MS_10000,
                                    "cpu_measured": cpu_10000,
                                    "cpu_met": cpu_10000 < TARGET_MS_10000}
    return out


def main(argv: list[str] | None = None) -> int:
    ns = parse(parser(__doc__, counts=[10, 100, 1000, 10000], one=[100, 1500], ticks=50,
                      steps=5000), argv)
    res = run(tuple(ns.counts), ns.ticks, ns.steps, tuple(ns.one))
    print("contention (groups of 4 machines per resource, trace off), ms per tick:")
    print("                    explanation ON (default)       explanation OFF")
    print("      machines        wall      CPU  us/mach/tick    wall      CPU   "
          "(ON, cyclic GC running)")
    for n in res["ms_per_tick"]:
        print(f"  {int(n):12d} {res['ms_per_tick'][n]:9.3f} {res['cpu_ms_per_tick'][n]:8.3f} "
              f"{res['us_per_machine_tick'][n]:10.2f} {res['ms_per_tick_explain_off'][n]:9.3f} "
              f"{res['cpu_ms_per_tick_explain_off'][n]:8.3f}   "
              f"({res['ms_per_tick_gc_running'][n]:.3f})")
    c = res["contention"]
    print(f"  (contention check, {c['machines']} machines: {c['preemptions_per_s']} "
          f"preemptions/s, {c['resumes_per_s']} resumes/s, {c['transitions_per_s']} "
          "transitions/s)")
    o = res["one_resource"]
    print("N machines bidding every tick for ONE resource (priorities 1..7), ms per tick, "
          "same columns:")
    for n in o["ms_per_tick"]:
        print(f"  {int(n):12d} {o['ms_per_tick'][n]:9.3f} {o['cpu_ms_per_tick'][n]:8.3f} "
              f"{o['us_per_machine_tick'][n]:10.2f} {o['ms_per_tick_explain_off'][n]:9.3f} "
              f"{o['cpu_ms_per_tick_explain_off'][n]:8.3f}   holder {o['holder'][n]}")
    u, cu = res["us_per_step"], res["cpu_us_per_step"]
    print("3-state statechart, one event step (wall / CPU us per step):")
    print(f"  hpts               {u['hpts']:8.2f} / {cu['hpts']:8.2f}   (explanation off)")
    print(f"  hpts (explain on)  {u['hpts_explain_on']:8.2f} / {cu['hpts_explain_on']:8.2f}")
    print(f"  sismic             {u['sismic']:8.2f} / {cu['sismic']:8.2f}   "
          f"hpts is {res['sismic_ratio']:.1f}x faster")
    print(f"  py_trees           {u['py_trees']:8.2f} / {cu['py_trees']:8.2f}   "
          f"hpts is {res['py_trees_ratio']:.1f}x faster")
    print("targets (issue 11):")
    for key, tgt in res["targets"].items():
        line = (f"  {key:18s} {tgt['target']:>6s}   measured {tgt['measured']:g}   "
                f"{'met' if tgt['met'] else 'NOT met'}")
        if "cpu_measured" in tgt:
            line += (f" (wall); CPU {tgt['cpu_measured']:g}   "
                     f"{'met' if tgt['cpu_met'] else 'NOT met'}")
        print(line)
    report(res, ns.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
