"""The film report (``director report RUN``): shot list, statistics and rule checks on
real runs, and its geometry helpers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import ROOT

from director import framing as F
from director import report as R
from director.cli import main
from director.engine import Engine
from director.story import load_story

KEYS = {"shots", "shot_length_s", "line_of_action_violations", "jump_cuts", "short_shots",
        "dead_air_s", "subject_visible_fraction", "min_camera_actor_distance_m",
        "max_camera_accel"}


@pytest.fixture(scope="module")
def museum_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("museum")
    story = load_story(ROOT / "stories/museum/story.yaml")
    Engine(story, duration=24.0, bodies=False).run(out)
    return out


def test_report_json_has_the_issue_keys_and_a_shot_list(museum_run, capsys):
    assert main(["report", str(museum_run), "--json"]) == 0
    out = capsys.readouterr().out
    rep = json.loads(out.strip().splitlines()[-1])
    assert KEYS <= set(rep)
    assert {"mean", "median", "min", "max"} <= set(rep["shot_length_s"])
    shots = rep["shots"]
    for s in shots:
        assert {"start", "end", "camera", "size", "subject", "transition"} <= set(s)
        assert s["end"] > s["start"]
    # the shots tile the film, in time order, the first one on the painting camera
    assert shots[0]["start"] == 0.0 and shots[-1]["end"] == pytest.approx(24.0)
    for a, b in zip(shots, shots[1:]):
        assert b["start"] == pytest.approx(a["end"])
    assert shots[0]["camera"] == "cam_room" and shots[0]["subject"] == "lilies"
    # the visitor reaches the east zone: the follow camera is cut to
    follow = [s for s in shots if s["camera"] == "cam_follow"]
    assert follow and follow[0]["transition"] == "cut" and follow[0]["subject"] == "visitor"
    assert follow[0]["size"] in F.SIZE_ORDER
    assert 0.0 <= rep["subject_visible_fraction"] <= 1.0
    assert rep["min_camera_actor_distance_m"] >= 0.0
    # the human-readable part comes first
    assert "line of action violations" in out and "shot length" in out


def test_report_of_a_missing_run_is_a_clean_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "not a run folder" in err and "Traceback" not in err


def test_line_side_and_capsule_geometry():
    assert F.line_side([0, 0], [1, 0], [0.5, 1]) == 1.0
    assert F.line_side([0, 0], [1, 0], [0.5, -1]) == -1.0
    assert F.line_side([0, 0], [1, 0], [3, 0]) == 0.0
    caps = R.actor_capsules(np.zeros(3), np.array([0.0, 0.0, 1.65]))
    # 1 m in front of the chest: 1 - body radius
    assert R.capsule_distance([1.0, 0, 1.0], caps) == pytest.approx(1.0 - R.BODY_R)
    # segment distance: two crossing segments at 0.3 m
    assert R.segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 0.3], [0, 1, 0.3]) == \
        pytest.approx(0.3)


def test_size_classes_follow_the_frame_span():
    for name in F.SIZE_ORDER:
        assert F.classify(F.SPANS[name]) == name
    spans = [F.SPANS[n] for n in F.SIZE_ORDER]
    assert spans == sorted(spans)  # tighter sizes span less
    with pytest.raises(ValueError, match="unknown shot size 'huge'"):
        F.size_of("huge")


# ---------------------------------------------------------------- subjects and object sizes


def test_painting_inserts_are_classed_by_their_share_of_the_frame(museum_run):
    rep = R.analyse(museum_run)
    paintings = [s for s in rep["shots"] if s["subject"] in ("lilies", "sunflowers",
                                                             "dancers", "pearl")]
    assert paintings
    for s in paintings:
        # a painting 2.6 m away fills about half the frame height: not a body's `full`
        assert s["size"] in ("medium_close", "close"), s
        assert s["subject_from"] == "task"
    assert [R.object_size_class(f) for f in (1.2, 0.7, 0.5, 0.35, 0.25, 0.15, 0.05)] == \
        list(F.SIZE_ORDER)
    assert R.object_size_class(0.0) == "unknown"


@pytest.fixture(scope="module")
def grocery_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("grocery")
    story = load_story(ROOT / "stories/night_grocery/story.yaml")
    Engine(story, duration=24.0, bodies=False).run(out)
    return out


def test_shots_whose_task_names_no_subject_are_named_from_the_frame(grocery_run):
    """The night grocery's credits (rails over a text panel) and its shop shots
    (look-ats of points, rails) name no subject in their tasks: the report names what is
    in frame -- the credits panel, then Jean, who walks into the shop."""
    rep = R.analyse(grocery_run)
    shots = rep["shots"]
    assert all(s["subject"] for s in shots), shots
    inferred = [s for s in shots if s["subject_from"] == "frame"]
    assert inferred and shots[0]["subject"] == "credits" and shots[0]["size"] != "unknown"
    assert {s["subject"] for s in inferred[1:]} <= {"jean", "sara"}, inferred
    # naming them changes no rule count and no visible fraction (the task's subject is
    # judged, as the editor does)
    assert rep["line_of_action_violations"] == 0 and rep["jump_cuts"] == 0
    assert rep["subject_visible_fraction"] == 1.0
