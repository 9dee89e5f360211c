"""servo.se3_float (the float twin of servo.se3) checked against servo.se3 and numpy."""

from __future__ import annotations

import numpy as np
import pytest

from servo import se3_float as V
from servo.se3 import exp_se3, exp_so3, log_so3, look_at_pose

RNG_SEED = 11


def _rot(M) -> tuple:
    return tuple(tuple(r) for r in np.asarray(M, dtype=float).tolist())


def _random_rotation(rng) -> np.ndarray:
    return exp_so3(rng.normal(size=3))


def test_vector_arithmetic_is_numpys_bit_for_bit():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(2000):
        a = rng.normal(size=3) * rng.choice([1e-3, 1.0, 1e3])
        b = rng.normal(size=3)
        k = float(rng.normal())
        fa, fb = tuple(a.tolist()), tuple(b.tolist())
        assert V.add(fa, fb) == tuple((a + b).tolist())
        assert V.sub(fa, fb) == tuple((a - b).tolist())
        assert V.scale(fa, k) == tuple((a * k).tolist())
        assert V.dot(fa, fb) == float(np.dot(a, b))
        assert V.norm(fa) == float(np.linalg.norm(a))
        assert V.cross(fa, fb) == tuple(np.cross(a, b).tolist())


def test_rotation_products_are_numpys_to_rounding():
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(500):
        A, B = _random_rotation(rng), rng.normal(size=(3, 3))
        v = rng.normal(size=3)
        fA, fB, fv = _rot(A), _rot(B), tuple(v.tolist())
        np.testing.assert_allclose(V.mul(fA, fv), A @ v, rtol=0, atol=1e-14)
        np.testing.assert_allclose(V.tmul(fA, fv), A.T @ v, rtol=0, atol=1e-14)
        np.testing.assert_allclose(V.matmul(fA, fB), A @ B, rtol=0, atol=1e-14)
        np.testing.assert_allclose(V.tmatmul(fA, fB), A.T @ B, rtol=0, atol=1e-14)
        assert V.columns(*(tuple(c) for c in A.T.tolist())) == fA


def test_pose_parts_and_to_pose_round_trip():
    rng = np.random.default_rng(RNG_SEED + 2)
    M = exp_se3(rng.normal(size=6))
    R, t = V.pose_parts(M)
    assert R == _rot(M[:3, :3]) and t == tuple(M[:3, 3].tolist())
    assert np.array_equal(V.to_pose(R, t), M)


def test_log_rot_is_log_so3_in_floats_at_every_angle():
    rng = np.random.default_rng(3)
    angles = list(rng.uniform(0.0, np.pi, 500)) + [0.0, 1e-7, 5e-5, 2e-4, np.pi - 2e-4,
                                                   np.pi - 5e-5, np.pi]
    for th in angles:
        u = rng.normal(size=3)
        R = exp_so3(u / np.linalg.norm(u) * th)
        assert np.array_equal(np.array(V.log_rot(R.tolist())), log_so3(R)), th


def test_exp_twist_moves_a_pose_as_exp_se3():
    rng = np.random.default_rng(4)
    for _ in range(200):
        M = exp_se3(rng.normal(size=6))
        tw = rng.normal(size=6) * rng.choice([1e-6, 1e-2, 1.0])
        R, t = V.exp_twist(M[:3, :3].tolist(), M[:3, 3].tolist(), tw.tolist(), 0.04)
        ref = M @ exp_se3(tw, 0.04)
        assert np.allclose(np.array(R), ref[:3, :3], atol=1e-12)
        assert np.allclose(np.array(t), ref[:3, 3], atol=1e-12)


def test_look_rot_is_look_at_poses_rotation():
    rng = np.random.default_rng(RNG_SEED + 3)
    for _ in range(500):
        eye, target = rng.normal(size=3) * 3, rng.normal(size=3) * 3
        wMc, ok = look_at_pose(eye, target)
        assert ok
        np.testing.assert_allclose(V.look_rot(tuple(eye), tuple(target)), wMc[:3, :3],
                                   rtol=0, atol=1e-14)
    # the degenerate cases of look_at_pose (ok False) are None here: the caller decides
    for eye, target in (((1.0, 2.0, 3.0), (1.0, 2.0, 3.0)), ((0.0, 0.0, 5.0), (0.0, 0.0, 0.0)),
                        ((0.0, 0.0, 0.0), (0.0, 0.0, 2.0))):
        assert not look_at_pose(eye, target)[1]
        assert V.look_rot(eye, target) is None


@pytest.mark.parametrize("tilt", [0.0, 0.3, -1.2])
def test_level_rot_removes_the_roll_keeping_the_optical_axis(tilt):
    rng = np.random.default_rng(RNG_SEED + 4)
    for _ in range(100):
        eye = rng.normal(size=3)
        wMc, _ = look_at_pose(eye, eye + np.array([np.cos(tilt), np.sin(tilt), tilt]))
        # roll the camera about its optical axis: level_rot undoes it
        rolled = wMc[:3, :3] @ exp_so3([0.0, 0.0, rng.uniform(-1.0, 1.0)])
        R = V.level_rot(_rot(rolled))
        np.testing.assert_allclose(R, wMc[:3, :3], rtol=0, atol=1e-14)
        assert np.array(R)[2, 0] == pytest.approx(0.0, abs=1e-15)  # x parallel to the ground
    assert V.level_rot(_rot(look_at_pose((0, 0, 5.0), (0, 0, 0))[0][:3, :3])) is None


def test_the_inverse_pose_in_floats_has_the_numpy_forms_bits():
    """servo.se3.inv works in floats: the bits of [[R^T, -(t R)], [0, 1]] in numpy."""
    from servo.se3 import inv

    rng = np.random.default_rng(8)
    for _ in range(20000):
        M = np.eye(4)
        M[:3] = rng.standard_normal((3, 4)) * 10.0 ** rng.uniform(-3, 3)
        R = M[:3, :3]
        want = np.eye(4)
        want[:3, :3] = R.T
        want[:3, 3] = -(M[:3, 3] @ R)
        assert inv(M).tobytes() == want.tobytes()
    M = np.eye(4)
    M[:3, :3] = exp_so3(np.array([0.3, -1.2, 0.5]))
    M[:3, 3] = (1.0, -2.0, 3.0)
    assert np.allclose(inv(M) @ M, np.eye(4), atol=1e-15)
def _level_numpy(wMc):
    """The director's former ``shots.base.level`` in numpy (Annex A): x = z x up, y = z x x."""
    z = wMc[:3, 2]
    x = np.cross(z, (0.0, 0.0, 1.0))
    n = np.linalg.norm(x)
    if n < 1e-6:
        return wMc
    x = x / n
    out = wMc.copy()
    out[:3, 0], out[:3, 1] = x, np.cross(z, x)
    return out


def test_level_pose_is_level_rot_on_a_pose_bit_for_bit():
    rng = np.random.default_rng(5)
    for k in range(2000):
        M = np.eye(4)
        M[:3, :3] = exp_so3(rng.normal(size=3))
        M[:3, 3] = rng.normal(size=3)
        if k % 10 == 0:  # a vertical optical axis: the pose itself
            M[:3, :3] = look_at_pose((0, 0, 5.0), (0, 0, 0))[0][:3, :3]
        out = V.level_pose(M)
        assert out.tobytes() == _level_numpy(M).tobytes()
        R = V.level_rot(V.pose_parts(M)[0])
        if R is None:
            assert out is M
        else:
            assert out.tobytes() == V.to_pose(R, V.pose_parts(M)[1]).tobytes()


def test_exp_twist_level_is_exp_twist_then_level_rot_bit_for_bit():
    """The shots' step (director.shots.shot) moves and re-levels the camera in one call:
    the same floats as the full product re-levelled, a vertical optical axis included
    (where the product is kept as it is)."""
    rng = np.random.default_rng(3)
    poses = [exp_se3(rng.normal(size=6), 1.0) for _ in range(300)]
    poses += [np.eye(4), look_at_pose([0, 0, 2], [0, 0.0, 0], up=[0, 1, 0])[0]]
    vertical = 0
    for P in poses:
        R, t = V.pose_parts(P)
        for k in (1e-6, 1e-2, 1.0):
            tw = (rng.normal(size=6) * k).tolist()
            Rn, tn = V.exp_twist(R, t, tw, 0.04)
            want = (V.level_rot(Rn) or Rn, tn)
            vertical += V.level_rot(Rn) is None
            assert V.exp_twist_level(R, t, tw, 0.04) == want
    assert vertical >= 2  # the fallback was exercised


def test_look_pose_is_to_pose_of_look_rot_bit_for_bit():
    rng = np.random.default_rng(RNG_SEED + 7)
    for k in range(3000):
        eye, target = (rng.normal(size=3) * 3).tolist(), (rng.normal(size=3) * 3).tolist()
        if k % 50 == 0:  # vertical views and an eye on its target: None, as look_rot
            target = [eye[0], eye[1], eye[2] + (1.0 if k % 100 else 0.0)]
        R = V.look_rot(eye, target)
        out = V.look_pose(eye, target)
        if R is None:
            assert out is None
        else:
            assert out.tobytes() == V.to_pose(R, eye).tobytes()
            wMc, ok = look_at_pose(eye, target)
            assert ok and out.tobytes() == wMc.tobytes()


def test_exp_so3_apply_is_exp_so3_times_the_vector_bit_for_bit():
    from servo.se3 import exp_so3_apply

    rng = np.random.default_rng(RNG_SEED + 8)
    for k in range(3000):
        w = (rng.normal(size=3) * (1e-6, 1e-3, 0.05, 1.0, 3.0)[k % 5]).tolist()
        if k % 300 == 0:
            w = [0.0, -0.0, 0.0]
        v = rng.normal(size=(4, 4))[:3, 2]  # a pose's column: a strided view
        want = (exp_so3(np.array(w)) @ v).tolist()
        assert np.array(exp_so3_apply(*w, v)).tobytes() == np.array(want).tobytes()
