"""Fig 3.20 — eye–head coordination for a fixed target, and the saccade main sequence.

(1) A fixed target appears 40° to the side: the eye and neck angles and the gaze
over time (compare in shape with Robinson 1964, thesis Fig 3.20a: the eye jumps
first, then returns toward the centre while the head turns and the gaze holds —
the vestibulo-ocular reflex). (2) Gaze shifts of 5–40° measured with a 30°/s
velocity criterion, the fitted main sequence duration = a + b·amplitude compared
with the human ranges (a ≈ 20–30 ms, b ≈ 2.2–2.7 ms/deg), and the head's share of
each shift.

    .venv/bin/python tools/experiments/eye_head.py --out DIR [--json]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import parse, public, pyplot, report, save_figure  # noqa: E402

from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.humanoid.realism import (  # noqa: E402
    EyeHeadCoordinator,
    fit_main_sequence,
    gaze_direction,
    saccade_durations,
)

HUMAN_INTERCEPT_MS = (20.0, 30.0)
HUMAN_SLOPE_MS_PER_DEG = (2.2, 2.7)


def _target(h, q, yaw_deg, dist=2.0):
    c = h.eyes_pose(q)[:3, 3]
    a = np.radians(yaw_deg)
    return c + dist * np.array([np.cos(a), 0.0, -np.sin(a)])  # yaw > 0: to the left


def shift(h, yaw_deg: float, seconds: float, dt: float) -> dict:
    """One gaze shift from rest to a fixed target; angles in degrees over time."""
    co = EyeHeadCoordinator(h, "5dof")
    q = h.q_neutral.copy()
    amp = co.look_at(_target(h, q, yaw_deg), q, 0.0)
    ey, nk = h.q_index("eye_yaw"), h.q_index("middle_cervical_Y")
    g0 = gaze_direction(h.eyes_pose(q))
    eye, neck, gaze, err, dirs = [0.0], [0.0], [0.0], [float(amp)], [g0]
    for k in range(int(round(seconds / dt))):
        q, info = co.step(q, dt, k * dt)
        g = gaze_direction(h.eyes_pose(q))
        dirs.append(g)
        eye.append(float(np.degrees(q[ey])))
        neck.append(float(np.degrees(q[nk])))
        # gaze yaw in the ground plane (left positive)
        gaze.append(float(np.degrees(np.arctan2(-g[2], g[0]))))
        err.append(float(np.degrees(info.gaze_error_rad)))
    t = np.arange(len(eye)) * dt
    return {
        "t": t,
        "eye": np.array(eye),
        "neck": np.array(neck),
        "gaze": np.array(gaze),
        "gaze_error": np.array(err),
        "dirs": np.array(dirs),
        "amplitude_deg": float(amp),
        "planned_duration_s": info.duration_s,
        "head_share": info.head_share,
    }


def run(
    fixed_deg: float = 40.0,
    amplitudes=(5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0),
    dt: float = 0.001,
    seconds: float = 1.0,
) -> dict:
    h = load_humanoid(eye_limits_deg=(35.0, 35.0))
    fixed = shift(h, fixed_deg, seconds, dt)
    n_sacc = int(fixed["planned_duration_s"] / dt)
    durs, shares = [], []
    for a in amplitudes:
        s = shift(h, a, 0.3, dt)
        durs.append(saccade_durations(s["t"], s["dirs"], 30.0)[0])
        shares.append(s["head_share"])
    intercept, slope = fit_main_sequence(amplitudes, durs)
    k_eye = int(np.argmax(fixed["eye"]))
    return {
        "fixed_target_deg": fixed_deg,
        "eye_peak_deg": float(fixed["eye"][k_eye]),
        "eye_peak_time_s": float(fixed["t"][k_eye]),
        "eye_final_deg": float(fixed["eye"][-1]),
        "neck_final_deg": float(fixed["neck"][-1]),
        "max_gaze_error_after_saccade_deg": float(np.max(fixed["gaze_error"][n_sacc + 5 :])),
        "amplitudes_deg": list(amplitudes),
        "durations_ms": [1000.0 * d for d in durs],
        "head_share": shares,
        "main_sequence_intercept_ms": intercept,
        "main_sequence_slope_ms_per_deg": slope,
        "intercept_in_human_range": HUMAN_INTERCEPT_MS[0] <= intercept <= HUMAN_INTERCEPT_MS[1],
        "slope_in_human_range": HUMAN_SLOPE_MS_PER_DEG[0] <= slope <= HUMAN_SLOPE_MS_PER_DEG[1],
        "_fixed": fixed,
    }


def plot(res: dict, out_dir: Path) -> list[str]:
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    f = res["_fixed"]
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.2))
    ms = 1000.0 * f["t"]
    ax[0].plot(ms, f["gaze"], "k-", lw=2, label="gaze (eye + head)")
    ax[0].plot(ms, f["eye"], "b-", label="eye in head")
    ax[0].plot(ms, f["neck"], "r--", label="neck (head)")
    ax[0].axhline(res["fixed_target_deg"], color="0.6", lw=0.8, ls=":")
    ax[0].set(
        xlabel="time (ms)",
        ylabel="angle (deg)",
        title=f"Fixed target at {res['fixed_target_deg']:.0f}° (cf. Robinson 1964, Fig 3.20)",
    )
    ax[0].legend()
    A = np.array(res["amplitudes_deg"])
    ax[1].plot(A, res["durations_ms"], "bo", label="measured (30°/s criterion)")
    a, b = res["main_sequence_intercept_ms"], res["main_sequence_slope_ms_per_deg"]
    ax[1].plot(A, a + b * A, "b-", label=f"fit: {a:.1f} ms + {b:.2f} ms/deg")
    lo = HUMAN_INTERCEPT_MS[0] + HUMAN_SLOPE_MS_PER_DEG[0] * A
    hi = HUMAN_INTERCEPT_MS[1] + HUMAN_SLOPE_MS_PER_DEG[1] * A
    ax[1].fill_between(A, lo, hi, color="0.85", label="human range")
    ax[1].set(xlabel="amplitude (deg)", ylabel="duration (ms)", title="Main sequence")
    ax[1].legend()
    return [str(save_figure(fig, out_dir / "eye_head.png", dpi=110))]


def main(argv=None) -> int:
    a = parse(__doc__, __file__, argv)
    res = run()
    m = public(res, figures=plot(res, a.out))
    print(
        f"eye peak {m['eye_peak_deg']:.1f}° at {1000 * m['eye_peak_time_s']:.0f} ms, "
        f"final eye {m['eye_final_deg']:.1f}°, neck {m['neck_final_deg']:.1f}°; "
        f"main sequence {m['main_sequence_intercept_ms']:.1f} ms + "
        f"{m['main_sequence_slope_ms_per_deg']:.2f} ms/deg"
    )
    report(m, a.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
