"""Predicted occlusion (issue 8 §4, "predicted occlusion (from the servo occlusion
module)"): the shot quality's line-of-sight tests and its prediction are servo's
(:mod:`servo.secondary.occlusion`), and a predicted occlusion raises the camera's
``bad_shot`` **ahead** of the occlusion -- measured on a real run where an actor walks
between the camera and its subject, against the item buffer's view of the subject's
eyes."""

from __future__ import annotations

import os

import numpy as np

from director import shot_quality as Q
from director.engine import Engine
from director.recording import Recording
from director.replay import Replay
from director.story import load_story
from servo.secondary import occlusion as OCC

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

STORY = """version: 1
title: a walker crosses
duration: 6.0
dt: 0.04
seed: 2
render: {width: 320, height: 180, fps: 25}
film: {coverage: false}
scene:
  objects:
    - {name: floor, type: plane, size: [12, 12], color: [0.4, 0.4, 0.4]}
  lights:
    - {name: key, type: directional, position: [3, -3, 5], look_at: [0, 0, 1], intensity: 3.0}
cameras:
  - {name: cam, position: [3.2, 0, 1.65], look_at: [0, 0, 1.5], fov: 45}
actors:
  - {name: ana, position: [0, 0], heading: 0}
  - {name: ben, position: [1.3, -3.0], heading: 90, params: {speed: 1.0}}
behaviours:
  - {name: watch, file: behaviours/watch.hpts, machine: Watch}
  - {name: walk, file: behaviours/watch.hpts, machine: Walker}
resources:
  - {name: viewpoint, initial: cam}
"""

HPTS = """machine Watch()
    resources viewpoint
    var s = none

    initial state Look uses viewpoint
        on enter: s = shot("cam", "ana", "full"); cut_to("cam")

machine Walker()
    var w = none

    initial state Go
        on enter: w = walk_to("ben", [1.3, 3.0])
"""


def test_the_shot_quality_uses_servos_occlusion_maths():
    assert Q.segment_near_spheres is OCC.segment_near_spheres
    assert Q.segment_hits_box is OCC.segment_crosses_box


def test_a_sphere_crossing_the_line_of_sight_is_predicted_at_its_tick():
    # camera at the origin looking at a target 4 m along x; a sphere of radius 0.19
    # 2 m along, 1 m to the side, coming at 1 m/s: it touches the line after 0.81 s
    dt = 0.04
    k = OCC.ticks_to_occlusion_few((0, 0, 0), (0, 0, 0), (4, 0, 0), (0, 0, 0), dt, 32,
                                   spheres=[(2.0, 1.0, 0.0, 0.19, 0.0, -1.0, 0.0)])
    assert k == 21  # the first tick past 0.81 s (1 - 21 * 0.04 = 0.16 < 0.19)
    # beyond the horizon: none; a static box across the camera's way: its tick
    assert OCC.ticks_to_occlusion_few((0, 0, 0), (0, 0, 0), (4, 0, 0), (0, 0, 0), dt, 16,
                                      spheres=[(2.0, 1.0, 0.0, 0.19, 0.0, -1.0, 0.0)]) is None
    # a wall beside the line (y >= 0.46, x in [1, 1.2]) and the camera moving to the
    # side at 1 m/s: the line of sight's y at x = 1 is 0.75 s, in the wall from 0.613 s
    box = (1.0, 0.46, -1.0, 1.2, 3.0, 1.0)
    assert OCC.ticks_to_occlusion_few((0, 0, 0), (0, 1.0, 0), (4, 0, 0), (0, 0, 0), dt,
                                      32, boxes=[box]) == 16
    # (the risk servo's predictor reads: 1 - k / n)
    assert OCC.risk_from_ticks(21, 32) == 1 - 21 / 32


def test_a_walker_between_camera_and_subject_raises_bad_shot_ahead(tmp_path):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "watch.hpts").write_text(HPTS, encoding="utf-8")
    (folder / "story.yaml").write_text(STORY, encoding="utf-8")
    out = tmp_path / "run"
    Engine(load_story(folder / "story.yaml"), bodies=False).run(out)
    rec = Recording.open(out / "recording")
    bad = [(k, e["args"]) for k in range(len(rec))
           for e in rec.meta_at(k).get("events", []) if e["name"] == "bad_shot"]
    assert bad and bad[0][1][0] == "cam", bad
    k_ev, (_cam, reason) = bad[0]
    assert reason.startswith("occlusion predicted in "), reason
    said = float(reason.split(" in ")[1].split()[0])
    assert 0.0 < said <= Q.PREDICT_S
    # the render: when does ben hide ana's eyes (fewer than half their pixels)?
    rp = Replay(out)
    try:
        from director import render as R

        cam = rp.world.cameras["cam"]
        ids_eyes = [rp.world.objects[f"ana/{e}"].id for e in ("eye_l", "eye_r")]

        def eyes(k):
            rp.set_tick(k)
            ids = R.item_buffer(rp.world, "cam", 4 * cam.width, 4 * cam.height)
            return int(np.isin(ids, ids_eyes).sum())

        full = eyes(max(0, k_ev - 5))
        assert full >= 30
        k_hid = next(k for k in range(k_ev, min(len(rec), k_ev + 40)) if eyes(k) < full / 2)
    finally:
        rp.world.close()
    # the event came before the occlusion (the eyes were still seen at its tick), by
    # about what it predicted (a walker's constant-velocity prediction: within 0.2 s)
    lead = (k_hid - k_ev) * rec.dt
    assert lead > 0.1, (k_ev, k_hid)
    assert abs(lead - said) <= 0.2, (lead, said)
