"""Thesis Fig 2.3: "see Monet's painting centred in the image" (§2.2.4.1).

The painting is a 0.8 × 0.6 m rectangle hung on a wall (the plane y = 0, facing
−y, centre at height 1.5 m); the task is four points (eq 2.9: an 8×6 matrix of
rank 6) to be seen at (a, b), (−a, b), (−a, −b), (a, −b) with a = 0.25, b = 0.1875
(normalised coordinates: the painting fills half the image width, seen
fronto-parallel from 1.6 m).  The camera starts 3.5 m away, off to the side, low
and rolled; all six degrees of freedom are constrained.  Figures as the thesis:
(a) the camera's image trajectories and a top view of the camera path,
(b) translation and (c) rotation velocities, (d) the errors of the four points.

    .venv/bin/python tools/experiments/monet.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Points  # noqa: E402
from servo.law import ConstantGain, Servo, TaskStatus, VisualTask  # noqa: E402
from servo.se3 import exp_se3, from_translation_thetau, inv, look_at  # noqa: E402

W, H = 0.8, 0.6
CENTER = np.array([0.0, 0.0, 1.5])
A, B = 0.25, 0.1875
# corners in the order of the desired image points (a, b), (−a, b), (−a, −b), (a, −b);
# seen from −y, image x is world +x and image y (down) is world −z
CORNERS = CENTER + np.array(
    [[W / 2, 0, -H / 2], [-W / 2, 0, -H / 2], [-W / 2, 0, H / 2], [W / 2, 0, H / 2]]
)
S_STAR = np.array([A, B, -A, B, -A, -B, A, -B])
START_EYE = np.array([1.8, -3.0, 0.9])
DT = 0.04


def start_pose() -> np.ndarray:
    """wMc: looking at a point 0.5 m left of the painting, rolled by 20°."""
    cMw = look_at(START_EYE, CENTER + [-0.5, 0.0, 0.2])
    roll = from_translation_thetau([0, 0, 0], [0, 0, np.radians(20.0)])
    return inv(roll @ cMw)


def run(max_steps: int = 600, gain: float = 0.6, precision: float = 1e-3) -> dict:
    task = VisualTask(Points(CORNERS), S_STAR, gain=ConstantGain(gain), precision=precision)
    servo = Servo(task, v_max=1.0, w_max=1.5)
    wMc = start_pose()
    hist = {"s": [], "e": [], "T": [], "eye": []}
    status = TaskStatus.RUNNING
    for _ in range(max_steps):
        r = servo.compute(inv(wMc))
        hist["s"].append(r.value)
        hist["e"].append(r.error)
        hist["eye"].append(wMc[:3, 3].copy())
        status = r.status
        if status is not TaskStatus.RUNNING:
            break
        hist["T"].append(r.twist)
        wMc = wMc @ exp_se3(r.twist, DT)
    e = np.array(hist["e"])
    z_axis = wMc[:3, 2]
    metrics = {
        "status": status.value,
        "steps": len(hist["T"]),
        "seconds": round(len(hist["T"]) * DT, 3),
        "initial_error": float(np.linalg.norm(e[0])),
        "final_error": float(np.linalg.norm(e[-1])),
        "final_distance_m": float(np.linalg.norm(wMc[:3, 3] - CENTER)),
        "final_axis_angle_deg": float(np.degrees(np.arccos(np.clip(z_axis @ [0, 1, 0], -1, 1)))),
        "max_speed_m_s": float(np.max(np.linalg.norm(np.array(hist["T"])[:, :3], axis=1))),
    }
    return {"metrics": metrics, "history": {k: np.array(v) for k, v in hist.items()}}


def plot(hist: dict, out: Path) -> Path:
    plt = pyplot()
    s, e, T, eye = hist["s"], hist["e"], hist["T"], hist["eye"]
    t = np.arange(len(T)) * DT
    te = np.arange(len(e)) * DT
    fig, ax = plt.subplots(2, 3, figsize=(13, 7.5))
    a = ax[0, 0]
    for i in range(4):
        a.plot(s[:, 2 * i], s[:, 2 * i + 1], lw=1)
    a.plot(*np.append(s[0].reshape(4, 2), s[:1, :2], 0).T, "o--", color="gray", label="start")
    a.plot(*np.append(S_STAR.reshape(4, 2), S_STAR[None, :2], 0).T, "k*-", label="desired")
    a.set_xlim(-0.6, 0.6)
    a.set_ylim(0.45, -0.45)
    a.set_aspect("equal")
    a.set_title("(a) camera view: image trajectories")
    a.legend(fontsize=7)
    a = ax[0, 1]
    a.plot(eye[:, 0], eye[:, 1], "g-", label="camera")
    a.plot(eye[0, 0], eye[0, 1], "go")
    a.plot([-W / 2, W / 2], [0, 0], "k-", lw=4, label="painting")
    a.set_aspect("equal")
    a.set_title("(a) top view")
    a.set_xlabel("x (m)")
    a.set_ylabel("y (m)")
    a.legend(fontsize=7)
    a = ax[0, 2]
    a.semilogy(te, np.linalg.norm(e, axis=1), "k-")
    a.set_title("‖e‖ (log scale)")
    a.set_xlabel("time (s)")
    a.grid(alpha=0.3, which="both")
    for a, sl, names, title in (
        (ax[1, 0], slice(0, 3), ("vx", "vy", "vz"), "(b) translation velocity (m/s)"),
        (ax[1, 1], slice(3, 6), ("ωx", "ωy", "ωz"), "(c) rotation velocity (rad/s)"),
    ):
        for k, n in zip(range(sl.start, sl.stop), names):
            a.plot(t, T[:, k], label=n)
        a.set_title(title)
        a.set_xlabel("time (s)")
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    a = ax[1, 2]
    for i in range(8):
        a.plot(te, e[:, i], lw=1)
    a.set_title("(d) image errors of the four points")
    a.set_xlabel("time (s)")
    a.grid(alpha=0.3)
    fig.suptitle("Positioning task relative to a rectangle (thesis Fig 2.3)")
    return save_figure(fig, out / "monet.png")


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(max_steps=120) if args.quick else run()
    path = plot(res["history"], args.out)
    m = res["metrics"]
    print(f"{m['status']} after {m['steps']} steps ({m['seconds']} s): error "
          f"{m['initial_error']:.3f} -> {m['final_error']:.2e}, distance "
          f"{m['final_distance_m']:.3f} m, axis angle {m['final_axis_angle_deg']:.2f} deg")
    report(m, args.json, path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
