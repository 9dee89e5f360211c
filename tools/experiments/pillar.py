"""The pillar (thesis §2.5.3.2, Fig 2.17): a target circles a pillar, the camera keeps
it centred at a constant distance and never lets the pillar hide it.

Primary task: a virtual sphere on the target (centring + image size = distance,
3 DoF). Secondary task: the image-based occlusion cost (eq 2.21–2.23) against the
pillar, its gain raised by the bounding-volume prediction (§2.5.2.3, Algorithm 1),
and obstacle avoidance (eq 2.17–2.19) so that the camera never touches the pillar.
The target's path is predefined (it reverses its direction twice, the "phases" of
Fig 2.17); the camera's commands are computed online. For comparison the same run
without secondary task (``none``) lets the pillar occlude the target.

Metrics: ``visible_fraction`` (rays from the camera to the target, as in the museum),
``distance_mean`` / ``distance_max_dev`` (m, camera–target distance), and the same
visible fraction for ``none``.

    .venv/bin/python tools/experiments/pillar.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure, sibling  # noqa: E402

museum = sibling("museum")

from servo.law import Weighted  # noqa: E402
from servo.scene import AABB, StaticScene  # noqa: E402
from servo.secondary.obstacles import ObstacleAvoidance  # noqa: E402
from servo.secondary.occlusion import ImageOcclusion, OcclusionPredictor  # noqa: E402

ORBIT = 2.5  # m, radius of the target's circle around the pillar
SPEED = 0.6  # m/s
HEIGHT = 1.0  # m, target centre height
DISTANCE = 4.0  # m, camera–target distance


def pillar_scene() -> StaticScene:
    return StaticScene([AABB([-0.5, -0.5, 0.0], [0.5, 0.5, 4.0], "pillar")])


class CirclingTarget:
    """Angle φ(t) around the pillar: counter-clockwise, then back, then forward again."""

    def __init__(self, phases=((0.0, 12.0, 1.0), (12.0, 22.0, -1.0), (22.0, 40.0, 1.0))):
        self.phases = phases
        self.omega = SPEED / ORBIT

    def angle(self, t: float) -> float:
        phi = 0.0
        for t0, t1, sign in self.phases:
            phi += sign * self.omega * (min(max(t, t0), t1) - t0)
        return phi

    def position(self, t: float) -> np.ndarray:
        a = self.angle(t)
        return np.array([ORBIT * np.cos(a), ORBIT * np.sin(a), HEIGHT])

    def velocity(self, t: float) -> np.ndarray:
        h = 1e-4
        return (self.position(t + h) - self.position(t - h)) / (2 * h)

    @property
    def end_time(self) -> float:
        return self.phases[-1][1]


def builder(scene: StaticScene, dt: float, alpha: float = 10.0, beta: float = 4.0,
            horizon: int = 64):
    def build(obs_t, obs_m):
        pred = OcclusionPredictor(scene, obs_t, 0.3, dt, horizon)

        def gain(cMw, t):
            return alpha * (0.3 + 0.7 * pred.risk(cMw, t))

        return [Weighted(ObstacleAvoidance(scene, 0.05, 1.0), 1.0),
                Weighted(ImageOcclusion(obs_t, scene, gain, beta), 1.0)]

    return build


def run(dt: float = 0.04, duration: float | None = None, keep: bool = False) -> dict:
    target = CirclingTarget()
    n = int(round((target.end_time if duration is None else duration) / dt))
    cam0 = target.position(0.0) + np.array([DISTANCE, 0.0, 0.6])
    out, runs = {}, {}
    for strat in ("none", "avoid"):
        scene = pillar_scene()
        b = builder(scene, dt) if strat == "avoid" else None
        res = museum.follow(scene, target, n, dt, cam0, distance=DISTANCE,
                            secondary_builder=b)
        runs[strat] = res
    avoid = runs["avoid"]
    out = {
        "visible_fraction": round(avoid.visible_fraction, 4),
        "collisions": avoid.collisions,
        "distance_mean": round(float(avoid.distance.mean()), 4),
        "distance_max_dev": round(float(np.max(np.abs(avoid.distance - DISTANCE))), 4),
        "none_visible_fraction": round(runs["none"].visible_fraction, 4),
    }
    if keep:
        out["_runs"] = runs
    return out


def plot(runs: dict, out: Path) -> list[Path]:
    plt = pyplot()

    res = runs["avoid"]
    fig = plt.figure(figsize=(13, 8))
    ax = fig.add_subplot(2, 2, 1)
    for i, lab in enumerate(("vx", "vy", "vz")):
        ax.plot(res.times, res.twists[:, i], lw=1, label=lab)
    ax.set_title("(b) camera translations (m/s)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    ax = fig.add_subplot(2, 2, 2)
    for i, lab in enumerate(("ωx", "ωy", "ωz")):
        ax.plot(res.times, res.twists[:, 3 + i], lw=1, label=lab)
    ax.set_title("(c) camera rotations (rad/s)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    ax = fig.add_subplot(2, 2, 3)
    ax.plot(res.times, res.distance, lw=1.2, label="with occlusion avoidance")
    ax.plot(runs["none"].times, runs["none"].distance, lw=0.8, ls="--", label="none")
    ax.set_title("(d) distance to the target (m)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    ax.plot(*res.camera.T, lw=1.2, label="camera")
    ax.plot(*res.target.T, "r--", lw=1, label="target")
    ax.plot(*runs["none"].camera.T, color="grey", lw=0.8, label="camera, none")
    xs, ys = np.meshgrid([-0.5, 0.5], [-0.5, 0.5])
    for z in (0.0, 4.0):
        ax.plot_surface(xs, ys, np.full_like(xs, z), color="gold", alpha=0.6)
    ax.set_title("(e) 3-D trajectory (pillar in yellow)")
    ax.legend(fontsize=7)
    fig.suptitle(f"Pillar: target visible {100 * res.visible_fraction:.1f} % "
                 f"(none: {100 * runs['none'].visible_fraction:.1f} %) — cf. thesis Fig 2.17")
    p1 = save_figure(fig, out / "pillar.png")
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.add_patch(plt.Rectangle((-0.5, -0.5), 1, 1, color="gold"))
    ax.plot(res.target[:, 0], res.target[:, 1], "r--", lw=1, label="target")
    ax.plot(res.camera[:, 0], res.camera[:, 1], lw=1.2, label="camera")
    ax.plot(runs["none"].camera[:, 0], runs["none"].camera[:, 1], color="grey", lw=0.8,
            label="camera, none")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Pillar, top view")
    p2 = save_figure(fig, out / "pillar_top.png", tight=False)
    return [p1, p2]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(duration=4.0, keep=True) if args.quick else run(keep=True)
    runs = res.pop("_runs")
    figs = plot(runs, args.out)
    print(f"visible {100 * res['visible_fraction']:.2f} % (none: "
          f"{100 * res['none_visible_fraction']:.2f} %), distance {res['distance_mean']:.3f} m "
          f"± {res['distance_max_dev']:.3f}, collisions {res['collisions']}")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
