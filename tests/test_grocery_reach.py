"""The hand-frame reach task on the Pinocchio humanoid (servo/humanoid/reach.py)."""

from __future__ import annotations

import numpy as np
import pytest

from servo.humanoid.model import load_humanoid
from servo.humanoid.reach import ReachTask
from servo.law import TaskStatus


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def _run(task, q, target, steps=300, dt=0.04):
    for _ in range(steps):
        q, st, info = task.step(q, target, dt)
        if st is not TaskStatus.RUNNING:
            return q, st, info
    return q, st, info


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_hand_reaches_a_point_in_front_within_the_joint_limits(human, side):
    task = ReachTask(human, side)
    q0 = human.q_neutral.copy()
    s = task.shoulder_position(q0)
    target = s + np.array([0.35, -0.25, 0.05 if side == "right" else -0.05])
    q, st, info = _run(task, q0, target)
    assert st is TaskStatus.CONVERGED
    assert np.linalg.norm(task.hand(q) - target) < task.precision
    assert np.all(q[task.qi] >= task.lo - 1e-12) and np.all(q[task.qi] <= task.hi + 1e-12)
    # only the arm moved
    others = np.setdiff1d(np.arange(len(q)), task.qi)
    np.testing.assert_array_equal(q[others], q0[others])


def test_a_point_beyond_the_stretched_arm_is_impossible_at_once(human):
    task = ReachTask(human, "right")
    q0 = human.q_neutral.copy()
    far = task.shoulder_position(q0) + np.array([1.0, 0.0, 0.0])
    q, st, info = task.step(q0, far, 0.04)
    assert st is TaskStatus.IMPOSSIBLE and "reach" in info.reason
    np.testing.assert_array_equal(q, q0)


def test_a_point_behind_the_back_the_limits_forbid_stalls_to_impossible(human):
    task = ReachTask(human, "right", stall_time=1.0)
    q0 = human.q_neutral.copy()
    s = task.shoulder_position(q0)
    # behind the back, across to the left shoulder blade: the arm cannot get there
    target = s + np.array([-0.25, -0.1, -0.4])
    q, st, info = _run(task, q0, target, steps=400)
    assert st is TaskStatus.IMPOSSIBLE
    assert np.all(q[task.qi] >= task.lo - 1e-12) and np.all(q[task.qi] <= task.hi + 1e-12)
    assert np.all(np.isfinite(q))


def test_joint_speeds_are_capped_and_rest_brings_the_arm_back(human):
    task = ReachTask(human, "right", max_speed=1.0)
    q0 = human.q_neutral.copy()
    target = task.shoulder_position(q0) + np.array([0.4, 0.0, 0.1])
    q1, _, _ = task.step(q0, target, 0.04)
    assert np.max(np.abs(q1 - q0)) <= 1.0 * 0.04 + 1e-12
    q, _, _ = _run(task, q0, target, steps=100)
    for _ in range(400):
        q, rest = task.rest_step(q, 0.04)
        if rest:
            break
    assert rest
    np.testing.assert_allclose(q[task.qi], q0[task.qi], atol=0.03)


def test_never_nan_on_a_degenerate_target(human):
    task = ReachTask(human, "right")
    q0 = human.q_neutral.copy()
    q, st, info = task.step(q0, np.array([np.nan, 0.0, 0.0]), 0.04)
    assert st is TaskStatus.IMPOSSIBLE and np.all(np.isfinite(q))
