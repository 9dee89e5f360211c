"""Potential-field planning in static scenes (thesis §2.5.1), smoothed into a TCB spline
(Annex C) and followed through the path-following secondary task (eq 2.16)."""

import numpy as np
import pytest

from servo.features import Point
from servo.law import Servo, VisualTask
from servo.planner import PlanningError, plan
from servo.scene import AABB, StaticScene
from servo.se3 import exp_se3, look_at
from servo.secondary import camera_position
from servo.secondary.path import PathFollowing
from servo.spline import SplineTravel

# a U-shaped trap open toward the start: plain gradient descent gets stuck in it
TRAP = StaticScene([AABB([2.0, -2.0, 0.0], [2.4, 2.0, 1.0], "bottom"),
                    AABB([0.0, 1.6, 0.0], [2.4, 2.0, 1.0], "top"),
                    AABB([0.0, -2.0, 0.0], [2.4, -1.6, 1.0], "low")])
BOUNDS = AABB([-2.0, -4.0, 0.5], [6.0, 4.0, 0.5])  # flat: plan in the plane z = 0.5
START, GOAL = [1.0, 0.0, 0.5], [4.5, 0.0, 0.5]


def clearance(points, scene):
    return min(min(b.distance(p) for b in scene.boxes()) for p in points)


@pytest.mark.parametrize("method", ["potential", "wavefront"])
def test_plan_escapes_the_trap_and_keeps_clear_of_the_walls(method):
    p = plan(TRAP, START, GOAL, BOUNDS, method=method, resolution=0.25, clearance=0.3)
    samples = p.spline.evaluate(np.linspace(0, 1, 300))
    np.testing.assert_allclose(samples[0], START, atol=1e-9)
    np.testing.assert_allclose(samples[-1], GOAL, atol=1e-9)
    assert clearance(samples, TRAP) > 0.15
    assert p.length < 14.0  # around the trap, not a random tour of the room
    if method == "potential":
        assert p.escapes >= 1  # the descent did meet the local minimum inside the U
    else:
        assert p.escapes == 0


def test_plan_is_deterministic_for_a_seed():
    a = plan(TRAP, START, GOAL, BOUNDS, seed=4)
    b = plan(TRAP, START, GOAL, BOUNDS, seed=4)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)


def test_plan_refuses_impossible_requests():
    with pytest.raises(PlanningError, match="start is inside"):
        plan(TRAP, [2.2, 0.0, 0.5], GOAL, BOUNDS)
    closed = StaticScene([AABB([3.0, -4.0, 0.0], [3.4, 4.0, 1.0], "wall")])
    with pytest.raises(PlanningError, match="cannot be reached"):
        plan(closed, START, GOAL, BOUNDS, method="wavefront")
    with pytest.raises(ValueError, match="method"):
        plan(TRAP, START, GOAL, BOUNDS, method="astar")


def test_camera_follows_the_planned_spline_while_looking_at_a_target():
    p = plan(TRAP, START, GOAL, BOUNDS, method="wavefront")
    travel = SplineTravel(p.spline, 12.0)
    look = np.array([2.0, 0.0, 3.0])  # something to look at above the trap
    task = VisualTask(Point(look), np.zeros(2), gain=1.0, margin=None)
    servo = Servo(task, [PathFollowing(travel, alpha=1.0)], v_max=3.0, w_max=2.0)
    cMw = look_at(START, look)
    dt, cams = 0.04, []
    for k in range(int(13.0 / dt)):
        r = servo.compute(cMw, k * dt, cMw=cMw)
        cMw = exp_se3(-r.twist, dt) @ cMw
        cams.append(camera_position(cMw))
    cams = np.array(cams)
    assert np.linalg.norm(cams[-1] - GOAL) < 0.05
    assert clearance(cams, TRAP) > 0.1  # never touched the trap
    assert np.linalg.norm(r.error) < 1e-3  # and kept the target centred
