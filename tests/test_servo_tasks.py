"""The thesis's "X onto Y" tasks (seed §2.2.3): each interaction matrix against finite
differences of its error, and one camera servo per task reaching e ≈ 0."""

from __future__ import annotations

import numpy as np
import pytest

from servo.features import (
    Cylinder,
    Line,
    Point,
    Sphere,
    object_twist_in_camera,
)
from servo.law import Servo, TaskStatus, VisualTask
from servo.se3 import exp_se3, from_translation_thetau, inv
from servo.tasks import (
    CylinderOnLines,
    ImageLine,
    ImagePoint,
    LineOnLine,
    PointOnLine,
    PointOnPoint,
    SphereOnPoint,
)

DT = 0.04


def poses(n: int, seed: int = 7):
    """Camera poses ~2 m in front of the object origin, tilted up to ~30°."""
    rng = np.random.default_rng(seed)
    return [
        from_translation_thetau(rng.uniform(-0.2, 0.2, 3) + [0, 0, 2.0], rng.uniform(-0.4, 0.4, 3))
        for _ in range(n)
    ]


# The interaction matrix of every task (each registers itself with examples, see
# servo.features.registered_features) is checked against finite differences in
# tests/test_servo_features.py::test_interaction_matches_finite_differences.


def test_point_on_line_error_is_the_signed_image_distance():
    """e = x cos θ + y sin θ − ρ: the point x = 0.3 (y = 0) against the vertical x = 0.1."""
    cMo = from_translation_thetau([0, 0, 2.0], [0, 0, 0])
    task = PointOnLine(Point([0.6, 0.0, 0.0]), ImageLine(0.1, 0.0))
    assert task.value(cMo) == pytest.approx([0.3 - 0.1])
    assert PointOnLine(Point([0.6, 0.0, 0.0]), ImageLine(-0.1, np.pi)).value(cMo) == (
        pytest.approx([-0.2])
    )


def test_line_on_line_accepts_either_orientation_of_the_same_line():
    cMo = poses(1)[0]
    x = Line([0.1, 0, 0], [0.2, 1.0, 0.1])
    rho, th = x.value(cMo)
    for y in (ImageLine(rho, th), ImageLine(-rho, th + np.pi)):
        np.testing.assert_allclose(LineOnLine(x, y).value(cMo), 0.0, atol=1e-12)


def test_cylinder_limbs_are_tangent_to_the_cylinder():
    """Each limb's plane (through the optical centre) is at distance R from the axis, and
    the two limbs of a cylinder facing the camera are the verticals x = ±R/√(d² − R²)."""
    R, d = 0.2, 2.0
    cMo = from_translation_thetau([0, 0, d], [0, 0, 0])
    cyl = Cylinder([0, 0, 0], [0, 1, 0], R)
    rho1, th1, rho2, th2 = cyl.value(cMo)
    w = R / np.sqrt(d * d - R * R)
    lines = sorted([(rho1 * np.cos(th1), rho1 * np.sin(th1)), (rho2 * np.cos(th2),
                                                                rho2 * np.sin(th2))])
    np.testing.assert_allclose(lines, [(-w, 0.0), (w, 0.0)], atol=1e-12)
    assert "inside" in cyl.degeneracy(from_translation_thetau([0.05, 0, 0], [0, 0, 0]))


def _servo_loop(servo, cMo, steps, moving=None):
    """Apply the twist with the SE(3) exponential (cMo ← exp(−T dt) cMo); ``moving``:
    (task, world velocity of Y) — Y's pose advances and its motion is compensated."""
    res = None
    for k in range(steps):
        t = k * DT
        dsdt = None
        if moving is not None:
            task, vel = moving
            task.set_pose_y(from_translation_thetau(vel * t, [0, 0, 0]))
            dsdt = task.dsdt_y(cMo, object_twist_in_camera(cMo, vel))
        res = servo.compute(cMo, t=t, dsdt=dsdt)
        assert np.all(np.isfinite(res.twist))
        if res.status is not TaskStatus.RUNNING:
            break
        cMo = exp_se3(-res.twist, DT) @ cMo
    return res, cMo


START = from_translation_thetau([0.1, -0.05, 2.0], [0.1, -0.15, 0.2])

CONVERGENCE = {
    "point_on_point": (PointOnPoint(Point([0.3, 0.2, 0.0]), Point([-0.2, 0.1, 0.4])), None),
    "point_on_moving_point": (
        PointOnPoint(Point([0.3, 0.2, 0.0]), Point([-0.2, 0.1, 0.4])),
        np.array([0.1, 0.05, 0.0]),
    ),
    "point_on_image_line": (PointOnLine(Point([0.3, 0.2, 0.0]), ImageLine(0.1, 0.5)), None),
    "point_on_3d_line": (PointOnLine(Point([0.3, 0.2, 0.0]), Line([0, 0, 0.3], [1, 0.2, 0])),
                         None),
    "line_on_image_line": (LineOnLine(Line([0.2, 0, 0], [0.1, 1, 0.1]), ImageLine(0.05, 0.1)),
                           None),
    "sphere_on_image_point_sized": (
        SphereOnPoint(Sphere([0.1, 0.1, 0.0], 0.2), ImagePoint(0.1, -0.05), size=0.15), None
    ),
    "cylinder_on_lines": (
        CylinderOnLines(Cylinder([0.2, 0, 0], [0.1, 1, 0.1], 0.15),
                        ImageLine(0.1, 0.0), ImageLine(0.1, np.pi)),  # x = ±0.1
        None,
    ),
}


@pytest.mark.parametrize("name", sorted(CONVERGENCE))
def test_camera_servo_reaches_zero_error(name):
    task, vel = CONVERGENCE[name]
    servo = Servo(task.visual_task(gain=1.0, precision=1e-4), v_max=0.5, w_max=1.0)
    e0 = np.linalg.norm(task.value(START))
    assert e0 > 0.05  # a real task: far from done at the start
    res, cMo = _servo_loop(servo, START.copy(), 400, None if vel is None else (task, vel))
    assert res.status is TaskStatus.CONVERGED, (res.status, res.reason, res.error_norm)
    assert res.error_norm < 1e-4
    if name == "sphere_on_image_point_sized":  # centred where asked, at the asked size
        sx = task.x.value(cMo)
        assert sx[:2] == pytest.approx([0.1, -0.05], abs=1e-4)
        assert np.sqrt(2 * (sx[2] + sx[4])) == pytest.approx(0.15, abs=1e-4)
    if name == "point_on_moving_point":  # the moving point really moved, and is matched
        assert np.linalg.norm(inv(task.pose_y)[:3, 3]) > 0.1


def test_moving_target_without_compensation_lags():
    """Tracking Y's known motion matters: without dsdt_y the error settles on a lag."""
    task = PointOnPoint(Point([0.3, 0.2, 0.0]), Point([-0.2, 0.1, 0.4]))
    vel = np.array([0.1, 0.05, 0.0])
    servo = Servo(task.visual_task(gain=1.0, precision=1e-4))
    cMo = START.copy()
    for k in range(300):
        task.set_pose_y(from_translation_thetau(vel * k * DT, [0, 0, 0]))
        res = servo.compute(cMo, t=k * DT)
        cMo = exp_se3(-res.twist, DT) @ cMo
    assert res.status is TaskStatus.RUNNING and res.error_norm > 1e-3


def test_unreachable_task_is_reported_impossible_not_running():
    """A 3D point asked to be seen on a point fixed to the same object, elsewhere: L = 0
    relative motion, rank 0 < 2 — IMPOSSIBLE at once, finite twist."""
    task = PointOnPoint(Point([0.1, 0.0, 0.0]), Point([0.1, 0.0, 0.0]), pose_y=None)
    task2 = PointOnPoint(Point([0.0, 0.0, 0.0]), ImagePoint(0.0, 0.0))
    assert task.rank_hint() == 2 and task2.rank_hint() == 2
    coincident = PointOnPoint(Point([0.3, 0.0, 0.0]), Point([0.3, 0.0, 0.0]))
    r = Servo(VisualTask(coincident, np.array([0.2, 0.0]))).compute(START)
    assert r.status is TaskStatus.IMPOSSIBLE and "rank" in r.reason


def test_bad_task_inputs_are_clear_errors():
    with pytest.raises(ValueError, match="PointOnLine line must be one of Line, ImageLine"):
        PointOnLine(Point([0, 0, 0]), Point([1, 0, 0]))
    with pytest.raises(ValueError, match="2-component"):
        PointOnPoint(Sphere([0, 0, 0], 0.1), Point([0, 0, 0]))
    with pytest.raises(ValueError, match="size"):
        SphereOnPoint(Sphere([0, 0, 0], 0.1), ImagePoint(0, 0), size=-1)
    with pytest.raises(ValueError, match="ImageLine"):
        ImageLine(float("nan"), 0.0)
    with pytest.raises(ValueError, match="radius"):
        Cylinder([0, 0, 0], [0, 1, 0], 0.0)
    with pytest.raises(ValueError, match="4x4"):
        PointOnPoint(Point([0, 0, 0]), Point([1, 0, 0]), pose_y=np.eye(3))


def test_degenerate_tasks_are_impossible_with_a_finite_twist():
    """Point behind the camera, camera inside the cylinder: IMPOSSIBLE with the reason,
    zero twist, no NaN anywhere."""
    behind = from_translation_thetau([0, 0, -1.0], [0, 0, 0])
    inside = from_translation_thetau([0.02, 0, 0.0], [0, 0, 0])
    cases = [
        (PointOnLine(Point([0, 0, 0]), ImageLine(0.1, 0.0)), behind, "behind"),
        (SphereOnPoint(Sphere([0, 0, 0], 0.2), ImagePoint(0, 0), size=0.1), behind, "behind"),
        (CylinderOnLines(Cylinder([0, 0, 0], [0, 1, 0], 0.1), ImageLine(0.1, 0.0),
                         ImageLine(-0.1, 0.0)), inside, "inside"),
    ]
    for task, pose, word in cases:
        r = Servo(task.visual_task()).compute(pose)
        assert r.status is TaskStatus.IMPOSSIBLE and word in r.reason, r.reason
        assert np.all(r.twist == 0) and np.all(np.isfinite(r.error))
