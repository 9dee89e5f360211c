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


ENDS = '''machine Edit()
    resources viewpoint
    var a = none

    initial state One uses viewpoint
        on enter: a = shot("cam_two", "jean", "close"); cut_to("cam_two")
        -> End after 2.0

    final state End
'''


def test_no_dead_air_the_default_coverage_takes_the_free_viewpoint(tmp_path):
    path = _story(tmp_path, "stories/dialogue/story.yaml", ENDS)
    out = tmp_path / "run"
    Engine(load_story(path), duration=16.0, bodies=False).run(out)
    rep = analyse(out)
    assert rep["dead_air_s"] == 0.0
    shots = rep["shots"]
    # the close-up, then the master two-shot of the pair on the same camera (a move)
    assert shots[0]["subject"] == "jean" and shots[0]["size"] in ("close", "medium_close")
    assert shots[1]["subject"] == "jean+sara" and shots[1]["transition"] == "move"
    assert shots[1]["size"] in ("full", "long")
    assert 2.0 <= shots[1]["start"] <= 2.2
    # and without the coverage the end is dead air
    text = path.read_text().replace("version: 1\n", "version: 1\nfilm: {coverage: false}\n")
    path.write_text(text)
    out2 = tmp_path / "run2"
    Engine(load_story(path), duration=16.0, bodies=False).run(out2)
    assert analyse(out2)["dead_air_s"] >= 13.0


BLOCK = '''machine Edit()
    resources viewpoint
    var a = none
    var b = none

    initial state Watch uses viewpoint
        on enter: a = shot("cam_two", "jean", "medium"); TWO; cut_to("cam_two")
        -> Away on bad_shot

    # the shot went bad: the behaviour adapts (another camera)
    state Away uses viewpoint
        on enter: cut_to("cam_a")

machine Walker(to: list)
    var w = none

    initial state Go
        on enter: w = walk_to("sara", to)
'''.replace("TWO;", 'b = two_shot("cam_a", "jean", "sara", "full");')


def test_a_shot_that_becomes_bad_raises_bad_shot_and_the_behaviour_adapts(tmp_path):
    import numpy as np

    from director.recording import Recording

    path = _story(tmp_path, "stories/dialogue/story.yaml", BLOCK)
    probe = tmp_path / "probe"
    Engine(load_story(path), duration=0.2, bodies=False).run(probe)
    cam = Recording.open(probe / "recording").pose("cam_two")[-1, :3, 3]
    jean = np.array([-0.8, 0.0])
    stop = (0.45 * cam[:2] + 0.55 * jean).round(2).tolist()  # sara walks into the view
    text = path.read_text().replace(
        "machine: Edit}\n", "machine: Edit}\n  - {name: walker, file: behaviours/edit.hpts, "
        f"machine: Walker, args: {{to: {stop}}}}}\n")
    path.write_text(text)
    out = tmp_path / "run"
    Engine(load_story(path), duration=10.0, bodies=False).run(out)
    rec = Recording.open(out / "recording")
    q = rec.signal("cam_two.quality")
    assert q[:10, 0].min() == 1.0  # jean fully visible at first
    bad = [(round(float(rec.times[k]), 2), e["args"]) for k in range(len(rec))
           for e in rec.meta_at(k).get("events", []) if e["name"] == "bad_shot"]
    assert bad and bad[0][1][0] == "cam_two", bad
    k_bad = int(round(bad[0][0] / rec.dt))
    # raised ahead of the occlusion (director.shot_quality's predicted occlusion): jean
    # still fully visible, sara hiding his eyes within the prediction's 0.5 s and most
    # of him a little later (here 1.80 s, then 2.48 s)
    assert bad[0][1][1].startswith("occlusion predicted in "), bad
    assert q[k_bad - 1, 0] == 1.0 and q[k_bad - 1, 3] > 0.0
    k_hidden = int(np.nonzero(q[:, 0] < 0.5)[0][0])
    assert 0.2 <= (k_hidden - k_bad) * rec.dt <= 1.0, (k_bad, k_hidden)
    rep = analyse(out)
    assert [s["camera"] for s in rep["shots"]][:2] == ["cam_two", "cam_a"]
    assert abs(rep["shots"][1]["start"] - bad[0][0]) < 1.6  # the cut follows (min_shot)


HOLD = '''machine Edit()
    resources viewpoint
    var a = none
    var b = none

    initial state Hold uses viewpoint
        on enter: a = shot("cam_two", "jean", "medium"); cut_to("cam_two")
        ANSWER
'''
ANSWERED = '''-> Away on max_shot

    state Away uses viewpoint
        on enter: b = shot("cam_b", "sara", "medium"); cut_to("cam_b")
        -> Hold on max_shot'''


@pytest.mark.parametrize("answered", [False, True])
def test_a_shot_reaching_max_shot_is_cut_to_coverage_unless_a_behaviour_answers(
        tmp_path, answered):
    """film.max_shot (4 s here): a behaviour holding one shot for ever gets the
    max_shot event; when it does not answer it, the director cuts to coverage -- a free
    camera turned to the shot's subject -- on the tick the shot is max_shot long, and
    the behaviour's camera comes back after film.min_shot: no shot of the film is
    longer than max_shot.  A behaviour that answers (cuts on max_shot) is obeyed."""
    machine = HOLD.replace("ANSWER", ANSWERED if answered else "")
    path = _story(tmp_path, "stories/dialogue/story.yaml", machine)
    text = path.read_text().replace("version: 1\n", "version: 1\nfilm: {max_shot: 4.0}\n")
    path.write_text(text)
    eng, rep = _run(tmp_path, path, 11.0)
    shots = rep["shots"]
    assert rep["long_shots"] == 0 and rep["dead_air_s"] == 0.0, shots
    assert max(s["end"] - s["start"] for s in shots) <= 4.0 + 1e-6
    if answered:  # on the event, delivered the tick before the shot is max_shot long
        assert 4.0 - 2 * 0.04 - 1e-6 <= shots[1]["start"] <= 4.0 + 1e-6
        assert eng.coverage_cuts == []
        assert (shots[1]["camera"], shots[1]["subject"]) == ("cam_b", "sara")
    else:
        assert math.isclose(shots[1]["start"], 4.0, abs_tol=1e-6)
        assert shots[1]["camera"] in ("cam_a", "cam_b") and shots[1]["subject"] == "jean"
        assert [s["camera"] for s in shots[::2]] == ["cam_two"] * len(shots[::2])
        back = shots[2]["start"]
        assert 5.5 - 1e-6 <= back <= 5.5 + 0.04 + 1e-6  # after min_shot (within a tick)
        # covered again when the shot it came back to is max_shot long
        assert [c[0] for c in eng.coverage_cuts] == pytest.approx([4.0, back + 4.0],
                                                                  abs=1e-6)
