"""Benchmark: the street's perception worker and what the simulation pays for it (issue 9).

Plays the street story (``--seconds`` of it, no rendering, recording written) with its
two attentive characters' eye views and saliency maps at 5 Hz each, and measures:

* **on the simulation thread** (``time.thread_time``): CPU ms per capture (describing
  the view, the inhibition zones and memory discs, sending them) and per consumed map
  (receiving it, naming and re-registering its fixations);
* **the simulation's wait** for each map (wall ms in ``_ProcessWorker.result``: the
  map was not ready :data:`~director.perception.eyes.DELAY_TICKS` ticks after its
  capture): mean, median, maximum and the job it was for;
* **in the worker process** (``time.process_time``): CPU ms per job, of which the
  saliency part (map, masks, fixations; the rest is the eye render) -- medians.

Load average before and after printed (a shared machine: compare CPU figures).

    PYOPENGL_PLATFORM=egl .venv/bin/python tools/bench/perception_worker.py [--seconds 20] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
STREET = ROOT / "stories" / "street" / "story.yaml"


def measure(seconds: float) -> dict:
    from director.engine import Engine
    from director.perception import eyes as E
    from director.story import load_story

    log = Path(tempfile.mkstemp(prefix="perception_worker_", suffix=".jsonl")[1])
    sal, eye = E._saliency_job, E._eye_job
    timing: dict = {}

    def timed_saliency(state, msg, rgb, depth):  # in the worker (patched before the fork)
        c0 = time.process_time()
        out = sal(state, msg, rgb, depth)
        timing["saliency"] = time.process_time() - c0
        return out

    def timed_eye(msg):
        c0 = time.process_time()
        out = eye(msg)
        with open(log, "a", encoding="utf-8") as f:
            f.write(json.dumps([time.process_time() - c0, timing["saliency"]]) + "\n")
        return out

    capture, consume, result = (E.Perception._capture, E.Perception._consume,
                                E._ProcessWorker.result)
    cap_ms, con_ms, waits = [], [], []

    def timed_capture(self, *a):
        c0 = time.thread_time()
        capture(self, *a)
        cap_ms.append(1000 * (time.thread_time() - c0))

    def timed_consume(self, *a):
        n = sum(len(v.pending) for v in self.visions.values())
        c0 = time.thread_time()
        consume(self, *a)
        if sum(len(v.pending) for v in self.visions.values()) < n:
            con_ms.append(1000 * (time.thread_time() - c0))

    def timed_result(self, jid, wait):
        w0 = time.perf_counter()
        out = result(self, jid, wait)
        waits.append((1000 * (time.perf_counter() - w0), jid))
        return out

    E._saliency_job, E._eye_job = timed_saliency, timed_eye
    E.Perception._capture, E.Perception._consume = timed_capture, timed_consume
    E._ProcessWorker.result = timed_result
    load0 = os.getloadavg()[0]
    try:
        eng = Engine(load_story(STREET), duration=seconds, bodies=False)
        n_warm = sum(1 for _ in open(log, encoding="utf-8"))  # the worker's warm-up views
        with tempfile.TemporaryDirectory() as tmp:
            w0, c0 = time.perf_counter(), time.process_time()
            eng.run(Path(tmp) / "run")
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        jobs = [json.loads(x) for x in log.read_text(encoding="utf-8").splitlines()][n_warm:]
    finally:
        E._saliency_job, E._eye_job = sal, eye
        E.Perception._capture, E.Perception._consume = capture, consume
        E._ProcessWorker.result = result
        log.unlink(missing_ok=True)
    if not waits or not jobs:
        raise SystemExit("no map went through a worker process (a GL context in this "
                         "process, or no fork here): nothing to measure")
    w = np.array([x[0] for x in waits])
    job = 1000 * np.median(np.array(jobs), axis=0)
    return {"seconds": seconds, "wall_s": wall, "sim_cpu_s": cpu,
            "sim_speed": seconds / wall, "sim_speed_cpu": seconds / cpu,
            "captures": len(cap_ms), "capture_cpu_ms": float(np.median(cap_ms)),
            "consume_cpu_ms": float(np.median(con_ms)) if con_ms else 0.0,
            "wait_ms_mean": float(w.mean()), "wait_ms_median": float(np.median(w)),
            "wait_ms_max": float(w.max()), "wait_max_job": int(waits[int(w.argmax())][1]),
            "worker_job_cpu_ms": float(job[0]), "worker_saliency_cpu_ms": float(job[1]),
            "worker_render_cpu_ms": float(job[0] - job[1]),
            "load_before": load0, "load_after": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds (20)")
    ap.add_argument("--json", action="store_true", help="last line: one JSON object")
    a = ap.parse_args(argv)
    r = measure(a.seconds)
    print(f"street {r['seconds']:g} s: {r['sim_speed']:.2f}x real time, "
          f"{r['sim_speed_cpu']:.2f}x per CPU s of the simulation; {r['captures']} captures")
    print(f"  simulation thread: capture {r['capture_cpu_ms']:.2f} ms CPU, consumed map "
          f"{r['consume_cpu_ms']:.2f} ms CPU (medians)")
    print(f"  wait per map: mean {r['wait_ms_mean']:.2f} ms, median {r['wait_ms_median']:.2f}, "
          f"max {r['wait_ms_max']:.1f} (job {r['wait_max_job']})")
    print(f"  worker per map: {r['worker_job_cpu_ms']:.2f} ms CPU (render "
          f"{r['worker_render_cpu_ms']:.2f}, map + fixations {r['worker_saliency_cpu_ms']:.2f})")
    print(f"  load average (1 min) before {r['load_before']:.1f}, after {r['load_after']:.1f}")
    if a.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
