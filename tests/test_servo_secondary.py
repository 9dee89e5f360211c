"""Secondary tasks (thesis §2.3–2.5): costs, gradients checked against finite
differences through the SE(3) exponential, feed-forward terms, and their effect
through the redundancy law."""

import numpy as np
import pytest
from helpers import load_experiment

from servo.features import Point
from servo.law import Servo, VisualTask
from servo.scene import AABB, Ball, StaticScene
from servo.se3 import exp_se3, look_at
from servo.secondary import SecondaryTask, Trajectory, WeightedSum, camera_position
from servo.secondary.distance import DistanceTask
from servo.secondary.obstacles import ObstacleAvoidance
from servo.secondary.occlusion import Corridor, ImageOcclusion, StayInLine
from servo.secondary.path import PathFollowing
from servo.spline import SplineTravel, TCBSpline


def poses(n=5, seed=3, target=(0.0, 0.0, 1.0)):
    """Camera poses around ``target``, looking near it (seeded)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        eye = np.asarray(target) + rng.uniform([-4, -4, -1], [4, 4, 2])
        if np.linalg.norm(eye - target) < 1.5:
            eye = eye + np.array([2.0, 0.0, 0.0])
        aim = np.asarray(target) + rng.normal(scale=0.3, size=3)
        out.append(look_at(eye, aim))
    return out


def fd_gradient(task, cMw, t, eps=1e-6):
    """Central differences of task.cost along each twist direction, exp_se3 convention:
    a camera twist T held during dt moves the world frame as exp_se3(−T, dt) · cMw."""
    g = np.zeros(6)
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1.0
        hp = task.cost(exp_se3(-e, eps) @ cMw, t)
        hm = task.cost(exp_se3(e, eps) @ cMw, t)
        g[k] = (hp - hm) / (2 * eps)
    return g


def fd_time(task, cMw, t, h=1e-5):
    return (task.gradient(cMw, t + h) - task.gradient(cMw, t - h)) / (2 * h)


def moving_target(t):
    return np.array([0.3 * t, 0.5 * np.sin(t), 1.0 + 0.1 * t])


SCENE = StaticScene([AABB([1.0, 1.0, 0.0], [1.6, 2.0, 2.0], "box"),
                     Ball([-1.5, 0.5, 1.2], 0.4, "ball")])


def tasks():
    travel = SplineTravel(TCBSpline([[3, 0, 1], [2, 3, 2], [-1, 4, 1.5], [-3, 1, 1]]), 10.0)
    return [
        DistanceTask(moving_target, 2.5),
        PathFollowing(travel, alpha=0.7),
        ObstacleAvoidance(SCENE, beta=0.3),
        StayInLine(moving_target, 3.0, alpha=0.5, offset=(0, 0, 0.5)),
        ImageOcclusion(moving_target, StaticScene([AABB([0.2, -0.3, 0.0], [0.6, 0.3, 3.0],
                                                        "pillar")]), alpha=2.0, beta=5.0),
        WeightedSum([DistanceTask([0, 0, 1], 2.0), ObstacleAvoidance(SCENE)], [1.0, 0.2]),
    ]


@pytest.mark.parametrize("task", tasks(), ids=lambda s: s.name)
def test_gradient_matches_finite_differences_of_the_cost(task):
    assert isinstance(task, SecondaryTask)
    checked = 0
    for cMw in poses(6):
        g = task.gradient(cMw, 0.7)
        fd = fd_gradient(task, cMw, 0.7)
        assert np.all(np.isfinite(g))
        np.testing.assert_allclose(g, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
        checked += np.abs(fd).max() > 1e-6
    assert checked >= 3  # the poses are not all where the cost is flat


@pytest.mark.parametrize("task", tasks()[:2] + tasks()[3:4], ids=lambda s: s.name)
def test_time_derivative_is_the_motion_of_the_reference(task):
    for cMw in poses(3, seed=5):
        np.testing.assert_allclose(task.time_derivative(cMw, 1.1), fd_time(task, cMw, 1.1),
                                   atol=2e-4)


def test_distance_gradient_by_hand():
    # target straight ahead at 4 m, desired 2.5 m: e2 = (z − z_d)(0, 0, −1, −y, x, 0)
    cMw = look_at([0, -4, 1], [0, 0, 1])
    g = DistanceTask([0, 0, 1], 2.5).gradient(cMw, 0.0)
    np.testing.assert_allclose(g, [0, 0, -1.5, 0, 0, 0], atol=1e-12)
    # descending it moves the camera forward (T = −λ e2 has v_z > 0)
    assert -g[2] > 0


def test_obstacle_gradient_pushes_away_from_the_closest_point():
    scene = StaticScene([AABB([-1, 1, 0], [1, 2, 2], "wall")])
    cMw = look_at([0, 0.5, 1], [0, 0.5, 5])  # 0.5 m from the wall, looking up along z
    task = ObstacleAvoidance(scene, beta=1.0)
    assert task.cost(cMw, 0) == pytest.approx(0.5 / 0.25)
    T = -task.gradient(cMw, 0)
    v_world = np.linalg.inv(cMw[:3, :3]) @ T[:3]
    assert v_world[1] < 0 and abs(v_world[0]) < 1e-12  # away from the wall (−y)
    np.testing.assert_allclose(np.linalg.norm(T[:3]), 1 / 0.5**3)


def test_obstacles_out_of_influence_are_ignored_and_inside_is_finite():
    scene = StaticScene([AABB([5, 5, 5], [6, 6, 6], "far")])
    task = ObstacleAvoidance(scene, influence=2.0)
    cMw = look_at([0, 0, 0], [1, 0, 0])
    assert task.cost(cMw, 0) == 0.0 and not task.gradient(cMw, 0).any()
    inside = look_at([5.5, 5.5, 5.5], [9, 9, 9])
    assert np.isfinite(task.cost(inside, 0)) and np.all(np.isfinite(task.gradient(inside, 0)))


def test_corridor_distance_drops_with_the_risk():
    risk = {"r": 0.0}
    task = Corridor([0, 0, 1], nominal=3.5, minimum=1.5, risk=lambda cMw, t: risk["r"])
    cMw = look_at([0, -3.5, 1], [0, 0, 1])
    assert task.cost(cMw, 0) == pytest.approx(0.0, abs=1e-18)
    risk["r"] = 1.0
    assert task.z_desired(cMw, 0) == pytest.approx(1.5)
    assert task.gradient(cMw, 0)[2] < 0  # move forward, toward the target


def test_distance_is_kept_through_the_servo_null_space():
    target = Trajectory(lambda t: np.array([t, 0.2 * t, 1.0]), lambda t: np.array([1, 0.2, 0]))
    task = VisualTask(Point([0, 0, 0]), np.zeros(2), gain=1.0, margin=None)
    dist = DistanceTask(target, 2.0)
    servo = Servo(task, [dist])
    cMw = look_at([-3.0, 0.5, 1.5], [0, 0, 1])
    dt = 0.04
    for k in range(150):
        t = k * dt
        wMo = np.eye(4)
        wMo[:3, 3] = target.position(t)
        r = servo.compute(cMw @ wMo, t, cMw=cMw)
        cMw = exp_se3(-r.twist, dt) @ cMw
    t = 150 * dt
    assert dist.depth(cMw, t) == pytest.approx(2.0, abs=0.02)
    assert np.linalg.norm(camera_position(cMw) - target.position(t)) == pytest.approx(2.0,
                                                                                      abs=0.03)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="positive"):
        DistanceTask([0, 0, 1], -1.0)
    with pytest.raises(ValueError, match="3-vector"):
        DistanceTask([0, 0], 2.0)
    with pytest.raises(ValueError, match="positive"):
        ObstacleAvoidance(SCENE, beta=0.0)
    with pytest.raises(ValueError, match="one weight per task"):
        WeightedSum([DistanceTask([0, 0, 1], 1.0)], [1.0, 2.0])


def test_distance_experiment_reaches_15_m_and_keeps_the_object_centred(tmp_path):
    exp = load_experiment("distance")
    res = exp.run(duration=12.0)
    assert res["distance_start"] > 24.0
    assert res["distance_final"] == pytest.approx(15.0, abs=0.05)
    assert res["settling_time"] < 8.0
    assert res["image_error_max"] < 5e-3


def test_tower_spline_experiment_keeps_the_tower_and_rides_the_spline(tmp_path):
    exp = load_experiment("tower_spline")
    res = exp.run(duration=44.0, keep=True)
    h = res.pop("_hist")
    assert res["primary_error_max"] < 1e-3  # vertical and centred all along
    assert res["distance_to_point_mean"] < 0.1
    assert res["end_error"] < 0.05  # the camera ends on the last key
    assert res["point_jump"] < 1e-9  # the travel-time change made no jump
    paths = exp.plot(h, tmp_path)
    assert all(p.stat().st_size > 10_000 for p in paths)
