"""Benchmark: µs per locomotion tick (both legs), closed-form leg IK vs the iterations.

The walk of ``servo.humanoid.locomotion.Locomotion`` on human.urdf: ``--ticks`` ticks of
20 ms, a request of 0.8 m/s forward and 0.2 m/s to the left for the first two thirds, then
standing (the feet come back under the hips).  Two contenders in the same process,
interleaved run by run: ``Locomotion(leg_ik="analytic")`` (closed form, thesis §3.5's
legs; the iterations only as fallback) and ``Locomotion(leg_ik="iterative")`` (damped
Gauss–Newton on Pinocchio's ``computeFrameJacobian``, warm-started).  Reported: the
median time per tick (process CPU time), their ratio, the largest joint difference
between the two walks (rad: both put the feet on the same targets) and each one's largest
IK residual (m).

    .venv/bin/python tools/bench/locomotion_bench.py [--runs 3] [--ticks 300] [--json]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bench_common import parse, parser, report  # noqa: E402

from servo.humanoid.locomotion import Locomotion  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402

DT = 0.02


def walk(h, leg_ik: str, ticks: int):
    loco = Locomotion(h, leg_ik=leg_ik)
    q = h.q_neutral.copy()
    times, resid, qs = [], 0.0, []
    for k in range(ticks):
        v = np.array([0.8, 0.0, -0.2]) if k < 2 * ticks // 3 else np.zeros(3)
        t0 = time.process_time_ns()
        q, info = loco.step(q, v, DT)
        times.append(time.process_time_ns() - t0)
        resid = max(resid, info.ik_residual_m)
        qs.append(q)
    return times, resid, np.array(qs)


def run(runs: int = 3, ticks: int = 300) -> dict:
    h = load_humanoid()
    ta, ti = [], []
    for _ in range(runs):  # interleaved
        t, ra, qa = walk(h, "analytic", ticks)
        ta += t
        t, ri, qi = walk(h, "iterative", ticks)
        ti += t
    us_a, us_i = 1e-3 * float(np.median(ta)), 1e-3 * float(np.median(ti))
    return {
        "us_per_tick": round(us_a, 1),
        "iterative_us_per_tick": round(us_i, 1),
        "iterative_ratio": round(us_i / us_a, 2),
        "max_joint_gap_rad": float(np.abs(qa - qi).max()),
        "ik_residual_m": ra,
        "iterative_ik_residual_m": ri,
        "ticks": ticks,
        "runs": runs,
    }


def main(argv=None) -> int:
    args = parse(parser(__doc__, runs=3, ticks=300), argv, positive=("runs", "ticks"))
    res = run(args.runs, args.ticks)
    print(f"closed-form legs : {res['us_per_tick']:9.1f} µs/tick")
    print(f"iterative legs   : {res['iterative_us_per_tick']:9.1f} µs/tick")
    print(f"ratio            : {res['iterative_ratio']:.2f}x faster than the iterations")
    print(
        f"same walk        : joints within {res['max_joint_gap_rad']:.1e} rad, IK residuals "
        f"{res['ik_residual_m']:.1e} / {res['iterative_ik_residual_m']:.1e} m"
    )
    report(res, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
