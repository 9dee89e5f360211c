"""The film director meta-behaviour (FilmDirector, @behaviours/director.hpts) on the
real engine: the arrival story (stories/arrival/).  It launches the camera behaviours,
raises priorities from the story's facts -- an actor entering the room, a dialogue
starting, an event tagged dramatic -- and the reactive mode competes for `viewpoint`
with resume; the film keeps the editing rules."""

from __future__ import annotations

import json

import pytest
from helpers import ROOT

from director.engine import Engine
from director.recording import Recording
from director.report import analyse
from director.story import load_story


@pytest.fixture(scope="module")
def arrival(tmp_path_factory):
    out = tmp_path_factory.mktemp("arrival")
    Engine(load_story(ROOT / "stories/arrival/story.yaml"), bodies=False).run(out)
    rec = Recording.open(out / "recording")
    trace = [json.loads(x) for x in (out / "trace.jsonl").read_text().splitlines() if x]
    return out, rec, trace


def _at(rec, t):
    return rec.meta_at(int(round(t / rec.dt)))


def test_the_director_launches_the_camera_behaviours(arrival):
    _out, _rec, trace = arrival
    kids = {r["machine_type"] for r in trace if r.get("parent") == "FilmDirector#1"}
    assert {"RoomFilming", "DialogueScene", "DramaticCloseUp"} <= kids


def test_story_facts_raise_priorities_and_the_viewpoint_follows(arrival):
    _out, rec, trace = arrival
    # Jean walking into the room raises room_enter (a zone), and the director's state
    entered = [r["t"] for r in trace if r.get("event") == "room_enter"
               and r["args"][0] == "jean"]
    assert len(entered) == 1 and 3.0 < entered[0] < 10.0
    states = [(r["t"], r["to"]) for r in trace if r.get("machine") == "FilmDirector#1"
              and "to" in r]
    assert ("Entrance" in [s for t, s in states if abs(t - entered[0]) < 0.1])
    order = [s for _t, s in states]
    i = order.index("Conversation")
    assert order[i:i + 3] == ["Conversation", "Drama", "Conversation"] and order[-1] == "Calm"

    def holder(t):
        return _at(rec, t)["resources"]["viewpoint"] or ""

    for t in (2.0, 8.0, 13.0):  # the room filming of Jean
        assert holder(t).startswith("RoomFilming"), (t, holder(t))
    for t in (15.0, 20.0, 23.0):  # dialogue_start at 14 s: the dialogue's priority rises
        assert holder(t).startswith("DialogueScene"), (t, holder(t))
    for t in (24.0, 26.0):  # dramatic.crash at 23.5 s: the forced close-up, above all
        assert holder(t).startswith("DramaticCloseUp"), (t, holder(t))
    for t in (27.0, 30.0):  # the dialogue resumes
        assert holder(t).startswith("DialogueScene"), (t, holder(t))
    assert holder(34.0).startswith("RoomFilming")  # dialogue_end at 32 s


def test_the_behaviours_put_aside_resume_the_state_they_left(arrival):
    _out, rec, _trace = arrival
    m = lambda t: _at(rec, t)["machines"]  # noqa: E731
    assert m(20.0)["RoomFilming#2"] == "Pause"
    left = m(14.0)["RoomFilming#2"]  # the state it was in when the dialogue took over
    assert m(34.0)["RoomFilming#2"] == left == "Follow"
    assert m(25.0)["DialogueScene#3"] == "Wait"
    assert m(23.48)["DialogueScene#3"] == m(27.0)["DialogueScene#3"] == "ReactA"


def test_the_arrival_film_keeps_the_rules(arrival):
    out, _rec, _trace = arrival
    rep = analyse(out)
    assert rep["line_of_action_violations"] == 0 and rep["jump_cuts"] == 0
    assert rep["short_shots"] == 0 and rep["dead_air_s"] == 0.0 and rep["frozen_s"] == 0.0
    assert rep["subject_visible_fraction"] >= 0.98
    cams = [s["camera"] for s in rep["shots"]]
    assert "cam_drama" in cams and cams[0] == "cam_room" and cams[-1] == "cam_room"
    drama = rep["shots"][cams.index("cam_drama")]
    assert drama["subject"] == "jean" and drama["size"] == "close"
    assert 23.5 <= drama["start"] <= 23.6
