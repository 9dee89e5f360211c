"""hpts runtime benchmark: tick cost under resource contention, and the same
small statechart run by hpts, sismic and py_trees side by side.

    .venv/bin/python tools/bench/hpts_bench.py [--counts 10 100 1000 10000]
                                               [--ticks 50] [--steps 5000] [--json]

1. **Contention**: ``N`` machines in groups of four share one exclusive
   resource per group (priorities 1, 2, 3, 4 in a group).  Each machine idles
   0.2 s, then polls ``free(R)`` every tick to enter ``Work`` (which uses R) for
   0.4 s; a stronger machine preempts a weaker worker (sent to its ``Pause``
   adaptation state, which resumes when R is free again).  Reported: ms per tick
   and µs per machine per tick, after a warm-up of 1 s of simulated time, with
   the trace off (no listener) -- the runtime's own cost.
2. **Statechart**: the 3-state cycle ``A -next-> B -next-> C -next-> A``; one
   *event step* = queue ``next`` and run one step.  hpts: ``rt.post("next");
   rt.step()`` (a whole tick, every phase); sismic: ``queue("next");
   execute_once()``; py_trees: a selector of three guarded sequences ticked once
   with the event on the blackboard.  The best of five repeats is kept for each,
   in the same process, and printed as ratios (how many times faster hpts is).

With ``--json`` the last line is one JSON object: ``ms_per_tick`` (keyed by
machine count), ``us_per_machine_tick``, ``us_per_step`` (per engine),
``sismic_ratio``, ``py_trees_ratio``.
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


def bench_contention(n: int, ticks: int = 50, warmup_s: float = 1.0,
                     pause_gc: bool = True) -> dict:
    groups = max(1, n // 4)
    program = contention_program(groups)
    rt = Runtime(program, None, dt=0.04, seed=0, pause_gc=pause_gc)
    for k in range(n):
        rt.launch(f"Worker{k % groups}", {"level": 1.0 + (k // groups) % 4})
    rt.run(warmup_s)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(ticks):
            rt.step()
        best = min(best, (time.perf_counter() - t0) / ticks)
    holders = len(rt.holders)
    return {"ms_per_tick": best * 1e3, "us_per_machine_tick": best * 1e6 / n,
            "holders": holders, "resources": groups}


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


def _best_of(fn, steps: int, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(steps)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


def bench_hpts_cycle(steps: int) -> tuple[float, str]:
    rt = Runtime(compile_source(CYCLE, "cycle.hpts"), None)
    rt.record_explain = False
    h = rt.launch("Cycle")

    def run(k: int) -> None:
        post, step = rt.post, rt.step
        for _ in range(k):
            post("next")
            step()

    us = _best_of(run, steps)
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

    us = _best_of(run, max(200, steps // 10))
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

    us = _best_of(run, max(200, steps // 10))
    return us, state["s"]


def run(counts=(10, 100, 1000, 10000), ticks: int = 50, steps: int = 5000) -> dict:
    ms, per, ms_gc = {}, {}, {}
    for n in counts:
        r = bench_contention(n, ticks)
        ms[str(n)] = round(r["ms_per_tick"], 4)
        per[str(n)] = round(r["us_per_machine_tick"], 3)
        ms_gc[str(n)] = round(bench_contention(n, ticks, pause_gc=False)["ms_per_tick"], 4)
    stats = contention_stats()
    h_us, h_state = bench_hpts_cycle(steps)
    s_us, s_state = bench_sismic_cycle(steps)
    p_us, p_state = bench_py_trees_cycle(steps)
    return {
        "ms_per_tick": ms,
        "us_per_machine_tick": per,
        "ms_per_tick_gc_running": ms_gc,
        "us_per_step": {"hpts": round(h_us, 3), "sismic": round(s_us, 3),
                        "py_trees": round(p_us, 3)},
        "sismic_ratio": round(s_us / h_us, 2),
        "py_trees_ratio": round(p_us / h_us, 2),
        "final_states": {"hpts": h_state, "sismic": s_state, "py_trees": p_state},
        "contention": stats,
    }


def main(argv: list[str] | None = None) -> int:
    ns = parse(parser(__doc__, counts=[10, 100, 1000, 10000], ticks=50, steps=5000), argv)
    res = run(tuple(ns.counts), ns.ticks, ns.steps)
    print("contention (groups of 4 machines per resource, trace off):")
    for n in res["ms_per_tick"]:
        print(f"  {int(n):6d} machines: {res['ms_per_tick'][n]:9.3f} ms/tick "
              f"{res['us_per_machine_tick'][n]:7.2f} us/machine/tick   "
              f"(cyclic GC left running: {res['ms_per_tick_gc_running'][n]:9.3f} ms/tick)")
    c = res["contention"]
    print(f"  (contention check, {c['machines']} machines: {c['preemptions_per_s']} "
          f"preemptions/s, {c['resumes_per_s']} resumes/s, {c['transitions_per_s']} "
          "transitions/s)")
    u = res["us_per_step"]
    print("3-state statechart, one event step:")
    print(f"  hpts     {u['hpts']:8.2f} us/step")
    print(f"  sismic   {u['sismic']:8.2f} us/step   hpts is {res['sismic_ratio']:.1f}x faster")
    print(f"  py_trees {u['py_trees']:8.2f} us/step   hpts is {res['py_trees_ratio']:.1f}x faster")
    report(res, ns.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
