"""Transitions between cameras: ``blend_to`` (an animated transition, recorded as
``blend``), ``cut_to(camera, true)`` (a forced early cut, counted by the report), and
``over_shoulder``'s size -- on real runs of real stories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import ROOT

from director import framing as F
from director.engine import Engine
from director.recording import Recording
from director.report import analyse
from director.shots.over_shoulder import over_shoulder_pose
from director.story import load_story


@pytest.fixture(scope="module")
def dialogue(tmp_path_factory):
    out = tmp_path_factory.mktemp("dialogue_blend")
    Engine(load_story(ROOT / "stories/dialogue/story.yaml"), duration=18.0,
           bodies=False).run(out)
    return out, analyse(out)


def test_the_dialogue_closes_on_a_continuous_blend(dialogue):
    folder, rep = dialogue
    last = rep["shots"][-1]
    assert last["camera"] == "cam_two" and last["transition"] == "blend"
    rec = Recording.open(folder / "recording")
    live = rec.live_cameras()
    k0 = int(round(last["start"] / rec.dt))
    old = live[k0 - 1]
    assert old in ("cam_a", "cam_b") and live[k0] == "cam_two"
    a = rec.pose(old)[:, :3, 3]
    two = rec.pose("cam_two")[:, :3, 3]
    # the frame at the switch is where the old camera was: no jump in the film
    assert np.linalg.norm(two[k0] - a[k0 - 1]) < 0.05
    # the two-shot camera itself stood far away (a cut would have jumped there)
    assert np.linalg.norm(two[k0 - 1] - a[k0 - 1]) > 1.0
    # the film's velocity is continuous across the switch and the blend: its change
    # per tick stays within the 2 m/s^2 bound (a cut would be a jump of metres)
    film = np.array([a[k] if live[k] == old else two[k] for k in range(k0 - 5, len(live))])
    vel = np.diff(film, axis=0) / rec.dt
    acc = np.linalg.norm(np.diff(vel, axis=0), axis=1) / rec.dt
    assert acc.max() <= 2.0 + 1e-6, acc.max()
    assert np.linalg.norm(two[-1] - two[k0 - 1]) < 0.3
    # the blend is eased: slow at both ends, fastest in the middle
    blend = [t for t in rec.meta_at(k0)["tasks"].values() if t["primitive"] == "blend_to"]
    assert blend and blend[0]["args"] == ["cam_two", 2.0]
    length = float(blend[0]["reason"].rsplit(" in ", 1)[1].split()[0])
    assert length >= 2.0  # as asked, or longer when the accel bound needs it
    kb = k0 + int(round(length / rec.dt))
    v = np.linalg.norm(np.diff(two[k0:kb + 1], axis=0), axis=1) / rec.dt
    assert v[len(v) // 2] > 4 * max(v[1], v[-2])
    assert rep["max_camera_accel"] <= 2.0 + 1e-6


def _story(tmp_path, machine: str):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "edit.hpts").write_text(machine, encoding="utf-8")
    src = (ROOT / "stories/shots/story.yaml").read_text(encoding="utf-8")
    head = src[:src.index("behaviours:\n  - name: wide")]
    (folder / "story.yaml").write_text(
        head + "behaviours:\n  - {name: edit, file: behaviours/edit.hpts, machine: Edit}\n"
        "resources:\n  - {name: viewpoint, initial: cam_wide}\n", encoding="utf-8")
    return folder / "story.yaml"


SHOTS = 'a = shot("cam_wide", "ana", "full"); b = shot("cam_tele", "ana", "close")'
EDIT = '''machine Edit(force: bool = false)
    resources viewpoint
    var a = none
    var b = none

    initial state One uses viewpoint
        on enter: SHOTS; cut_to("cam_wide")
        -> Two after 0.4

    state Two uses viewpoint
        on enter: cut_to("cam_tele", force)
'''.replace("SHOTS", SHOTS)


@pytest.mark.parametrize("force", [False, True])
def test_a_forced_cut_comes_at_once_and_is_counted(tmp_path, force):
    path = _story(tmp_path, EDIT.replace("force: bool = false", f"force: bool = "
                                         f"{'true' if force else 'false'}"))
    out = tmp_path / "run"
    Engine(load_story(path), duration=3.0, bodies=False).run(out)
    rep = analyse(out)
    shots = rep["shots"]
    assert [s["camera"] for s in shots] == ["cam_wide", "cam_tele"]
    if force:  # cut at 0.4 s, before film.min_shot (1.5 s): a violation, counted
        assert math.isclose(shots[1]["start"], 0.4, abs_tol=0.05)
        assert rep["forced_cuts"] == 1 and rep["short_shots"] == 1
    else:  # the cut waits for the minimum shot length
        assert math.isclose(shots[1]["start"], 1.5, abs_tol=0.05)
        assert rep["forced_cuts"] == 0 and rep["short_shots"] == 0


@pytest.mark.parametrize("fov,sizes", [(40.0, {"full"}),
                                       (22.0, {"medium", "medium_long", "full"})])
def test_over_shoulder_sizes_frame_the_speaker_at_that_size(fov, sizes):
    a, hb = np.array([-0.8, 0.0, 1.0]), np.array([0.8, 0.0, 1.654])
    w, h = 640, 360
    f = (h / 2) / math.tan(math.radians(fov) / 2)
    ok = set()
    for size in F.SIZE_ORDER:
        pose = over_shoulder_pose(a, hb, w, f, 1.0, size=size, height=h)
        if pose is None:
            continue
        ok.add(size)
        cMw = np.linalg.inv(pose)
        skull = hb + [0, 0, F.REST["skull"] - F.REST["eyes"]]
        pc = cMw[:3, :3] @ skull + cMw[:3, 3]
        row = (h / 2 + f * pc[1] / pc[2]) / h
        assert abs(row - F.SIZES[size].top_line) < 0.01, (size, row)
        span = 2 * pc[2] * math.tan(math.radians(fov) / 2)
        assert F.classify(span) == size
        # the speaker's head on a third of the width
        head = cMw[:3, :3] @ hb + cMw[:3, 3]
        u = (w / 2 + f * head[0] / head[2]) / w
        assert min(abs(u - 1 / 3), abs(u - 2 / 3)) < 0.01
    assert ok == sizes
