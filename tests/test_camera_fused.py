"""The over-the-shoulder servo's fused scalar step (director/shots/over_shoulder.py) is
the general law of servo.law (the head point and the axis line stacked, tracking fed
forward), on the dialogue's real cameras and actors: the same twist, pose and error."""

from __future__ import annotations

import copy

import numpy as np
from helpers import ROOT

from director.engine import Engine
from director.shots.over_shoulder import OverShoulder
from director.story import load_story

DIALOGUE = ROOT / "stories" / "dialogue" / "story.yaml"


def test_the_fused_over_shoulder_step_is_the_general_law():
    eng = Engine(load_story(DIALOGUE), duration=12.0, bodies=False)
    checked = 0
    for k in range(eng.n_ticks):
        eng.step()
        if k % 10:
            continue
        t = (k + 1) * eng.dt
        for ag in eng.cameras.values():
            task = ag.task
            if not isinstance(task, OverShoulder) or task.report.status == "impossible":
                continue
            fused, general = copy.deepcopy(task), copy.deepcopy(task)
            cam_f, cam_g = copy.deepcopy(ag.camera), copy.deepcopy(ag.camera)
            pose_f = fused.fused_step(cam_f, t, eng.dt)
            assert pose_f is not None  # a well-posed dialogue shot takes the fused step
            pose_g = general.general_step(cam_g, eng.world, t, eng.dt)
            assert np.allclose(fused.twist, general.twist, rtol=1e-9, atol=1e-12)
            assert np.allclose(pose_f, pose_g, rtol=0, atol=1e-12)
            assert abs(fused.report.error - general.report.error) < 1e-12
            assert np.allclose(fused.report.features, general.report.features, atol=1e-9)
            assert fused.report.status == general.report.status
            checked += 1
    assert checked >= 10


def test_a_degenerate_over_shoulder_step_goes_to_the_general_law():
    """The speaker's head behind the camera: the fused step declines, the general law
    reports the task impossible (a clean status, no NaN)."""
    eng = Engine(load_story(DIALOGUE), duration=6.0, bodies=False)
    for _k in range(eng.n_ticks):
        eng.step()
        found = [ag for ag in eng.cameras.values() if isinstance(ag.task, OverShoulder)]
        if found:
            break
    ag = found[0]
    task = copy.deepcopy(ag.task)
    cam = copy.deepcopy(ag.camera)
    pose = cam.pose.copy()
    pose[:3, :3] = pose[:3, :3] @ np.diag([-1.0, 1.0, -1.0])  # turned round
    cam.pose = pose
    assert task.fused_step(cam, 6.0, eng.dt) is None
    out = task.step(cam, eng.world, 6.0, eng.dt)
    assert np.all(np.isfinite(out))
    assert task.report.status == "impossible"
