"""Fig 3.15–3.17 — transitions between gaze tasks.

(1) Three balls looked at in turn (thesis Fig 3.15–3.16): the virtual target moves
from one ball to the next by **polar interpolation around the body** (sigmoid α
over τ, §3.4.2.3) — the path circles the humanoid instead of crossing it, stays in
front of the image plane (validity test), and the mean image error stays small and
nearly constant during each transition (a lag error: the servo does not compensate
the virtual target's motion, as in the thesis). The third ball is *behind* the
humanoid's image plane when the second transition starts: without interpolation it
could not be looked at. A straight-line interpolation is run for comparison
(its path enters the body's zone).
(2) Point → sphere in 1 s (Fig 3.17): the point is embedded as a sphere of radius
0 (eq 3.24) and features, desired features and interaction matrices are morphed
(eq 3.17–3.20); compared with a hard switch (velocity jump).

    .venv/bin/python tools/experiments/transitions.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parser, public, pyplot, report, save_figure  # noqa: E402

from servo.features import Point, Sphere  # noqa: E402
from servo.humanoid.gaze import GazeServo, look_at_point  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.humanoid.transitions import (  # noqa: E402
    BodyFrame,
    PolarTargetTransition,
    blend_weight,
    in_front_of_image_plane,
    morph,
    morph_velocity,
    point_as_sphere,
)


def _cMw(oMe: np.ndarray) -> np.ndarray:
    R, c = oMe[:3, :3], oMe[:3, 3]
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R.T, -R.T @ c
    return M


class Sequence3:
    """Ball 1 until t1, polar transition to ball 2 over τ, hold, then to ball 3."""

    def __init__(self, balls, body, t1, t2, tau, linear=False, steepness=2.0):
        self.balls, self.t1, self.t2, self.tau, self.linear = balls, t1, t2, tau, linear
        self.tr = [
            PolarTargetTransition(balls[0], balls[1], t1, tau, body, steepness=steepness),
            PolarTargetTransition(balls[1], balls[2], t2, tau, body, steepness=steepness),
        ]

    def __call__(self, t: float) -> np.ndarray:
        tr = self.tr[0] if t < self.t2 else self.tr[1]
        if self.linear:
            a = tr.alpha(t)
            return a * tr.p1 + (1 - a) * tr.p2
        return tr.target(t)[0]


def three_balls(dt=0.02, seconds=12.0, tau=2.5, gain=10.0, linear=False) -> dict:
    h = load_humanoid()
    chain = h.chain("10dof")
    q = h.q_neutral.copy()
    chest = (
        h.frame_pose(q, "middle_thoracic_Y")[:3, 3]
        if h.model.existFrame("middle_thoracic_Y")
        else h.eyes_pose(q)[:3, 3]
    )
    body = BodyFrame.make(chest, h.up, h.forward)
    eye = h.eyes_pose(q)[:3, 3]
    balls = [
        eye + np.array([1.2, -0.3, -0.8]),  # ahead, left, a bit low
        eye + np.array([0.9, -0.5, 0.9]),  # ahead right
        eye + np.array([-0.5, -0.2, -1.2]),  # to the left and BEHIND the eyes
    ]
    t1, t2 = 3.0, 7.0
    seq = Sequence3(balls, body, t1, t2, tau, linear)
    servo = GazeServo(h, chain, look_at_point(seq), gain=gain)
    ts, err, valid, min_r, path = [], [], [], [], []
    status_names = []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        p = seq(t)
        oMe = h.eyes_pose(q)
        valid.append(in_front_of_image_plane(oMe, p))
        min_r.append(float(np.linalg.norm((p - chest) - ((p - chest) @ h.up) * h.up)))
        path.append(p)
        q, status, info = servo.step(q, dt, t)
        ts.append(t)
        err.append(info.error_norm)
        status_names.append(status.value)
    ts, err = np.array(ts), np.array(err)

    def window(a, b):
        m = (ts >= a) & (ts < b)
        return err[m]

    during1 = window(t1 + 0.25 * tau, t1 + 0.75 * tau)
    during2 = window(t2 + 0.25 * tau, t2 + 0.75 * tau)
    return {
        "t": ts,
        "error": err,
        "path": np.array(path),
        "valid": np.array(valid),
        "min_horizontal_radius": np.array(min_r),
        "ball3_behind_image_plane_at_start": not in_front_of_image_plane(
            h.eyes_pose(h.q_neutral), balls[2]
        ),
        "mean_error_transition1": float(np.mean(during1)),
        "mean_error_transition2": float(np.mean(during2)),
        "spread_transition1": float(np.std(during1) / max(np.mean(during1), 1e-12)),
        "spread_transition2": float(np.std(during2) / max(np.mean(during2), 1e-12)),
        "initial_error": float(err[0]),
        "final_error": float(err[-1]),
        "all_targets_valid": bool(np.all(valid)),
        "impossible_ticks": int(sum(s == "impossible" for s in status_names)),
        "closest_approach_m": float(np.min(min_r)),
        "t1": t1,
        "t2": t2,
        "tau": tau,
    }


def point_to_sphere(dt=0.01, seconds=3.0, tau=1.0, gain=3.0, hard=False) -> dict:
    """Look at a point, then from t=0.5 s morph into a sphere task on another ball."""
    h = load_humanoid()
    chain = h.chain("5dof")
    q = h.q_neutral.copy()
    eye = h.eyes_pose(q)[:3, 3]
    p_point = eye + np.array([2.0, 0.0, 0.0])  # already centred at start
    c_ball, r_ball = eye + np.array([1.6, 0.25, -0.7]), 0.12
    ball = Sphere(c_ball, r_ball)
    depth = float(np.linalg.norm(c_ball - eye))
    s2_star = Sphere((0.0, 0.0, depth), r_ball).value(np.eye(4))  # centred, same distance
    t_start = 0.5
    ts, err_final, qd_jump, qdots = [], [], [], []
    prev = None
    for k in range(int(round(seconds / dt))):
        t = k * dt
        oMe, J = chain.pose_and_jacobian(q)
        cMw = _cMw(oMe)
        xy = Point(p_point).value(cMw)
        z = float((cMw[:3, :3] @ p_point + cMw[:3, 3])[2])
        s1, L1 = point_as_sphere(xy, z, 5)  # eq 3.24
        s1_star = np.zeros(5)
        s2, L2 = ball.value_and_interaction(cMw)
        a = (1.0 if t < t_start else 0.0) if hard else blend_weight(t, t_start, tau)
        s3, s3s, L3 = morph(s1, s2, a), morph(s1_star, s2_star, a), morph(L1, L2, a)
        qdot = morph_velocity(L3, J, s3, s3s, gain)  # eq 3.20
        qdot = np.clip(qdot, -chain.velocity_limit, chain.velocity_limit)
        if prev is not None:
            qd_jump.append(float(np.max(np.abs(qdot - prev))))
        prev = qdot
        qdots.append(qdot)
        q = chain.set(q, np.clip(chain.get(q) + qdot * dt, chain.lower, chain.upper))
        ts.append(t)
        err_final.append(float(np.linalg.norm(s2 - s2_star)))
    return {
        "t": np.array(ts),
        "sphere_error": np.array(err_final),
        "max_velocity_jump_rad_s": float(np.max(qd_jump)),
        "final_sphere_error": float(err_final[-1]),
        "qdot": np.array(qdots),
        "tau": tau,
        "t_start": t_start,
    }


def run(seconds: float = 12.0, dt: float = 0.02) -> dict:
    polar = three_balls(dt=dt, seconds=seconds)
    linear = three_balls(dt=dt, seconds=seconds, linear=True)
    morph_res = point_to_sphere()
    hard = point_to_sphere(hard=True)
    keys = [k for k, v in polar.items() if not isinstance(v, np.ndarray)]
    return {
        "polar": {k: polar[k] for k in keys},
        "linear": {k: linear[k] for k in keys},
        "point_to_sphere": {
            "tau_s": morph_res["tau"],
            "final_sphere_error": morph_res["final_sphere_error"],
            "max_velocity_jump_rad_s": morph_res["max_velocity_jump_rad_s"],
            "hard_switch_max_velocity_jump_rad_s": hard["max_velocity_jump_rad_s"],
        },
        "_polar": polar,
        "_linear": linear,
        "_morph": morph_res,
        "_hard": hard,
    }


def plot(res: dict, out_dir: Path) -> list[str]:
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    P, Lr = res["_polar"], res["_linear"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    ax[0].semilogy(P["t"], np.maximum(P["error"], 1e-9), "b-", label="polar interpolation")
    ax[0].semilogy(Lr["t"], np.maximum(Lr["error"], 1e-9), "r:", label="linear (3D) interpolation")
    for t0 in (P["t1"], P["t2"]):
        ax[0].axvspan(t0, t0 + P["tau"], color="0.9")
    ax[0].set(xlabel="time (s)", ylabel="image error ‖s − s*‖", title="Three balls (Fig 3.16)")
    ax[0].legend(fontsize=8)
    # top view of the target paths (X forward, Z right): the polar path circles the body
    for R, style, lab in ((P, "b-", "polar"), (Lr, "r:", "linear")):
        ax[1].plot(R["path"][:, 2], R["path"][:, 0], style, label=lab)
    ax[1].plot([0], [0], "ko", ms=12, label="body")
    ax[1].set(
        xlabel="Z (right, m)", ylabel="X (forward, m)", title="Target paths, top view (Fig 3.14)"
    )
    ax[1].axis("equal")
    ax[1].legend(fontsize=8)
    M, H = res["_morph"], res["_hard"]
    ax[2].plot(M["t"], np.abs(M["qdot"]).max(axis=1), "b-", label="morph τ = 1 s")
    ax[2].plot(H["t"], np.abs(H["qdot"]).max(axis=1), "r:", label="hard switch")
    ax[2].axvspan(M["t_start"], M["t_start"] + M["tau"], color="0.9")
    ax[2].set(xlabel="time (s)", ylabel="max |q̇| (rad/s)", title="Point → sphere (Fig 3.17)")
    ax[2].legend(fontsize=8)
    return [str(save_figure(fig, out_dir / "transitions.png", dpi=110))]


def main(argv=None) -> int:
    a = parser(__doc__, __file__).parse_args(argv)
    res = run()
    figs = plot(res, a.out)
    m = public(res)
    m["figures"] = figs
    p = m["polar"]
    print(
        f"polar: mean image error during transitions {p['mean_error_transition1']:.4f}, "
        f"{p['mean_error_transition2']:.4f} (initial {p['initial_error']:.3f}); "
        f"closest approach {p['closest_approach_m']:.2f} m (linear "
        f"{m['linear']['closest_approach_m']:.2f} m); point→sphere velocity jump "
        f"{m['point_to_sphere']['max_velocity_jump_rad_s']:.3f} rad/s vs hard "
        f"{m['point_to_sphere']['hard_switch_max_velocity_jump_rad_s']:.3f}"
    )
    report(m, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
