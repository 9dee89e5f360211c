"""The float forms the actors' and the recording's hot paths use in place of numpy calls
give numpy's results bit for bit (signed zeros included): ``HumanoidAgent.step``,
``Eyelids.step``, ``Engine._record`` (issue 12 §2: the museum at 50x real time)."""

from __future__ import annotations

import itertools
import math

import numpy as np

from director.world import H2W_R

VALUES = [0.0, -0.0, 1.5, -2.5, 1e-300, -3.7e10, 0.1]


def _bits(x) -> bytes:
    return np.asarray(x, dtype=np.float64).tobytes()


def test_h2w_products_as_floats():
    for w in itertools.product(VALUES, repeat=3):
        x, y, z = w
        assert _bits(H2W_R @ np.array(w)) == _bits((x + 0.0, 0.0 - z, y + 0.0))
        assert _bits(H2W_R.T @ np.array(w)) == _bits((x + 0.0, z + 0.0, 0.0 - y))


def test_norms_and_dots_as_floats():
    rng = np.random.default_rng(12)
    for _ in range(20000):
        a = rng.standard_normal(2) * 10.0 ** rng.uniform(-6, 6)
        b = rng.standard_normal(2)
        x, y = a.tolist()
        u, v = b.tolist()
        assert float(np.linalg.norm(a)) == math.sqrt(x * x + y * y)
        assert float(a @ b) == x * u + y * v


def test_scalar_clip_as_min_max():
    xs = [0.0, -0.0, 1.0, -1.0, 0.5, math.inf, -math.inf, 2.0]
    for x, lo, hi in itertools.product(xs + [math.nan], xs, xs):
        assert _bits(np.clip(x, lo, hi)) == _bits(min(max(x, lo), hi))


def test_list_equality_is_array_equal():
    """``_gaze_step``'s idle test compares lists where it compared arrays."""
    a = np.array([0.0, 1.0, -2.0])
    for b in (a.copy(), np.array([-0.0, 1.0, -2.0]), np.array([math.nan, 1.0, -2.0]),
              np.array([0.0, 1.0, -2.5])):
        assert (a.tolist() == b.tolist()) == np.array_equal(a, b)
    n = np.array([math.nan])
    assert (n.tolist() == n.tolist()) == np.array_equal(n, n)


def test_h2w_rotation_product_as_floats():
    """``HumanoidAgent.eyes_pose``: H2W_R times the rotation block of a 4x4 pose."""
    rng = np.random.default_rng(3)
    for k in range(4000):
        M = np.eye(4)
        M[:3, :3] = (rng.choice(VALUES, size=(3, 3)) if k % 2 else rng.standard_normal((3, 3)))
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = M[:3, :3].tolist()
        assert _bits(H2W_R @ M[:3, :3]) == _bits(((r00 + 0.0, r01 + 0.0, r02 + 0.0),
                                                  (0.0 - r20, 0.0 - r21, 0.0 - r22),
                                                  (r10 + 0.0, r11 + 0.0, r12 + 0.0)))


def test_dot3_and_norm3_as_floats():
    """``HumanoidAgent._head_virtual_f``: slerp's cosine and a 3-vector's norm."""
    rng = np.random.default_rng(4)
    for _ in range(20000):
        a = rng.standard_normal(3) * 10.0 ** rng.uniform(-4, 4)
        b = rng.standard_normal(3)
        x, y, z = a.tolist()
        u, v, w = b.tolist()
        assert float(a @ b) == x * u + y * v + z * w
        assert float(np.linalg.norm(a)) == math.sqrt(x * x + y * y + z * z)


def test_eyes_centre_does_not_move_with_the_eye_joints():
    """HumanoidAgent.head reads the eyes' centre from the head pose (the eyes at 0): the
    same bits as the eyes' own pose at any eye angles, at every body scale."""
    from servo.humanoid.model import load_humanoid

    rng = np.random.default_rng(5)
    for scale in (1.0, 0.93, 1.1):
        h = load_humanoid(scale=scale)
        iy, ip = h.q_index("eye_yaw"), h.q_index("eye_pitch")
        for _ in range(20000):
            q = h.q_neutral + rng.normal(0.0, 0.5, h.model.nq) * (rng.random() < 0.5)
            q[h.q_index("root_x")], q[h.q_index("root_z")] = rng.normal(0.0, 5.0, 2)
            qh = q.copy()
            qh[iy] = qh[ip] = 0.0
            assert _bits(h.eyes_pose(q)[:3, 3]) == _bits(h.eyes_pose(qh)[:3, 3])


def test_agent_head_is_its_eyes_pose_origin():
    """HumanoidAgent.head (from the head pose) and eyes_pose (the full forward
    kinematics) give the same bits, on the configurations of a walk and a gaze."""
    from director.humanoid_agent import HumanoidAgent, actor_humanoid

    class Spec:
        height = 1.70

    a = HumanoidAgent("a", actor_humanoid(Spec()), (0.5, -1.0), 30.0, np.random.default_rng(1))
    a.set_gaze(lambda t: np.array([2.0, 1.0 + 0.3 * t, 1.2]), 1e-3, None)
    a.set_walk(lambda t: np.array([3.0, 2.0, 0.0]), 0.25, False, None)
    for k in range(120):
        a.step(k * 0.04, 0.04)
        head = a.head()  # first, at a new q: from the head pose
        x, y, z = a.h.eyes_pose(a.q)[:3, 3].tolist()  # the full forward kinematics
        assert _bits(head) == _bits((x, 0.0 - z, y + a.ground))
        assert _bits(head) == _bits(a.eyes_pose()[:3, 3])
