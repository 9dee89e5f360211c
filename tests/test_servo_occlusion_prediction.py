"""Occlusion prediction (c), the camera's own motion (thesis §2.5.2.3), timed by Algorithm 1
(dichotomy) and by ray casting, and both routes of (b) through ``risk``: each predicted
time, counted by hand, and the risk-driven gain rising as the occluder nears."""

import numpy as np
import pytest

from servo.scene import AABB, StaticScene
from servo.se3 import look_at
from servo.secondary import Trajectory
from servo.secondary.occlusion import OcclusionPredictor, corridor_depth

DT, HORIZON = 0.1, 64
TARGET = [4.0, 0.0, 1.0]
CAMERA = look_at([0.0, 0.0, 1.0], TARGET)
# the camera's desired position slides sideways (+y) at 1 m/s, e.g. a path to follow
GOAL = Trajectory(lambda t: np.array([0.0, t, 1.0]), lambda t: np.array([0.0, 1.0, 0.0]))


def wall(y0):
    """A 0.4 m thick wall halfway, from y0 to y0 + 1 (z from 0 to 2)."""
    return StaticScene([AABB([1.8, y0, 0.0], [2.2, y0 + 1.0, 2.0], "wall")])


def predictor(y0, **kw):
    scene = wall(y0) if y0 is not None else StaticScene([])
    return OcclusionPredictor(scene, TARGET, 0.0, DT, HORIZON, **kw)


@pytest.mark.parametrize(
    "y0,dichotomy,raycast",
    # volume (camera, target, goal at 0.1 n m): meets the wall once 0.1 n ≥ y0;
    # line of sight from (0, 0.1 k) to the target: y = 0.1 k (1 − x/4) reaches y0 at the
    # wall's near face x = 1.8 once 0.055 k ≥ y0
    [(1.55, 16, 29), (0.75, 8, 14)],
)
def test_camera_motion_ticks_counted_by_hand(y0, dichotomy, raycast):
    pred = predictor(y0)
    assert pred.camera_motion_ticks(CAMERA, 0.0, camera_goal=GOAL) == dichotomy
    assert pred.camera_motion_ticks(CAMERA, 0.0, camera_goal=GOAL, method="raycast") == raycast
    # the same through risk(), with the goal given once to the predictor
    pred_goal = predictor(y0, camera_goal=GOAL)
    for method, n in (("dichotomy", dichotomy), ("raycast", raycast)):
        r = pred_goal.risk(CAMERA, 0.0, include_static=False, include_camera=True, method=method)
        assert r == pytest.approx(1 - n / HORIZON)
    # a camera velocity instead of a desired position: the camera itself slides
    assert pred.camera_motion_ticks(CAMERA, 0.0, camera_velocity=[0, 1.0, 0]) == dichotomy


@pytest.mark.parametrize("method", ["dichotomy", "raycast"])
def test_risk_driven_gain_rises_as_the_occluder_nears(method):
    """The gain of the avoidance motion (here a corridor's shortening, as in the corridor
    experiment) grows as the wall comes closer to where the camera is going; without the
    camera prediction (c) the static prediction (b) sees nothing (target at rest)."""
    risks, depths = [], []
    for y0 in (None, 2.8, 1.55, 0.75):
        pred = predictor(y0, camera_goal=GOAL)
        assert pred.risk(CAMERA, 0.0, method=method) == 0.0  # (b) alone: nothing coming

        def risk(cMw, t, pred=pred):
            return pred.risk(cMw, t, include_camera=True, method=method)

        risks.append(risk(CAMERA, 0.0))
        depths.append(corridor_depth(4.0, 2.0, risk)(CAMERA, 0.0))
    assert risks[0] == 0.0
    assert all(b > a for a, b in zip(risks, risks[1:], strict=False)), risks
    assert all(b < a for a, b in zip(depths, depths[1:], strict=False)), depths
    assert depths[0] == pytest.approx(4.0)


def test_raycast_route_of_the_target_prediction():
    """(b) by ray casting: a target walking behind a wall at 1 m/s, 20 ticks to its face
    (the dichotomy route is tested in test_servo_occlusion)."""
    scene = StaticScene([AABB([2.0, -5.0, 0.0], [2.2, 5.0, 3.0], "wall")])
    target = Trajectory(lambda t: np.array([t, 0.0, 1.0]), lambda t: np.array([1.0, 0, 0]))
    pred = OcclusionPredictor(scene, target, 0.0, DT, HORIZON)
    cMw = look_at([-3.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    assert pred.risk(cMw, 0.0, method="raycast") == pytest.approx(1 - 20 / HORIZON)


def test_bad_prediction_settings_are_clear_errors():
    pred = predictor(1.55)
    with pytest.raises(ValueError, match="method must be"):
        pred.risk(CAMERA, 0.0, method="bisection")
    with pytest.raises(ValueError, match="include_camera needs"):
        pred.risk(CAMERA, 0.0, include_camera=True)
    with pytest.raises(ValueError, match="camera_velocity must be finite"):
        pred.camera_motion_ticks(CAMERA, 0.0, camera_velocity=[np.nan, 0, 0])
