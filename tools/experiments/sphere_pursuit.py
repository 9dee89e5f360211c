"""Thesis Fig 2.5: pursuit of a moving sphere seen centred at a constant image size (§2.2.4.3).

A sphere (radius 0.3 m) travels at 0.5 m/s along a path that turns twice (east,
north, east again).  The task is the sphere's ellipse ``(xc, yc, n20, n11, n02)``
(Annex B) kept at its value for a camera 3 m away looking at the centre: it
constrains three degrees of freedom including the translation along the optical
axis, so the camera follows the sphere at a fixed distance.  Without
compensation (α = 0) the sphere lags behind its desired image position (the
tracking error of §2.2.4.2) and the distance drifts; with α = 1 the camera keeps
the sphere centred at 3 m, and only two brief deviations remain, at the two
changes of direction (the velocity jump is known one tick late) — the thesis's
Fig 2.5 observation.  Figures: top view of the sphere and camera paths, camera views of the
ellipse, image error and camera–sphere distance against time.

    .venv/bin/python tools/experiments/sphere_pursuit.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Sphere, object_twist_in_camera  # noqa: E402
from servo.law import Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, from_translation_thetau, inv, look_at  # noqa: E402

RADIUS = 0.3
DISTANCE = 3.0
SPEED = 0.5
WAYPOINTS = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [3.0, 3.0, 1.0], [6.0, 3.0, 1.0]])
DT = 0.04
LAMBDA = 1.0
ALPHAS = (0.0, 1.0)


def sphere_motion(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity (world) at time t along the waypoints, constant speed."""
    seg = np.diff(WAYPOINTS, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    d = SPEED * t
    for start, v, length in zip(WAYPOINTS[:-1], seg, lengths):
        if d <= length:
            u = v / length
            return start + u * d, u * SPEED
        d -= length
    return WAYPOINTS[-1].copy(), np.zeros(3)


def duration() -> float:
    return float(np.linalg.norm(np.diff(WAYPOINTS, axis=0), axis=1).sum() / SPEED)


def simulate(alpha: float, steps: int | None = None) -> dict:
    n = int(round(duration() / DT)) if steps is None else steps
    feature = Sphere([0.0, 0.0, 0.0], RADIUS)
    s_star = feature.value(from_translation_thetau([0, 0, DISTANCE], [0, 0, 0]))
    task = VisualTask(feature, s_star, gain=LAMBDA)
    servo = Servo(task, alpha=alpha)
    p0, _ = sphere_motion(0.0)
    wMc = inv(look_at(p0 + [0.0, -DISTANCE, 0.0], p0))
    hist = {"t": [], "s": [], "e": [], "dist": [], "eye": [], "sphere": [], "status": []}
    for k in range(n):
        t = k * DT
        p, v = sphere_motion(t)
        wMo = np.eye(4)
        wMo[:3, 3] = p
        cMw = inv(wMc)
        r = servo.compute(cMw @ wMo, t, v_obj=object_twist_in_camera(cMw, v, point=p))
        for key, val in (("t", t), ("s", r.value), ("e", r.error), ("eye", wMc[:3, 3].copy()),
                         ("sphere", p), ("dist", np.linalg.norm(p - wMc[:3, 3])),
                         ("status", r.status.value)):
            hist[key].append(val)
        wMc = wMc @ exp_se3(r.twist, DT)
    out = {k: np.array(v) for k, v in hist.items()}
    out["s_star"] = s_star
    return out


def run(steps: int | None = None) -> dict:
    metrics, hist = {}, {}
    for a in ALPHAS:
        h = simulate(a, steps)
        centre = np.linalg.norm(h["e"][:, :2], axis=1)
        size = np.sqrt(h["s"][:, 2] / h["s_star"][2]) - 1.0  # relative image radius change
        metrics[f"alpha_{a:g}"] = {
            "peak_centre_error": float(centre.max()),
            "final_centre_error": float(centre[-1]),
            "max_distance_deviation_m": float(np.max(np.abs(h["dist"] - DISTANCE))),
            "max_relative_size_change": float(np.max(np.abs(size))),
            "impossible_ticks": int(np.sum(h["status"] == "impossible")),
        }
        hist[a] = h
    return {"metrics": metrics, "history": hist}


def _ellipse(s, k=60):
    N = np.array([[s[2], s[3]], [s[3], s[4]]])
    w, V = np.linalg.eigh(N)
    t = np.linspace(0, 2 * np.pi, k)
    circle = np.stack([np.cos(t), np.sin(t)])
    return (V @ (2.0 * np.sqrt(np.maximum(w, 0))[:, None] * circle)).T + s[:2]


def plot(hist: dict, out: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    a = ax[0, 0]
    h0 = hist[ALPHAS[0]]
    a.plot(h0["sphere"][:, 0], h0["sphere"][:, 1], "r-", lw=2, label="sphere")
    for alpha, style in zip(ALPHAS, ("g-", "b--")):
        h = hist[alpha]
        a.plot(h["eye"][:, 0], h["eye"][:, 1], style, label=f"camera α = {alpha:g}")
    idx = np.linspace(0, len(h0["t"]) - 1, 9).astype(int)
    for i in idx:
        a.plot(*np.stack([h0["eye"][i, :2], h0["sphere"][i, :2]]).T, ":", color="gray", lw=0.8)
    a.set_aspect("equal")
    a.set_title("top view (dotted: lines of sight, α = 0)")
    a.set_xlabel("x (m)")
    a.set_ylabel("y (m)")
    a.legend(fontsize=8)
    a = ax[0, 1]
    cmap = plt.get_cmap("viridis")
    for j, i in enumerate(idx):
        a.plot(*_ellipse(h0["s"][i]).T, color=cmap(j / len(idx)), lw=1)
    a.plot(*_ellipse(h0["s_star"]).T, "k--", lw=1.5, label="desired")
    a.set_xlim(-0.4, 0.4)
    a.set_ylim(0.3, -0.3)
    a.set_aspect("equal")
    a.set_title("camera views of the sphere (α = 0, colour = time)")
    a.legend(fontsize=8)
    a = ax[1, 0]
    for alpha, style in zip(ALPHAS, ("g-", "b--")):
        h = hist[alpha]
        a.plot(h["t"], np.linalg.norm(h["e"][:, :2], axis=1), style, label=f"α = {alpha:g}")
    a.set_title("image error of the sphere's centre")
    a.set_xlabel("time (s)")
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    a = ax[1, 1]
    for alpha, style in zip(ALPHAS, ("g-", "b--")):
        h = hist[alpha]
        a.plot(h["t"], h["dist"], style, label=f"α = {alpha:g}")
    a.axhline(DISTANCE, color="k", lw=0.8)
    a.set_title("camera–sphere distance (m)")
    a.set_xlabel("time (s)")
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
    fig.suptitle("Pursuit of a sphere at constant image size (thesis Fig 2.5)")
    return save_figure(fig, out / "sphere_pursuit.png")


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(steps=60) if args.quick else run()
    path = plot(res["history"], args.out)
    for k, m in res["metrics"].items():
        print(f"{k:8s} peak centre error {m['peak_centre_error']:.2e}, distance within "
              f"{m['max_distance_deviation_m']:.3f} m, size within "
              f"{100 * m['max_relative_size_change']:.2f} %")
    report(res["metrics"], args.json, path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
