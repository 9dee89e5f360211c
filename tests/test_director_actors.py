"""Actors and lights in the film, on the real stack (Pinocchio human, pyrender through
EGL, the hpts runtime): realistic gaze shifts, eyelids seen in renders, a light moved
by a behaviour, and the behaviours' names in the recording."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from director.engine import Engine
from director.recording import Recording
from director.render import item_buffer, render
from director.story import load_story
from servo.humanoid.model import EYE_JOINTS
from servo.humanoid.realism import HumanSpeedLimits

DT = 0.04

# ------------------------------------------------------------------ gaze shifts

SHIFT_STORY = """\
version: 1
duration: 4.0
dt: 0.04
seed: 3
scene:
  objects:
    - {name: floor, type: plane, size: [16, 16]}
cameras:
  - {name: cam, position: [3, 0, 1.6], look_at: [0, 0, 1.5], fov: 40}
actors:
  - {name: sara, position: [0, 0], heading: 0}
behaviours:
  - {name: glance, file: b.hpts, machine: Shift, agent: sara}
"""

# the second target is 30 deg to sara's left: a shift the head shares (> 20 deg) with
# no turn of the whole body (that starts beyond 35 deg)
SHIFT = """\
machine Shift(actor)
    var look = none
    initial state Ahead
        on enter: look = look_at_point(actor, [4.0, 0.0, 1.6], 0.01)
        -> Aside after 2s
    state Aside
        on enter: look = look_at_point(actor, [4.0, 2.3, 1.6], 0.01)
"""
SWITCH_TICK = 50  # t = 2.0 s: the tick whose hpts step starts the second gaze


def _shift_run(tmp_path: Path, realistic: bool):
    folder = tmp_path / ("real" if realistic else "plain")
    folder.mkdir()
    (folder / "b.hpts").write_text(SHIFT)
    (folder / "story.yaml").write_text(SHIFT_STORY)
    eng = Engine(load_story(folder / "story.yaml"), bodies=False)
    eng.actors["sara"].realistic_gaze = realistic
    eng.run(folder / "run")
    rec = Recording.open(folder / "run" / "recording")
    return eng.actors["sara"], rec


@pytest.fixture(scope="module")
def shifts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("shifts")
    return _shift_run(tmp, True), _shift_run(tmp, False)


def test_a_gaze_shift_eyes_lead_then_the_head_follows_and_the_eyes_recentre(shifts):
    """Thesis §3.6.1 (Fig 3.20): the eyes jump first (saccade), the head follows and
    the vestibulo-ocular reflex brings the eyes back to centre; meanwhile the gaze
    stays on the target."""
    (sara, rec), _ = shifts
    h = sara.h
    q = rec.joints("sara")
    eyes = np.degrees(np.linalg.norm(q[:, [h.q_index(j) for j in EYE_JOINTS]], axis=1))
    neck_j = [j for j in h.chain("5dof").joint_names if j not in EYE_JOINTS]
    neck = np.degrees(np.linalg.norm(q[:, [h.q_index(j) for j in neck_j]], axis=1))
    after = slice(SWITCH_TICK, len(q))
    k_eye = SWITCH_TICK + int(np.argmax(eyes[after]))
    k_neck = SWITCH_TICK + int(np.argmax(neck[after]))
    assert eyes[k_eye] > 8.0  # the eyes did turn toward the new target ...
    assert k_eye < k_neck  # ... and peaked before the neck
    assert (k_eye - SWITCH_TICK) * DT < 0.6  # a quick shift, not a drift
    assert eyes[-1] < 0.3 * eyes[k_eye]  # the eyes re-centred
    assert neck[-1] > 2.0 * eyes[-1]  # the head carries the gaze now
    # and the gaze is on the new target at the end (< 1 deg)
    e = sara.eyes_pose()
    d = np.array([4.0, 2.3, 1.6]) - e[:3, 3]
    assert math.degrees(math.acos(min(1.0, float(e[:3, 2] @ d / np.linalg.norm(d))))) < 1.0
    # the gaze task's status went running -> done after the shift
    st = [next(iter(rec[i].tasks.values()))["status"] for i in range(len(rec))]
    assert st[SWITCH_TICK + 1] == "running" and st[-1] == "done"


def test_gaze_joint_speeds_stay_within_human_limits(shifts):
    """Eyes <= 700 deg/s, neck <= 300 deg/s, trunk <= 60 deg/s (realism.py): the
    recorded configurations, differentiated, never exceed them."""
    (sara, rec), _ = shifts
    chain = sara.h.chain("10dof")
    caps = HumanSpeedLimits().for_chain(chain)
    qdot = np.diff(rec.joints("sara")[:, chain.q_index], axis=0) / DT
    assert np.all(np.abs(qdot) <= caps * (1 + 1e-9))
    assert np.abs(qdot).max() > 0.2  # it did move (rad/s)


def test_a_new_gaze_target_blends_in_without_a_velocity_jump(shifts):
    """The head follows a gaze shift smoothly: its target moves on a minimum-jerk
    path (HumanoidAgent._head_virtual), so the trunk and neck velocities ramp up from
    rest; the plain servo's instant switch (the control) jumps to its peak speed in
    one tick.  (The eyes are ballistic by design -- a saccade -- and not checked
    here: tests/test_saccades.py measures them.)"""
    (sara, rec), (_, plain) = shifts
    chain = sara.h.chain(list(sara.HEAD_JOINTS))

    def jump_ratio(r):
        qdot = np.diff(r.joints("sara")[:, chain.q_index], axis=0) / DT
        acc = np.abs(np.diff(qdot, axis=0)).max(axis=1)  # per tick, worst joint
        peak = np.abs(qdot[SWITCH_TICK:]).max()
        # the first two ticks of the shift: what a viewer sees as a jerk at the cut-in
        return acc[SWITCH_TICK - 1:SWITCH_TICK + 1].max() / peak, acc.max() / peak

    at_switch, worst = jump_ratio(rec)
    plain_switch, _ = jump_ratio(plain)
    assert plain_switch > 0.9  # the instant switch: rest -> peak speed in one tick
    assert at_switch < 0.15  # the transition: a gentle start
    assert worst < 0.5  # and no tick changes the speed by more than half its peak


# ------------------------------------------------------------------ eyelids


def test_eyelids_close_over_the_eyes_in_a_real_render():
    """A close-up of the face (director.render): the dark eyeballs show between the
    lids when open, are half covered when sulky, and disappear under the skin-coloured
    lids when the actor's eyelids (servo.humanoid.eyelids) are guided shut."""
    from director.actor_body import ActorBody
    from director.engine import EngineWorld
    from director.humanoid_agent import HumanoidAgent
    from director.render import Renderer
    from director.world import Camera, Light
    from servo.humanoid.model import load_humanoid
    from servo.se3 import look_at_pose

    h = load_humanoid()
    a = HumanoidAgent("ann", h, (0.0, 0.0), 0.0, np.random.default_rng(0), blink_rate=0.0)
    w = EngineWorld()
    body = ActorBody(w, "ann", h, a.ground)
    e = a.eyes_pose()[:3, 3]
    eye = e + np.array([0.35, 0.0, 0.0])  # 35 cm in front of the face
    w.add_camera(Camera("close", look_at_pose(eye, e)[0], fov=30, width=320, height=240))
    w.add_light(Light("key", "directional", look_at_pose(eye + [0, 0, 0.3], e)[0], intensity=3.0))
    r = Renderer(w, 320, 240)
    try:
        def dark_pixels(level):
            a.eyelids.guide(level, blinking=False)
            for _ in range(50):  # 2 s: the lids move at 2 openings per second
                a.opening = a.eyelids.step(DT)
            body.pose(a.q, a.opening)
            rgb, _ = r.render("close")
            uv, z = w.cameras["close"].project(np.array([o.pose[:3, 3] for o in body.eyes]))
            assert np.all(z > 0) and np.all((uv > 20) & (uv < [300, 220]))
            n = 0
            for u, v in uv:  # 40 x 40 px around each eye (an eye is ~ 20 px wide)
                patch = rgb[int(v) - 20:int(v) + 20, int(u) - 20:int(u) + 20].astype(int)
                n += int((patch.max(axis=2) < 90).sum())
            return a.opening, n

        o_open, n_open = dark_pixels("open")
        o_sulky, n_sulky = dark_pixels("sulky")
        o_shut, n_shut = dark_pixels("closed")
        o_again, n_again = dark_pixels(1.0)
    finally:
        r.close()
    assert (o_open, o_sulky, o_shut, o_again) == (1.0, 0.5, 0.0, 1.0)
    assert n_open > 400  # both pupils show
    assert 0.2 * n_open < n_sulky < 0.8 * n_open  # half-closed lids hide part of them
    assert n_shut == 0  # shut: skin only
    assert n_again == n_open  # and they come back


# ------------------------------------------------------------------ lighting

LIGHT_STORY = """\
version: 1
duration: {duration}
dt: 0.04
seed: 1
render: {{width: 160, height: 90, fps: 25}}
scene:
  ambient: [0.05, 0.05, 0.05]
  objects:
    - {{name: floor, type: plane, size: [10, 10]}}
    - {{name: statue, type: sphere, radius: 0.4, position: [0, 0, 1.2]}}
  lights:
    - {{name: key, type: spot, position: [0.5, 3.0, 1.2], look_at: [0, 0, 1.2],
        intensity: 12}}
cameras:
  - {{name: cam, position: [3, 0, 1.2], look_at: [0, 0, 1.2], fov: 40}}
behaviours:
  - {{name: lit, file: b.hpts, machine: Lit}}
"""

LIT = """\
machine Lit()
    var h = none
    initial state Go
        on enter: h = light_target("key", "statue", "{criterion}")
        -> Lost when h.impossible
    final state Lost
"""


def _mean_intensity(world, camera, name):
    """The object's mean intensity in a full render of the camera (item-buffer mask)."""
    rgb, _ = render(world, camera)
    ids = item_buffer(world, camera)
    m = ids == world.objects[name].id
    assert m.sum() > 500
    return float(rgb[m].astype(float).mean() / 255.0), m


def test_a_light_moved_by_a_behaviour_lights_the_target_for_the_live_camera(tmp_path):
    """light_target (thesis §2.6.2, eq 2.29): the spot starts from the statue's side;
    moving as a virtual camera focused on the statue it comes round toward the
    camera, and the statue's mean intensity in the live camera's image rises; the
    light keeps its distance and keeps pointing at the statue."""
    (tmp_path / "b.hpts").write_text(LIT.format(criterion="intensity"))
    (tmp_path / "story.yaml").write_text(LIGHT_STORY.format(duration=3.2))
    eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    w = eng.world
    before, _ = _mean_intensity(w, "cam", "statue")
    d0 = np.linalg.norm(w.lights["key"].pose[:3, 3] - [0, 0, 1.2])
    statuses = []
    for _ in range(eng.n_ticks):
        rec = eng.step()
        # the light's task (not the default coverage's master shot of the camera)
        statuses += [t["status"] for t in rec.tasks.values() if t["primitive"] != "master"]
    after, _ = _mean_intensity(w, "cam", "statue")
    assert after > before + 0.08  # clearly brighter (0.34 -> ~0.5 measured)
    li = w.lights["key"].pose
    c = np.array([0.0, 0.0, 1.2])
    assert abs(np.linalg.norm(li[:3, 3] - c) - d0) < 0.05  # same distance
    to = (c - li[:3, 3]) / np.linalg.norm(c - li[:3, 3])
    assert float(li[:3, 2] @ to) > math.cos(math.radians(1.0))  # still aimed at it
    assert set(statuses) == {"running"}
    # the light's motion is in the recording
    eng2 = Engine(load_story(tmp_path / "story.yaml"), duration=0.4, bodies=False)
    eng2.run(tmp_path / "run")
    poses = Recording.open(tmp_path / "run" / "recording").pose("key")
    assert np.linalg.norm(poses[-1][:3, 3] - poses[0][:3, 3]) > 0.01


def test_the_contrast_criterion_brings_out_the_shading_for_the_live_camera(tmp_path):
    """light_target(..., "contrast") (eq 2.25-2.28): the statue's mean squared image
    gradient inside its silhouette, measured on the live camera's full render, rises
    (a grazing light models the shape)."""
    from scipy.ndimage import binary_erosion

    def contrast(world):
        rgb, _ = render(world, "cam")
        m = binary_erosion(item_buffer(world, "cam") == world.objects["statue"].id,
                           iterations=3)
        gy, gx = np.gradient(rgb.astype(float).mean(axis=2) / 255.0)
        return float((gx[m] ** 2 + gy[m] ** 2).mean())

    (tmp_path / "b.hpts").write_text(LIT.format(criterion="contrast"))
    (tmp_path / "story.yaml").write_text(LIGHT_STORY.format(duration=1.6))
    eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    before = contrast(eng.world)
    for _ in range(eng.n_ticks):
        eng.step()
    assert contrast(eng.world) > 1.1 * before


def test_light_target_mistakes_are_clear_errors(tmp_path):
    from director.engine import EngineError
    from director.story import StoryError

    # at run time: a plane (an object, not a lit one), a computed criterion
    for call, msg in ((' h = light_target("key", "floor")', "unknown object 'floor'"),
                      (' h = light_target("key", "statue", "gl" + "ow")',
                       "unknown lighting criterion 'glow'; lighting criteria: intensity")):
        (tmp_path / "b.hpts").write_text(LIT.replace(
            ' h = light_target("key", "statue", "{criterion}")', call))
        (tmp_path / "story.yaml").write_text(LIGHT_STORY.format(duration=0.2))
        eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
        with pytest.raises(EngineError, match=msg):
            eng.step()
    # when the story loads: a literal light name, a literal criterion
    for call, msg in ((' h = light_target("keys", "statue")',
                       r"b.hpts:4:\d+: unknown light 'keys' \(did you mean 'key'\?\)"),
                      (' h = light_target("key", "statue", "glow")',
                       "b.hpts:4:[0-9]+: unknown lighting criterion 'glow'; lighting "
                       "criteria: intensity, luminance, contrast")):
        (tmp_path / "b.hpts").write_text(LIT.replace(
            ' h = light_target("key", "statue", "{criterion}")', call))
        with pytest.raises(StoryError, match=msg):
            load_story(tmp_path / "story.yaml")


# ------------------------------------------------------------------ recorded names


def test_the_recording_names_each_launched_machine_by_its_behaviour(shifts):
    """The story launched behaviour ``glance`` (machine Shift): the recording keeps
    the hpts instance name (``Shift#1``) and says it is ``glance``."""
    (_, rec), _ = shifts
    assert rec.header["version"] == 3 and rec.header["minor"] == 0  # behaviours: since 1.1
    # (and the default coverage the engine launches in every story with cameras)
    assert rec.behaviours() == {"glance": ["Shift#1"], "coverage": ["DirectorCoverage#2"]}
    assert rec.instance_of("glance") == "Shift#1"
    assert "Shift#1" in rec[0].machines and rec[0].behaviours == {
        "Shift#1": "glance", "DirectorCoverage#2": "coverage"}
    states = rec.machine_states("glance")
    assert states[0] == "Ahead" and states[-1] == "Aside"
    with pytest.raises(Exception, match="no behaviour 'observe'.*glance"):
        rec.instance_of("observe")


class _Handle:
    """A behaviour's task handle as the bridge gives it (the outside world here)."""

    suspended = False
    status = "running"

    def cancel(self):
        pass


@pytest.mark.parametrize("azimuth,elevation", [(110, -30), (110, -40), (-110, -35)])
def test_walking_and_looking_far_behind_and_down_keeps_head_level_trunk_upright(
        azimuth, elevation):
    """Issue 9 (Donders/Listing, the torso upright while looking): an actor walking at
    0.9 m/s while looking 110 deg behind and down at a point that moves with it (real
    Pinocchio model).  The gaze lands on it (the head at the edge of its reach, the
    eyes taking the rest); the head's roll stays within 3 deg and the thorax within
    5 deg of upright sideways and 6 deg overall (before: 4.5 deg of roll, 12 deg
    sideways, 23 deg of lean, the trunk at its limits)."""
    from director.humanoid_agent import HumanoidAgent
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    a = HumanoidAgent("walker", h, (0.0, 0.0), 0.0, np.random.default_rng(1))
    a.set_walk(lambda t: np.array([20.0, 0.0, 0.0]), 0.3, False, _Handle())

    def target(t):
        r, hd, el = a.root, a.heading() + math.radians(azimuth), math.radians(elevation)
        return np.array([r[0] + 2.5 * math.cos(hd) * math.cos(el),
                         r[1] + 2.5 * math.sin(hd) * math.cos(el), 1.6 + 2.5 * math.sin(el)])

    a.set_gaze(target, 1e-3, _Handle(), t=0.0)
    up = np.array([0.0, 1.0, 0.0])  # humanoid frame: X forward, Y up, Z right
    rolls, sideways, tilts = [], [], []
    for k in range(150):
        a.step(k * 0.04, 0.04)
        q0 = a.q.copy()
        q0[h.q_index("eye_yaw")] = q0[h.q_index("eye_pitch")] = 0.0
        rolls.append(math.degrees(math.asin(float(h.eyes_pose(q0)[:3, 0] @ up))))
        thorax_up = h.frame_pose(a.q, "middle_thorax")[:3, 1]
        yaw = a.heading()
        right = np.array([math.sin(yaw), 0.0, math.cos(yaw)])
        sideways.append(math.degrees(math.asin(float(thorax_up @ right))))
        tilts.append(math.degrees(math.acos(float(np.clip(thorax_up @ up, -1.0, 1.0)))))
    assert a.speed > 0.8  # walking all along
    assert a.gaze_report.error < 1e-2  # the gaze is on the target
    assert max(map(abs, rolls)) <= 3.0
    assert max(map(abs, sideways)) <= 5.0 and max(tilts) <= 6.0
