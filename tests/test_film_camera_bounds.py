"""A camera's own acceleration bounds (issue 8 §2: "an acceleration bound per camera
(story key, default 2 m/s^2, 180 deg/s^2)"): ``cameras[].accel`` and
``cameras[].angular_accel`` override ``film.accel`` / ``film.angular_accel`` for that
camera, are checked with ``story.yaml:LINE:`` errors, and bound the live camera's
motion on a real run (its film report's peaks)."""

from __future__ import annotations

import json

import pytest
from helpers import ROOT

from director.engine import Engine
from director.report import analyse
from director.story import check_story, load_story

STORY = """\
version: 1
title: bounds
duration: 10.0
dt: 0.04
render: {{width: 320, height: 180, fps: 25}}
scene:
  objects:
    - {{name: floor, type: plane, size: [40, 40]}}
cameras:
  - {{name: cam, position: [-4, 5, 1.6], look_at: [-6, 0, 1.2], fov: 45{extra}}}
actors:
  - {{name: ben, position: [-6, 0], heading: 0, params: {{speed: 0.9}}}}
behaviours:
  - name: follow
    file: gallery.hpts
    machine: Gallery
    agent: cam
    args: {{subject: ben, sizes: [full, medium_long], angles: [eye, high], side: left,
            hold: 3.0}}
  - name: stroll
    file: gallery.hpts
    machine: Stroll
    agent: ben
    args: {{a: [-6, 0], b: [30, 0]}}
resources:
  - {{name: viewpoint, initial: cam}}
"""

def _story(tmp_path, extra: str = ""):
    folder = tmp_path / "story"
    folder.mkdir(parents=True)
    (folder / "gallery.hpts").write_text(
        (ROOT / "stories/shots/behaviours/gallery.hpts").read_text())
    path = folder / "story.yaml"
    path.write_text(STORY.format(extra=extra))
    return path


def _peaks(tmp_path, extra: str = ""):
    path = _story(tmp_path, extra)
    out = tmp_path / "run"
    Engine(load_story(path), bodies=False).run(out)
    rep = analyse(out)
    return rep["max_camera_accel"], rep["max_camera_angular_accel_deg"]


def test_a_camera_with_lower_bounds_moves_within_them(tmp_path):
    acc, ang = _peaks(tmp_path / "film")
    # the film's defaults: the moves between the sizes reach well past 0.5 m/s^2 and
    # 40 deg/s^2 (so the bounds below are felt)
    assert 0.6 < acc <= 2.0 + 1e-6 and 45.0 < ang <= 180.0 + 1e-6, (acc, ang)
    slow_acc, slow_ang = _peaks(tmp_path / "own", ", accel: 0.5, angular_accel: 40")
    assert slow_acc <= 0.5 + 1e-6 and slow_ang <= 40.0 + 1e-6, (slow_acc, slow_ang)


def test_the_engine_gives_each_camera_its_own_bounds_or_the_films(tmp_path):
    path = _story(tmp_path, ", accel: 0.7")
    eng = Engine(load_story(path), bodies=False)
    cam = eng.cameras["cam"]
    assert (cam.accel, cam.angular_accel) == (0.7, 180.0)  # the film's angular bound


@pytest.mark.parametrize("extra, message", [
    (", accel: 0", "must be in [0.01, 100.0], got 0"),
    (", accel: -1.5", "must be in [0.01, 100.0], got -1.5"),
    (", accel: fast", "expected a number, got the text 'fast'"),
    (", angular_accel: 0", "must be in [1.0, 10000.0], got 0"),
    (", angular_accel: [90]", "expected a number"),
])
def test_a_bad_camera_bound_is_a_story_line_error(tmp_path, extra, message):
    path = _story(tmp_path, extra)
    _story_obj, problems = check_story(path)
    line = STORY.splitlines().index(next(ln for ln in STORY.splitlines()
                                         if ln.startswith("  - {{name: cam,"))) + 1
    texts = [str(p) for p in problems]
    assert any(t.startswith(f"{path}:{line}:") and message in t for t in texts), texts


def test_the_published_schema_has_the_camera_bounds():
    schema = json.loads((ROOT / "stories/story.schema.json").read_text())
    props = schema["$defs"]["CameraSpec"]["properties"]
    assert props["accel"]["minimum"] == 0.01 and props["accel"]["type"] == "number"
    assert props["angular_accel"]["minimum"] == 1.0
