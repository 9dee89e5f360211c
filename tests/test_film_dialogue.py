"""The dialogue story (thesis Fig 5.9a): its film report keeps the editing rules, and
the speaker is framed on a third of the image (measured on real renders)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from helpers import ROOT

from director import render as R
from director.engine import Engine
from director.replay import Replay
from director.report import analyse
from director.story import load_story

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


@pytest.fixture(scope="module")
def dialogue(tmp_path_factory):
    out = tmp_path_factory.mktemp("dialogue")
    Engine(load_story(ROOT / "stories/dialogue/story.yaml"), bodies=False).run(out)
    return out, analyse(out)


def test_the_dialogue_keeps_the_editing_rules(dialogue):
    _folder, rep = dialogue
    assert rep["line_of_action_violations"] == 0
    assert rep["jump_cuts"] == 0
    assert rep["short_shots"] == 0
    assert rep["dead_air_s"] == 0.0
    assert rep["subject_visible_fraction"] >= 0.98
    assert rep["min_camera_actor_distance_m"] >= 0.5
    assert rep["max_camera_accel"] <= 2.0 + 1e-6
    shots = rep["shots"]
    # opened and closed by the two-shot, shot / reverse shot on the speaker between
    assert shots[0]["camera"] == shots[-1]["camera"] == "cam_two"
    assert shots[0]["subject"] == "jean+sara"
    middle = shots[1:-1]
    assert [s["camera"] for s in middle] == ["cam_a", "cam_b", "cam_a", "cam_b"]
    assert [s["subject"] for s in middle] == ["sara", "jean", "sara", "jean"]
    assert all(s["transition"] == "cut" for s in shots[1:-1])
    assert shots[-1]["transition"] == "blend"  # the scene closes on a blend


def test_the_speaker_is_on_a_third_within_2_percent_of_the_width(dialogue):
    folder, rep = dialogue
    rp = Replay(folder)
    try:
        for s in rep["shots"][1:-1]:
            k = rp.index_at(s["end"] - 0.1)  # settled, just before the next cut
            rp.set_tick(k)
            cam = rp.world.cameras[s["camera"]]
            ids = R.item_buffer(rp.world, s["camera"], cam.width, cam.height)
            head = np.nonzero(ids == rp.world.objects[f"{s['subject']}/middle_head_0"].id)
            assert head[1].size > 50
            u = 0.5 * (head[1].min() + head[1].max() + 1) / cam.width
            third = min(abs(u - 1 / 3), abs(u - 2 / 3))
            assert third <= 0.02, (s, u)
    finally:
        rp.world.close()
