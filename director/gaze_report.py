"""``director report RUN --gaze``: how believable the characters' eyes were in a run.

Read from the run folder alone (``recording/``: every actor's joint configuration and
eyelids per tick; ``perception.jsonl`` when the actors were attentive), per actor:

* **gaze shifts** ("saccades"): the gaze direction (z of the ``eyes`` frame, by
  Pinocchio from the recorded q) and the eyes in the head both moving faster than
  30 °/s, the usual velocity criterion of eye trackers
  (:func:`servo.humanoid.realism.saccade_durations`);
  per shift its amplitude (angle between the directions at its start and end), its
  duration, its peak angular velocity, and the head's share (the head's own
  rotation, the eye joints zeroed, over the gaze's).  **Sampling**: a tick is 40 ms
  at 25 Hz, longer than half a human saccade, so the engine records, for every tick
  during which a saccade flew, the *eye angles at 8 sub-steps of the tick* (the
  signal ``ACTOR.eye_fine``: a flag, then yaw/pitch pairs; 5 ms at 25 Hz --
  :attr:`director.humanoid_agent.HumanoidAgent.eye_fine`).  The report inserts those
  samples between the ticks, the trunk and neck joints interpolated linearly
  between the two ticks' recorded q, and measures on that series: durations are
  resolved to 5 ms, measured from recorded angles (the planned saccade is never
  read back).  Recordings without the signal are measured at the tick;
* the **main sequence** fit duration = intercept + slope × amplitude (ms, ms/deg;
  human: 20--30 ms + 2.2--2.7 ms/deg, Carpenter 1988), the share of shifts under
  15° (human: most of them; Bahill et al. 1975), the head share below / above 20°
  (human: ≈ 0 below 20°, Freedman & Sparks 1997);
* **blinks per minute** (the opening crossing below 0.5) and the largest **head
  roll** (the eyes frame's x axis out of the horizontal plane, deg; Donders /
  Listing: a few degrees);
* **mutual gaze** and **gaze away** durations in a conversation (an actor's gaze
  within 5° of another's eyes; Eyes Alive: ≈ 3.1 s talking, 7.9 s listening);
* the **refixation rate** (``perception.jsonl``: the share of the actor's saliency
  maps whose strongest fixation is an object it looked at less than 10 s before --
  what the visual memory suppresses).

``--json`` ends with one JSON line: ``{"actors": {name: {"saccades", "main_sequence_ms":
{"intercept", "slope"}, "peak_velocity_deg_s", "share_under_15deg",
"head_share_small", "head_share_large", "blinks_per_min", "max_head_roll_deg",
"refixation_rate", "mutual_gaze_s", "gaze_away_s"}}, "duration": s}``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from director.errors import DirectorError
from director.recording import Recording, RecordingError

THRESHOLD_DEG_S = 30.0
MUTUAL_DEG = 5.0


class GazeReportError(DirectorError, ValueError):
    """A run folder whose gaze cannot be reported on (clean message)."""


def angle_deg(a, b) -> float:
    """The angle between two 3-vectors, degrees (atan2 of |a x b| and a.b: exact near
    0 and 180 degrees, where acos loses its digits)."""
    return math.degrees(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b))))


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the True runs, end exclusive."""
    out, start = [], None
    for k, m in enumerate(mask):
        if m and start is None:
            start = k
        if not m and start is not None:
            out.append((start, k))
            start = None
    if start is not None:
        out.append((start, len(mask)))
    return out


def actor_series(h, Q: np.ndarray):
    """Per tick: gaze direction, head direction (eye joints zeroed), eye position,
    head roll (deg), in the humanoid's frame (a constant rotation of the world's)."""
    ey, ep = h.q_index("eye_yaw"), h.q_index("eye_pitch")
    up = np.asarray(h.up, dtype=float)
    gaze, head, pos, roll = [], [], [], []
    for q in Q:
        M = h.eyes_pose(q)
        q0 = np.array(q, dtype=float)
        q0[ey] = q0[ep] = 0.0
        M0 = h.eyes_pose(q0)
        gaze.append(M[:3, 2])
        head.append(M0[:3, 2])
        pos.append(M[:3, 3])
        roll.append(math.degrees(math.asin(float(np.clip(M0[:3, 0] @ up, -1, 1)))))
    return np.array(gaze), np.array(head), np.array(pos), np.array(roll)


def fine_series(h, Q: np.ndarray, t: np.ndarray, fine: np.ndarray | None):
    """``(times, gaze, head)``: the per-tick series with the sub-tick eye samples of
    ``fine`` (the ``ACTOR.eye_fine`` signal, module docstring) inserted -- body joints
    interpolated linearly between ticks k-1 and k, eye angles as recorded."""
    ey, ep = h.q_index("eye_yaw"), h.q_index("eye_pitch")
    if fine is None or fine.shape[1] < 3 or not np.any(fine[:, 0] > 0.5):
        gaze, head, _p, _r = actor_series(h, Q)
        return t, gaze, head, _eye_dirs(Q[:, ey], Q[:, ep])
    n = (fine.shape[1] - 1) // 2
    times, qs = [float(t[0])], [np.asarray(Q[0], dtype=float)]
    for k in range(1, len(t)):
        if fine[k, 0] > 0.5:
            q0, q1 = np.asarray(Q[k - 1], dtype=float), np.asarray(Q[k], dtype=float)
            for i in range(1, n + 1):
                qi = q0 + (q1 - q0) * (i / n)
                qi[ey], qi[ep] = fine[k, 2 * i - 1], fine[k, 2 * i]
                times.append(float(t[k - 1] + (t[k] - t[k - 1]) * i / n))
                qs.append(qi)
        else:
            times.append(float(t[k]))
            qs.append(np.asarray(Q[k], dtype=float))
    qs = np.array(qs)
    gaze, head, _p, _r = actor_series(h, qs)
    return np.array(times), gaze, head, _eye_dirs(qs[:, ey], qs[:, ep])


def _eye_dirs(yaw: np.ndarray, pitch: np.ndarray) -> np.ndarray:
    """The eye-in-head directions of eye angles (servo.humanoid.saccade's d(ψ, θ))."""
    cp = np.cos(pitch)
    return np.stack([-np.sin(yaw) * cp, -np.sin(pitch), np.cos(yaw) * cp], axis=1)


def analyse(folder) -> dict:
    from servo.humanoid.model import load_humanoid  # Pinocchio (heavy): the analysis only

    folder = Path(folder)
    try:
        rec = Recording.open(folder / "recording")
    except (RecordingError, OSError) as exc:
        raise GazeReportError(f"{folder}: not a readable run folder ({exc})") from None
    t = np.asarray(rec.times, dtype=float)
    if len(t) < 2:
        raise GazeReportError(f"{folder}: the recording has fewer than 2 ticks")
    dt = float(t[1] - t[0])
    duration = float(t[-1] - t[0] + dt)
    h = load_humanoid()
    series = {a: actor_series(h, rec.joints(a)) for a in rec.actors}
    stats = {}
    pj = folder / "perception.jsonl"
    if pj.exists():
        lines = [json.loads(x) for x in pj.read_text(encoding="utf-8").splitlines() if x]
        if lines and "stats" in lines[-1]:
            stats = lines[-1]["stats"]
    out = {}
    names = set(rec.signal_names)
    for a, (gaze_k, _hk, pos, roll) in series.items():
        fine = rec.signal(f"{a}.eye_fine") if f"{a}.eye_fine" in names else None
        tf, gaze, head, eye = fine_series(h, rec.joints(a), t, fine)
        step = np.diff(tf)
        speed = np.array([angle_deg(g0, g1) for g0, g1 in zip(gaze[:-1], gaze[1:])]) / step
        espeed = np.array([angle_deg(g0, g1) for g0, g1 in zip(eye[:-1], eye[1:])]) / step
        shifts = []
        # a saccade: the gaze AND the eyes in their orbits faster than the threshold
        # (the gaze carried by the head with the eyes still, or held by the VOR while
        # the head turns, is not one)
        for s, e in true_runs((speed > THRESHOLD_DEG_S) & (espeed > THRESHOLD_DEG_S)):
            amp = angle_deg(gaze[s], gaze[e])
            if amp < 1.0:
                continue
            shifts.append({"t": round(float(tf[s]), 3), "amplitude_deg": amp,
                           "duration_ms": 1000.0 * float(tf[e] - tf[s]),
                           "peak_deg_s": float(speed[s:e].max()),
                           "head_share": min(1.5, angle_deg(head[s], head[e]) / amp)})
        gaze = gaze_k
        amps = np.array([x["amplitude_deg"] for x in shifts])
        durs = np.array([x["duration_ms"] for x in shifts])
        ms = {"intercept": None, "slope": None}
        if len(shifts) >= 2 and np.ptp(amps) > 1e-6:
            slope, icpt = np.polyfit(amps, durs, 1)
            ms = {"intercept": round(float(icpt), 2), "slope": round(float(slope), 3)}
        small = [x["head_share"] for x in shifts if x["amplitude_deg"] < 20]
        large = [x["head_share"] for x in shifts if x["amplitude_deg"] >= 20]
        opening = rec.eyelids(a)[:, 0]
        closed = opening < 0.5
        blinks = int(np.sum(closed[1:] & ~closed[:-1]) + (1 if closed[0] else 0))
        # mutual gaze with any other actor
        mutual, away = [], []
        for b, (_g, _h, pos_b, _r) in series.items():
            if b == a:
                continue
            look = np.array([angle_deg(gaze[k], pos_b[k] - pos[k]) < MUTUAL_DEG
                             for k in range(len(t))])
            if look.any():
                mutual += [(e - s) * dt for s, e in true_runs(look)]
                gaps = true_runs(~look)
                away += [(e - s) * dt for s, e in gaps][1:-1] if len(gaps) > 2 else []
        st = stats.get(a, {})
        fx = st.get("maps", 0)
        out[a] = {
            "saccades": len(shifts),
            "main_sequence_ms": ms,
            "peak_velocity_deg_s": round(float(np.max([x["peak_deg_s"] for x in shifts])), 1)
            if shifts else 0.0,
            "share_under_15deg": round(float(np.mean(amps < 15)), 3) if shifts else None,
            "head_share_small": round(float(np.mean(small)), 3) if small else None,
            "head_share_large": round(float(np.mean(large)), 3) if large else None,
            "blinks_per_min": round(60.0 * blinks / duration, 2),
            "max_head_roll_deg": round(float(np.max(np.abs(roll))), 2),
            "refixation_rate": round(st.get("map_refixations", 0) / fx, 3) if fx else None,
            "mutual_gaze_s": round(float(np.mean(mutual)), 2) if mutual else None,
            "gaze_away_s": round(float(np.mean(away)), 2) if away else None,
        }
    return {"actors": out, "duration": round(duration, 3)}


def text(rep: dict) -> str:
    lines = [f"gaze report ({rep['duration']:g} s)"]
    for a, r in rep["actors"].items():
        ms = r["main_sequence_ms"]
        seq = (f"{ms['intercept']:.0f} ms + {ms['slope']:.2f} ms/deg"
               if ms["intercept"] is not None else "n/a")
        lines.append(f"  {a}: {r['saccades']} gaze shifts, main sequence {seq} (human 20-30 ms "
                     f"+ 2.2-2.7 ms/deg), peak {r['peak_velocity_deg_s']} deg/s, "
                     f"{r['blinks_per_min']} blinks/min, head roll <= {r['max_head_roll_deg']} "
                     f"deg, refixation rate {r['refixation_rate']}, mutual gaze "
                     f"{r['mutual_gaze_s']} s, gaze away {r['gaze_away_s']} s")
    return "\n".join(lines)


def run(args) -> int:
    try:
        rep = analyse(args.folder)
    except GazeReportError as exc:
        print(f"director: {exc}", file=sys.stderr)
        return 2
    print(text(rep))
    if getattr(args, "json", False):
        print(json.dumps(rep, sort_keys=True))
    return 0
