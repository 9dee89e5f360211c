"""The museum re-filmed with the film grammar (issue 8): its film report keeps the
clearance, the acceleration bound, no dead air and the subject in view."""

from __future__ import annotations

import pytest
from helpers import ROOT

from director.engine import Engine
from director.report import analyse
from director.story import load_story


@pytest.fixture(scope="module")
def museum(tmp_path_factory):
    out = tmp_path_factory.mktemp("museum_film")
    story = load_story(ROOT / "stories/museum/story.yaml")
    Engine(story, bodies=False).run(out)
    return analyse(out), story


def test_the_museum_film_keeps_the_camera_work_rules(museum):
    rep, story = museum
    assert rep["min_camera_actor_distance_m"] >= story.film.clearance
    assert rep["max_camera_accel"] <= story.film.accel + 1e-6
    assert rep["max_camera_angular_accel_deg"] <= story.film.angular_accel + 1e-6
    assert rep["dead_air_s"] == 0.0
    assert rep["subject_visible_fraction"] >= 0.98
    assert rep["short_shots"] == 0 and rep["long_shots"] == 0
    cams = [s["camera"] for s in rep["shots"]]
    # the two painting cameras take turns, the follow camera cuts in once
    assert cams.count("cam_follow") == 1 and {"cam_room", "cam_room2"} <= set(cams)
    assert all(s["transition"] == "cut" for s in rep["shots"][1:])
