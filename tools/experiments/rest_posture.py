"""Fig 3.21 — a long tracking test with and without the least-effort rest posture.

A 5-DoF chain (neck 3 + eyes 2, thesis §3.6.3) tracks a target moving on a
periodic figure-of-eight in front of the humanoid for ``ticks`` ticks (3 000 in the
thesis).
Without a secondary task the redundant joints drift (pseudo-inverse resolved rates
are not cyclic); with ``RestPosture`` (e2 = α (q − q_rest), rest = mid-range, eq
3.29–3.30) in the null space the posture stays natural. Reports the distance to
rest (rad) of both runs and the image error (the visual task is kept in both).

    .venv/bin/python tools/experiments/rest_posture.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parser, public, pyplot, report, save_figure  # noqa: E402

from servo.humanoid.gaze import GazeServo, look_at_point  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.humanoid.realism import RestPosture  # noqa: E402

PERIOD_S = 12.0  # the target's figure-of-eight repeats; at each period end it is dead ahead


def target_path(eye_centre: np.ndarray):
    """A figure-of-eight 1.2 m ahead, ±1.5 m across, ±0.6 m up and down
    (human.urdf axes: X forward, Y up, Z right); periodic, straight ahead at t = kT."""
    c = np.asarray(eye_centre, dtype=float)
    w = 2.0 * np.pi / PERIOD_S

    def p(t: float) -> np.ndarray:
        return c + np.array([1.2, 0.6 * np.sin(2.0 * w * t), 1.5 * np.sin(w * t)])

    return p


def run(
    ticks: int = 3000,
    dt: float = 0.04,
    alpha: float = 0.5,
    gain: float = 4.0,
    chain_name: str = "5dof",
    rest: str = "mid",
) -> dict:
    """Track the same periodic target twice (without / with rest posture).

    The distance to rest is sampled at the end of every period, when the target is
    back straight ahead: a posture that drifts is then visible as a growing distance
    although the eyes see exactly the same thing."""
    h = load_humanoid()
    chain = h.chain(chain_name)
    rest_task = RestPosture(alpha=alpha, rest=rest)
    q0 = h.q_neutral.copy()
    path = target_path(h.eyes_pose(q0)[:3, 3])
    per = int(round(PERIOD_S / dt))
    out: dict = {
        "ticks": ticks,
        "dt": dt,
        "alpha": alpha,
        "chain": chain_name,
        "rest": rest,
        "joints": list(chain.joint_names),
    }
    traces = {}
    for key, secondary in (("without", ()), ("with", (rest_task,))):
        servo = GazeServo(
            h, chain, look_at_point(path), gain=gain, secondary=secondary, compensation=1.0
        )
        q = q0.copy()
        dist, err, qs = [rest_task.distance(chain.get(q), chain)], [], [chain.get(q)]
        for k in range(ticks):
            q, status, info = servo.step(q, dt, k * dt)
            dist.append(rest_task.distance(chain.get(q), chain))
            err.append(info.error_norm)
            qs.append(chain.get(q))
        dist = np.array(dist)
        traces[key] = (dist, np.array(err), np.array(qs))
        out[key] = {
            "final_distance_to_rest_rad": float(dist[-1]),
            "distance_at_period_ends_rad": [float(v) for v in dist[::per]],
            "max_distance_rad": float(np.max(dist)),
            "mean_image_error": float(np.mean(err[len(err) // 20 :])),
            "final_posture_deg": [float(v) for v in np.degrees(qs[-1])],
        }
    out["_traces"] = traces
    return out


def plot(res: dict, out_dir: Path) -> list[str]:
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    tr = res["_traces"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    it = np.arange(res["ticks"] + 1)
    for key, style in (("without", "r-"), ("with", "b-")):
        axes[0].plot(it, tr[key][0], style, label=f"{key} rest posture")
        axes[1].semilogy(it[1:], np.maximum(tr[key][1], 1e-9), style, label=key)
    axes[0].set(
        xlabel="iteration", ylabel="‖q − q_rest‖ (rad)", title="Distance to rest (Fig 3.21)"
    )
    axes[0].legend()
    axes[1].set(xlabel="iteration", ylabel="‖s − s*‖", title="Image error (task kept)")
    names = res["joints"]
    x = np.arange(len(names))
    axes[2].bar(x - 0.2, np.degrees(tr["without"][2][-1]), 0.4, color="r", label="without")
    axes[2].bar(x + 0.2, np.degrees(tr["with"][2][-1]), 0.4, color="b", label="with")
    axes[2].set_xticks(x, names, rotation=30, ha="right", fontsize=7)
    axes[2].set(ylabel="deg", title=f"Posture at iteration {res['ticks']}")
    axes[2].legend()
    return [str(save_figure(fig, out_dir / "rest_posture.png", dpi=110))]


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument("--ticks", type=int, default=3000)
    a = ap.parse_args(argv)
    if a.ticks < 10:
        ap.error("--ticks must be >= 10")
    res = run(ticks=a.ticks)
    metrics = public(res, figures=plot(res, a.out))
    for key in ("without", "with"):
        print(
            f"{key:8s} rest posture: distance to rest at the end "
            f"{metrics[key]['final_distance_to_rest_rad']:.3f} rad, "
            f"mean image error {metrics[key]['mean_image_error']:.2e}"
        )
    report(metrics, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
