"""Riding a Kochanek–Bartels spline while keeping a tower vertical and centred
(thesis §2.4.2, Fig 2.8, Annex C).

Primary task: the tower's axis, a 3-D line, seen as the image line x = 0 (ρ = 0,
θ = 0: vertical and centred) — 2 DoF, the interaction matrix of a line has rank 2.
Secondary task: path following (eq 2.16), h_s = ½ α ‖ᶜC(t)‖², C(t) a point travelling
along a TCB spline around the tower (Annex C; tension/continuity/bias per key,
ease-in/ease-out, Kochanek's speed correction). Halfway the travel time is changed
from 30 s to 40 s while running: the chased point does not jump.

Metrics: ``primary_error_max`` (max ‖e1‖ after the first 5 s), ``distance_to_point_max``
and ``distance_to_point_mean`` (m, camera to the chased point after 5 s),
``end_error`` (m, camera to the last key at the end), ``point_jump`` (m, motion of the
chased point over the tick where the travel time changes).
Figures: (b) primary error, (c) distance to the chased point, (d) 3-D trajectory.

    .venv/bin/python tools/experiments/tower_spline.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Line  # noqa: E402
from servo.law import AdaptiveGain, Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, look_at  # noqa: E402
from servo.secondary import camera_position  # noqa: E402
from servo.secondary.path import PathFollowing  # noqa: E402
from servo.spline import EaseInOut, SplineTravel, TCBSpline  # noqa: E402

TOWER_HEIGHT = 30.0
KEYS = np.array([[25.0, 0.0, 3.0], [18.0, 18.0, 6.0], [0.0, 22.0, 12.0], [-15.0, 12.0, 18.0],
                 [-16.0, -8.0, 22.0], [-2.0, -20.0, 26.0], [14.0, -12.0, 28.0]])
TENSION = [0.0, 0.2, 0.0, -0.2, 0.0, 0.3, 0.0]
CONTINUITY = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
BIAS = [0.0, 0.1, 0.0, 0.0, -0.1, 0.0, 0.0]


def run(dt: float = 0.04, duration: float = 44.0, change_at: float = 15.0,
        keep: bool = False) -> dict:
    spline = TCBSpline(KEYS, TENSION, CONTINUITY, BIAS, durations="uniform")
    travel = SplineTravel(spline, 30.0, EaseInOut(0.15, 0.15), by_arclength=False)
    tower = Line([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    task = VisualTask(tower, np.zeros(2), gain=AdaptiveGain(2.0, 0.5, 10.0), margin=None)
    path = PathFollowing(travel, alpha=1.0)
    servo = Servo(task, [path], alpha=1.0, v_max=10.0, w_max=1.5)
    cMw = look_at([30.0, -6.0, 2.0], [0.0, 3.0, 10.0])  # tower off-centre and tilted at first
    hist = {k: [] for k in ("t", "e", "dist", "cam", "pt")}
    jump = 0.0
    for k in range(int(round(duration / dt))):
        t = k * dt
        if abs(t - change_at) < dt / 2:
            before = travel.position(t)
            travel.set_duration(40.0, t)
            jump = float(np.linalg.norm(travel.position(t) - before))
        r = servo.compute(cMw, t, cMw=cMw)
        cam = camera_position(cMw)
        pt = travel.position(t)
        hist["t"].append(t)
        hist["e"].append(r.error)
        hist["dist"].append(float(np.linalg.norm(pt - cam)))
        hist["cam"].append(cam)
        hist["pt"].append(pt)
        cMw = exp_se3(-r.twist, dt) @ cMw
    h = {k: np.array(v) for k, v in hist.items()}
    late = h["t"] >= 5.0
    out = {
        "primary_error_max": float(np.max(np.linalg.norm(h["e"][late], axis=1))),
        "distance_to_point_max": round(float(h["dist"][late].max()), 4),
        "distance_to_point_mean": round(float(h["dist"][late].mean()), 4),
        "end_error": round(float(np.linalg.norm(h["cam"][-1] - KEYS[-1])), 4),
        "point_jump": jump,
    }
    if keep:
        out["_hist"] = h
    return out


def plot(h: dict, out: Path) -> list[Path]:
    plt = pyplot()
    fig = plt.figure(figsize=(15, 4.8))
    ax = fig.add_subplot(1, 3, 1)
    ax.plot(h["t"], h["e"][:, 0], lw=1, label="ρ − ρ*")
    ax.plot(h["t"], h["e"][:, 1], lw=1, label="θ − θ*")
    ax.set_title("(b) primary task error (line: ρ, θ)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = fig.add_subplot(1, 3, 2)
    ax.plot(h["t"], h["dist"], lw=1.2)
    ax.axvline(15.0, color="grey", ls=":", lw=0.8, label="travel time 30 s → 40 s")
    ax.set_title("(c) distance to the chased point (m)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = fig.add_subplot(1, 3, 3, projection="3d")
    ax.plot(*h["cam"].T, lw=1.5, label="camera")
    s = TCBSpline(KEYS, TENSION, CONTINUITY, BIAS, durations="uniform")
    ax.plot(*s.evaluate(np.linspace(0, 1, 300)).T, "r--", lw=1, label="TCB spline")
    ax.scatter(*KEYS.T, color="red", s=12)
    ax.plot([0, 0], [0, 0], [0, TOWER_HEIGHT], color="k", lw=4, label="tower")
    ax.set_title("(d) camera trajectory along the spline")
    ax.legend(fontsize=8)
    fig.suptitle("Tower kept vertical and centred while riding a Kochanek spline (cf. Fig 2.8)")
    return [save_figure(fig, out / "tower_spline.png")]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(duration=6.0, change_at=2.0, keep=True) if args.quick else run(keep=True)
    h = res.pop("_hist")
    figs = plot(h, args.out)
    print(f"primary error ≤ {res['primary_error_max']:.2e}, distance to the chased point "
          f"≤ {res['distance_to_point_max']:.3f} m (mean {res['distance_to_point_mean']:.3f}), "
          f"end {res['end_error']:.3f} m, jump at the time change {res['point_jump']:.2e} m")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
