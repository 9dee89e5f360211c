"""A live camera that starts closer than film.clearance to an actor (placed there by the
story) and is given a shot leaves the clearance eased (issue 8 §2: "every camera motion
is eased"): within film.accel, never closer than it started, out of it in a few tenths
of a second.  (It was pushed to the clearance in one tick: 67 m/s^2 for 10 cm.)"""

from __future__ import annotations

import numpy as np

from director import camera_motion as M
from director.engine import Engine
from director.recording import Recording
from director.report import analyse
from director.story import load_story

STORY = """version: 1
title: inside the clearance
duration: 4.0
dt: 0.04
seed: 1
render: {width: 320, height: 180, fps: 25}
film: {coverage: false}
scene:
  objects:
    - {name: floor, type: plane, size: [20, 20], color: [0.4, 0.4, 0.4]}
cameras:
  - {name: cam, position: [0.6, 0.1, 1.6], look_at: [0, 0, 1.5], fov: 40}
actors:
  - {name: ana, position: [0, 0], heading: 0}
behaviours:
  - {name: p, file: behaviours/p.hpts, machine: P}
resources:
  - {name: viewpoint, initial: cam}
"""

HPTS = """machine P()
    resources viewpoint
    var s = none

    initial state Wait uses viewpoint
        on enter: cut_to("cam")
        -> Frame after 1.0

    state Frame uses viewpoint
        on enter: s = shot("cam", "ana", "medium")
"""


def test_a_live_camera_inside_the_clearance_leaves_it_eased(tmp_path):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "p.hpts").write_text(HPTS, encoding="utf-8")
    (folder / "story.yaml").write_text(STORY, encoding="utf-8")
    out = tmp_path / "run"
    eng = Engine(load_story(folder / "story.yaml"), bodies=False)
    eng.run(out)
    rec = Recording.open(out / "recording")
    ana = eng.actors["ana"]
    caps = M.actor_capsules_f(ana.feet, ana.head())  # (she stands)
    gaps = [M.clearance_of(p, caps) for p in rec.pose("cam")]
    start = gaps[0]
    assert start < 0.45  # the story put the camera inside the 0.5 m clearance
    assert min(gaps) >= start - 1e-9  # never closer than it started
    k_out = next(k for k, g in enumerate(gaps) if g >= 0.5 - 1e-9)
    assert 1.0 < rec.times[k_out] < 2.0, rec.times[k_out]  # out, eased, in < 1 s
    assert min(gaps[k_out:]) >= 0.5 - 1e-9  # and it stays out
    rep = analyse(out)
    assert rep["max_camera_accel"] <= 2.0 + 1e-6, rep["max_camera_accel"]
    # (an acceleration-bounded ramp: the acceleration may switch in one tick, from
    # +2 to -2 m/s^2 at most -- 4 / 0.04 = 100 m/s^3)
    assert rep["max_camera_jerk"] <= 100.0 + 1e-6, rep["max_camera_jerk"]
    # the shot goes on from there: the camera framed her in the end
    task = eng.cameras["cam"].task
    assert task is not None and task.report.status == "done"
    assert np.isfinite(rep["max_camera_jerk"])
