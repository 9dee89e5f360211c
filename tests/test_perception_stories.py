"""The perception behaviours run by real characters in stories (the real Pinocchio
model, eye renders through EGL, the hpts runtime): Search and GraspAttention in
stories/shop (the search ends on a `seen` event, the gaze is on the object while
reaching and on the place while putting down, the grasp outranks a distraction on
`vision`)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
ROOT = Path(__file__).resolve().parents[1]
SHOP = ROOT / "stories" / "shop" / "story.yaml"
PLACE = np.array([0.0, 0.40, 1.36])


def _run(story: Path, folder: Path, *extra: str):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYOPENGL_PLATFORM="egl")
    out = subprocess.run([sys.executable, "-m", "director.cli", "run", str(story), "--out",
                          str(folder), "--no-render", *extra], capture_output=True, text=True,
                         env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    trace = [json.loads(x) for x in (folder / "trace.jsonl").read_text().splitlines()]
    return trace


@pytest.fixture(scope="module")
def shop(tmp_path_factory):
    folder = tmp_path_factory.mktemp("shop") / "run"
    trace = _run(SHOP, folder, "--duration", "12")
    return folder, trace


def _moves(trace, machine_type):
    inst = [r["launch"] for r in trace if r.get("machine_type") == machine_type]
    assert inst, f"no {machine_type} launched"
    return inst[0], [r for r in trace if r.get("machine") == inst[0] and "to" in r]


def test_search_scans_the_shelf_until_the_cookies_are_seen(shop):
    _, trace = shop
    search, moves = _moves(trace, "Search")
    scans = [r for r in moves if r["to"] == "Scan"]
    found = [r for r in moves if r["to"] == "Found"]
    assert len(scans) >= 3 and len(found) == 1  # it looked around before finding them
    seen = [r for r in trace if r.get("event") == "seen" and r["t"] <= found[0]["t"]]
    assert seen[-1]["args"][:2] == ["lea", "cookies"]  # a seen event ended it...
    assert "cookies" in seen[-1]["args"][2]
    others = {r["args"][1] for r in seen[:-1]}
    assert others - {"cookies"}, "only the cookies were ever seen"  # ...not the first one
    assert any(r["to"] == "Done" for r in moves)


def test_grasp_looks_at_the_object_then_at_the_place(shop):
    """GraspAttention with the real reach (pick / put_down, servo.humanoid.reach): the
    gaze is on the cookies while the hand goes for them, on the place while putting
    them down, and the cookies end there."""
    from director.humanoid_agent import H2W_R
    from director.recording import Recording
    from servo.humanoid.model import load_humanoid

    folder, trace = shop
    grasp, moves = _moves(trace, "GraspAttention")
    t_reach = next(r["t"] for r in moves if r["to"] == "Reach")
    t_put = next(r["t"] for r in moves if r["to"] == "Put")
    t_done = next(r["t"] for r in moves if r["to"] == "Done")
    assert t_reach < t_put < t_done
    rec = Recording.open(folder / "recording")
    t = np.asarray(rec.times)
    h = load_humanoid()
    Q = rec.joints("lea")
    P = rec.pose("cookies")
    cookies = P[:, :3, 3]
    # look_at_object aims at an informed object's label (its info.look hint)
    label = P[:, :3, :3] @ np.array([0.0, -0.036, 0.0]) + cookies
    errs_reach, errs_put = [], []
    from director.humanoid_agent import SOLE_BELOW_FOOT_FRAME
    from servo.humanoid.locomotion import Locomotion

    z0 = -Locomotion(h).ground + SOLE_BELOW_FOOT_FRAME  # HumanoidAgent.to_world
    for k in range(len(t)):
        M = h.eyes_pose(Q[k])
        e = H2W_R @ M[:3, 3] + np.array([0.0, 0.0, z0])
        g = H2W_R @ M[:3, 2]
        for lo, hi, target, out in ((t_reach + 0.3, t_put, label[k], errs_reach),
                                    (t_put + 0.3, t_done, PLACE, errs_put)):
            if lo <= t[k] < hi:
                d = target - e
                out.append(math.degrees(math.acos(float(np.clip(g @ d / np.linalg.norm(d),
                                                                -1, 1)))))
    assert errs_reach and errs_put
    assert np.median(errs_reach) < 3.0 and np.median(errs_put) < 3.0, (
        np.median(errs_reach), np.median(errs_put))
    # the cookies were carried to the place
    k_end = int(np.searchsorted(t, t_done))
    assert np.linalg.norm(cookies[k_end][:2] - PLACE[:2]) < 0.15
    assert np.linalg.norm(cookies[0] - [0.22, 0.40, 1.475]) < 1e-6


def test_the_grasp_outranks_the_distraction_on_vision(shop):
    """Competition on `vision` (thesis §6.3): the Distraction (priority 0.5 + 1.5 x 0.9
    = 1.85) outranks the Search (1.5) but not GraspAttention (3): while the grasp
    runs, the drifting balloon is the strongest fixation and the Distraction wants
    to look (it waits in Decide), yet vision stays with the grasp; the Distraction
    gets it the tick the grasp releases it."""
    folder, trace = shop
    grasp, moves = _moves(trace, "GraspAttention")
    t0 = next(r["t"] for r in moves if r["to"] == "Reach")
    t1 = next(r["t"] for r in moves if r["to"] == "Done")
    holders = [r for r in trace if r.get("resource") == "lea.vision" and t0 <= r["t"] < t1]
    assert holders and all(r["holder"] == grasp for r in holders)
    maps = [json.loads(x) for x in (folder / "perception.jsonl").read_text().splitlines()[:-1]]
    balloon = [m["t"] for m in maps if m["actor"] == "lea" and m["fixations"]
               and m["fixations"][0]["object"] == "balloon" and t0 < m["t"] < t1]
    assert balloon, "the balloon never was the strongest fixation during the grasp"
    dist, dmoves = _moves(trace, "Distraction")
    looks = [r for r in dmoves if r["to"] == "Look"]
    assert not [r for r in looks if t0 <= r["t"] < t1]
    waiting = [r for r in dmoves if r["to"] == "Decide" and t0 < r["t"] < t1]
    assert waiting and any(abs(r["t"] - t1) < 1e-6 for r in looks)
    given = [r for r in trace if r.get("resource") == "lea.vision" and abs(r["t"] - t1) < 1e-6]
    assert given and given[-1]["holder"] == dist


# ------------------------------------------------------------------ conversation
CHAT = ROOT / "stories" / "chat" / "story.yaml"


@pytest.fixture(scope="module")
def chat(tmp_path_factory):
    folder = tmp_path_factory.mktemp("chat") / "run"
    _run(CHAT, folder)
    from director.gaze_report import analyse

    return folder, analyse(folder)["actors"]


def test_conversation_blinks_at_26_per_minute_closing_faster_than_opening(chat):
    """A real 60 s run: every speaker and listener blinks 26/min within 10 % (the
    conversation rate, servo.humanoid.eyelids), and in the recorded lids a blink
    closes in fewer ticks than it opens (80 ms down, 200 ms up)."""
    from director.recording import Recording

    folder, rep = chat
    rec = Recording.open(folder / "recording")
    for name in ("ana", "ben", "cleo", "dan"):
        assert abs(rep[name]["blinks_per_min"] - 26.0) <= 2.6, (name, rep[name])
        o = rec.eyelids(name)[:, 0]
        closing, opening = [], []
        k = 1
        while k < len(o):
            if o[k] < o[k - 1] - 1e-9 and o[k - 1] >= 1.0 - 1e-9:  # a blink starts
                j = k
                while j < len(o) and o[j] < o[j - 1] - 1e-9:
                    j += 1
                m = j  # lowest (or shut) from here
                while m < len(o) and o[m] < 1.0 - 1e-9:
                    m += 1
                low = int(np.argmin(o[k - 1:m])) + k - 1
                closing.append(low - (k - 1))
                opening.append(m - low)
                k = m
            k += 1
        assert len(closing) >= 20
        assert np.mean(closing) < np.mean(opening), (name, np.mean(closing), np.mean(opening))


def test_conversation_mutual_gaze_by_role_and_shyness(chat):
    """Eyes Alive (Lee et al. 2002): mutual gaze ~3.1 s talking, ~7.9 s listening for
    an average person, measured by director report --gaze (gaze within 5 deg of the
    partner's eyes); the shy pair looks at each other for less and away for longer."""
    _, rep = chat
    m = {n: rep[n]["mutual_gaze_s"] for n in ("ana", "ben", "cleo", "dan")}
    away = {n: rep[n]["gaze_away_s"] for n in ("ana", "ben", "cleo", "dan")}
    assert 2.5 <= m["ana"] <= 4.5, m  # talking, at ease: 3.1 x 1.2
    assert 6.0 <= m["ben"] <= 11.5 and m["ben"] > 2.0 * m["ana"], m  # listening
    assert m["cleo"] < 0.7 * m["ana"] and m["dan"] < 0.7 * m["ben"], m  # shy: less
    assert away["cleo"] > 1.5 * away["ana"] and away["dan"] > 1.5 * away["ben"], away


def _sideways_lean_deg(h, q) -> float:
    """The thorax's up axis out of the body's sagittal plane (deg): a sideways lean."""
    up = h.frame_pose(q, "middle_thorax")[:3, 1]
    yaw = float(q[h.q_index("root_yaw")])
    right = np.array([math.sin(yaw), 0.0, math.cos(yaw)])  # humanoid frame: Y up, Z right
    return abs(math.degrees(math.asin(float(np.clip(up @ right, -1.0, 1.0)))))


def test_heads_stay_level_and_trunks_upright_in_conversation(chat):
    """Donders/Listing and least effort (real Pinocchio model, 60 s): the head's roll
    stays within 3 deg (director report --gaze: max_head_roll_deg) and the thorax
    never leans sideways more than 6 deg while the characters look at each other and
    at the floor."""
    from director.recording import Recording
    from servo.humanoid.model import load_humanoid

    folder, rep = chat
    rec = Recording.open(folder / "recording")
    h = load_humanoid()
    for name in ("ana", "ben", "cleo", "dan"):
        assert rep[name]["max_head_roll_deg"] <= 3.0, (name, rep[name]["max_head_roll_deg"])
        q = rec.joints(name)
        assert max(_sideways_lean_deg(h, x) for x in q[::5]) <= 6.0


def test_the_museum_visitor_keeps_head_level_and_trunk_upright(tmp_path):
    """The museum (the issue's report: head roll 22--38 deg, the torso leaning
    sideways at a painting): over 20 s, roll <= 3 deg, sideways lean <= 5 deg."""
    from director.gaze_report import analyse
    from director.recording import Recording
    from servo.humanoid.model import load_humanoid

    _run(ROOT / "stories" / "museum" / "story.yaml", tmp_path / "run", "--duration", "20")
    rep = analyse(tmp_path / "run")["actors"]
    rec = Recording.open(tmp_path / "run" / "recording")
    h = load_humanoid()
    for name, r in rep.items():
        assert r["max_head_roll_deg"] <= 3.0, (name, r["max_head_roll_deg"])
        assert max(_sideways_lean_deg(h, x) for x in rec.joints(name)[::5]) <= 5.0


def test_blinks_come_with_large_gaze_shifts(chat):
    """Gaze-evoked blinks (Evinger et al. 1994): in the 60 s conversation, a large
    share of the large saccades (>= 25 deg, measured from the recorded eye angles)
    start with a blink -- many times what chance would give at 26 blinks/min --
    while the rate stays the configured one (test above)."""
    import director.gaze_report as G
    from director.recording import Recording
    from servo.humanoid.model import load_humanoid

    folder, _ = chat
    rec = Recording.open(folder / "recording")
    h = load_humanoid()
    t = np.asarray(rec.times)
    for name in ("ana", "ben", "cleo", "dan"):
        tf, gaze, _head, eye = G.fine_series(h, rec.joints(name), t,
                                             rec.signal(f"{name}.eye_fine"))
        dt = np.diff(tf)
        sp = np.array([G.angle_deg(a, b) for a, b in zip(gaze[:-1], gaze[1:])]) / dt
        es = np.array([G.angle_deg(a, b) for a, b in zip(eye[:-1], eye[1:])]) / dt
        big = [tf[s] for s, e in G.true_runs((sp > 30) & (es > 30))
               if G.angle_deg(gaze[s], gaze[e]) >= 25.0]
        o = rec.eyelids(name)[:, 0]
        starts = t[1:][(o[1:] < 1 - 1e-9) & (o[:-1] >= 1 - 1e-9)]
        with_blink = [b for b in big if np.any((starts >= b - 0.05) & (starts <= b + 0.1))]
        chance = len(starts) / t[-1] * 0.15  # a blink start in a 0.15 s window
        assert len(big) >= 8, (name, len(big))
        share = len(with_blink) / len(big)
        assert share >= 0.3 and share >= 4 * chance, (name, share, chance)


def test_the_shopper_searches_the_shelf_with_her_eyes_and_neck_not_bent_over(shop):
    """Issue 10: while the search scans the shelf from its top board to its bottom one
    (0.6 m in front of her) Lea's head pitches at most 41 deg down and her trunk bends at
    most 8 deg; the eyes take the rest of a look down (before: 52.7 and 12.0, the trunk
    at its limit).  And the search still converges on the low spots it can reach and
    finds the cookies (the test above): with the head aimed beyond its reach, the head's
    servo stopped as impossible and the look was lost though the eyes could have
    finished it."""
    from director.recording import Recording
    from servo.humanoid.model import load_humanoid
    from servo.humanoid.posture import posture_series

    folder, trace = shop
    search, moves = _moves(trace, "Search")
    t_found = next(r["t"] for r in moves if r["to"] == "Found")
    rec = Recording.open(folder / "recording")
    t = np.asarray(rec.times)
    s = posture_series(load_humanoid(), rec.joints("lea"))
    during = t <= t_found
    assert s["head_pitch"][during].max() <= 41.0, s["head_pitch"][during].max()
    assert s["trunk_flexion"].max() <= 8.0, s["trunk_flexion"].max()
    # every spot of the shelf she looked at and could reach was a converged look: a
    # scan left by its timeout (no `seen`) is a spot below the eyes' reach
    scans = [r for r in moves if r.get("from") == "Scan"]
    timed_out = [r for r in scans if r["why"].startswith("after")]
    assert len(timed_out) <= len(scans) // 3, (len(timed_out), len(scans))
