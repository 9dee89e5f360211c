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
(3) Chain switch 5 → 10 DoF in the middle of a look (eq 3.16), against ``set_chain``.

Every transition is the servo's own (``GazeServo.transition_to``, run inside
``GazeServo.step``: joint limits, velocity limits and statuses apply as on any tick);
the experiment only says when to start one.

    .venv/bin/python tools/experiments/transitions.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, public, pyplot, report, save_figure  # noqa: E402

from servo.features import Sphere  # noqa: E402
from servo.humanoid.gaze import GazeServo, look_at_point, look_from_distance  # noqa: E402
from servo.humanoid.limits import PerAxisLimits, violation  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.humanoid.transitions import BodyFrame, in_front_of_image_plane  # noqa: E402


def _cMw(oMe: np.ndarray) -> np.ndarray:
    R, c = oMe[:3, :3], oMe[:3, 3]
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R.T, -R.T @ c
    return M


def _looked_at(servo: GazeServo, t: float) -> np.ndarray:
    """The 3D point the servo is looking at: the transition's virtual target, else the
    task's point."""
    vt = servo.virtual_target(t)
    return vt[0] if vt is not None else servo.task.feature_at(t).points[0]


def three_balls(dt=0.02, seconds=12.0, tau=2.5, gain=10.0, linear=False) -> dict:
    """Look at three balls in turn; each change is ``GazeServo.transition_to(…,
    path="polar")`` (or ``"linear"``), α almost a ramp (steepness 2)."""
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
    path = "linear" if linear else "polar"
    servo = GazeServo(h, chain, look_at_point(balls[0]), gain=gain)
    ts, err, valid, min_r, track = [], [], [], [], []
    status_names = []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        for t_switch, ball in ((t1, balls[1]), (t2, balls[2])):
            if abs(t - t_switch) < 0.5 * dt:
                servo.transition_to(
                    look_at_point(ball), tau=tau, path=path, body=body, steepness=2.0
                )
        oMe = h.eyes_pose(q)
        q, status, info = servo.step(q, dt, t)
        p = _looked_at(servo, t)
        valid.append(in_front_of_image_plane(oMe, p))
        min_r.append(float(np.linalg.norm((p - chest) - ((p - chest) @ h.up) * h.up)))
        track.append(p)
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
        "path": np.array(track),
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
    """Look at a point, then from t = 0.5 s go to a sphere task on another ball:
    ``transition_to`` embeds the point as a sphere of radius 0 (eq 3.24) and morphs
    features, desired features and L over τ (eq 3.17–3.20); ``hard``: ``set_task``."""
    h = load_humanoid()
    chain = h.chain("5dof")
    q = h.q_neutral.copy()
    eye = h.eyes_pose(q)[:3, 3]
    p_point = eye + np.array([2.0, 0.0, 0.0])  # already centred at start
    c_ball, r_ball = eye + np.array([1.6, 0.25, -0.7]), 0.12
    ball = Sphere(c_ball, r_ball)
    depth = float(np.linalg.norm(c_ball - eye))
    sphere_task = look_from_distance(c_ball, r_ball, depth)  # centred, same distance
    s2_star = sphere_task.desired
    # a 5-DoF chain barely changes the sphere's size: directions under 1e-3 σ_max dropped
    servo = GazeServo(h, chain, look_at_point(p_point), gain=gain, rank_tol=1e-3)
    t_start = 0.5
    ts, err_final, qd_jump, qdots, statuses = [], [], [], [], []
    prev = None
    for k in range(int(round(seconds / dt))):
        t = k * dt
        if abs(t - t_start) < 0.5 * dt:
            if hard:
                servo.set_task(sphere_task)
            else:
                servo.transition_to(sphere_task, tau=tau)
        q_new, status, _ = servo.step(q, dt, t)
        qdot = (chain.get(q_new) - chain.get(q)) / dt
        q = q_new
        if prev is not None:
            qd_jump.append(float(np.max(np.abs(qdot - prev))))
        prev = qdot
        qdots.append(qdot)
        statuses.append(status.value)
        ts.append(t)
        s2 = ball.value(_cMw(h.eyes_pose(q)))
        err_final.append(float(np.linalg.norm(s2 - s2_star)))
    return {
        "t": np.array(ts),
        "sphere_error": np.array(err_final),
        "max_velocity_jump_rad_s": float(np.max(qd_jump)),
        "final_sphere_error": float(err_final[-1]),
        "impossible_ticks": int(sum(s == "impossible" for s in statuses)),
        "qdot": np.array(qdots),
        "tau": tau,
        "t_start": t_start,
    }


def chain_switch(dt=0.01, seconds=1.2, tau=0.5, gain=3.0, hard=False) -> dict:
    """5-DoF → 10-DoF in the middle of a look (eq 3.16, ``transition_to(chain=…)``;
    ``hard``: ``set_chain``), per-axis joint limits on."""
    h = load_humanoid()
    q = h.q_neutral.copy()
    tgt = h.eyes_pose(q)[:3, 3] + np.array([1.5, 0.4, -1.2])
    servo = GazeServo(h, "5dof", look_at_point(tgt), gain=gain, limits=PerAxisLimits())
    c10 = h.chain("10dof")
    t_switch = 0.3
    ts, speed, err, worst = [], [], [], 0.0
    for k in range(int(round(seconds / dt))):
        t = k * dt
        if abs(t - t_switch) < 0.5 * dt:
            servo.set_chain("10dof") if hard else servo.transition_to(chain="10dof", tau=tau)
        q_new, _, info = servo.step(q, dt, t)
        speed.append((c10.get(q_new) - c10.get(q)) / dt)
        q = q_new
        worst = max(worst, float(violation(c10.get(q), c10.lower, c10.upper).max()))
        ts.append(t)
        err.append(info.error_norm)
    speed = np.array(speed)
    return {
        "t": np.array(ts),
        "qdot": speed,
        "error": np.array(err),
        "max_velocity_jump_rad_s": float(np.abs(np.diff(speed, axis=0)).max()),
        "max_violation_rad": worst,
        "t_switch": t_switch,
        "tau": tau,
    }


def run(seconds: float = 12.0, dt: float = 0.02) -> dict:
    polar = three_balls(dt=dt, seconds=seconds)
    linear = three_balls(dt=dt, seconds=seconds, linear=True)
    morph_res = point_to_sphere()
    hard = point_to_sphere(hard=True)
    switch, switch_hard = chain_switch(), chain_switch(hard=True)
    keys = [k for k, v in polar.items() if not isinstance(v, np.ndarray)]
    return {
        "chain_switch_5_to_10dof": {
            "tau_s": switch["tau"],
            "max_velocity_jump_rad_s": switch["max_velocity_jump_rad_s"],
            "instant_switch_max_velocity_jump_rad_s": switch_hard["max_velocity_jump_rad_s"],
            "max_violation_rad": switch["max_violation_rad"],
            "final_error": float(switch["error"][-1]),
        },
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
        "_switch": switch,
        "_switch_hard": switch_hard,
    }


def plot(res: dict, out_dir: Path) -> list[str]:
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    P, Lr = res["_polar"], res["_linear"]
    fig, ax = plt.subplots(1, 4, figsize=(20, 4.2))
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
    S, SH = res["_switch"], res["_switch_hard"]
    ax[3].plot(S["t"], np.abs(S["qdot"]).max(axis=1), "b-", label="transition_to, τ = 0.5 s")
    ax[3].plot(SH["t"], np.abs(SH["qdot"]).max(axis=1), "r:", label="set_chain (instant)")
    ax[3].axvspan(S["t_switch"], S["t_switch"] + S["tau"], color="0.9")
    ax[3].set(xlabel="time (s)", ylabel="max |q̇| (rad/s)", title="Chain 5 → 10 DoF (eq 3.16)")
    ax[3].legend(fontsize=8)
    return [str(save_figure(fig, out_dir / "transitions.png", dpi=110))]


def main(argv=None) -> int:
    a = parse(__doc__, __file__, argv)
    res = run()
    m = public(res, figures=plot(res, a.out))
    p = m["polar"]
    print(
        f"polar: mean image error during transitions {p['mean_error_transition1']:.4f}, "
        f"{p['mean_error_transition2']:.4f} (initial {p['initial_error']:.3f}); "
        f"closest approach {p['closest_approach_m']:.2f} m (linear "
        f"{m['linear']['closest_approach_m']:.2f} m); point→sphere velocity jump "
        f"{m['point_to_sphere']['max_velocity_jump_rad_s']:.3f} rad/s vs hard "
        f"{m['point_to_sphere']['hard_switch_max_velocity_jump_rad_s']:.3f}; chain 5→10 "
        f"velocity jump {m['chain_switch_5_to_10dof']['max_velocity_jump_rad_s']:.3f} vs "
        f"instant {m['chain_switch_5_to_10dof']['instant_switch_max_velocity_jump_rad_s']:.3f}"
    )
    report(m, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
