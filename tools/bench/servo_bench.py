"""Benchmark: µs per step of the 4-point IBVS task, ``servo`` vs machinevision-toolbox.

Peer: Peter Corke's machinevision-toolbox-python ``IBVS`` on its standard RVC3
example (Sec. 15.2.2): ``CentralCamera.Default`` (f = 8 mm, 10 µm pixels → 800 px,
1000×1000, principal point (500, 500)) at pose ``Trans(1, 1, −3)·Rz(0.6)``, four
points ``mkgrid(2, side=0.5, pose=Tz(3))``, desired image points ±200 px around
the principal point, λ = 0.08, exact depths.

Ours solves the same problem with the public API: ``VisualTask(Points(P), s*,
gain=0.08)`` + ``Servo.compute`` + the pose update ``cMw ← exp_se3(−T, 1)·cMw``
(the toolbox applies ``pose ← pose·Delta(v)``, its first-order exponential), with
the field-of-view check on (image half-extent 500/800).  The two laws are the same
in normalised vs pixel units, so the trajectories agree; the benchmark checks it.
Both run in the same process, interleaved run by run, on the same machine load.

    .venv/bin/python tools/bench/servo_bench.py [--runs 10] [--steps 200] [--json]
"""

from __future__ import annotations

import contextlib
import io
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bench_common import parse, parser, report  # noqa: E402

from servo.features import Points  # noqa: E402
from servo.law import Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, inv  # noqa: E402

F_PX = 800.0
PP = np.array([500.0, 500.0])
LAMBDA = 0.08


def corke_setup():
    from machinevisiontoolbox import IBVS, CentralCamera, mkgrid
    from spatialmath import SE3

    camera = CentralCamera.Default(pose=SE3.Trans(1, 1, -3) * SE3.Rz(0.6))
    P = mkgrid(2, side=0.5, pose=SE3.Tz(3))
    pd = 200 * np.array([[-1, -1, 1, 1], [-1, 1, 1, -1]]) + np.c_[camera.pp]
    ibvs = IBVS(camera, P=P, p_d=pd, lmbda=LAMBDA, graphics=False)
    return ibvs, P, pd, camera.pose.A.copy()


def corke_run(ibvs, steps):
    """Per-step wall times (s), camera positions, pixel error norms."""
    ibvs.init()
    times, pos, err = [], [], []
    with contextlib.redirect_stdout(io.StringIO()):
        for k in range(steps):
            t0 = time.perf_counter()
            ibvs.step(k)
            times.append(time.perf_counter() - t0)
            pos.append(ibvs.camera.pose.t.copy())
            err.append(ibvs.history[-1].enorm)
    return np.array(times), np.array(pos), np.array(err)


def ours_setup(P, pd):
    s_star = ((np.asarray(pd, dtype=float).T - PP) / F_PX).reshape(-1)
    half = 500.0 / F_PX
    task = VisualTask(Points(np.asarray(P).T), s_star, gain=LAMBDA, image=(half, half))
    return Servo(task)


def ours_run(servo, wMc0, steps):
    cMw = inv(wMc0)
    times, pos, err = [], [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        r = servo.compute(cMw)
        cMw = exp_se3(-r.twist, 1.0) @ cMw
        times.append(time.perf_counter() - t0)
        pos.append(inv(cMw)[:3, 3])
        err.append(F_PX * r.error_norm)  # pixels, as the toolbox reports it
    return np.array(times), np.array(pos), np.array(err)


def run(runs: int = 10, steps: int = 200) -> dict:
    ibvs, P, pd, wMc0 = corke_setup()
    servo = ours_setup(P, pd)
    ours_t, corke_t = [], []
    for _ in range(runs):  # interleaved: both see the same machine load
        t, pos_c, err_c = corke_run(ibvs, steps)
        corke_t.append(t)
        t, pos_o, err_o = ours_run(servo, wMc0, steps)
        ours_t.append(t)
    us = float(np.median(np.concatenate(ours_t)) * 1e6)
    us_c = float(np.median(np.concatenate(corke_t)) * 1e6)

    def first_below(err, tol=0.5):
        idx = np.nonzero(err < tol)[0]
        return int(idx[0]) if idx.size else None

    return {
        "us_per_step": round(us, 2),
        "corke_us_per_step": round(us_c, 2),
        "corke_ratio": round(us_c / us, 2),
        "runs": runs,
        "steps": steps,
        "ours_steps_to_0.5px": first_below(err_o),
        "corke_steps_to_0.5px": first_below(err_c),
        # Delta(v) (first order) vs the exact exponential differ on the large first steps;
        # both laws end at the same pose
        "final_camera_position_gap_m": float(np.linalg.norm(pos_o[-1] - pos_c[-1])),
    }


def main(argv=None) -> int:
    args = parse(parser(__doc__, runs=10, steps=200), argv, positive=("runs", "steps"))
    res = run(args.runs, args.steps)
    print(f"servo            : {res['us_per_step']:8.2f} µs/step")
    print(f"machinevision IBVS: {res['corke_us_per_step']:8.2f} µs/step")
    print(f"ratio            : {res['corke_ratio']:.1f}x faster")
    gap = res["final_camera_position_gap_m"]
    print(
        f"same trajectory  : steps to 0.5 px {res['ours_steps_to_0.5px']} vs "
        f"{res['corke_steps_to_0.5px']}, final camera gap {gap:.1e} m"
    )
    report(res, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
