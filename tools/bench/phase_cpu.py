"""Benchmark: the simulation thread's CPU per tick, by phase, of the engine's stories.

What ``tools/bench/engine_bench.py`` breaks down in wall-clock time, measured in CPU
time of the simulation thread (``time.thread_time`` as the engine's phase clock): on a
shared machine it does not count the waits for other processes, and the perception
worker's CPU (its own process, the second core) is left out.  The stories and
arguments of ``engine_bench.SIM_STORIES``, no rendering, recording written;
``--seconds`` cuts each story short (0: whole).  Compare two versions by running this
script from each checkout in the same minutes.

    .venv/bin/python tools/bench/phase_cpu.py [--seconds 0] [--json] [STORY ...]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _bench_common  # noqa: E402,F401 - the repository root on sys.path
import engine_bench  # noqa: E402

import director.engine as E  # noqa: E402
from director.story import load_story  # noqa: E402


def run(stories, seconds: float = 0.0) -> dict:
    out = {}
    clock = E.time
    try:
        for name in stories:
            path, kw, _target = engine_bench.SIM_STORIES[name]
            kw = dict(kw)
            if seconds > 0:
                kw["duration"] = float(seconds)
            eng = E.Engine(load_story(path), bodies=False, profile=True, **kw)
            if hasattr(eng, "phase_clock"):  # the engine's own phase clock
                eng.phase_clock = time.thread_time
            else:  # an engine timing its phases with time.perf_counter
                E.time = types.SimpleNamespace(perf_counter=time.thread_time)
            with tempfile.TemporaryDirectory() as d:
                eng.run(Path(d) / "run")
            n = max(eng.tick, 1)
            out[name] = {k: round(v / n * 1e3, 3) for k, v in eng.phases.items()}
            out[name]["ticks"] = eng.tick
    finally:
        E.time = clock
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("stories", nargs="*", default=list(engine_bench.SIM_STORIES))
    ap.add_argument("--seconds", type=float, default=0.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    bad = [s for s in a.stories if s not in engine_bench.SIM_STORIES]
    if bad:
        ap.error(f"unknown stories {bad}; known: {list(engine_bench.SIM_STORIES)}")
    res = run(a.stories, a.seconds)
    for name, ph in res.items():
        parts = ", ".join(f"{k} {v:.2f}" for k, v in ph.items() if k != "ticks")
        print(f"{name:14s} {ph['ticks']} ticks, simulation-thread CPU ms per tick: {parts}")
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
