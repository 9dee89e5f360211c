"""Actors of different sizes (a story actor's ``height``): the real Pinocchio model scaled
joints and meshes together, so eye height, foot contact, steps, reach and the rendered
silhouette all follow; Jean and Sara are told apart at a glance."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from director.actor_body import ActorBody  # noqa: E402
from director.engine import Engine, EngineWorld  # noqa: E402
from director.framing import REST, anthropometry, rest_heights  # noqa: E402
from director.humanoid_agent import (  # noqa: E402
    HUMAN_STATURE,
    SOLE_BELOW_FOOT_FRAME,
    HumanoidAgent,
    actor_humanoid,
)
from director.story import StoryError, load_story  # noqa: E402
from servo.humanoid.reach import ReachTask  # noqa: E402
from servo.law import TaskStatus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


class _Spec:
    def __init__(self, height):
        self.height = height


def _agent(height, pos=(0.0, 0.0), heading=0.0):
    h = actor_humanoid(_Spec(height))
    return HumanoidAgent("a", h, pos, heading, np.random.default_rng(0))


def test_the_stature_constant_is_the_models_skull_height():
    assert rest_heights()["skull"] == pytest.approx(HUMAN_STATURE, abs=0.002)
    assert REST["skull"] == pytest.approx(HUMAN_STATURE, abs=0.002)


@pytest.mark.parametrize("height", [1.55, 1.62, 1.86, 1.98])
def test_a_sized_actor_stands_on_the_floor_with_eyes_and_skull_at_scale(height):
    a = _agent(height)
    s = height / HUMAN_STATURE
    # the shot sizes' anthropometric points follow the body (skull top = the height)
    rest = rest_heights(a.h)
    assert rest["skull"] == pytest.approx(height, abs=0.01)
    assert rest["eyes"] == pytest.approx(REST["eyes"] * s, abs=0.01)
    assert a.eyes_pose()[2, 3] == pytest.approx(REST["eyes"] * s, abs=0.01)
    # the meshes are scaled with the joints: the soles touch the floor, the head is on
    # the neck (the top of the meshes is the skull point)
    w = EngineWorld()
    body = ActorBody(w, "a", a.h, a.ground)
    body.pose(a.q)
    zs = [(o.pose[:3, :3] @ o.shape.mesh.vertices.T).T[:, 2] + o.pose[2, 3] for o in body.parts]
    assert abs(min(z.min() for z in zs)) < 0.02
    assert max(z.max() for z in zs) == pytest.approx(height, abs=0.03)
    # the eyeballs sit in the (scaled) head: within the skull's height band
    eye_z = [e.pose[2, 3] for e in body.eyes]
    assert all(abs(z - REST["eyes"] * s) < 0.03 for z in eye_z)
    assert anthropometry(a.h).points(a)["skull"][2] == pytest.approx(height, abs=0.01)


def _walk(a, speed=0.9, seconds=4.0, dt=0.04):
    """Walk straight ahead; per tick, the two foot frames' world positions."""
    q = a.q.copy()
    feet = []
    for _ in range(int(seconds / dt)):
        q, _ = a.loco.step(q, np.array([speed, 0.0, 0.0]), dt)
        a.q = q
        feet.append([a.to_world(a.h.frame_pose(q, f"{s}_foot")[:3, 3]) for s in ("right", "left")])
    return np.array(feet)  # (ticks, 2, 3)


def _steps(track):
    """Landings of one foot: its positions while still (stance), one per stance."""
    v = np.linalg.norm(np.diff(track[:, :2], axis=0), axis=1)
    still = v < 1e-4
    spots, prev = [], False
    for i, s in enumerate(still):
        if s and not prev:
            spots.append(track[i + 1, :2])
        prev = s
    return np.array(spots)


def test_a_taller_actor_takes_longer_steps_and_keeps_his_feet_on_the_floor():
    strides = {}
    for height in (1.62, 1.86):
        a = _agent(height)
        feet = _walk(a)
        stand = SOLE_BELOW_FOOT_FRAME * a.scale  # the foot frame above its sole
        # foot contact: no foot below the floor, and one foot always on it
        assert feet[:, :, 2].min() > stand - 0.005
        assert np.abs(feet[:, :, 2].min(axis=1) - stand).max() < 0.005
        assert np.linalg.norm(a.feet[:2]) > 2.5  # both walked ~0.9 m/s
        spots = _steps(feet[:, 0])
        assert len(spots) >= 3
        strides[height] = float(np.median(np.linalg.norm(np.diff(spots, axis=0), axis=1)))
    # same speed: the taller takes the longer strides (cycles scale with the legs)
    assert strides[1.86] > 1.05 * strides[1.62], strides


def test_both_reach_a_packet_on_the_counter_and_the_arm_scales():
    arms = {}
    for height in (1.62, 1.86):
        a = _agent(height)
        task = ReachTask(a.h, "right")
        arms[height] = task.reach
        s = a.to_world(task.shoulder_position(a.q))
        # a packet on a counter 1.05 m high, 0.3 m in front of the shoulder
        target_w = np.array([s[0] + 0.3, s[1], 1.05])
        target = a.to_humanoid(target_w)
        status = TaskStatus.RUNNING
        q = a.q.copy()
        for _ in range(100):
            q, status, info = task.step(q, target, 0.04)
            if status != TaskStatus.RUNNING:
                break
        assert status == TaskStatus.CONVERGED, (height, info)
        assert np.all(q[task.qi] >= task.lo - 1e-9) and np.all(q[task.qi] <= task.hi + 1e-9)
        a.q = q
        assert np.linalg.norm(a.to_world(task.hand(q)) - target_w) < 0.02
    assert arms[1.86] / arms[1.62] == pytest.approx(1.86 / 1.62, rel=1e-6)


SIDE_BY_SIDE = """\
version: 1
duration: 0.08
dt: 0.04
seed: 1
scene:
  background: [0, 0, 0]
  ambient: [0.6, 0.6, 0.6]
cameras:
  - {name: cam, position: [6, 0, 1.0], look_at: [0, 0, 1.0], fov: 40}
actors:
  - {name: tall, position: [0, 0.6], heading: 0, height: 1.86}
  - {name: small, position: [0, -0.6], heading: 0, height: 1.62}
"""


def test_on_a_render_the_tall_one_stands_a_head_above(tmp_path):
    from director.render import renderer_of

    f = tmp_path / "story.yaml"
    f.write_text(SIDE_BY_SIDE)
    eng = Engine(load_story(f))
    eng.step()
    for name, body in eng.bodies.items():  # as the director's cut poses them (replay)
        body.pose(eng.actors[name].q, eng.actors[name].opening)
    rgb, _ = renderer_of(eng.world).render("cam", 320, 240, depth=False)
    fg = rgb.astype(int).sum(axis=2) > 30
    # the camera looks along -x: the actor at +y (tall) is on the image's right
    heights = {}
    for name, cols in (("small", slice(0, 160)), ("tall", slice(160, 320))):
        rows = np.where(fg[:, cols].any(axis=1))[0]
        assert len(rows) > 20, name
        heights[name] = rows.max() - rows.min()
    ratio = heights["tall"] / heights["small"]
    assert ratio == pytest.approx(1.86 / 1.62, rel=0.05), heights


def test_a_height_out_of_range_is_a_story_error_with_its_line(tmp_path):
    f = tmp_path / "story.yaml"
    f.write_text(SIDE_BY_SIDE.replace("height: 1.62", "height: 0.4"))
    with pytest.raises(StoryError) as exc:
        load_story(f)
    msg = str(exc.value)
    assert "story.yaml:12:" in msg and "height" in msg and "must be in [1.3, 2.1]" in msg


def test_jean_and_sara_differ_in_height_in_the_night_grocery():
    story = load_story(ROOT / "stories" / "night_grocery" / "story.yaml")
    heights = {a.name: a.height for a in story.actors}
    assert heights["jean"] - heights["sara"] >= 0.2
