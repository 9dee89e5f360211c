"""Pursuit of a moving object at a given distance (thesis §2.3, eq 2.14, Fig 2.6).

Primary task: keep the object's centre at the image centre (a point, 2 DoF).
Secondary task: distance keeping h_s = ½ (z − z_d)² with z_d = 15 m (eq 2.14),
projected in the primary task's null space, its feed-forward term ∂e2/∂t computed
from the object's known velocity; the primary task compensates the object's motion
(α = 1, thesis §2.2.4.2). The object drives along a curved road at 4 m/s; the camera
starts 25 m away.

Metrics: ``distance_start``, ``distance_final`` (m), ``settling_time`` (s, first time
after which |z − z_d| stays under 0.5 m), ``image_error_max`` (max ‖s − s*‖ after 2 s,
normalised image units). Figures: (a) distance to the object, (b) image errors.

    .venv/bin/python tools/experiments/distance.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Point, object_twist_in_camera  # noqa: E402
from servo.law import Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, look_at  # noqa: E402
from servo.secondary import camera_position  # noqa: E402
from servo.secondary.distance import DistanceTask  # noqa: E402
from servo.spline import SplineTravel, TCBSpline  # noqa: E402

Z_DESIRED = 15.0
ROAD = np.array([[0.0, 0.0, 1.0], [30.0, 5.0, 1.0], [55.0, 30.0, 1.0], [60.0, 60.0, 1.0],
                 [40.0, 85.0, 1.0], [10.0, 90.0, 1.0]])


def run(dt: float = 0.04, duration: float = 40.0, lam: float = 1.0, keep: bool = False) -> dict:
    travel = SplineTravel(TCBSpline(ROAD), TCBSpline(ROAD).length / 4.0)
    task = VisualTask(Point([0.0, 0.0, 0.0]), np.zeros(2), gain=lam, margin=None)
    dist = DistanceTask(travel, Z_DESIRED)
    servo = Servo(task, [dist], alpha=1.0, v_max=12.0, w_max=2.0)
    cMw = look_at([-20.0, -15.0, 6.0], travel.position(0.0))
    times, d, errs = [], [], []
    cams = []
    for k in range(int(round(duration / dt))):
        t = k * dt
        p = travel.position(t)
        wMo = np.eye(4)
        wMo[:3, 3] = p
        v_obj = object_twist_in_camera(cMw, travel.velocity(t), point=p)
        r = servo.compute(cMw @ wMo, t, cMw=cMw, v_obj=v_obj)
        times.append(t)
        d.append(dist.depth(cMw, t))
        errs.append(r.error)
        cams.append(camera_position(cMw))
        cMw = exp_se3(-r.twist, dt) @ cMw
    times, d, errs = np.array(times), np.array(d), np.array(errs)
    outside = np.nonzero(np.abs(d - Z_DESIRED) >= 0.5)[0]
    settle = float(times[outside[-1] + 1]) if outside.size and outside[-1] + 1 < len(times) else (
        0.0 if not outside.size else float("inf"))
    out = {
        "distance_start": round(float(d[0]), 4),
        "distance_final": round(float(d[-1]), 4),
        "settling_time": round(settle, 3),
        "image_error_max": float(np.max(np.linalg.norm(errs[times >= 2.0], axis=1))),
    }
    if keep:
        out["_hist"] = {"t": times, "d": d, "e": errs, "cam": np.array(cams),
                        "obj": np.array([travel.position(t) for t in times])}
    return out


def plot(h: dict, out: Path) -> list[Path]:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    axes[0].plot(h["t"], h["d"], lw=1.5)
    axes[0].axhline(Z_DESIRED, color="grey", ls="--", lw=0.8, label="desired 15 m")
    axes[0].set_title("(a) distance to the object (m)")
    axes[0].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    axes[1].plot(h["t"], h["e"][:, 0], lw=1, label="x − x*")
    axes[1].plot(h["t"], h["e"][:, 1], lw=1, label="y − y*")
    axes[1].set_title("(b) image error (normalised units)")
    axes[1].set_xlabel("time (s)")
    axes[1].legend(fontsize=8)
    axes[2].plot(h["obj"][:, 0], h["obj"][:, 1], "r--", lw=1, label="object")
    axes[2].plot(h["cam"][:, 0], h["cam"][:, 1], lw=1.5, label="camera")
    axes[2].set_aspect("equal")
    axes[2].set_title("top view (m)")
    axes[2].legend(fontsize=8)
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.suptitle("Pursuit at a given distance: point centring + distance task (cf. Fig 2.6)")
    return [save_figure(fig, out / "distance.png")]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(duration=6.0, keep=True) if args.quick else run(keep=True)
    h = res.pop("_hist")
    figs = plot(h, args.out)
    print(f"distance {res['distance_start']:.2f} m → {res['distance_final']:.3f} m "
          f"(settled in {res['settling_time']:.2f} s), image error ≤ {res['image_error_max']:.2e}")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
