"""The dialogue story (thesis Fig 5.9a): its film report keeps the editing rules, and
the speaker is framed on a third of the image (measured on real renders)."""

from __future__ import annotations

import os

import numpy as np
import pytest
from helpers import ROOT, face_and_gaze

from director.engine import Engine
from director.recording import Recording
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
    # opened by the two-shot, closed by a blend back to it; each turn of speech: the
    # external reverse on the speaker, the listener's reaction on cam_two, the
    # internal reverse on the speaker
    assert shots[0]["camera"] == shots[-1]["camera"] == "cam_two"
    assert shots[0]["subject"] == shots[-1]["subject"] == "jean+sara"
    assert all(s["transition"] == "cut" for s in shots[1:-1])
    assert shots[-1]["transition"] == "blend"
    middle = [(s["camera"], s["subject"], s["primitive"]) for s in shots[1:-1]]
    turn_b = [("cam_a", "sara", "over_shoulder"), ("cam_two", "jean", "shot"),
              ("cam_a", "sara", "shot")]
    turn_a = [("cam_b", "jean", "over_shoulder"), ("cam_two", "sara", "shot"),
              ("cam_b", "jean", "shot")]
    # the story's lines: 9 s (two beats: the external reverse, the reaction), then
    # 13.5 s twice (three: and the internal reverse)
    assert middle == turn_b[:2] + turn_a + turn_b, middle
    # the internal reverse stands inside the pair (between the two actors along their
    # line), the external one outside it, behind the listener
    rec = Recording.open(_folder / "recording")
    jean, sara = np.array([-0.8, 0.0]), np.array([0.8, 0.0])
    u = (sara - jean) / np.linalg.norm(sara - jean)
    for s in shots[1:-1]:
        if s["camera"] == "cam_two":
            continue
        k = int(round((s["end"] - 0.1) / rec.dt))
        along = float((rec.pose(s["camera"])[k, :2, 3] - jean) @ u) / 1.6
        if s["primitive"] == "shot":  # internal
            assert 0.0 < along < 1.0, (s, along)
        else:  # external
            assert along < 0.0 or along > 1.0, (s, along)


def test_a_turn_is_cut_in_beats_that_follow_its_line(dialogue):
    """The reaction shot and the internal reverse last what the line leaves them: a
    line of L s (the speaker event's argument) is cut into n = floor(L / 4.5) equal
    shots (at most 3), each >= film.min_shot -- so the film cuts no more often than
    the turns need: a mean shot length in Salt's 4-6 s of contemporary films (it was
    2.08 s with fixed 2 s reactions)."""
    _folder, rep = dialogue
    story = load_story(ROOT / "stories/dialogue/story.yaml")
    turns = [(e.at, e.args["line"]) for e in story.timeline if e.event.startswith("speaker")]
    shots = rep["shots"][1:-1]
    for at, line in turns:
        mine = [s for s in shots if at - 1e-6 <= s["start"] < at + line - 1e-6]
        n = max(1, min(3, int(line // 4.5)))
        assert len(mine) == n, (at, mine)
        for s in mine:
            assert abs((s["end"] - s["start"]) - line / n) <= 0.1, (at, s)
    assert 4.0 <= rep["shot_length_s"]["mean"] <= 6.0, rep["shot_length_s"]


def test_every_face_is_on_the_third_opposite_its_gaze(dialogue):
    """Looking room (issue 8's 2 % rule, on the face): in every over-the-shoulder shot,
    reaction shot and internal reverse the speaker's or listener's face -- the middle of
    the eyeballs as rendered -- is within 2 % of the width of a thirds line, the one on
    the side opposite the way the actor looks (the left third when looking right: the
    open two thirds in front of the face)."""
    folder, rep = dialogue
    rp = Replay(folder)
    try:
        for s in rep["shots"][1:-1]:
            k = rp.index_at(s["end"] - 0.1)  # settled, just before the next cut
            u, look = face_and_gaze(rp, s["subject"], s["camera"], k)
            assert abs(look) > 0.01, (s, look)  # a profile or three-quarter view
            third = 1 / 3 if look > 0 else 2 / 3
            assert abs(u - third) <= 0.02, (s, u, look)
    finally:
        rp.world.close()


def test_the_face_point_is_the_rendered_eyeballs_middle():
    from director.actor_body import ActorBody
    from director.framing import FACE_FORWARD

    assert FACE_FORWARD == ActorBody.EYE_OFFSET[2]


def test_the_dialogue_closes_on_a_continuous_blend(dialogue):
    folder, rep = dialogue
    last = rep["shots"][-1]
    assert last["camera"] == "cam_two" and last["transition"] == "blend"
    rec = Recording.open(folder / "recording")
    live = rec.live_cameras()
    k0 = int(round(last["start"] / rec.dt))
    old = live[k0 - 1]
    assert old in ("cam_a", "cam_b", "cam_two") and live[k0] == "cam_two"
    a = rec.pose(old)[:, :3, 3]
    two = rec.pose("cam_two")[:, :3, 3]
    # the frame at the switch is where the old camera was: no jump in the film
    assert np.linalg.norm(two[k0] - a[k0 - 1]) < 0.05
    # the two-shot stands far away (a cut would have jumped there)
    assert np.linalg.norm(two[-1] - a[k0 - 1]) > 1.0
    # the film's velocity is continuous across the switch and the blend: its change
    # per tick stays within the 2 m/s^2 bound (a cut would be a jump of metres)
    film = np.array([a[k] if live[k] == old else two[k] for k in range(k0 - 5, len(live))])
    vel = np.diff(film, axis=0) / rec.dt
    acc = np.linalg.norm(np.diff(vel, axis=0), axis=1) / rec.dt
    assert acc.max() <= 2.0 + 1e-6, acc.max()
    # the blend is eased: slow at both ends, fastest in the middle
    blend = [t for t in rec.meta_at(k0)["tasks"].values() if t["primitive"] == "blend_to"]
    assert blend and blend[0]["args"] == ["cam_two", 2.0]
    length = float(blend[0]["reason"].rsplit(" in ", 1)[1].split()[0])
    assert length >= 2.0  # as asked, or longer when the accel bound needs it
    kb = k0 + int(round(length / rec.dt))
    v = np.linalg.norm(np.diff(two[k0:kb + 1], axis=0), axis=1) / rec.dt
    assert v[len(v) // 2] > 4 * max(v[1], v[-2])
    assert rep["max_camera_accel"] <= 2.0 + 1e-6
