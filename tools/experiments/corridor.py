"""The corridor with a right turn (thesis §2.5.3.4, Fig 2.19): fusion of three
secondary tasks — distance, obstacles, occlusion.

The target walks along a 2 m wide corridor that turns right. Keeping the nominal
3.5 m would let the inner corner hide it, and moving sideways to avoid that pushes the
camera into the outer wall. Primary task: keep the target centred (a point, 2 DoF).
Secondary tasks, fused in one weighted sum (servo.secondary.WeightedSum):

* the corridor policy — the distance task (eq 2.14) whose desired distance drops
  from 3.5 m toward 1.5 m while the bounding-volume prediction (§2.5.2.3,
  Algorithm 1) reports a risk, then returns to 3.5 m;
* obstacle avoidance (eq 2.17–2.19);
* the image-based occlusion cost (eq 2.21–2.23).

Expected (thesis): the distance, 3.5 m at first, drops below 2.5 m at the bend, then
returns to its nominal value; the target stays visible and the camera touches no wall.
For comparison ``distance_only`` is the same walk with the distance task alone.

    .venv/bin/python tools/experiments/corridor.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure, sibling  # noqa: E402

museum = sibling("museum")

from servo.scene import AABB, StaticScene  # noqa: E402
from servo.secondary.occlusion import OcclusionPredictor, corridor_fusion  # noqa: E402
from servo.spline import SplineTravel, TCBSpline  # noqa: E402

NOMINAL, MINIMUM = 3.5, 1.5  # m
SPEED = 0.7  # m/s


def corridor_scene() -> StaticScene:
    """Corridor 1 along +x (y ∈ [−1, 1]), then a right turn into corridor 2 along −y
    (x ∈ [12, 14]); floor at z = 0, ceiling at z = 2.6."""
    B = AABB
    return StaticScene([
        B([-4.0, 1.0, 0.0], [14.2, 1.2, 2.8], "north wall"),
        B([-4.0, -1.2, 0.0], [12.0, -1.0, 2.8], "inner wall 1"),
        B([11.8, -14.0, 0.0], [12.0, -1.0, 2.8], "inner wall 2"),
        B([14.0, -14.0, 0.0], [14.2, 1.2, 2.8], "east wall"),
        B([-4.2, -1.2, 0.0], [-4.0, 1.2, 2.8], "west end"),
        B([-4.0, -14.0, -0.2], [14.2, 1.2, 0.0], "floor"),
        B([-4.0, -14.0, 2.6], [14.2, 1.2, 2.8], "ceiling"),
    ])


def target_travel() -> SplineTravel:
    keys = np.array([[0.0, 0.0, 1.2], [5.0, 0.0, 1.2], [10.5, 0.0, 1.2], [12.7, -0.4, 1.2],
                     [13.0, -2.5, 1.2], [13.0, -6.0, 1.2], [13.0, -10.0, 1.2]])
    sp = TCBSpline(keys, tension=0.3)
    return SplineTravel(sp, sp.length / SPEED)


def run(dt: float = 0.04, keep: bool = False, fusion: bool = True) -> dict:
    travel = target_travel()
    n = int(round(travel.end_time / dt))
    cam0 = np.array([-3.3, 0.0, 1.6])

    def build(obs_t, obs_m):
        scene = state["scene"]
        pred = OcclusionPredictor(scene, obs_t, 0.3, dt, 64, ignore=("floor", "ceiling"))

        def risk(cMw, t):
            return pred.risk(cMw, t)

        task = corridor_fusion(obs_t, scene, NOMINAL, MINIMUM, risk, beta_obstacle=0.05,
                               influence=0.7, alpha_occlusion=2.0, beta_occlusion=6.0,
                               occlusion_ignore=("floor", "ceiling"))
        return [task]

    def build_distance_only(obs_t, obs_m):
        from servo.secondary.distance import DistanceTask

        return [DistanceTask(obs_t, NOMINAL)]

    state = {"scene": corridor_scene()}
    res = museum.follow(state["scene"], travel, n, dt, cam0, primary="point", distance=NOMINAL,
                        secondary_builder=build if fusion else build_distance_only)
    bend = (res.target[:, 0] > 11.0) & (res.target[:, 1] > -3.0)
    out = {
        "distance_start": round(float(res.distance[int(2.0 / dt)]), 4),
        "distance_min_at_bend": round(float(res.distance[bend].min()), 4),
        "distance_end": round(float(res.distance[-1]), 4),
        "visible_fraction": round(res.visible_fraction, 4),
        "collisions": res.collisions,
    }
    if fusion:  # the same walk with the distance task alone, for comparison
        base = run(dt, keep=keep, fusion=False)
        out["distance_only"] = {k: base[k] for k in ("visible_fraction", "collisions")}
        if keep:
            out["_baseline"] = base["_run"]
    if keep:
        out["_run"] = res
    return out


def plot(res, out: Path, baseline=None) -> list[Path]:
    plt = pyplot()
    from matplotlib.patches import Rectangle

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.2, 1]})
    ax = axes[0]
    for b in corridor_scene().boxes():
        if b.name in ("floor", "ceiling"):
            continue
        ax.add_patch(Rectangle(b.lo[:2], *(b.hi - b.lo)[:2], color="gold"))
    ax.plot(res.target[:, 0], res.target[:, 1], "r--", lw=1, label="target")
    ax.plot(res.camera[:, 0], res.camera[:, 1], "g", lw=1.5, label="camera (fusion)")
    if baseline is not None:
        ax.plot(baseline.camera[:, 0], baseline.camera[:, 1], color="tab:red", lw=1,
                label="camera (distance task only)")
    for k in range(0, len(res.times), 75):
        ax.plot([res.camera[k, 0], res.target[k, 0]], [res.camera[k, 1], res.target[k, 1]],
                color="grey", lw=0.4)
    ax.set_aspect("equal")
    ax.set_title("top view (grey: lines of sight every 3 s)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    ax.plot(res.times, res.distance, lw=1.5, color="g", label="fusion")
    if baseline is not None:
        ax.plot(baseline.times, baseline.distance, lw=1, color="tab:red",
                label="distance task only")
    ax.axhline(NOMINAL, color="grey", ls="--", lw=0.8, label="nominal 3.5 m")
    ax.axhline(2.5, color="red", ls=":", lw=0.8, label="2.5 m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("camera–target distance (m)")
    ax.set_title("distance: fusion of distance + obstacle + occlusion")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.suptitle("Corridor with a right turn (cf. thesis Fig 2.19)")
    return [save_figure(fig, out / "corridor.png")]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(dt=0.08, keep=True) if args.quick else run(keep=True)
    r = res.pop("_run")
    base = res.pop("_baseline")
    figs = plot(r, args.out, base)
    print(f"distance {res['distance_start']:.2f} m → {res['distance_min_at_bend']:.2f} m at the "
          f"bend → {res['distance_end']:.2f} m; visible {100 * res['visible_fraction']:.1f} %, "
          f"collisions {res['collisions']}; distance task only: visible "
          f"{100 * res['distance_only']['visible_fraction']:.1f} %, "
          f"collisions {res['distance_only']['collisions']}")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
