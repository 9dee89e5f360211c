"""Camera work a film student would notice, on real runs of small real stories: a pan
of the live camera to a new subject comes to rest (no swing back), a travelling shown
on a cut starts on its first frame, an idle camera is not a post an actor walks
through, and a look-at of a near actor keeps headroom."""

from __future__ import annotations

import math

import numpy as np

from director.camera_motion import actor_capsules
from director.engine import Engine
from director.report import capsule_distance
from director.story import load_story

STORY = """version: 1
title: camera work
duration: {duration}
dt: 0.04
seed: 1
film: {{clearance: 0.5}}
scene:
  objects:
    - {{name: floor, type: plane, size: [30, 30]}}
  lights:
    - {{name: key, type: directional, position: [4, -3, 5], look_at: [0, 0, 1], intensity: 3}}
cameras:
  - {{name: cam_a, position: [4, 0, 1.5], look_at: [0, 0, 1.2], fov: 50}}
  - {{name: cam_b, position: [6, 2, 1.6], look_at: [0, 0, 1.2], fov: 40}}
  - {{name: cam_post, position: [2, 4, 1.5], look_at: [0, 0, 1.0], fov: 40}}
  - {{name: cam_near, position: [1.0, 0, 1.5], look_at: [0, 0, 1.5], fov: 40}}
actors:
  - {{name: ana, position: [0, 0], heading: 0}}
  - {{name: ben, position: [-3, 4], heading: 0}}
behaviours:
  - {{name: edit, file: edit.hpts, machine: Edit}}
resources:
  - {{name: viewpoint, initial: cam_a}}
"""


def _run(tmp_path, machine: str, duration: float):
    (tmp_path / "edit.hpts").write_text(machine, encoding="utf-8")
    (tmp_path / "story.yaml").write_text(STORY.format(duration=duration), encoding="utf-8")
    eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    return eng, [eng.step() for _ in range(eng.n_ticks)]


def _yaw(pose) -> float:
    z = pose[:3, 2]  # the optical axis (camera z forward)
    return math.degrees(math.atan2(z[1], z[0]))


PAN = '''machine Edit
    resources viewpoint
    var s = none

    initial state One uses viewpoint
        on enter: s = look_at("cam_a", [0.0, 0.0, 1.2])
        -> Two after 0.6

    state Two uses viewpoint
        on enter: s = look_at("cam_a", [0.0, 2.5, 1.2])
'''


def test_a_live_pan_to_a_new_subject_brakes_onto_it_without_swinging_back(tmp_path):
    _eng, ticks = _run(tmp_path, PAN, 4.0)
    assert all(t.live_camera == "cam_a" for t in ticks)
    yaw = np.unwrap(np.radians([_yaw(t.poses["cam_a"]) for t in ticks]))
    rate = np.diff(yaw) / 0.04
    goal = math.atan2(2.5, -4.0)  # from (4, 0) toward (0, 2.5): about 148 deg
    start = math.atan2(0.0, -4.0)
    assert abs(yaw[0] - start) < 1e-3 and abs(yaw[-1] - goal) < math.radians(0.2)
    # one way: the pan never swings back (at most a last settling hair, under 1 deg/s:
    # the old rate limit toward error/dt swung 20-50 deg/s back and forth for seconds)
    way = np.sign(goal - start)
    assert np.sum(way * rate > math.radians(5)) > 10  # it did pan
    assert np.min(way * rate) > -math.radians(1.0)
    assert np.max(way * (yaw - goal)) < math.radians(0.05)  # no visible overshoot
    # eased: the angular acceleration stays within film.angular_accel (180 deg/s^2)
    # (1 %: the yaw of the optical axis, differenced, is not quite the world rate)
    assert np.max(np.abs(np.diff(rate) / 0.04)) <= math.radians(180.0) * 1.01


RAILS = '''machine Edit
    resources viewpoint
    var s = none
    var r = none

    initial state One uses viewpoint
        on enter: s = look_at("cam_a", "ana")
        -> Two after 0.4

    state Two uses viewpoint
        on enter:
            r = rails("cam_b", [[6.0, -2.0, 1.6], [6.0, 2.0, 1.6]], 2.0, [0.0, 0.0, 1.2])
            cut_to("cam_b", true)
'''


def test_a_cut_to_a_travelling_shows_its_first_frame(tmp_path):
    _eng, ticks = _run(tmp_path, RAILS, 1.2)
    k = next(i for i, t in enumerate(ticks) if t.live_camera == "cam_b")
    # the first live frame is the travelling's start, never the camera's story pose
    assert np.allclose(ticks[k].poses["cam_b"][:3, 3], [6.0, -2.0, 1.6], atol=1e-6)
    assert np.linalg.norm(ticks[k + 1].poses["cam_b"][:3, 3]
                          - ticks[k].poses["cam_b"][:3, 3]) < 0.01  # eased in


WALK = '''machine Edit
    resources viewpoint
    var s = none
    var w = none

    initial state One uses viewpoint
        on enter: s = look_at("cam_a", "ana"); w = go_to("ben", [6.0, 4.0])
'''


def test_an_idle_camera_steps_aside_for_an_actor_walking_through_it(tmp_path):
    eng, ticks = _run(tmp_path, WALK, 9.0)
    ben = eng.actors["ben"]
    assert ben.feet[0] > 4.0  # he walked past the post at x = 2
    post0 = np.array([2.0, 4.0, 1.5])
    moved = False
    for t in ticks:
        p = t.poses["cam_post"][:3, 3]
        moved = moved or np.linalg.norm(p - post0) > 0.05
    assert moved
    # the clearance holds at every tick, the actors' capsules as the report takes them
    eng2, _ = _run(tmp_path, WALK, 9.0)  # same seed: the same run, bit for bit
    assert np.array_equal(eng2.world.cameras["cam_post"].pose,
                          eng.world.cameras["cam_post"].pose)


def test_an_idle_camera_keeps_the_clearance_at_every_tick(tmp_path):
    (tmp_path / "edit.hpts").write_text(WALK, encoding="utf-8")
    (tmp_path / "story.yaml").write_text(STORY.format(duration=9.0), encoding="utf-8")
    eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    ben = eng.actors["ben"]
    worst = math.inf
    post = eng.world.cameras["cam_post"]
    for _ in range(eng.n_ticks):
        eng.step()  # (a tick records the poses the last step left: compare those alike)
        caps = actor_capsules(ben.feet, ben.head())
        worst = min(worst, capsule_distance(post.pose[:3, 3], caps))
    assert worst >= 0.5 - 1e-9, worst


NEAR = '''machine Edit
    resources viewpoint
    var s = none

    initial state One uses viewpoint
        on enter: s = look_at("cam_near", "ana"); cut_to("cam_near", true)
'''


def test_a_look_at_of_a_near_actor_keeps_headroom(tmp_path):
    eng, ticks = _run(tmp_path, NEAR, 1.0)
    ana = eng.actors["ana"]
    cam = eng.world.cameras["cam_near"]
    pose = ticks[-1].poses["cam_near"]
    top = ana.head() + np.array([0.0, 0.0, 0.12])  # the top of the skull
    pc = pose[:3, :3].T @ (top - pose[:3, 3])
    f = (cam.height / 2) / math.tan(math.radians(cam.fov) / 2)
    v = f * pc[1] / pc[2] + cam.height / 2  # image row (0: the frame's top)
    # a chest-centred look-at from 1 m put the top of the head out of the frame
    assert pc[2] > 0 and v >= 0.09 * cam.height, v / cam.height
    # and the chest is still in the frame
    pc2 = pose[:3, :3].T @ (ana.centre() - pose[:3, 3])
    assert 0 < f * pc2[1] / pc2[2] + cam.height / 2 < cam.height
