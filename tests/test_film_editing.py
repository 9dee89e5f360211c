"""The editing rules the director enforces (director/editing.py), on real runs of real
stories: the line of action (a crossing cut refused, allowed through a neutral shot),
the 30-degree rule (a would-be jump cut becomes a blend), no cut in the first 0.5 s
of a camera move, and the max_shot event."""

from __future__ import annotations

import math

import pytest
from helpers import ROOT

from director.engine import Engine
from director.report import analyse
from director.story import load_story


def _story(tmp_path, source: str, machine: str, cameras: str | None = None):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "edit.hpts").write_text(machine, encoding="utf-8")
    src = (ROOT / source).read_text(encoding="utf-8")
    head = src[:src.index("\nbehaviours:\n")]
    if cameras is not None:
        a, b = head.index("cameras:\n"), head.index("\nactors:\n")
        head = head[:a] + cameras + head[b:]
    (folder / "story.yaml").write_text(
        head + "\nbehaviours:\n  - {name: edit, file: behaviours/edit.hpts, machine: Edit}\n"
        "resources:\n  - {name: viewpoint, initial: cam_two}\n", encoding="utf-8")
    return folder / "story.yaml"


def _run(tmp_path, path, duration):
    out = tmp_path / "run"
    eng = Engine(load_story(path), duration=duration, bodies=False)
    eng.run(out)
    return eng, analyse(out)


SETUP = ('two = two_shot("cam_two", "jean", "sara", "full"); '
         'x = shot("cam_a", "jean", "medium", "eye", "SIDE"); '
         'n = shot("cam_b", "jean", "medium", "high", "auto")')
CROSS = '''machine Edit()
    resources viewpoint
    var two = none
    var x = none
    var n = none

    initial state Two uses viewpoint
        on enter: SETUP; cut_to("cam_two")
        -> Cross after 2.0

    state Cross uses viewpoint
        on enter: cut_to("cam_a")
        -> Neutral after 2.0

    state Neutral uses viewpoint
        on enter: cut_to("cam_b")
        -> Cross2 after 2.0

    state Cross2 uses viewpoint
        on enter: cut_to("cam_a")
'''
# cam_b starts on the line of interest, behind sara: its "auto" shot of jean is neutral
CAMS = """cameras:
  - {name: cam_two, position: [0, -4, 1.6], look_at: [0, 0, 1.3], fov: 45}
  - {name: cam_a, position: [-2, -1, 1.6], look_at: [0, 0, 1.5], fov: 40}
  - {name: cam_b, position: [3.5, 0, 1.6], look_at: [0, 0, 1.5], fov: 40}
"""


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_cut_across_the_line_is_refused_unless_through_a_neutral_shot(tmp_path, side):
    machine = CROSS.replace("SETUP", SETUP).replace("SIDE", side)
    eng, rep = _run(tmp_path, _story(tmp_path, "stories/dialogue/story.yaml", machine,
                                     CAMS), 7.0)
    shots = [(s["camera"], round(s["start"], 2)) for s in rep["shots"]]
    assert rep["line_of_action_violations"] == 0
    crossing = [r for r in eng.refusals if r[2] == "line of action"]
    if crossing:  # jean's other side: refused at 2 s, cam_two stays; via cam_b at 4 s
        assert shots == [("cam_two", 0.0), ("cam_b", 4.0), ("cam_a", 6.0)], shots
        assert crossing[0][:2] == (2.0, "cam_a")
    else:  # the two-shot's side: the cut at 2 s goes through
        assert shots[:2] == [("cam_two", 0.0), ("cam_a", 2.0)], shots


def test_exactly_one_side_of_jean_crosses_the_line(tmp_path):
    refused = []
    for side in ("left", "right"):
        machine = CROSS.replace("SETUP", SETUP).replace("SIDE", side)
        eng, _rep = _run(tmp_path / side, _story(tmp_path / side,
                                                 "stories/dialogue/story.yaml", machine,
                                                 CAMS), 2.5)
        refused.append(any(r[2] == "line of action" for r in eng.refusals))
    assert sorted(refused) == [False, True]


JUMP = '''machine Edit()
    resources viewpoint
    var a = none
    var b = none

    initial state One uses viewpoint
        on enter: A; B; cut_to("cam_wide")
        -> Two after 2.0

    state Two uses viewpoint
        on enter: cut_to("cam_tele")
'''.replace("A;", 'a = shot("cam_wide", "ana", "medium", "eye", "left");').replace(
    "B;", 'b = shot("cam_tele", "ana", "SIZE", "eye", "left");')


@pytest.mark.parametrize("size,transition", [("medium", "blend"), ("close", "cut")])
def test_a_would_be_jump_cut_becomes_a_blend(tmp_path, size, transition):
    path = _story(tmp_path, "stories/shots/story.yaml", JUMP.replace("SIZE", size))
    text = path.read_text().replace("initial: cam_two", "initial: cam_wide")
    path.write_text(text)
    _eng, rep = _run(tmp_path, path, 4.5)
    shots = rep["shots"]
    assert [s["camera"] for s in shots] == ["cam_wide", "cam_tele"]
    assert shots[1]["transition"] == transition
    assert math.isclose(shots[1]["start"], 2.0, abs_tol=0.05)
    assert rep["jump_cuts"] == 0


MOVE = '''machine Edit()
    resources viewpoint
    var a = none
    var b = none

    initial state One uses viewpoint
        on enter: A; B; cut_to("cam_wide")
        -> Move after 2.0

    state Move uses viewpoint
        on enter: a = shot("cam_wide", "ana", "close", "high")
        -> Cut after 0.2

    state Cut uses viewpoint
        on enter: cut_to("cam_tele")
'''.replace("A;", 'a = shot("cam_wide", "ana", "full");').replace(
    "B;", 'b = shot("cam_tele", "ana", "close");')


def test_no_cut_in_the_first_half_second_of_a_camera_move(tmp_path):
    path = _story(tmp_path, "stories/shots/story.yaml", MOVE)
    path.write_text(path.read_text().replace("initial: cam_two", "initial: cam_wide"))
    eng, rep = _run(tmp_path, path, 4.0)
    shots = rep["shots"]
    assert [s["camera"] for s in shots] == ["cam_wide", "cam_tele"]
    # asked at 2.2 s, 0.2 s into the live camera's move: the cut waits until 0.5 s of it
    assert 2.45 <= shots[1]["start"] <= 2.65, shots[1]["start"]
    assert any(r[2].startswith("the live camera's move") for r in eng.refusals)
