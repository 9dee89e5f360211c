"""The plots read what happened: a turn on the spot shows as angular speed, and the
joints plot lists every joint that moved (neck and torso yaw included)."""

from __future__ import annotations

import numpy as np

from director.plots import moved_joint_groups, pose_speeds


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    m = np.eye(4)
    m[:2, :2] = [[c, -s], [s, c]]
    return m


def test_a_turn_on_the_spot_reads_as_angular_speed_not_zero():
    dt = 0.04
    rate = np.radians(57.0)  # rad/s, as the museum camera turns between paintings
    poses = np.array([_rot_z(rate * k * dt) for k in range(50)])
    lin, ang = pose_speeds(poses, dt)
    assert np.allclose(lin, 0.0)
    assert np.allclose(np.degrees(ang[1:]), 57.0, atol=1e-6)
    assert ang[0] == 0.0


def test_a_dolly_reads_as_linear_speed():
    dt = 0.04
    poses = np.array([np.eye(4) for _ in range(10)])
    poses[:, 0, 3] = 1.5 * dt * np.arange(10)
    lin, ang = pose_speeds(poses, dt)
    assert np.allclose(lin[1:], 1.5) and np.allclose(ang, 0.0)


def test_moved_joints_are_grouped_by_chain_and_still_ones_left_out():
    names = [(0, "eye_yaw"), (1, "middle_cervical_Y"), (2, "middle_thoracic_Y"),
             (3, "left_knee_Z"), (4, "right_wrist_X")]
    q = np.zeros((100, 5))
    q[:, 0] = np.radians(np.linspace(0, 20, 100))
    q[:, 1] = np.radians(np.linspace(0, 30, 100))
    q[:, 2] = np.radians(np.linspace(0, 30, 100))
    q[:, 4] = np.radians(0.1)  # constant: did not move
    groups = dict(moved_joint_groups(names, q))
    assert groups["eyes"] == [("eye_yaw", 0)]
    assert groups["neck"] == [("middle_cervical_Y", 1)]
    assert groups["torso"] == [("middle_thoracic_Y", 2)]
    assert "legs" not in groups and "arms" not in groups
