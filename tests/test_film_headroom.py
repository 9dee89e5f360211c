"""Headroom of the over-the-shoulder shot (issue 8 §1, Arijon / Mascelli: the eyes of a
single on the upper third line): measured on real renders -- the item buffer's rows of
the speaker's eyeballs and skull -- in the dialogue story and in the night grocery's
shop talk.  A level optical axis at the speaker's eye height put the eyes on the centre
line (rows 0.50, skull top at 0.41: 40 % headroom)."""

from __future__ import annotations

import os

import numpy as np
from helpers import ROOT

from director.engine import Engine
from director.replay import Replay
from director.report import analyse
from director.story import load_story

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def _rows(rp, camera: str, speaker: str, other: str, k: int):
    """(eyes row, skull-top row, share of the frame that is ``other``) in ``camera``'s
    item buffer at tick index ``k``; rows as fractions of the height from the top."""
    from director import render as R

    rp.set_tick(k)
    cam = rp.world.cameras[camera]
    ids = R.item_buffer(rp.world, camera, cam.width, cam.height)
    obj = rp.world.objects
    eyes = np.concatenate([np.nonzero(ids == obj[f"{speaker}/{e}"].id)[0]
                           for e in ("eye_l", "eye_r")])
    head = np.nonzero(ids == obj[f"{speaker}/middle_head_0"].id)[0]
    assert eyes.size >= 5 and head.size >= 5, (camera, k)
    mine = [o.id for n, o in obj.items() if n.startswith(other + "/")]
    return (float(eyes.mean() + 0.5) / cam.height, float(head.min()) / cam.height,
            float(np.isin(ids, mine).mean()))


def _check_over_shoulders(folder, at_least: int):
    rep = analyse(folder)
    shots = [s for s in rep["shots"] if s["primitive"] == "over_shoulder"]
    assert len(shots) >= at_least, rep["shots"]
    rp = Replay(folder)
    try:
        actors = list(rp.bodies)
        for s in shots:
            other = next(a for a in actors if a != s["subject"])
            for t in (s["start"] + 0.3, s["end"] - 0.1):
                eyes, skull, fg = _rows(rp, s["camera"], s["subject"], other, rp.index_at(t))
                # the eyes on the upper third line (within 3 % of the height), the
                # skull inside the frame with some headroom above it
                assert abs(eyes - 1 / 3) <= 0.03, (s, t, eyes)
                assert 0.05 < skull < eyes, (s, t, skull)
                # the near actor's shoulder still in the foreground
                assert fg >= 0.03, (s, t, fg)
    finally:
        rp.world.close()
    return rep


def test_the_dialogue_over_shoulders_put_the_eyes_on_the_upper_third(tmp_path):
    Engine(load_story(ROOT / "stories/dialogue/story.yaml"), bodies=False).run(tmp_path)
    rep = _check_over_shoulders(tmp_path, 3)
    assert rep["line_of_action_violations"] == rep["jump_cuts"] == rep["short_shots"] == 0
    assert rep["dead_air_s"] == 0.0


def test_the_grocery_shop_talk_over_shoulders_too(tmp_path):
    story = load_story(ROOT / "stories/night_grocery/story.yaml")
    Engine(story, bodies=False, duration=33.0).run(tmp_path)
    _check_over_shoulders(tmp_path, 2)
