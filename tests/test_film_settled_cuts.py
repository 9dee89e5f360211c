"""Cuts at settled framings (issue 8 §3, director/editing.py): a cut to a camera whose
framing has not settled waits until it does, at most SETTLE_WAIT_S -- on real runs of a
museum room where the second camera is given a painting and cut to at once."""

from __future__ import annotations

from helpers import ROOT

from director.editing import SETTLE_ERROR, SETTLE_WAIT_S
from director.engine import Engine
from director.recording import Recording
from director.report import analyse
from director.story import load_story

EDIT = '''machine Edit()
    resources viewpoint
    var a = none
    var b = none

    initial state One uses viewpoint
        on enter: a = look_at_painting("cam_room", "lilies", 2.6, 0.0); cut_to("cam_room")
        -> Two after 2.0

    state Two uses viewpoint
        on enter: b = look_at_painting("cam_room2", "PAINTING", 2.6, 0.0)
        -> Three after 0.04

    state Three uses viewpoint
        on enter: cut_to("cam_room2")
'''


def _run(tmp_path, painting: str, cam_room2: str | None = None):
    import shutil

    folder = tmp_path / "story"
    shutil.copytree(ROOT / "stories/museum", folder)
    (folder / "behaviours" / "edit.hpts").write_text(EDIT.replace("PAINTING", painting),
                                                     encoding="utf-8")
    src = (folder / "story.yaml").read_text(encoding="utf-8")
    head = src[:src.index("\nbehaviours:\n")]
    if cam_room2 is not None:
        a = head.index("  - {name: cam_room2,")
        b = head.index("\n", a)
        head = head[:a] + cam_room2 + head[b:]
    (folder / "story.yaml").write_text(
        head + "\nbehaviours:\n  - {name: edit, file: behaviours/edit.hpts, machine: Edit}\n"
        "resources:\n  - {name: viewpoint, initial: cam_room}\n", encoding="utf-8")
    out = tmp_path / "run"
    eng = Engine(load_story(folder / "story.yaml"), duration=5.0, bodies=False)
    eng.run(out)
    return eng, analyse(out), Recording.open(out / "recording")


def _error(rec, k, cam):
    tasks = [(float(key.rsplit("@", 1)[1]), t) for key, t in rec.meta_at(k)["tasks"].items()
             if t["agent"] == cam and t["primitive"] == "look_at_painting"]
    return max(tasks, key=lambda x: x[0])[1]["error"]


def test_a_cut_waits_for_the_new_framing_to_settle(tmp_path):
    # cam_room2 stands 0.1 m off its sunflowers shot, turned a little: its framing
    # settles in under a second -- the cut, asked at 2.04 s, comes when it has (2.4 s)
    eng, rep, rec = _run(tmp_path, "sunflowers",
                         "  - {name: cam_room2, position: [2.5, 1.3, 1.6], "
                         "look_at: [2.6, 4, 1.6], fov: 50}")
    shots = rep["shots"]
    assert [s["camera"] for s in shots] == ["cam_room", "cam_room2"]
    t_cut = shots[1]["start"]
    assert 2.04 + 0.04 < t_cut < 2.04 + SETTLE_WAIT_S, t_cut
    k = int(round(t_cut / rec.dt))
    assert _error(rec, k, "cam_room2") <= SETTLE_ERROR + 1e-9
    assert _error(rec, k - 2, "cam_room2") > SETTLE_ERROR  # it had not settled before
    assert [d[1] for d in eng.editor.delayed] == ["cam_room2"]
    assert any("has not settled" in r[2] for r in eng.refusals)


def test_a_framing_that_does_not_settle_in_time_lets_the_cut_through(tmp_path):
    # the dancers, across the room: the camera travels for seconds; the cut waits
    # SETTLE_WAIT_S and then comes (the film does not hold a shot for ever)
    eng, rep, rec = _run(tmp_path, "dancers")
    shots = rep["shots"]
    assert [s["camera"] for s in shots] == ["cam_room", "cam_room2"]
    t_cut = shots[1]["start"]
    assert abs(t_cut - (2.04 + SETTLE_WAIT_S)) <= 0.041 + 1e-9, t_cut
    assert _error(rec, int(round(t_cut / rec.dt)), "cam_room2") > SETTLE_ERROR
    assert len(eng.editor.delayed) == 1


ACTION = '''machine Edit()
    resources viewpoint
    var a = none
    var b = none
    var w = none

    initial state One uses viewpoint
        on enter: a = look_at_painting("cam_room", "lilies", 2.6, 0.0); cut_to("cam_room"); WALK
        -> Two after 2.0

    state Two uses viewpoint
        on enter: b = pursuit("cam_room2", "visitor")
        -> Three after 0.04

    state Three uses viewpoint
        on enter: cut_to("cam_room2")
'''


def _run_action(tmp_path, walking: bool):
    import shutil

    folder = tmp_path / ("walk_story" if walking else "still_story")
    shutil.copytree(ROOT / "stories/museum", folder)
    walk = 'w = walk_to("visitor", [3.0, -1.0])' if walking else 'w = none'
    (folder / "behaviours" / "edit.hpts").write_text(ACTION.replace("WALK", walk),
                                                     encoding="utf-8")
    src = (folder / "story.yaml").read_text(encoding="utf-8")
    head = src[:src.index("\nbehaviours:\n")]
    (folder / "story.yaml").write_text(
        head + "\nbehaviours:\n  - {name: edit, file: behaviours/edit.hpts, machine: Edit}\n"
        "resources:\n  - {name: viewpoint, initial: cam_room}\n", encoding="utf-8")
    out = tmp_path / ("walk" if walking else "still")
    eng = Engine(load_story(folder / "story.yaml"), duration=4.0, bodies=False)
    eng.run(out)
    rec = Recording.open(out / "recording")
    k = int(round(2.08 / rec.dt))
    err = [t for key, t in rec.meta_at(k)["tasks"].items() if t["agent"] == "cam_room2"
           and t["primitive"] == "pursuit"][0]["error"]
    return eng, analyse(out), err, rec.signal("visitor.speed")[k, 0]


def test_a_cut_on_action_does_not_wait_for_the_framing(tmp_path):
    """cam_room2 turned to pursue the visitor, across the room: its framing has not
    settled 0.04 s later -- the visitor walking (> 0.3 m/s), the cut goes at once (a
    cut on action); standing, it waits."""
    eng, rep, err, speed = _run_action(tmp_path, walking=True)
    assert err > SETTLE_ERROR and speed > 0.3, (err, speed)
    assert rep["shots"][1]["camera"] == "cam_room2"
    assert abs(rep["shots"][1]["start"] - 2.08) < 0.041, rep["shots"][1]["start"]
    assert eng.editor.delayed == []
    eng2, rep2, err2, speed2 = _run_action(tmp_path, walking=False)
    assert err2 > SETTLE_ERROR and speed2 < 0.3
    assert rep2["shots"][1]["start"] > 2.08 + 0.041
    assert [d[1] for d in eng2.editor.delayed] == ["cam_room2"]
