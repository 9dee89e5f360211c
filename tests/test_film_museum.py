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
    # no frozen picture: each painting is pushed in on, the film ends on the visitor
    assert rep["frozen_s"] == 0.0 and rep["frozen_times"] == []
    assert rep["shots"][-1]["subject"] == "visitor"
    assert rep["shots"][-1]["end"] - rep["shots"][-1]["start"] >= story.film.min_shot


def test_the_report_counts_a_frozen_picture(tmp_path):
    """The museum as it was before the push-ins (no `pushes`, no `visitor`): the
    sunflowers and the last painting are a still camera on a still painting for more
    than 8 s -- `frozen_s` counts them, though none of it is dead air."""
    import shutil

    folder = tmp_path / "museum"
    shutil.copytree(ROOT / "stories/museum", folder)
    path = folder / "story.yaml"
    src = path.read_text(encoding="utf-8")
    a, b = src.index("      pushes:\n"), src.index("      visitor: visitor\n")
    path.write_text(src[:a] + src[b + len("      visitor: visitor\n"):], encoding="utf-8")
    out = tmp_path / "run"
    Engine(load_story(path), bodies=False).run(out)
    rep = analyse(out)
    assert rep["dead_air_s"] == 0.0
    assert rep["frozen_limit_s"] == 8.0
    spans = rep["frozen_times"]
    assert rep["frozen_s"] >= 2 * 8.0 and len(spans) >= 2
    assert spans[-1][1] == pytest.approx(40.0) and spans[-1][1] - spans[-1][0] > 11.0
    assert rep["frozen_s"] == pytest.approx(sum(e - s for s, e in spans), abs=1e-3)
