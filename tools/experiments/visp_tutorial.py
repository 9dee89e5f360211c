"""ViSP's IBVS tutorial (tutorial-ibvs-4pts), reproduced with ``servo``.

A square of half-side 0.1 m in the object plane z = 0; desired pose cdMo =
translation (0, 0, 0.75); start cMo = translation (0.15, −0.1, 1), θu = (10°, −10°,
50°); dt = 0.04 s; the twist is saturated at 0.2 m/s and 0.7 rad/s by uniform
scaling (ViSP's ``vpRobot`` defaults); the camera moves as ViSP's
``vpSimulatorCamera``: ``wMc ← wMc · exp(T dt)``, i.e. ``cMo ← exp(−T dt) · cMo``.
Each iteration measures s, computes the twist from that error and applies it; the
run stops at the first iteration whose measured ‖e‖² < 1e-4 and the count is the
number of twists applied before it.  Expected: constant λ = 0.5 → 191 / 211 / 203
(current / desired / mean interaction matrix), adaptive (λ0 = 4, λ∞ = 0.4, λ'0 = 30)
→ 91 / 101 / 96.

    .venv/bin/python tools/experiments/visp_tutorial.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, pyplot, report, save_figure  # noqa: E402

from servo.features import Points  # noqa: E402
from servo.law import AdaptiveGain, ConstantGain, Servo, VisualTask  # noqa: E402
from servo.se3 import exp_se3, from_translation_thetau  # noqa: E402

SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
CDMO = from_translation_thetau([0.0, 0.0, 0.75], [0.0, 0.0, 0.0])
CMO0 = from_translation_thetau([0.15, -0.1, 1.0], np.radians([10.0, -10.0, 50.0]))
DT = 0.04
GAINS = {"constant": ConstantGain(0.5), "adaptive": AdaptiveGain(4.0, 0.4, 30.0)}
MODES = ("current", "desired", "mean")


def simulate(mode: str, gain, max_iter: int = 2000) -> dict:
    """One tutorial run: returns the iteration count and the error / twist histories."""
    task = VisualTask(Points(SQUARE), CDMO, interaction=mode, gain=gain, margin=None)
    servo = Servo(task, v_max=0.2, w_max=0.7)
    cMo = CMO0.copy()
    errors, twists = [], []
    for it in range(max_iter):
        r = servo.compute(cMo)
        errors.append(r.error)
        if r.error @ r.error < 1e-4:
            return {"iterations": it, "errors": np.array(errors), "twists": np.array(twists)}
        twists.append(r.twist)
        cMo = exp_se3(-r.twist, DT) @ cMo
    return {"iterations": None, "errors": np.array(errors), "twists": np.array(twists)}


def run(max_iter: int = 2000, histories: bool = False) -> dict:
    """Counts ``{"constant": {current, desired, mean}, "adaptive": {…}}``."""
    out: dict = {}
    hist: dict = {}
    for gname, gain in GAINS.items():
        out[gname] = {}
        for mode in MODES:
            res = simulate(mode, gain, max_iter)
            out[gname][mode] = res["iterations"]
            hist[(gname, mode)] = res
    if histories:
        out["_histories"] = hist
    return out


def plot(hist: dict, out: Path) -> list[Path]:
    plt = pyplot()
    paths = []
    for gname in GAINS:
        fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex="col")
        for j, mode in enumerate(MODES):
            res = hist[(gname, mode)]
            e, T = res["errors"], res["twists"]
            ax = axes[0, j]
            for i in range(e.shape[1]):
                ax.plot(e[:, i], lw=1, label=f"e{i + 1}")
            ax.set_title(f"{mode} L — {res['iterations']} iterations")
            ax.set_ylabel("error s − s*")
            ax.grid(True, alpha=0.3)
            ax = axes[1, j]
            names = ["vx", "vy", "vz", "ωx", "ωy", "ωz"]
            for i in range(6):
                ax.plot(T[:, i], lw=1, label=names[i])
            ax.set_xlabel("iteration")
            ax.set_ylabel("camera twist (m/s, rad/s)")
            ax.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=7, ncol=2)
        axes[1, 0].legend(fontsize=7, ncol=2)
        fig.suptitle(f"ViSP IBVS tutorial, 4 points, {gname} gain")
        paths.append(save_figure(fig, out / f"visp_tutorial_{gname}.png"))
    return paths


def main(argv=None) -> int:
    args = parse(__doc__, __file__, argv, quick=True)
    res = run(histories=True)
    hist = res.pop("_histories")
    figs = plot(hist, args.out)
    for g in GAINS:
        print(f"{g:9s} " + "  ".join(f"{m}={res[g][m]}" for m in MODES))
    report(res, args.json, figs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
