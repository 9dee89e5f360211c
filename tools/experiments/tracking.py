"""Thesis Fig 2.4: tracking a moving object, drag error compensated with weight α (§2.2.4.2).

An object moves at constant velocity (0.6 m/s, sideways and slightly away) in front
of the camera; the task is one point, the object's centre, seen at the image
centre.  At the start the error is zero (object facing the camera).  The law is
``T = −λ L⁺ e − α L⁺ (∂s/∂t)_object`` (eq 2.11 weighted by α): α = 0 lets the
error grow before it settles (it never vanishes), α = 0.9 compensates most of
it, α = 1 keeps the object exactly centred.  Metrics: peak and final image error
for α ∈ {0, 0.9, 1}.

    .venv/bin/python tools/experiments/tracking.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Point, object_twist_in_camera  # noqa: E402
from servo.law import Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, inv, look_at  # noqa: E402

ALPHAS = (0.0, 0.9, 1.0)
VELOCITY = np.array([0.6, 0.1, 0.0])  # m/s, world frame
EYE = np.array([0.0, -3.0, 1.2])
START = np.array([0.0, 0.0, 1.2])
DT = 0.04
LAMBDA = 0.8


def simulate(alpha: float, steps: int = 200) -> dict:
    """One run: image errors (steps, 2) of the object's centre."""
    wMc = inv(look_at(EYE, START))
    task = VisualTask(Point([0.0, 0.0, 0.0]), np.zeros(2), gain=LAMBDA)
    servo = Servo(task, alpha=alpha)
    errors = []
    for k in range(steps):
        p = START + VELOCITY * (k * DT)
        wMo = np.eye(4)
        wMo[:3, 3] = p
        cMw = inv(wMc)
        r = servo.compute(cMw @ wMo, v_obj=object_twist_in_camera(cMw, VELOCITY, point=p))
        errors.append(r.error)
        wMc = wMc @ exp_se3(r.twist, DT)
    return {"errors": np.array(errors)}


def run(steps: int = 200) -> dict:
    metrics, hist = {}, {}
    for a in ALPHAS:
        res = simulate(a, steps)
        n = np.linalg.norm(res["errors"], axis=1)
        metrics[f"alpha_{a:g}"] = {"peak_error": float(n.max()), "final_error": float(n[-1])}
        hist[a] = res["errors"]
    return {"metrics": metrics, "history": hist}


def plot(hist: dict, out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    titles = {0.0: "(a) no correction", 0.9: "(b) α = 0.9", 1.0: "(c) total correction"}
    for ax, a in zip(axes, ALPHAS):
        e = hist[a]
        t = np.arange(len(e)) * DT
        ax.plot(t, e[:, 0], label="x − x*")
        ax.plot(t, e[:, 1], label="y − y*")
        ax.set_title(titles[a])
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("image error (normalised)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Errors in three tracking experiments (thesis Fig 2.4)")
    return save_figure(fig, out / "tracking.png")


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(steps=60) if args.quick else run()
    path = plot(res["history"], args.out)
    for k, m in res["metrics"].items():
        print(f"{k:10s} peak {m['peak_error']:.2e}  final {m['final_error']:.2e}")
    report(res["metrics"], args.json, path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
