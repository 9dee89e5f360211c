"""The shots' float rewrites give numpy's bits: ``rotate_toward`` (director.shots.base)
against its numpy form (the one it replaced), on random cameras and targets."""

from __future__ import annotations

import math

import numpy as np

from director.shots.base import rotate_toward
from servo.se3 import cross3, exp_se3, exp_so3, look_at_pose
from servo.se3_float import level_pose as level


def _rotate_toward_numpy(wMc, target, w_max, dt, gain=2.0):
    eye = wMc[:3, 3]
    d = np.asarray(target, dtype=float) - eye
    n = np.linalg.norm(d)
    if n < 1e-9:
        return wMc, 0.0
    d = d / n
    z = wMc[:3, 2]
    angle = math.acos(float(np.clip(z @ d, -1.0, 1.0)))
    if angle < 1e-9:
        return level(wMc), 0.0
    step = min(angle, gain * angle * dt, w_max * dt)
    axis = cross3(z, d)
    if np.linalg.norm(axis) < 1e-9:
        axis = wMc[:3, 1]
    axis = axis / np.linalg.norm(axis)
    z_new = exp_so3(step * axis) @ z
    pose, _ = look_at_pose(eye, eye + z_new, previous_right=wMc[:3, 0])
    return pose, angle - step


def test_rotate_toward_is_its_numpy_form_bit_for_bit():
    rng = np.random.default_rng(12)
    for k in range(3000):
        wMc, _ = look_at_pose(rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3))
        if k % 3 == 0:
            wMc = level(wMc @ exp_se3(rng.standard_normal(6) * 0.3))
        target = rng.uniform(-5, 5, 3)
        if k % 5 == 0:  # on the axis: no turn
            target = wMc[:3, 3] + 2.0 * wMc[:3, 2]
        if k % 7 == 0:  # straight up: a degenerate view
            target = wMc[:3, 3] + np.array([0.0, 0.0, 1.0])
        w_max = float(rng.uniform(0.2, 2.0))
        a = _rotate_toward_numpy(wMc, target, w_max, 0.04)
        b = rotate_toward(wMc, target, w_max, 0.04)
        assert a[0].tobytes() == b[0].tobytes() and a[1] == b[1], k


def test_framing_twist_of_a_rank_deficient_matrix_is_finite_and_solves_the_task():
    """Two equal rows (the two framed points at one row: L of rank 2): the framing
    servo's twist comes from servo.linalg's pseudo-inverse -- finite, and it drives the
    error of the rows L can move (L T = -gain e1 on the range of L), no NaN."""
    import numpy as np

    from director.shots.shot import framing_twist

    r = (0.0, -1.2, 0.3, 0.1, 0.0)
    L = ((-1.5, 0.0, 0.2, 0.0, 0.4), r, r)
    e1 = (0.02, 0.05, 0.05)
    T = np.array(framing_twist(L, e1, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), 0.8, 0.5))
    assert np.all(np.isfinite(T))
    np.testing.assert_allclose(np.array(L) @ T, -0.8 * np.array(e1), atol=1e-12)
