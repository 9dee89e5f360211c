"""director.vec3 (the shots' float arithmetic) against servo.se3, its reference."""

from __future__ import annotations

import numpy as np

from director import vec3 as V
from servo.se3 import exp_se3, exp_so3, log_so3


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
