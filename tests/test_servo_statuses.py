"""Statuses the behaviour layer relies on (issue 3 §2): a rank loss present from the first
step, the stall rule, a line leaving the image; and clean errors for bad gains and bad
planning requests."""

from __future__ import annotations

import numpy as np
import pytest

from servo.features import Line, Point, Points, object_twist_in_camera
from servo.gains import AdaptiveGain
from servo.law import Servo, TaskStatus, VisualTask
from servo.planner import plan
from servo.scene import AABB, StaticScene
from servo.se3 import exp_se3, from_translation_thetau

DT = 0.04
START = from_translation_thetau([0.05, 0.02, 1.0], [0.0, 0.0, 0.0])


def run(servo, cMo, steps, t0=0.0, moving=None):
    """Servo loop (cMo ← exp(−T dt) cMo); ``moving``: (feature's 3D point, world velocity)
    — the target point drifts and the law is told nothing of it."""
    history = []
    for k in range(steps):
        t = t0 + k * DT
        if moving is not None:
            obj = from_translation_thetau(moving * t, [0, 0, 0])
            pose = cMo @ obj
        else:
            pose = cMo
        r = servo.compute(pose, t=t)
        history.append(r)
        assert np.all(np.isfinite(r.twist)) and np.all(np.isfinite(r.error))
        if r.status is not TaskStatus.RUNNING:
            break
        cMo = exp_se3(-r.twist, DT) @ cMo
    return history, cMo


def coincident_task(s_star):
    """Two coincident 3D points, s* given as a vector (no L* to measure the rank on)."""
    return VisualTask(Points([[0.0, 0.0, 0.0]] * 2), np.asarray(s_star, dtype=float))


def test_coincident_points_asked_apart_are_impossible_from_the_first_step():
    """The issue's case: 0.2 apart, around where the points are seen. Was RUNNING for
    300 steps and more: the expected rank came from the first (already low) rank."""
    task = coincident_task([-0.1, 0.0, 0.1, 0.0])
    assert task.expected_rank == 4  # 2 per point, from the features
    hist, _ = run(Servo(task), START, 300)
    assert hist[-1].status is TaskStatus.IMPOSSIBLE and "rank" in hist[-1].reason
    assert len(hist) == 1  # said at once: nothing of the error can be reduced


def test_coincident_points_far_from_the_goal_first_do_what_they_can():
    """Asked apart *and* elsewhere: the servo first moves the points toward the middle of
    the two asked places (the part of the error it can reduce), and says IMPOSSIBLE once
    the part it cannot reduce is half the error or more."""
    hist, cMo = run(Servo(coincident_task([0.3, 0.0, 0.5, 0.0])), START, 300)
    assert hist[-1].status is TaskStatus.IMPOSSIBLE and "rank" in hist[-1].reason
    assert 10 < len(hist) < 300
    x, y = Point([0.0, 0.0, 0.0]).value(cMo)
    assert x - 0.05 > 0.15 and abs(y) < 0.02  # went toward the middle (0.4, 0), from 0.05


def test_coincident_points_asked_together_converge():
    hist, _ = run(Servo(VisualTask(Points([[0.0, 0.0, 0.0]] * 2), np.array([0.1, 0, 0.1, 0]),
                               gain=1.0, precision=1e-4)), START, 300)
    assert hist[-1].status is TaskStatus.CONVERGED


def test_stall_rule_reports_no_progress_and_is_off_by_default():
    """A target drifting at 5 cm/s that the law is not told about: the error settles on a
    lag.  With stall_time = 2 s the task ends IMPOSSIBLE ("no progress") about 2 s after
    the lag settled; without it, RUNNING."""
    vel = np.array([0.05, 0.0, 0.0])
    task = VisualTask(Point([0.0, 0.0, 0.0]), np.zeros(2), precision=1e-4)
    hist, _ = run(Servo(task, stall_time=2.0), START, 400, moving=vel)
    last = hist[-1]
    assert last.status is TaskStatus.IMPOSSIBLE and "no progress" in last.reason
    assert 2.0 <= (len(hist) - 1) * DT < 8.0
    assert last.error_norm > 1e-3  # the lag: 0.05 m/s / (λ = 0.5 · Z ≈ 1 m) ≈ 0.1
    hist, _ = run(Servo(task), START, 400, moving=vel)
    assert hist[-1].status is TaskStatus.RUNNING
    # told about the motion (tracking, α = 1), it converges instead
    servo = Servo(task, stall_time=2.0)
    cMo = START
    for k in range(400):
        t = k * DT
        pose = cMo @ from_translation_thetau(vel * t, [0, 0, 0])
        r = servo.compute(pose, t=t, v_obj=object_twist_in_camera(pose, vel))
        if r.status is not TaskStatus.RUNNING:
            break
        cMo = exp_se3(-r.twist, DT) @ cMo
    assert r.status is TaskStatus.CONVERGED


def test_stall_clock_restarts_when_the_goal_changes():
    task = VisualTask(Point([0.0, 0.0, 0.0]), np.zeros(2), precision=1e-6)
    servo = Servo(task, stall_time=1.0)
    vel = np.array([0.05, 0.0, 0.0])
    hist, _ = run(servo, START, 400, moving=vel)
    assert "no progress" in hist[-1].reason
    task.set_desired(np.array([-0.3, 0.0]))  # a larger error than the stalled one
    r = servo.compute(START, t=len(hist) * DT)
    assert r.status is TaskStatus.RUNNING


def test_a_line_can_leave_the_image():
    """A vertical 3D line at x = X, depth 1 m: its image x = X/1 (ρ = ±X). The image is
    ±0.577 wide (60° field of view), the margin 0.2: inside up to |ρ| = 0.777."""
    cMo = from_translation_thetau([0, 0, 1.0], [0, 0, 0])
    task_at = {X: VisualTask(Line([X, 0, 0], [0, 1, 0]), np.array([0.0, 0.0]), margin=0.2)
               for X in (0.7, 0.9, -0.9)}
    assert Servo(task_at[0.7]).compute(cMo).status is TaskStatus.RUNNING
    for X in (0.9, -0.9):
        r = Servo(task_at[X]).compute(cMo)
        assert r.status is TaskStatus.IMPOSSIBLE and "line outside the image" in r.reason
    # a horizontal line y = 0.5 is within the image's half-height 0.433 + 0.2 …
    flat = VisualTask(Line([0, 0.5, 0], [1, 0, 0]), np.array([0.0, np.pi / 2]), margin=0.2)
    assert Servo(flat).compute(cMo).status is TaskStatus.RUNNING
    # … y = 0.7 is not (though |ρ| = 0.7 < 0.777, the half-width's bound)
    low = VisualTask(Line([0, 0.7, 0], [1, 0, 0]), np.array([0.0, np.pi / 2]), margin=0.2)
    assert "line outside" in Servo(low).compute(cMo).reason


def test_adaptive_gain_refuses_lam0_below_lam_inf():
    with pytest.raises(ValueError, match="lam0 >= lam_inf"):
        AdaptiveGain(0.4, 4.0, 30.0)
    assert AdaptiveGain(1.0, 1.0, 30.0)(5.0) == 1.0  # equal: a constant gain


SCENE = StaticScene([AABB([2.0, -1.0, 0.0], [2.4, 1.0, 1.0], "wall")])
BOUNDS = AABB([-2.0, -4.0, 0.5], [6.0, 4.0, 0.5])


@pytest.mark.parametrize(
    "start,goal,message",
    [
        ([np.nan, 0.0, 0.5], [4.5, 0.0, 0.5], "start must be 3 finite numbers"),
        ([1.0, 0.0, 0.5], [4.5, np.inf, 0.5], "goal must be 3 finite numbers"),
        ([1.0, 0.0], [4.5, 0.0, 0.5], "start must be 3 finite numbers"),
        ([1.0, 0.0, 0.5], [9.0, 0.0, 0.5], "goal .* is outside the planning bounds"),
        ([1.0, 0.0, 2.0], [4.5, 0.0, 0.5], "start .* is outside the planning bounds"),
    ],
)
def test_planner_refuses_bad_start_and_goal(start, goal, message):
    with pytest.raises(ValueError, match=message):
        plan(SCENE, start, goal, BOUNDS)
