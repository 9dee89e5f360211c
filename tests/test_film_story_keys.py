"""The story's film keys: ``min_shot`` must be shorter than ``max_shot`` -- a clean
``story.yaml:LINE`` error naming both, from the loader and from ``director run``."""

from __future__ import annotations

import shutil

import pytest
from helpers import ROOT

from director.cli import main
from director.story import StoryError, load_story


def _story(tmp_path, film: str):
    src = (ROOT / "stories/museum/story.yaml").read_text(encoding="utf-8")
    folder = tmp_path / "museum"
    shutil.copytree(ROOT / "stories/museum", folder)
    text = src.replace("duration: 40.0\n", f"film: {film}\nduration: 40.0\n")
    (folder / "story.yaml").write_text(text, encoding="utf-8")
    line = text.splitlines().index(f"film: {film}") + 1
    return folder / "story.yaml", line


@pytest.mark.parametrize("film", ["{min_shot: 5, max_shot: 2}", "{min_shot: 3, max_shot: 3}",
                                  "{min_shot: 13}"])
def test_min_shot_not_below_max_shot_is_a_file_line_error(tmp_path, film):
    path, line = _story(tmp_path, film)
    with pytest.raises(StoryError) as exc:
        load_story(path)
    msg = str(exc.value)
    assert f"story.yaml:{line}:" in msg and "must be shorter than max_shot" in msg, msg
    assert "Traceback" not in msg


def test_director_run_refuses_it_with_one_line(tmp_path, capsys):
    path, line = _story(tmp_path, "{min_shot: 5, max_shot: 2}")
    assert main(["run", str(path), "--no-render", "--duration", "0.1",
                 "--out", str(tmp_path / "run")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"story.yaml:{line}: film: min_shot (5 s) must be shorter " \
        "than max_shot (2 s)" in err[0], err


def test_a_valid_pair_loads(tmp_path):
    path, _ = _story(tmp_path, "{min_shot: 2, max_shot: 9}")
    film = load_story(path).film
    assert (film.min_shot, film.max_shot) == (2.0, 9.0)
