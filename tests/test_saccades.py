"""Saccades at human speed and the head/eyes' posture, on the real stack: the
ballistic main-sequence profile (servo.humanoid.saccade), the eye-angle convention
checked against Pinocchio, the main sequence measured by ``director report --gaze``
from the eye angles recorded at sub-tick resolution in a real run, and the eyes in
their sockets, the lids following the eye's pitch."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from servo.humanoid.model import load_humanoid
from servo.humanoid.saccade import MainSequence, Saccade, eye_angles, profile, profile_rate

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def test_eye_angles_invert_the_pinocchio_eyes(human):
    """eye_angles(R_head, d) gives back the eye joints that point the eyes along d."""
    rng = np.random.default_rng(1)
    q = human.q_neutral.copy()
    ey, ep = human.q_index("eye_yaw"), human.q_index("eye_pitch")
    q[human.q_index("middle_cervical_Z")] = 0.3  # a pitched, turned head
    q[human.q_index("middle_thoracic_Y")] = -0.4
    R0 = human.eyes_pose(q)[:3, :3]
    for _ in range(20):
        yaw, pitch = rng.uniform(-0.45, 0.45, 2)
        q[ey], q[ep] = yaw, pitch
        d = human.eyes_pose(q)[:3, 2]
        y2, p2 = eye_angles(R0, d)
        assert abs(y2 - yaw) < 1e-9 and abs(p2 - pitch) < 1e-9


def test_the_profile_is_a_ballistic_main_sequence():
    m = MainSequence()
    assert math.isclose(m.duration(20.0), 0.073)  # 25 ms + 2.4 ms/deg
    for amp in (2.0, 10.0, 20.0, 30.0, 40.0, 70.0):
        r = m.ramp(amp)
        xs = np.linspace(0.0, 1.0, 4001)
        s = np.array([profile(x, r) for x in xs])
        v = np.array([profile_rate(x, r) for x in xs])
        assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= -1e-12)
        # the rate is the derivative of the position (numerically)
        assert np.abs(np.gradient(s, xs)[1:-1] - v[1:-1]).max() < 1e-3
        peak = v.max() * amp / m.duration(amp)
        assert math.isclose(peak, m.peak_velocity(amp), rel_tol=1e-3)
        assert peak <= m.peak_cap_deg_s + 1e-6  # the human saturation (~500 deg/s)
    assert 300 < m.peak_velocity(10.0) < 320 and math.isclose(m.peak_velocity(40.0), 480.0)
    # a saccade lands on its (moving) target and follows it afterwards
    s = Saccade(1.0, np.array([0.0, 0.0, 1.0]), 20.0)
    u = np.array([math.sin(math.radians(20)), 0.0, math.cos(math.radians(20))])
    assert np.allclose(s.direction(0.9, u), [0, 0, 1]) and np.allclose(s.direction(1.2, u), u)
    mid = s.direction(1.0 + s.duration / 2, u)
    assert math.isclose(math.degrees(math.acos(mid[2])), 10.0, abs_tol=1e-6)


def _story(folder: Path) -> Path:
    """Sara fixates 14 points 1 s apart, 5--25 deg from one another (yaw and pitch)."""
    angles = [0, 5, -3, 9, -6, 6, -12, 4, 20, 8, -10, 2, 24, 0]
    lines = ["machine Saccades(actor)", "    var look = none"]
    for i, a in enumerate(angles):
        y = 4.0 * math.tan(math.radians(a))
        z = 1.55 + (0.25 if i % 3 == 1 else (-0.2 if i % 3 == 2 else 0.0))
        nxt = f"S{(i + 1) % len(angles)}"
        lines += [f"    {'initial ' if i == 0 else ''}state S{i}",
                  f"        on enter: look = look_at_point(actor, [4.0, {y:.3f}, {z:.2f}], 0.01)",
                  f"        -> {nxt} after 1s"]
    folder.mkdir(parents=True)
    (folder / "saccades.hpts").write_text("\n".join(lines) + "\n")
    story = folder / "story.yaml"
    story.write_text("""version: 1
title: saccades
duration: 14.0
dt: 0.04
seed: 5
scene:
  objects:
    - {name: floor, type: plane, size: [10, 10], color: [0.5, 0.5, 0.5]}
cameras:
  - {name: cam, position: [3, -2, 1.6], look_at: [0, 0, 1.5]}
actors:
  - {name: sara, position: [0, 0], heading: 0, blink_rate: 17}
behaviours:
  - {name: look, file: saccades.hpts, machine: Saccades, agent: sara}
resources:
  - {name: viewpoint, initial: cam}
""")
    return story


@pytest.fixture(scope="module")
def saccade_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("saccades")
    story = _story(tmp / "story")
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYOPENGL_PLATFORM="egl")
    out = subprocess.run([sys.executable, "-m", "director.cli", "run", str(story), "--out",
                          str(tmp / "run"), "--no-render"], capture_output=True, text=True,
                         env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    rep = subprocess.run([sys.executable, "-m", "director.cli", "report", str(tmp / "run"),
                          "--gaze", "--json"], capture_output=True, text=True, env=env,
                         timeout=300)
    assert rep.returncode == 0, rep.stderr
    return tmp / "run", json.loads(rep.stdout.strip().splitlines()[-1])["actors"]["sara"]


def test_the_main_sequence_measured_from_a_real_run_is_human(saccade_run):
    """director report --gaze fits duration = intercept + slope x amplitude on the
    recorded eye angles: 20--30 ms + 2.2--2.7 ms/deg, a 20 deg saccade in 60--80 ms,
    peak velocity 300--500 deg/s (Carpenter 1988; Bahill et al. 1975)."""
    _, r = saccade_run
    assert r["saccades"] >= 13  # one per target change
    ms = r["main_sequence_ms"]
    assert 20.0 <= ms["intercept"] <= 30.0, ms
    assert 2.2 <= ms["slope"] <= 2.7, ms
    assert 60.0 <= ms["intercept"] + 20.0 * ms["slope"] <= 80.0
    assert 300.0 <= r["peak_velocity_deg_s"] <= 500.0
    assert r["head_share_small"] < 0.1  # below 20 deg the eyes do it alone


def test_the_report_measures_at_sub_tick_resolution(saccade_run):
    """The saccades are recorded as eye angles at 8 sub-steps of the ticks they fly
    in (signal sara.eye_fine): at the tick alone a 70 ms saccade would read as 2 ticks
    (80 ms) whatever its amplitude, and no slope could be fitted."""
    from director.recording import Recording

    folder, _ = saccade_run
    rec = Recording.open(folder / "recording")
    fine = rec.signal("sara.eye_fine")
    flying = fine[:, 0] > 0.5
    assert 20 <= flying.sum() <= 50  # ~2-3 ticks for each of the 14 saccades
    # the last sub-sample of a tick is the tick's recorded eye angles
    q = rec.joints("sara")
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    ey, ep = h.q_index("eye_yaw"), h.q_index("eye_pitch")
    k = np.flatnonzero(flying)
    assert np.allclose(fine[k, -2], q[k, ey]) and np.allclose(fine[k, -1], q[k, ep])


def test_eyeballs_stay_in_their_sockets_and_lids_follow_the_eye_pitch(human):
    """At head pitches from -40 to +40 deg the eyeballs' centres stay fixed in the head
    link's frame (world coordinates through Pinocchio) and as near the face mesh as
    upright; the upper lid rises when the eyes look up (Eyelids.pose_for)."""
    from director.actor_body import ActorBody
    from director.engine import EngineWorld
    from director.humanoid_agent import HumanoidAgent

    a = HumanoidAgent("ann", human, (0.0, 0.0), 0.0, np.random.default_rng(0), blink_rate=0.0)
    w = EngineWorld()
    body = ActorBody(w, "ann", human, a.ground)
    local, near, lids = [], [], []
    for pitch in (-40, -20, 0, 20, 40):
        q = a.q.copy()
        q[human.q_index("middle_cervical_Z")] = math.radians(pitch)
        q[human.q_index("eye_pitch")] = math.radians(pitch / 2)
        body.pose(q, 1.0)
        Hw = body.H2W @ human.frame_pose(q, "middle_head")
        V = np.vstack([(p.pose @ np.c_[p.shape.mesh.vertices,
                                       np.ones(len(p.shape.mesh.vertices))].T).T[:, :3]
                       for p in body.parts if "middle_head" in p.name])
        for e in body.eyes:
            c = e.pose[:3, 3]
            local.append((np.linalg.inv(Hw) @ np.append(c, 1.0))[:3])
            near.append(float(np.linalg.norm(V - c, axis=1).min()))
        # the left upper lid's margin direction (its plate's z), in the head frame
        lids.append(Hw[:3, :3].T @ body.lids[0][0].pose[:3, 2])
    local = np.array(local)
    assert np.abs(local[0::2] - local[0]).max() < 1e-6  # left eye fixed in the head
    assert np.abs(local[1::2] - local[1]).max() < 1e-6
    near = np.array(near)  # per eye, at every pitch: as near the face as upright
    assert near.max() < 0.035 and np.ptp(near[0::2]) < 1e-6 and np.ptp(near[1::2]) < 1e-6
    lids = np.array(lids)
    # head frame y up: eyes 20 deg up -> the margin ~14 deg higher than at 0 (0.7 x pitch)
    elev = np.degrees(np.arcsin(np.clip(np.array(lids)[:, 1], -1, 1)))
    assert elev[4] - elev[2] > 10.0 and elev[2] - elev[0] > 10.0


def test_a_target_moved_while_the_head_rests_is_followed(human):
    """The gaze target is re-read every tick (the agent remembers it only within one
    gaze step): once the head has come to rest on a still target, moving that target
    (the same target function, the world changed) makes the head turn to it again."""
    from director.humanoid_agent import HumanoidAgent

    a = HumanoidAgent("ann", human, (0.0, 0.0), 0.0, np.random.default_rng(0), blink_rate=0.0)
    e = a.eyes_pose()[:3, 3]
    spot = [e + np.array([2.0, 0.0, 0.0])]  # 2 m ahead (the world is z up, x ahead)
    a.set_gaze(lambda t: spot[0], 0.02, None)
    t = 0.0
    for _ in range(100):
        a.step(t, 0.04)
        t += 0.04
    assert a.head_rest is not None  # at rest on the still target

    def off_target(p):
        M = a.eyes_pose()
        d = (p - M[:3, 3]) / np.linalg.norm(p - M[:3, 3])
        return math.degrees(math.acos(min(1.0, float(M[:3, 2] @ d))))

    spot[0] = e + 2.0 * np.array([math.cos(math.radians(50)), math.sin(math.radians(50)), 0.0])
    assert off_target(spot[0]) > 45
    for _ in range(75):
        a.step(t, 0.04)
        t += 0.04
    assert off_target(spot[0]) < 2.0  # beyond the eyes' 28 deg: the head turned too
