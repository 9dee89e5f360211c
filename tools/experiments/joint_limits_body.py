"""Fig 3.10 — a point passing over the head along an axis parallel to the body.

The humanoid's eyes track a point travelling on a straight line parallel to the body's
sagittal axis, 0.5 m above the eyes, from 3 m in front to 3 m behind (tracking
compensation α = 1): the gaze must go up, overhead and back.  (We read the thesis's
"axe parallèle à l'axe du corps" this way: it is the path that makes the eyes roll back
and the body lean back as in its Fig 3.10; a vertical line in front never asks for
more than 90° and is shared by the axes without reaching the limits.)

A 9-DoF chain (lumbar 2, thorax yaw and roll, neck 3, eyes 2: the thesis's count) has
the thesis's limits (§3.3.3): eyes ±28°, neck and pelvis ±45° (clipped to the URDF's).
Three runs:

* ``none`` — plain pseudo-inverse: the eyes roll up past their range and the neck
  turns past its own (Fig 3.10 a, c);
* ``gradient`` — the gradient secondary task (eq 3.9–3.12, β = 10) with the thesis's
  stop rule (§3.3.3, :meth:`GradientLimits.stop_rule`): once the pitch axes in their
  critical zone can no longer be relieved by the redundancy the task is impossible and
  stops — before any axis crosses; so the method keeps the limits by itself here
  (``max_violation_rad_method_alone.gradient`` 0, hard-limit guard never acting:
  ``guard_ticks`` 0).  Without the stop rule, the bare secondary task loses against the
  tracking task and crosses (``max_violation_rad_bare_gradient`` ≈ 0.32 rad): a bigger
  β does not help, the null space has nothing left to give on the pitch axes;
* ``per_axis`` — the per-axis gains (eq 3.13–3.15).

With limits the eyes (smallest range) stop first, then the neck and the pelvis, and the
body leans back; when every pitch axis is stopped the task is impossible and the
motion stops (Fig 3.10 b, d).  Reports the worst limit violation (rad) of each run —
as the servo ships (its hard-limit guard on) and for the method alone (guard off) — the
number of ticks where the guard acted, the time
each group of axes enters its critical zone, the final angles and the stop time.

    .venv/bin/python tools/experiments/joint_limits_body.py --out DIR [--json]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import pinocchio as pin  # noqa: E402
from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.humanoid.gaze import GazeServo, look_at_point  # noqa: E402
from servo.humanoid.limits import GradientLimits, PerAxisLimits, thresholds, violation  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.law import TaskStatus  # noqa: E402

EYES_DEG = 28.0
BODY_DEG = 45.0
HEIGHT_M = 0.5  # the point passes 0.5 m above the eyes…
FROM_M, TO_M = 3.0, -3.0  # …from 3 m in front to 3 m behind
GROUPS = {  # pitch axes serve an upward gaze (human.urdf: about Z, negative = look up)
    "eyes": ("eye_pitch",),
    "neck": ("middle_cervical_Z",),
    "pelvis": ("middle_lumbar_Z",),
}
COLOURS = {"eyes": "tab:green", "neck": "tab:red", "pelvis": "tab:blue"}


def thesis_chain(h):
    """The thesis's 9-DoF chain (abdomen 3 + thorax 1 there): the 10-DoF chain without
    the thorax pitch — human.urdf stops that one at −22.5° backward, so it would
    saturate before everything else and hide the eyes/neck/pelvis order of Fig 3.10."""
    names = [n for n in h.chain("10dof").joint_names if n != "middle_thoracic_Z"]
    c = h.chain(names)
    lim = np.array(
        [np.deg2rad(EYES_DEG if n.startswith("eye_") else BODY_DEG) for n in c.joint_names]
    )
    return c.with_limits(-lim, lim)


def run(out: Path | None = None, duration: float = 8.0, dt: float = 0.01, gain: float = 5.0):
    h = load_humanoid()
    q0 = h.q_neutral.copy()  # upright, looking ahead
    eye = h.eyes_pose(q0)[:3, 3]

    def target(t: float) -> np.ndarray:
        # X forward, Y up: a straight line over the head in the body's sagittal plane
        u = min(t, duration) / duration
        return eye + np.array([FROM_M + (TO_M - FROM_M) * u, HEIGHT_M, 0.0])

    chain = thesis_chain(h)
    idx = {g: [chain.joint_names.index(n) for n in names] for g, names in GROUPS.items()}
    _, qbar_max = thresholds(chain.lower, chain.upper, 0.1)
    qbar_min, _ = thresholds(chain.lower, chain.upper, 0.1)
    methods = {
        "none": None,
        "gradient": GradientLimits(rho=0.1, beta=10.0),
        "per_axis": PerAxisLimits(rho=0.1),
    }
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(dt) and dt > 0):
        raise ValueError(f"duration and dt must be finite and > 0, got {duration}, {dt}")
    ticks = max(1, int(round(duration / dt)))
    res: dict = {
        "max_violation_rad": {},
        "max_violation_rad_method_alone": {},
        "guard_ticks": {},
        "zone_entry_s": {},
        "final_deg": {},
        "stopped_at_s": {},
        "stop_reason": {},
        "max_image_error": {},
    }
    hist = {}
    for name, method in methods.items():
        # "none" is the plain pseudo-inverse, no guard; the methods run twice: as the
        # servo ships (hard-limit stop rule on) and alone (guard off) for honesty.
        for guard in (False,) if method is None else (True, False):
            servo = GazeServo(
                h,
                chain,
                look_at_point(target),
                gain=gain,
                limits=method,
                compensation=1.0,
                hard_limits=guard,
                stall_time=None,
            )
            q, traj, worst, stop, emax, why, guarded = q0, [], 0.0, None, 0.0, "", 0
            for k in range(ticks):
                q, st, info = servo.step(q, dt, k * dt)
                qc = chain.get(q)
                traj.append(qc)
                worst = max(worst, float(violation(qc, chain.lower, chain.upper).max()))
                guarded += int(info.clamped.size > 0)
                if st is TaskStatus.IMPOSSIBLE:
                    stop, why = round(k * dt, 3), info.reason
                    break
                emax = max(emax, info.error_norm)
            if method is not None and not guard:
                res["max_violation_rad_method_alone"][name] = round(worst, 6)
                continue
            traj = np.array(traj)
            t = np.arange(len(traj)) * dt
            entry = {}
            for g, ii in idx.items():
                zone = (traj[:, ii] <= qbar_min[ii]) | (traj[:, ii] >= qbar_max[ii])
                inzone = np.any(zone, axis=1)
                entry[g] = round(float(t[np.argmax(inzone)]), 3) if inzone.any() else None
            hist[name] = (t, traj, q, stop)
            res["max_violation_rad"][name] = round(worst, 6)
            res["guard_ticks"][name] = guarded
            res["zone_entry_s"][name] = entry
            res["final_deg"][name] = {
                g: [round(float(np.rad2deg(traj[-1, i])), 2) for i in ii] for g, ii in idx.items()
            }
            res["stopped_at_s"][name] = stop
            res["stop_reason"][name] = why
            res["max_image_error"][name] = float(f"{emax:.4g}")
    res["max_violation_rad_method_alone"]["none"] = res["max_violation_rad"]["none"]
    # the bare gradient secondary task (no stop rule, no guard), for comparison
    bare = GazeServo(
        h,
        chain,
        look_at_point(target),
        gain=gain,
        limits=GradientLimits(rho=0.1, beta=10.0, stop_rule=False),
        compensation=1.0,
        hard_limits=False,
        stall_time=None,
    )
    q, worst = q0, 0.0
    for k in range(ticks):
        q, st, _ = bare.step(q, dt, k * dt)
        worst = max(worst, float(violation(chain.get(q), chain.lower, chain.upper).max()))
        if st is TaskStatus.IMPOSSIBLE:
            break
    res["max_violation_rad_bare_gradient"] = round(worst, 6)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        ends = {k: target(v[0][-1]) for k, v in hist.items()}
        res["figure"] = str(plot(h, chain, idx, hist, out / "joint_limits_body.png", ends))
    return res


def _stick(ax, h, q, title, target=None):
    """Side view (X forward, Y up) of the skeleton: joint origins joined to parents."""
    m, d = h.model, h.model.createData()
    pin.forwardKinematics(m, d, q)
    for j in range(1, m.njoints):
        p = m.parents[j]
        if p == 0:
            continue
        a, b = d.oMi[p].translation, d.oMi[j].translation
        ax.plot([a[0], b[0]], [a[1], b[1]], "k-", lw=1.5)
    e = h.eyes_pose(q)
    ax.plot(e[0, 3], e[1, 3], "o", color="tab:green", ms=4)
    if target is not None:
        ax.plot(target[0], target[1], "*", color="tab:orange", ms=9)
    ax.arrow(e[0, 3], e[1, 3], 0.3 * e[0, 2], 0.3 * e[1, 2], color="tab:green", width=0.005)
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 0.8)
    ax.set_ylim(-1.0, 1.2)
    ax.set_title(title, fontsize=9)
    ax.grid(True, alpha=0.3)


def plot(h, chain, idx, hist, path: Path, hist_targets=None) -> Path:
    plt = pyplot()
    labels = {
        "none": "without limits",
        "gradient": "gradient, β = 10 + stop rule",
        "per_axis": "per-axis",
    }
    fig, axes = plt.subplots(2, 3, figsize=(13, 8), gridspec_kw={"height_ratios": [1.2, 1]})
    for col, (name, (t, traj, q, stop)) in enumerate(hist.items()):
        tgt = hist_targets[name] if hist_targets else None
        _stick(axes[0, col], h, q, f"({'abc'[col]}) {labels[name]}: end pose", tgt)
        ax = axes[1, col]
        for g, ii in idx.items():
            for j, i in enumerate(ii):
                ax.plot(
                    t,
                    np.rad2deg(traj[:, i]),
                    color=COLOURS[g],
                    lw=1.2,
                    ls="-" if j == 0 else "--",
                    label=chain.joint_names[i],
                )
        for deg in (EYES_DEG, BODY_DEG):
            ax.axhline(-deg, color="gray", lw=0.6, ls=":")
            ax.axhline(deg, color="gray", lw=0.6, ls=":")
        if stop is not None:
            ax.axvline(stop, color="r", lw=0.8, ls=":")
        ax.set_title(labels[name])
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    axes[1, 0].set_ylabel("joint angle (deg); limits ±28° eyes, ±45° neck, pelvis")
    axes[1, 0].legend(fontsize=7)
    fig.suptitle(
        "Joint limits: a point passing over the head (Fig 3.10); both methods alone keep the "
        "limits (gradient: with the thesis's stop rule)"
    )
    return save_figure(fig, path)


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, duration=8.0)
    res = run(out=args.out, duration=args.duration)
    for name, v in res["max_violation_rad"].items():
        print(
            f"{name:9s} worst violation {v:.4f} rad  zone entry {res['zone_entry_s'][name]}"
            f"  final {res['final_deg'][name]}"
        )
    report(res, args.json, res["figure"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
