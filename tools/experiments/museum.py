"""The museum (thesis §2.5.3.3, Fig 2.18): follow a target through two rooms on two
floors joined by a stair, with a second moving object, comparing three strategies.

Primary task: a virtual sphere on the target (centre + image size: 3 DoF, the camera
keeps the target centred at 3 m). Secondary tasks, cascaded by priority (servo.law):

* ``none`` — nothing: the camera cuts through walls and loses the target;
* ``static`` — obstacle avoidance (eq 2.17–2.19) + image-based occlusion avoidance
  (eq 2.21–2.23) against the static scene, its gain set by the predicted risk
  (bounding volumes, Algorithm 1);
* ``static_moving`` — the same plus the moving object: prediction (a) (its ray against
  the view volume) raises the gain, and it counts as an occluder.

The target's motion is unknown to the camera: each tick it observes the target's
position and estimates its velocity from the last tick (the same for the moving
object). Metrics per strategy: ``visible_fraction`` (fraction of ticks where the target
is in the field of view and more than half of the rays cast from the camera to its
centre and to 4 surface samples reach it) and ``collisions`` (times the camera enters
the 0.1 m shell of a wall, floor, ceiling or the moving object).

    .venv/bin/python tools/experiments/museum.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Point, Sphere, object_twist_in_camera  # noqa: E402
from servo.law import Servo, VisualTask, Weighted  # noqa: E402
from servo.scene import AABB, StaticScene  # noqa: E402
from servo.se3 import exp_se3, from_translation_thetau, look_at  # noqa: E402
from servo.secondary import camera_position  # noqa: E402
from servo.secondary.obstacles import ObstacleAvoidance  # noqa: E402
from servo.secondary.occlusion import (  # noqa: E402
    ImageOcclusion,
    OcclusionPredictor,
    StayInLine,
)
from servo.spline import SplineTravel, TCBSpline  # noqa: E402

STRATEGIES = ("none", "static", "static_moving")
TAN_FOV = np.tan(np.radians(30.0))


# ------------------------------------------------------------------ simulation core
class Observed:
    """What the camera knows of a moving thing: last position, velocity by difference.

    ``position(t)`` extrapolates linearly from the last observation (the predictions of
    §2.5.2.3 assume a constant velocity)."""

    def __init__(self, p0) -> None:
        self.t = 0.0
        self.p = np.asarray(p0, dtype=float).copy()
        self.v = np.zeros(3)

    def observe(self, t: float, p) -> None:
        p = np.asarray(p, dtype=float)
        if t > self.t:
            self.v = (p - self.p) / (t - self.t)
        self.t, self.p = t, p.copy()

    def position(self, t: float) -> np.ndarray:
        return self.p + (t - self.t) * self.v

    def velocity(self, t: float) -> np.ndarray:
        return self.v.copy()


@dataclass
class FollowResult:
    times: np.ndarray
    camera: np.ndarray
    target: np.ndarray
    visible: np.ndarray
    colliding: np.ndarray
    distance: np.ndarray
    twists: np.ndarray
    moving: dict = field(default_factory=dict)
    moving_colliding: np.ndarray | None = None

    @property
    def visible_fraction(self) -> float:
        return float(np.mean(self.visible))

    @staticmethod
    def _events(flags) -> int:
        c = np.asarray(flags, dtype=int)
        return int(np.sum(np.diff(np.concatenate([[0], c])) == 1)) if c.size else 0

    @property
    def collisions(self) -> int:
        """Times the camera entered the shell of a static object (wall, floor, stair…)."""
        return self._events(self.colliding)

    @property
    def moving_collisions(self) -> int:
        """Times the camera entered the shell of a moving object."""
        return 0 if self.moving_colliding is None else self._events(self.moving_colliding)


def target_visible(scene: StaticScene, cMw: np.ndarray, center, radius: float,
                   ignore=()) -> bool:
    """In the field of view and > half of 5 rays (centre + 4 limb samples) unobstructed."""
    c = cMw[:3, :3] @ center + cMw[:3, 3]
    if c[2] <= radius or abs(c[0] / c[2]) > TAN_FOV or abs(c[1] / c[2]) > 0.75 * TAN_FOV:
        return False
    cam = camera_position(cMw)
    R = cMw[:3, :3]
    samples = [center] + [center + 0.7 * radius * s * R[k] for k in (0, 1) for s in (-1, 1)]
    clear = sum(scene.line_of_sight(cam, p, ignore) for p in samples)
    return clear > len(samples) / 2


def follow(scene: StaticScene, target, n_ticks: int, dt: float, camera0, *,
           radius: float = 0.3, distance: float = 3.0, secondary_builder=None,
           moving: dict | None = None, lam: float = 1.0, v_max: float = 2.0,
           w_max: float = 1.5, collision_margin: float = 0.1, on_tick=None,
           primary: str = "sphere") -> FollowResult:
    """Follow ``target`` (anything with ``position(t)``) with a sphere task at ``distance``
    (``primary="sphere"``: centring + image size, 3 DoF) or only keep it centred
    (``primary="point"``, 2 DoF: the distance is then a secondary task's business).

    ``secondary_builder(observed_target, observed_moving) -> list`` gives the secondary
    tasks (priority order); ``moving``: name → callable t → centre of a scene object
    moved every tick. The camera only sees positions (velocities are estimated).
    """
    moving = dict(moving or {})
    p0 = np.asarray(target.position(0.0), dtype=float)
    obs_t = Observed(p0)
    obs_m = {n: Observed(f(0.0)) for n, f in moving.items()}
    if primary not in ("sphere", "point"):
        raise ValueError(f"primary must be 'sphere' or 'point', got {primary!r}")
    feat = Sphere([0.0, 0.0, 0.0], radius) if primary == "sphere" else Point([0.0, 0.0, 0.0])
    task = VisualTask(feat, from_translation_thetau([0, 0, distance], [0, 0, 0]),
                      gain=lam, margin=None, precision=1e-9)
    secondary = secondary_builder(obs_t, obs_m) if secondary_builder else []
    servo = Servo(task, secondary, alpha=1.0, v_max=v_max, w_max=w_max)
    cMw = look_at(camera0, p0)
    rec = {k: [] for k in ("t", "cam", "tgt", "vis", "col", "mcol", "dist", "tw")}
    mov_rec = {n: [] for n in moving}
    for k in range(n_ticks):
        t = k * dt
        p = np.asarray(target.position(t), dtype=float)
        obs_t.observe(t, p)
        for n, f in moving.items():
            c = np.asarray(f(t), dtype=float)
            scene.move(n, c)
            obs_m[n].observe(t, c)
            mov_rec[n].append(c)
        wMo = np.eye(4)
        wMo[:3, 3] = p
        cMo = cMw @ wMo
        v_obj = object_twist_in_camera(cMw, obs_t.velocity(t), point=p)
        r = servo.compute(cMo, t, cMw=cMw, v_obj=v_obj)
        cam = camera_position(cMw)
        rec["t"].append(t)
        rec["cam"].append(cam)
        rec["tgt"].append(p)
        rec["vis"].append(target_visible(scene, cMw, p, radius))
        hits = scene.inside(cam, collision_margin)
        rec["col"].append(any(h not in moving for h in hits))
        rec["mcol"].append(any(h in moving for h in hits))
        rec["dist"].append(float(np.linalg.norm(p - cam)))
        rec["tw"].append(r.twist)
        if on_tick is not None:
            on_tick(k, t, cMw, r)
        cMw = exp_se3(-r.twist, dt) @ cMw
    return FollowResult(np.array(rec["t"]), np.array(rec["cam"]), np.array(rec["tgt"]),
                        np.array(rec["vis"]), np.array(rec["col"]), np.array(rec["dist"]),
                        np.array(rec["tw"]), {n: np.array(v) for n, v in mov_rec.items()},
                        np.array(rec["mcol"]))


def avoidance_builder(scene: StaticScene, *, radius: float, dt: float, with_moving: bool,
                      beta_obstacle: float = 0.02, influence: float = 0.8,
                      alpha_occlusion: float = 0.2, beta_occlusion: float = 12.0,
                      alpha_moving: float = 10.0, horizon: int = 64, moving_names=(),
                      distance: float = 3.0, alpha_line: float = 0.3, height: float = 0.6,
                      reach: float = 1.5):
    """Secondary tasks of the avoiding strategies, in priority order: obstacles, (moving
    occluders), static occluders, stay in line with the target's motion."""
    moving_names = tuple(moving_names)

    def build(obs_t, obs_m):
        vel = {n: obs_m[n].velocity for n in moving_names} if with_moving else {}
        pred = OcclusionPredictor(scene, obs_t, radius, dt, horizon, moving=vel,
                                  ignore=moving_names)

        def alpha_static(cMw, t):
            return alpha_occlusion * (0.25 + 0.75 * pred.risk(cMw, t, include_moving=False))

        def alpha_mov(cMw, t):
            return alpha_moving * pred.risk(cMw, t, include_static=False)

        flat = tuple(b.name for b in scene.boxes() if "floor" in b.name or "ceiling" in b.name)
        tasks = [Weighted(ObstacleAvoidance(scene, beta_obstacle, influence,
                                            ignore=() if with_moving else moving_names), 1.0)]
        if with_moving:
            tasks.append(Weighted(ImageOcclusion(obs_t, scene, alpha_mov, beta_occlusion,
                                                 only=moving_names, sweep=vel,
                                                 name="moving_occlusion"), 1.0))
        tasks.append(Weighted(ImageOcclusion(obs_t, scene, alpha_static, beta_occlusion,
                                             ignore=moving_names + flat, reach=reach), 1.0))
        tasks.append(Weighted(StayInLine(obs_t, distance, alpha_line, offset=(0, 0, height)),
                              1.0))
        return tasks

    return build


# ------------------------------------------------------------------ the museum
def museum_scene() -> StaticScene:
    """Room A (ground floor, y 0–8) and room B (floor at z = 3, y 8–16), a stair between."""
    B = AABB
    boxes = [
        # room A shell
        B([-0.2, -0.2, -0.2], [12.2, 0.0, 3.4], "A south wall"),
        B([-0.2, 0.0, -0.2], [0.0, 8.0, 3.4], "A west wall"),
        B([12.0, 0.0, -0.2], [12.2, 8.0, 3.4], "A east wall"),
        B([0.0, 0.0, -0.2], [12.0, 8.0, 0.0], "A floor"),
        B([0.0, 0.0, 3.2], [12.0, 7.9, 3.4], "A ceiling"),
        B([0.0, 3.9, 0.0], [7.5, 4.1, 3.2], "wall 1"),
        # wall between the rooms, with the stair's door x 9–11
        B([0.0, 7.9, 0.0], [9.0, 8.1, 6.4], "A/B wall west"),
        B([11.0, 7.9, 0.0], [12.0, 8.1, 6.4], "A/B wall east"),
        B([9.0, 7.9, 3.2], [11.0, 8.1, 6.4], "door lintel"),
        # room B: raised floor (z = 3) around the stairwell, shell
        B([0.0, 8.1, 0.0], [9.0, 16.0, 3.0], "B floor west"),
        B([11.0, 8.1, 0.0], [12.0, 16.0, 3.0], "B floor east"),
        B([9.0, 12.0, 0.0], [11.0, 16.0, 3.0], "B floor north"),
        B([-0.2, 8.0, 0.0], [0.0, 16.2, 6.4], "B west wall"),
        B([12.0, 8.0, 0.0], [12.2, 16.2, 6.4], "B east wall"),
        B([0.0, 16.0, 0.0], [12.0, 16.2, 6.4], "B north wall"),
        B([0.0, 8.1, 6.2], [12.0, 16.0, 6.4], "B ceiling"),
        B([4.2, 12.4, 3.0], [8.0, 12.6, 6.2], "wall 2"),
        # the moving visitor (moved every tick)
        B([5.6, 15.0, 3.0], [6.4, 15.8, 4.8], "visitor"),
    ]
    for k in range(8):
        y0 = 8.1 + 0.4875 * k
        boxes.append(B([9.0, y0, 0.0], [11.0, y0 + 0.4875, 3.0 * (k + 1) / 8], f"step {k + 1}"))
    return StaticScene(boxes)


TARGET_KEYS = np.array([
    [4.0, 2.0, 1.0], [6.0, 2.0, 1.0], [8.5, 2.2, 1.0], [9.8, 4.0, 1.0], [8.0, 5.8, 1.0],
    [4.0, 6.0, 1.0], [2.5, 6.5, 1.0], [4.5, 7.0, 1.0], [8.5, 6.9, 1.0], [10.0, 7.5, 1.0],
    [10.0, 8.6, 1.3], [10.0, 10.0, 2.6], [10.0, 11.6, 4.0], [9.6, 14.0, 4.0], [7.0, 14.4, 4.0],
    [3.5, 14.4, 4.0], [1.8, 13.0, 4.0], [2.0, 10.6, 4.0], [4.5, 10.2, 4.0], [7.5, 10.4, 4.0],
])
SPEED = 0.8  # m/s


def target_travel() -> SplineTravel:
    sp = TCBSpline(TARGET_KEYS, tension=0.2)
    return SplineTravel(sp, sp.length / SPEED)


def visitor(t: float) -> np.ndarray:
    """The second moving object: walks east across room B at 0.7 m/s, through the
    line of sight of a camera that ignores it (m)."""
    x = 5.5 + 0.7 * np.clip(t - 37.0, 0.0, 7.5)
    return np.array([x, 13.3, 3.9])


def run(dt: float = 0.04, duration: float | None = None, strategies=STRATEGIES,
        keep: bool = False) -> dict:
    """Metrics per strategy: {name: {visible_fraction, collisions}} (+ runs if keep)."""
    travel = target_travel()
    total = travel.end_time if duration is None else duration
    n = int(round(total / dt))
    cam0 = np.array([1.2, 2.0, 1.6])
    out: dict = {}
    runs = {}
    for strat in strategies:
        if strat not in STRATEGIES:
            raise ValueError(f"unknown strategy {strat!r}; choose from {STRATEGIES}")
        scene = museum_scene()
        builder = None
        if strat != "none":
            builder = avoidance_builder(scene, radius=0.3, dt=dt,
                                        with_moving=strat == "static_moving",
                                        moving_names=("visitor",))
        res = follow(scene, travel, n, dt, cam0, secondary_builder=builder,
                     moving={"visitor": visitor})
        out[strat] = {"visible_fraction": round(res.visible_fraction, 4),
                      "collisions": res.collisions,
                      "moving_collisions": res.moving_collisions}
        runs[strat] = res
    if keep:
        out["_runs"] = runs
    return out


def plot(runs: dict, out: Path) -> list[Path]:
    plt = pyplot()
    from matplotlib.patches import Rectangle

    scene = museum_scene()
    colors = {"none": "tab:red", "static": "tab:blue", "static_moving": "tab:green"}
    labels = {"none": "no constraint", "static": "static occluders",
              "static_moving": "static + moving occluders"}
    fig, axes = plt.subplots(1, 2, figsize=(13, 7))
    for ax, (floor, zlo, zhi) in zip(axes, (("ground floor (room A)", 0.0, 3.0),
                                            ("upper floor (room B)", 3.0, 6.2))):
        for b in scene.boxes():
            if b.name == "visitor" or b.hi[2] <= zlo + 0.05 or b.lo[2] >= zhi - 0.05:
                continue
            if "floor" in b.name or "ceiling" in b.name:
                continue
            ax.add_patch(Rectangle(b.lo[:2], *(b.hi - b.lo)[:2], color="gold", alpha=0.8))
        for name, res in runs.items():
            sel = (res.camera[:, 1] < 8.0) if zlo < 3.0 else (res.camera[:, 1] >= 8.0)
            ax.plot(res.camera[sel, 0], res.camera[sel, 1], color=colors[name], lw=1.5,
                    label=f"camera — {labels[name]}")
        res0 = next(iter(runs.values()))
        sel = (res0.target[:, 1] < 8.0) if zlo < 3.0 else (res0.target[:, 1] >= 8.0)
        ax.plot(res0.target[sel, 0], res0.target[sel, 1], "r--", lw=1, label="target")
        if "visitor" in res0.moving and zlo >= 3.0:
            m = res0.moving["visitor"]
            ax.plot(m[:, 0], m[:, 1], "b:", lw=1.5, label="moving object")
        ax.set_title(floor)
        ax.set_aspect("equal")
        ax.set_xlim(-1, 13)
        ax.set_ylim(-1, 17)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Museum: camera trajectories for the three strategies (cf. thesis Fig 2.18)")
    p1 = save_figure(fig, out / "museum_trajectories.png")

    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for name, res in runs.items():
        axes[0].plot(res.times, res.visible + 0.02 * list(runs).index(name), color=colors[name],
                     lw=1, label=f"{labels[name]} ({100 * res.visible_fraction:.1f} % visible)")
        axes[1].plot(res.times, res.distance, color=colors[name], lw=1)
    axes[0].set_ylabel("target visible")
    axes[0].legend(fontsize=7)
    axes[1].set_ylabel("camera–target distance (m)")
    axes[1].set_xlabel("time (s)")
    for a in axes:
        a.grid(True, alpha=0.3)
    p2 = save_figure(fig, out / "museum_visibility.png")
    return [p1, p2]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(duration=4.0, keep=True) if args.quick else run(keep=True)
    runs = res.pop("_runs")
    figs = plot(runs, args.out)
    for k, v in res.items():
        print(f"{k:14s} visible {100 * v['visible_fraction']:6.2f} %   "
              f"collisions {v['collisions']} (moving object: {v['moving_collisions']})")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
