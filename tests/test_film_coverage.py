"""The director's max_shot coverage (Engine._coverage_cut) gives a free camera a sized
shot of the subject, not a bare look-at from wherever it stands: in the shot gallery
as it was (tests/data/gallery_show.yaml: its Show machine holds a camera 14 s > max_shot
12 s) the coverage shots are `full`
shots of Ana, not far tiny figures, and the subject stays in view."""

from __future__ import annotations

import shutil

import pytest
from helpers import ROOT

from director.engine import COVER_MIN_SIZE, Engine
from director.report import analyse
from director.story import load_story


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    out = tmp_path_factory.mktemp("gallery_cover")
    folder = tmp_path_factory.mktemp("gallery_show")
    (folder / "behaviours").mkdir()
    shutil.copy(ROOT / "stories/shots/behaviours/gallery.hpts", folder / "behaviours")
    shutil.copy(ROOT / "tests/data/gallery_show.yaml", folder / "story.yaml")
    eng = Engine(load_story(folder / "story.yaml"), bodies=False)
    eng.run(out)
    return eng, analyse(out)


def test_coverage_gives_a_free_camera_a_sized_shot(gallery):
    eng, rep = gallery
    assert len(eng.coverage_cuts) >= 2
    by_start = {round(s["start"], 2): s for s in rep["shots"]}
    for t, _old, new in eng.coverage_cuts:
        s = by_start[round(t, 2)]
        assert s["camera"] == new and s["subject"] == "ana"
        assert s["size"] == "full", s  # was `long`: a look-at of Ana from ~18 m
    assert rep["subject_visible_fraction"] >= 0.98  # was 0.951
    assert rep["line_of_action_violations"] == 0 and rep["jump_cuts"] == 0
    assert 0.0 < COVER_MIN_SIZE < 0.5
