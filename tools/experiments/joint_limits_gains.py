"""Fig 3.9 — joint-limit avoidance: the gradient method's β against the per-axis gains.

A point circles the humanoid at eye height, 1.5 m away, from straight ahead to 140°
on its left, at constant angular speed; the eyes track it (point task, tracking
compensation α = 1, thesis §2.2.4.2).  Three redundant axes serve the lateral motion —
thorax yaw (±60°), neck yaw (±90°) and eye yaw (±28°) — plus the eye pitch, and they
reach their activation thresholds in turn.  The sweep (140°) stays within the sum of
the three yaw axes' thresholds (0.8 × (60 + 90 + 28) = 142.4°), so every run tracks the
whole way and the four runs are compared over the same duration (at 150° the per-axis
method, which stops every axis at its threshold, declares the task impossible at
7.64 s of 8: p > n_r).  Four runs (thesis §3.3.3): the gradient secondary task
(eq 3.9–3.12) with β = 0.1, 1, 10, then the per-axis method (eq 3.13–3.15).  Joint
values are normalised as in the thesis: the limit is ±1, the activation threshold
(ρ = 0.1) ±0.8.  The hard-limit guard is off: what you see is the method alone.
Reports, for each run, the maximum normalised excursion over the three axes, when it
stopped (``None``: tracked the whole way) and ``all_tracked_whole_way``.

    .venv/bin/python tools/experiments/joint_limits_gains.py --out DIR [--json]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.humanoid.gaze import GazeServo, look_at_point  # noqa: E402
from servo.humanoid.limits import GradientLimits, PerAxisLimits  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.law import TaskStatus  # noqa: E402

AXES = ("middle_thoracic_Y", "middle_cervical_Y", "eye_yaw")
CHAIN = AXES + ("eye_pitch",)
METHODS = {
    "beta_0.1": GradientLimits(rho=0.1, beta=0.1),
    "beta_1": GradientLimits(rho=0.1, beta=1.0),
    "beta_10": GradientLimits(rho=0.1, beta=10.0),
    "per_axis": PerAxisLimits(rho=0.1),
}
SWEEP_DEG = 140.0  # < 142.4°, the sum of the yaw axes' activation thresholds


def run(
    out: Path | None = None, duration: float = 8.0, dt: float = 0.01, gain: float = 5.0
) -> dict:
    """Run the four methods; write the figure into ``out`` when given."""
    h = load_humanoid()
    q0 = h.q_neutral.copy()
    centre = h.eyes_pose(q0)[:3, 3]

    def target(t: float) -> np.ndarray:  # human.urdf: X forward, Y up, Z right
        a = np.deg2rad(SWEEP_DEG) * min(t, duration) / duration
        return centre + 1.5 * np.array([np.cos(a), 0.0, -np.sin(a)])

    if not (math.isfinite(duration) and duration > 0 and math.isfinite(dt) and dt > 0):
        raise ValueError(f"duration and dt must be finite and > 0, got {duration}, {dt}")
    ticks = max(1, int(round(duration / dt)))
    res: dict = {"max_normalised_excursion": {}, "stopped_at_s": {}, "max_image_error": {}}
    hist = {}
    for name, method in METHODS.items():
        servo = GazeServo(
            h,
            list(CHAIN),
            look_at_point(target),
            gain=gain,
            limits=method,
            compensation=1.0,
            hard_limits=False,
            stall_time=None,
        )
        c = servo.chain
        mid = 0.5 * (c.lower + c.upper)
        half = 0.5 * (c.upper - c.lower)
        q, traj, errs, stop = q0, [], [], None
        for k in range(ticks):
            q, st, info = servo.step(q, dt, k * dt)
            traj.append((c.get(q) - mid) / half)
            errs.append(info.error_norm)
            if st is TaskStatus.IMPOSSIBLE:
                stop = round(k * dt, 3)
                break
        traj = np.array(traj)[:, : len(AXES)]
        hist[name] = (np.arange(len(traj)) * dt, traj, stop)
        res["max_normalised_excursion"][name] = round(float(np.abs(traj).max()), 4)
        res["stopped_at_s"][name] = stop
        res["max_image_error"][name] = float(f"{max(errs):.3g}")
    res["sweep_deg"] = SWEEP_DEG
    res["all_tracked_whole_way"] = all(v is None for v in res["stopped_at_s"].values())
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        res["figure"] = str(plot(hist, out / "joint_limits_gains.png"))
    return res


def plot(hist: dict, path: Path) -> Path:
    plt = pyplot()
    titles = {
        "beta_0.1": "(a) β = 0.1",
        "beta_1": "(b) β = 1",
        "beta_10": "(c) β = 10",
        "per_axis": "(d) per-axis gains",
    }
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, sharey=True)
    for ax, (name, (t, traj, stop)) in zip(axes.ravel(), hist.items()):
        for i, axis in enumerate(AXES):
            ax.plot(t, traj[:, i], lw=1.2, label=axis)
        for y, style in ((1.0, "-"), (0.8, "--"), (-0.8, "--"), (-1.0, "-")):
            ax.axhline(y, color="k", lw=0.8, ls=style)
        if stop is not None:
            ax.axvline(stop, color="r", lw=0.8, ls=":", label="impossible: stop")
        ax.set_title(titles[name])
        ax.set_ylim(-1.3, 1.3)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("normalised q (limit ±1, threshold ±0.8)")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        "Joint-limit avoidance: gradient task vs per-axis gains (Fig 3.9)\n"
        f"{SWEEP_DEG:g}° sweep, within the yaw axes' thresholds (142.4°): every run tracks "
        "the whole way"
    )
    return save_figure(fig, path)


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, duration=8.0)
    res = run(out=args.out, duration=args.duration)
    for name, v in res["max_normalised_excursion"].items():
        stop = res["stopped_at_s"][name]
        print(
            f"{name:9s} max normalised excursion {v:.3f}"
            + (f"  (impossible, stopped at {stop:.2f} s)" if stop is not None else "")
        )
    report(res, args.json, res["figure"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
