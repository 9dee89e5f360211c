"""ViSP's IBVS tutorial in pixels, with a ViSP camera and the ViSP-compatible configuration.

What a ViSP user writes (tutorial-ibvs-4pts): a ``vpCameraParameters(px, py, u0, v0)``
camera, four points whose desired image is given in pixels, ``vpServo`` with λ = 0.5
and ``vpSimulatorCamera`` (dt = 0.04 s, 0.2 m/s and 0.7 rad/s saturation, stop at the
first ‖e‖² < 1e-4).  With ``servo``: ``CameraParameters`` (ViSP's names),
``camera.features(pixels)`` for s*, ``servo.compat.VISP`` for the rest, in a few lines
(``ibvs`` below).  The camera is 640×480, px = py = 800, (u0, v0) = (320, 240): the
desired pixels are those of the tutorial's desired pose cdMo = (0, 0, 0.75), so the counts
must be ViSP's: 191 / 211 / 203 (current / desired / mean interaction matrix, constant
λ), 91 / 101 / 96 (adaptive gain 4, 0.4, 30).  The depth of the desired features (L*,
"desired" and "mean") is 0.75 m, as ViSP's ``pd.buildFrom(x, y, Z)``.

    .venv/bin/python tools/experiments/visp_camera.py --out DIR [--json]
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
from servo.law import AdaptiveGain  # noqa: E402
from servo.se3 import from_translation_thetau  # noqa: E402

CAMERA = CameraParameters(px=800, py=800, u0=320, v0=240, width=640, height=480)
SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
CMO0 = from_translation_thetau([0.15, -0.1, 1.0], np.radians([10.0, -10.0, 50.0]))
# the tutorial's desired image: the square at 0.75 m on the optical axis, in pixels
DESIRED_PX = CAMERA.pixels(SQUARE[:, :2] / 0.75)
Z_DESIRED = 0.75
MODES = ("current", "desired", "mean")
GAINS = {"constant": None, "adaptive": AdaptiveGain(4.0, 0.4, 30.0)}


def ibvs(mode: str, gain=None) -> compat.Run:
    """The tutorial, as a ViSP user writes it with servo."""
    s_star = CAMERA.features(DESIRED_PX)  # pixels -> normalised (x1, y1, …)
    desired_points = Points.from_pixels(DESIRED_PX, Z_DESIRED, CAMERA)  # for L*
    L_star = desired_points.interaction(np.eye(4))
    task = compat.visual_task(
        Points(SQUARE), s_star, compat.VISP, CAMERA, mode, gain, desired_interaction=L_star
    )
    return compat.run(compat.servo(task, compat.VISP), CMO0, compat.VISP)


def run(histories: bool = False) -> dict:
    out: dict = {}
    hist = {}
    for gname, gain in GAINS.items():
        out[gname] = {}
        for mode in MODES:
            r = ibvs(mode, gain)
            out[gname][mode] = r.iterations
            hist[(gname, mode)] = r
    r = hist[("constant", "current")]
    out["final_error_px"] = round(CAMERA.to_pixel_distance(float(np.linalg.norm(r.errors[-1]))), 4)
    if histories:
        out["_histories"] = hist
    return out


def plot(hist: dict, out: Path) -> list[Path]:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    ax = axes[0]
    for mode, style in zip(MODES, ("-", "--", ":"), strict=True):
        r = hist[("constant", mode)]
        uv = CAMERA.feature_pixels(r.values.reshape(-1)).reshape(len(r.values), -1, 2)
        for i in range(uv.shape[1]):
            ax.plot(uv[:, i, 0], uv[:, i, 1], style, lw=1, color=f"C{i}",
                    label=f"{mode} L" if i == 0 else None)  # fmt: skip
    ax.plot(DESIRED_PX[:, 0], DESIRED_PX[:, 1], "k+", ms=12, label="desired")
    ax.set_xlim(0, CAMERA.width)
    ax.set_ylim(CAMERA.height, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("u (pixels)")
    ax.set_ylabel("v (pixels)")
    ax.set_title("image trajectories, constant λ = 0.5")
    ax.legend(fontsize=8)
    ax = axes[1]
    for (gname, mode), r in hist.items():
        e = np.array([CAMERA.to_pixel_distance(float(np.linalg.norm(x))) for x in r.errors])
        ax.semilogy(e, lw=1, label=f"{gname} {mode}: {r.iterations}")
    ax.axhline(CAMERA.to_pixel_distance(1e-2), color="k", lw=0.8, ls="--")
    ax.set_xlabel("iteration")
    ax.set_ylabel("‖e‖ (pixels)")
    ax.set_title("error; stop at ‖e‖² < 1e-4 (normalised), as ViSP")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.suptitle("ViSP tutorial-ibvs-4pts with CameraParameters and servo.compat.VISP")
    return [save_figure(fig, out / "visp_camera.png")]


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv)
    res = run(histories=True)
    hist = res.pop("_histories")
    figs = plot(hist, args.out)
    for g in GAINS:
        print(f"{g:9s} " + "  ".join(f"{m}={res[g][m]}" for m in MODES))
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
