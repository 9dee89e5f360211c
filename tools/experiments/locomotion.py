"""Fig 3.18 — walk toward a ball moving sideways, then side-step to keep the distance.

The gaze task is a point on the ball's centre, on the 13-DoF chain (root x, y, z +
10); the root translations' velocities come from the distance-keeping secondary
task (thesis eq 3.25–3.26) projected in the null space of the gaze task. The
locomotion module turns the requested root velocity into a walk (blend of the
forward / backward / side-step cycles, eq 3.27, time-warped to the requested speed,
eq 3.28); the gaze servo re-synchronises from the walking body every tick. Reports
the distance kept, the image error, which cycles were blended, and the **foot skate**
(horizontal world speed of the stance feet, Pinocchio FK).

    .venv/bin/python tools/experiments/locomotion.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, public, pyplot, report, save_figure  # noqa: E402

from servo.humanoid.gaze import GazeServo, look_at_point  # noqa: E402
from servo.humanoid.locomotion import (  # noqa: E402
    DistanceKeeping,
    Locomotion,
    foot_skate,
    root_velocity_request,
)
from servo.humanoid.model import load_humanoid  # noqa: E402


def run(
    seconds: float = 16.0,
    dt: float = 0.02,
    start_distance: float = 4.0,
    keep: float = 1.5,
    ball_speed: float = 0.3,
    gain: float = 3.0,
    weight: float = 1.0,
    saturation_m: float = 0.35,
) -> dict:
    h = load_humanoid()
    chain = h.chain("13dof")
    q = h.q_neutral.copy()
    eye0 = h.eyes_pose(q)[:3, 3]
    ball0 = eye0 + np.array([start_distance, -0.6, 0.0])

    def ball(t: float) -> np.ndarray:  # moves to the humanoid's right (+Z) from t = 0
        return ball0 + np.array([0.0, 0.0, ball_speed * t])

    keep_task = DistanceKeeping(h, chain, ball, keep, weight=weight, saturation_m=saturation_m)
    servo = GazeServo(
        h, chain, look_at_point(ball), gain=gain, secondary=(keep_task,), compensation=1.0
    )
    loco = Locomotion(h)
    data = h.model.createData()
    root_idx = chain.q_index[:3]
    rows = []
    feet = []
    prev_stance = {"right": True, "left": True}
    legs = []
    leg_idx = [h.q_index(f"right_{j}") for j in ("hip_Z", "knee_Z", "ankle_Z", "hip_X")]
    for k in range(int(round(seconds / dt))):
        t = k * dt
        q_servo, status, info = servo.step(q, dt, t)
        v_req = root_velocity_request(chain, info.qdot)
        q_servo[root_idx] = q[root_idx]  # the locomotion module owns the root
        q_new, li = loco.step(q_servo, v_req, dt)
        both = {s: li.stance[s] and prev_stance[s] for s in li.stance}
        skate = foot_skate(h, q, q_new, dt, both, data)
        prev_stance = dict(li.stance)
        q = q_new
        pin.framesForwardKinematics(h.model, data, q)
        feet.append(
            [
                data.oMf[h.model.getFrameId(f"{s}_foot")].translation.copy()
                for s in ("right", "left")
            ]
        )
        legs.append(np.degrees(q[leg_idx]))
        off = ball(t + dt) - q[root_idx]
        off[1] = 0.0
        b = li.blend
        fwd_w = 0.0
        side_w = 0.0
        if b is not None and li.walking:
            names = [loco.cycles[b.i].name, loco.cycles[b.j].name]
            for nm, w in zip(names, (b.k, 1 - b.k)):
                if nm in ("forward", "backward"):
                    fwd_w += w
                else:
                    side_w += w
        rows.append(
            (
                t,
                float(np.linalg.norm(off)),
                info.error_norm,
                skate,
                *li.root_velocity,
                float(li.walking),
                fwd_w,
                side_w,
                float(li.stance["right"]),
                float(li.stance["left"]),
                *q[root_idx],
            )
        )
    R = np.array(rows)
    t, dist, err, skate = R[:, 0], R[:, 1], R[:, 2], R[:, 3]
    vel = R[:, 4:7]
    walking, fwd_w, side_w = R[:, 7], R[:, 8], R[:, 9]
    n = len(t)
    early = slice(int(0.5 / dt), int(3.0 / dt))
    late = slice(int(0.6 * n), n)
    stance_any = (R[:, 10] + R[:, 11]) > 0
    return {
        "seconds": seconds,
        "dt": dt,
        "keep_distance_m": keep,
        "start_distance_m": float(dist[0]),
        "final_distance_m": float(dist[-1]),
        "mean_abs_distance_error_last_40pct_m": float(np.mean(np.abs(dist[late] - keep))),
        "max_image_error": float(np.max(err[int(1.0 / dt) :])),
        "mean_image_error": float(np.mean(err[int(1.0 / dt) :])),
        "forward_weight_early": float(np.mean(fwd_w[early])),
        "side_weight_late": float(np.mean(side_w[late])),
        "max_foot_skate_m_s": float(np.max(skate[stance_any])),
        "mean_foot_skate_m_s": float(np.mean(skate[stance_any])),
        "walking_fraction": float(np.mean(walking)),
        "_t": t,
        "_dist": dist,
        "_err": err,
        "_skate": skate,
        "_vel": vel,
        "_fwd": fwd_w,
        "_side": side_w,
        "_root": R[:, 12:15],
        "_feet": np.array(feet),
        "_ball": np.array([ball(x) for x in t]),
        "_legs": np.array(legs),
        "right_leg_range_deg": {
            j: [float(np.min(c)), float(np.max(c))]
            for j, c in zip(("hip_Z", "knee_Z", "ankle_Z", "hip_X"), np.array(legs).T)
        },
    }


def plot(res: dict, out_dir: Path) -> list[str]:
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    t = res["_t"]
    fig, ax = plt.subplots(1, 4, figsize=(19, 4.2))
    ax[0].plot(res["_ball"][:, 2], res["_ball"][:, 0], "r-", label="ball")
    ax[0].plot(res["_root"][:, 2], res["_root"][:, 0], "k-", label="pelvis")
    for k, (c, lab) in enumerate((("b", "right foot"), ("g", "left foot"))):
        f = res["_feet"][:, k]
        ax[0].plot(f[:, 2], f[:, 0], c + ".", ms=2, label=lab)
    ax[0].set(xlabel="Z (right, m)", ylabel="X (forward, m)", title="Top view (Fig 3.18)")
    ax[0].axis("equal")
    ax[0].legend(fontsize=8)
    ax[1].plot(t, res["_dist"], "k-", label="distance to ball (m)")
    ax[1].axhline(res["keep_distance_m"], color="0.6", ls=":")
    ax[1].plot(t, res["_fwd"], "b-", label="forward/backward cycle weight")
    ax[1].plot(t, res["_side"], "g-", label="side-step cycle weight")
    ax[1].set(xlabel="time (s)", title="Distance kept; walk cycles blended (eq 3.27)")
    ax[1].legend(fontsize=8)
    ax[2].semilogy(t, np.maximum(res["_skate"], 1e-12), "m-", lw=0.8)
    ax[2].axhline(0.01, color="r", ls=":", label="1 cm/s (visible sliding)")
    ax[2].set(xlabel="time (s)", ylabel="stance foot speed (m/s)", title="Foot skate")
    ax[2].legend(fontsize=8)
    for k, (lab, c) in enumerate(
        (("hip flexion", "b"), ("knee flexion", "r"), ("ankle", "g"), ("hip abduction", "m"))
    ):
        ax[3].plot(t, res["_legs"][:, k], c + "-", lw=1, label=lab)
    ax[3].set(xlabel="time (s)", ylabel="deg", title="Right leg joints (procedural cycles)")
    ax[3].legend(fontsize=8)
    return [str(save_figure(fig, out_dir / "locomotion.png", dpi=110))]


def main(argv=None) -> int:
    a = parse(__doc__, __file__, argv)
    res = run()
    m = public(res, figures=plot(res, a.out))
    print(
        f"distance {m['start_distance_m']:.2f} → {m['final_distance_m']:.2f} m "
        f"(keep {m['keep_distance_m']}), forward weight early {m['forward_weight_early']:.2f}, "
        f"side weight late {m['side_weight_late']:.2f}, max foot skate "
        f"{m['max_foot_skate_m_s']:.2e} m/s, max image error {m['max_image_error']:.2e}"
    )
    report(m, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
