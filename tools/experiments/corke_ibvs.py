"""Corke's IBVS example (RVC3 §15.2.2) with Corke's conventions, through servo.compat.CORKE.

What a user of Peter Corke's machinevision-toolbox writes: ``CentralCamera.Default``
(f = 8 mm, 10 µm pixels, 1000×1000, principal point (500, 500)) at
``Trans(1, 1, −3)·Rz(0.6)``, four points ``mkgrid(2, side=0.5, pose=Tz(3))``, desired
image points ±200 px around the principal point, ``IBVS(lmbda=0.08, eterm=0.5)``: the
camera moves by the first-order ``pose ← pose·Delta(v)`` once per step and the run ends at
the step whose error is below 0.5 px (its twist applied).  With ``servo``:
``CameraParameters.from_focal``, ``camera.features(pixels)`` for s* and
``servo.compat.CORKE`` (first-order update, pixel stopping rule); the exact exponential
update (``CORKE.replace(update="exponential")``) is run beside it.  Metrics: the steps
(84, as the toolbox), the final camera position (near (0, 0, 2): the 0.5 m square seen
400 px wide at f = 800 px is 1 m ahead) and the final error in pixels; the tests compare
them with the toolbox itself (``tools/bench/servo_bench.py``'s peer).

    .venv/bin/python tools/experiments/corke_ibvs.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo import compat  # noqa: E402
from servo.camera import CameraParameters  # noqa: E402
from servo.features import Points  # noqa: E402
from servo.se3 import exp_so3, inv  # noqa: E402

CAMERA = CameraParameters.from_focal(8e-3, 10e-6, 1000, 1000)  # CentralCamera.Default
WMC0 = np.eye(4)
WMC0[:3, :3] = exp_so3([0.0, 0.0, 0.6])
WMC0[:3, 3] = (1.0, 1.0, -3.0)
P = np.array([[-0.25, -0.25, 3.0], [-0.25, 0.25, 3.0], [0.25, 0.25, 3.0], [0.25, -0.25, 3.0]])
DESIRED_PX = 200.0 * np.array([[-1, -1], [-1, 1], [1, 1], [1, -1]]) + (CAMERA.u0, CAMERA.v0)


def ibvs(convention: compat.Convention = compat.CORKE, max_iter: int = 1000) -> compat.Run:
    """The example, as a toolbox user writes it with servo."""
    task = compat.visual_task(Points(P), CAMERA.features(DESIRED_PX), convention, CAMERA)
    return compat.run(compat.servo(task, convention), inv(WMC0), convention, max_iter)


def run(histories: bool = False) -> dict:
    out: dict = {}
    hist = {}
    for label, conv in (("first_order", compat.CORKE),
                        ("exponential", compat.CORKE.replace(update="exponential"))):  # fmt: skip
        r = ibvs(conv)
        hist[label] = r
        out[label] = {
            "steps": r.iterations,
            "final_camera_position": [round(float(v), 9) for v in inv(r.cMo)[:3, 3]],
            "final_error_px": round(CAMERA.to_pixel_distance(float(np.linalg.norm(r.errors[-1]))),
                                    4),  # fmt: skip
        }
    a = np.array(out["first_order"]["final_camera_position"])
    b = np.array(out["exponential"]["final_camera_position"])
    out["update_gap_m"] = float(np.linalg.norm(a - b))
    if histories:
        out["_histories"] = hist
    return out


def plot(hist: dict, out: Path) -> list[Path]:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    ax = axes[0]
    for label, style in (("first_order", "-"), ("exponential", ":")):
        r = hist[label]
        uv = CAMERA.feature_pixels(r.values.reshape(-1)).reshape(len(r.values), -1, 2)
        for i in range(uv.shape[1]):
            ax.plot(uv[:, i, 0], uv[:, i, 1], style, color=f"C{i}", lw=1.2,
                    label=f"{label} update" if i == 0 else None)  # fmt: skip
    ax.plot(DESIRED_PX[:, 0], DESIRED_PX[:, 1], "k+", ms=12, label="desired")
    ax.set_xlim(0, CAMERA.width)
    ax.set_ylim(CAMERA.height, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("u (pixels)")
    ax.set_ylabel("v (pixels)")
    ax.set_title("image trajectories (RVC3 Fig. 15.9)")
    ax.legend(fontsize=8)
    ax = axes[1]
    for label in ("first_order", "exponential"):
        r = hist[label]
        e = [CAMERA.to_pixel_distance(float(np.linalg.norm(x))) for x in r.errors]
        ax.semilogy(e, lw=1.2, label=f"{label}: {r.iterations} steps")
    ax.axhline(0.5, color="k", lw=0.8, ls="--", label="eterm 0.5 px")
    ax.set_xlabel("step")
    ax.set_ylabel("‖e‖ (pixels)")
    ax.set_title("pixel error, λ = 0.08")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.suptitle("Corke's IBVS example with CameraParameters and servo.compat.CORKE")
    return [save_figure(fig, out / "corke_ibvs.png")]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv)
    res = run(histories=True)
    hist = res.pop("_histories")
    figs = plot(hist, args.out)
    for label in ("first_order", "exponential"):
        r = res[label]
        print(f"{label:12s} steps={r['steps']} final camera {r['final_camera_position']}")
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
