"""``group_shot`` (issue 8 §1: "a group framing of 2-4 actors"): a real run with three
and four actors, measured on the item buffer -- every head in the frame box, the
camera on the side of the outermost pair's line that the pair's other shots keep --
and the bad requests as ``file:line:col`` errors of the behaviour."""

from __future__ import annotations

import os

import numpy as np
import pytest

from director.engine import Engine, EngineError
from director.report import analyse
from director.story import load_story

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

STORY = """version: 1
title: group shots
duration: 7.0
dt: 0.04
seed: 1
render: {width: 640, height: 360, fps: 25}
film: {coverage: false}
scene:
  objects:
    - {name: floor, type: plane, size: [16, 16], color: [0.4, 0.4, 0.4]}
  lights:
    - {name: key, type: directional, position: [3, -3, 5], look_at: [0, 0, 1], intensity: 3.0}
cameras:
  - {name: cam3, position: [4, 1, 1.6], look_at: [0, 0, 1.4], fov: 45}
  - {name: cam4, position: [-4, -1, 1.6], look_at: [0, 0, 1.4], fov: 45}
actors:
  - {name: ana, position: [0.2, -1.2], heading: 90}
  - {name: ben, position: [0.6, 0.1], heading: 180}
  - {name: cy, position: [-0.1, 1.3], heading: -90}
  - {name: dan, position: [-0.7, 0.2], heading: 0}
behaviours:
  - {name: groups, file: behaviours/groups.hpts, machine: Groups}
resources:
  - {name: viewpoint, initial: cam3}
"""

HPTS = """machine Groups()
    resources viewpoint
    var g3 = none
    var g4 = none

    initial state Three uses viewpoint
        on enter: G3; G4; cut_to("cam3")
        -> Four after 3.5

    state Four uses viewpoint
        on enter: cut_to("cam4")
""".replace("G3", 'g3 = group_shot("cam3", ["cy", "ana", "ben"], "full")').replace(
    "G4", 'g4 = group_shot("cam4", ["dan", "ana", "cy", "ben"], "medium_long")')


def _story(tmp_path, hpts: str = HPTS):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "groups.hpts").write_text(hpts, encoding="utf-8")
    (folder / "story.yaml").write_text(STORY, encoding="utf-8")
    return folder / "story.yaml"


@pytest.fixture(scope="module")
def groups(tmp_path_factory):
    out = tmp_path_factory.mktemp("groups")
    Engine(load_story(_story(out)), bodies=False).run(out / "run")
    return out / "run"


def _heads(rp, camera: str, actors, k: int):
    """Per actor: (leftmost, rightmost column, top row) of its head in the item buffer,
    as fractions of the width / height."""
    from director import render as R

    rp.set_tick(k)
    cam = rp.world.cameras[camera]
    ids = R.item_buffer(rp.world, camera, cam.width, cam.height)
    out = {}
    for a in actors:
        rows, cols = np.nonzero(ids == rp.world.objects[f"{a}/middle_head_0"].id)
        assert cols.size >= 20, f"{a}'s head not seen by {camera} at tick {k}"
        out[a] = (cols.min() / cam.width, (cols.max() + 1) / cam.width, rows.min() / cam.height)
    return out


def test_a_group_of_three_and_of_four_fits_the_frame_box(groups):
    from director.editing import side_of_line
    from director.replay import Replay

    rep = analyse(groups)
    shots = [(s["camera"], s["subject"], s["primitive"], s["transition"])
             for s in rep["shots"]]
    # (both framings stand square to the same line of interest, on its same side, but
    # a group of four is a new subject for the 30-degree rule: a cut, not a blend)
    assert shots == [("cam3", "ana+ben+cy", "group_shot", "cut"),
                     ("cam4", "ana+ben+cy+dan", "group_shot", "cut")], shots
    assert rep["line_of_action_violations"] == 0 and rep["subject_visible_fraction"] >= 0.98
    rp = Replay(groups)
    try:
        for cam, actors, t in (("cam3", ("ana", "ben", "cy"), 3.4),
                               ("cam4", ("ana", "ben", "cy", "dan"), 6.9)):
            k = rp.index_at(t)
            heads = _heads(rp, cam, actors, k)
            # every head inside the frame box: within 0.38 of the width from the centre
            # (its middle) and wholly in the frame; the skulls below the top edge
            for a, (lo, hi, top) in heads.items():
                assert 0.0 < lo and hi < 1.0 and top > 0.0, (cam, a, lo, hi, top)
                assert abs(0.5 * (lo + hi) - 0.5) <= 0.38 + 0.01, (cam, a, lo, hi)
            # the group's middle on the centre column (within 3 % of the width)
            left = min(h[0] for h in heads.values())
            right = max(h[1] for h in heads.values())
            assert abs(0.5 * (left + right) - 0.5) <= 0.03, (cam, left, right)
            # the line of interest is the outermost pair's (ana - cy): the camera on the
            # side every shot of that pair keeps (primitives.line_of_interest_side: -1)
            pos = rp.world.cameras[cam].pose[:3, 3]
            a_xy = np.array([0.2, -1.2, 0.0])
            c_xy = np.array([-0.1, 1.3, 0.0])
            assert side_of_line(a_xy, c_xy, pos) == -1.0, (cam, pos)
    finally:
        rp.world.close()


BAD = [
    ('group_shot(cam, ["ana"])', "group_shot frames 2 to 4 actors, got 1 (use shot for one)"),
    ('group_shot(cam, ["ana", "ben", "cy", "dan", "ana"])', "group_shot frames 2 to 4 actors, "
                                                           "got 5"),
    ('group_shot(cam, ["ana", "ben", "ana"])', "group_shot needs different actors, got 'ana'"),
    # computed: a literal 'floor' is refused when the story loads (tests/test_director_story.py)
    ('group_shot(cam, ["ana", "flo" + "or"])', "group_shot actor must be an actor, got 'floor'"),
    ('group_shot(cam, "ana")', "group_shot needs a list of 2 to 4 actors"),
    # computed: a literal "huge" is refused when the story loads (as below)
    ('group_shot(cam, ["ana", "ben"], "hu" + "ge")', "unknown shot size 'huge'"),
]


@pytest.mark.parametrize("call,needle", BAD)
def test_bad_group_requests_are_file_line_col_errors(tmp_path, call, needle):
    hpts = ("machine Groups()\n    var s = none\n    var cam = \"cam3\"\n\n"
            f"    initial state A\n        on enter: s = {call}\n")
    story = load_story(_story(tmp_path, hpts))
    eng = Engine(story, duration=0.2, bodies=False)
    with pytest.raises(EngineError) as exc:
        eng.run()
    msg = str(exc.value)
    assert "groups.hpts:6:" in msg and needle in msg, msg
    # the user's message names the call and the mistake, not the class raising it
    assert f"primitive group_shot() failed: {needle}" in msg and "Error" not in msg, msg


def test_a_literal_bad_group_size_fails_when_the_story_loads(tmp_path):
    """``group_shot(cam, [..], "huge")``: the size is one of the declared choices,
    checked at load, FILE:LINE:COL of the literal in the behaviour file."""
    from director.story import StoryError

    hpts = ("machine Groups()\n    var s = none\n    var cam = \"cam3\"\n\n"
            '    initial state A\n        on enter: s = group_shot(cam, ["ana", "ben"], '
            '"huge", "hihg")\n')
    with pytest.raises(StoryError) as exc:
        load_story(_story(tmp_path, hpts))
    msg = str(exc.value)
    assert "groups.hpts:6:" in msg and "unknown shot size 'huge'; shot sizes: " in msg, msg
    assert "unknown shot angle 'hihg' (did you mean 'high'?)" in msg, msg
