"""Standby cameras at a perception rate (director/agents.py, director/shot_quality.py):
the live camera steps and is measured every tick; a standby camera at rest (its shot
done, still) steps once every agents.STANDBY_TICKS ticks and stands in between; every
standby camera's shot quality is measured every shot_quality.PERIOD ticks; a settled
painting shot stands still (servo dead band).  The director's decisions stay the
same: the dialogue's cuts are those of every camera stepped and measured every tick."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from director import agents, shot_quality
from director.camera_motion import actor_capsules
from director.engine import Engine
from director.report import analyse
from director.story import load_story

MUSEUM = ROOT / "stories" / "museum" / "story.yaml"
DIALOGUE = ROOT / "stories" / "dialogue" / "story.yaml"


def _watch(eng):
    """Per tick: the cameras that stepped, the cameras measured, and the live one."""
    stepped, measured = [], []
    q = eng.quality
    measure = q.measure

    def measuring(cam, names=None, pose=None):
        if names is None and pose is None:
            measured[-1].add(cam)
        return measure(cam, names, pose)
    q.measure = measuring
    lives, poses, near, errs = [], [], [], []
    for _k in range(eng.n_ticks):
        before = {n: ag.steps for n, ag in eng.cameras.items()}  # a camera's steps
        measured.append(set())
        rec = eng.step()
        stepped.append({n for n, ag in eng.cameras.items() if ag.steps != before[n]})
        lives.append(rec.live_camera)
        poses.append({n: ag.camera.pose.tobytes() for n, ag in eng.cameras.items()})
        errs.append({n: (ag.task.report.status, ag.task.report.error) if ag.task else
                     (None, 0.0) for n, ag in eng.cameras.items()})
        # each camera's distance to the actors' capsules' surfaces
        near.append(min(_clearance(ag.camera.pose[:3, 3], a) for ag in eng.cameras.values()
                        for a in eng.actors.values()))
    return stepped, measured, lives, poses, near, errs


def _clearance(p, actor):
    out = np.inf
    for a, b, r in actor_capsules(actor.feet, actor.head()):
        d = b - a
        s = 0.0 if d @ d < 1e-12 else float(np.clip((p - a) @ d / (d @ d), 0.0, 1.0))
        out = min(out, float(np.linalg.norm(p - (a + s * d))) - r)
    return out


@pytest.fixture(scope="module")
def museum():
    """30 s of the museum, watched tick by tick (the painting cameras rest from ~20 s,
    while the follow camera is live)."""
    eng = Engine(load_story(MUSEUM), duration=30.0, bodies=False)
    return eng, _watch(eng)


def test_live_every_tick_standby_at_the_perception_rate(museum):
    eng, (stepped, measured, lives, poses, near, _errs) = museum
    n = len(lives)
    for k in range(1, n):
        # the live camera steps every tick (its frame is seen) and, once it has been
        # live a tick (the engine tells the cameras after the snapshot), is measured
        assert lives[k] in stepped[k], k
        if lives[k - 1] == lives[k]:
            assert lives[k] in measured[k], k
    for name in eng.cameras:
        ticks = [k for k in range(n) if name in measured[k]]
        assert max(np.diff(ticks)) <= shot_quality.PERIOD  # never staler than the rate
    # the standby painting camera stood at rest (its shot done) part of the time: it
    # stepped on fewer ticks, and its pose did not change on the ticks it stood
    standby = [name for name in eng.cameras
               if sum(name in s for s in stepped) < n - n // 8]
    assert standby, [sum(name in s for s in stepped) for name in eng.cameras]
    gaps = [(k, name) for k in range(1, n) for name in standby
            if name not in stepped[k] and lives[k] != name]
    assert len(gaps) > 50
    assert all(poses[k][name] == poses[k - 1][name] for k, name in gaps)  # it stands
    assert min(near) >= 0.5 - 1e-9  # and every camera kept the clearance, resting or not
    # a standby camera is measured on 1 / PERIOD of its ticks (PERIOD 1, the default:
    # every camera every tick, issue 8 §4)
    for name in eng.cameras:
        stand = [k for k in range(n) if lives[k] != name and (k == 0 or lives[k - 1] != name)]
        if len(stand) > 40:
            share = sum(name in measured[k] for k in stand) / len(stand)
            assert 1 / shot_quality.PERIOD - 0.1 <= share <= 1 / shot_quality.PERIOD + 0.35, (
                name, share)


def test_a_settled_painting_shot_stands_still(museum):
    """The museum's live painting camera, its shot done and settled: its pose stays the
    same bits from tick to tick (the dead band), its error below the precision."""
    eng, (_stepped, _measured, lives, poses, _near, errs) = museum
    name = "cam_room2"
    still = [k for k in range(1, len(poses)) if poses[k][name] == poses[k - 1][name]
             and lives[k] == name]
    assert len(still) > 25  # a second of frames at least
    assert all(errs[k][name][0] == "done" and errs[k][name][1] < 0.01 for k in still)


def test_the_cuts_are_those_of_every_camera_every_tick(tmp_path, monkeypatch):
    """The dialogue's shot list (cameras, subjects, sizes, times) with the standby rates
    is the one with every camera stepped and measured every tick."""
    story = load_story(DIALOGUE)
    Engine(story, duration=22.0, bodies=False).run(tmp_path / "rate")
    monkeypatch.setattr(agents, "STANDBY_TICKS", 1)
    monkeypatch.setattr(shot_quality, "PERIOD", 1)
    Engine(story, duration=22.0, bodies=False).run(tmp_path / "every")
    a, b = analyse(tmp_path / "rate"), analyse(tmp_path / "every")
    assert len(a["shots"]) >= 5
    assert [(s["camera"], s["subject"], s["size"], s["start"], s["transition"])
            for s in a["shots"]] == [(s["camera"], s["subject"], s["size"], s["start"],
                                      s["transition"]) for s in b["shots"]]
    assert a["line_of_action_violations"] == b["line_of_action_violations"] == 0
    assert a["max_camera_accel"] <= 2.0 + 1e-6
