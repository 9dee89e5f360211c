"""Distance keeping: h_s = ½ (z − z_d)² (thesis eq 2.14).

z is the depth (camera-frame z, metres) of a target point, z_d the desired depth.
The target point moves with the camera twist as ṗ = −v − ω × p (p in the camera
frame), so ż = −v_z − ω_x y + ω_y x and

    e2 = ∂h_s/∂r = (z − z_d) · (0, 0, −1, −y, x, 0)

(the thesis keeps only the v_z term; the rotation terms vanish when the target is on
the optical axis, which the primary task usually ensures). A controller applying
T = −λ e2 moves forward when the target is too far (z > z_d).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from servo.secondary import Trajectory, to_camera


class DistanceTask:
    """Keep a target point at depth ``z_desired`` (m) — thesis eq 2.14.

    ``target``: a world point, a callable t → point, or a :class:`Trajectory`.
    ``z_desired``: a number or a callable ``(cMw, t) -> float`` (the corridor policy of
    :mod:`servo.secondary.occlusion` lowers it while an occlusion is predicted).
    """

    def __init__(self, target, z_desired: float | Callable[[np.ndarray, float], float],
                 name: str = "distance") -> None:
        self.target = Trajectory.of(target)
        if not callable(z_desired) and not (np.isfinite(z_desired) and z_desired > 0):
            raise ValueError(f"desired distance must be a positive number of metres, "
                             f"got {z_desired!r}")
        self._zd = z_desired
        self.name = name

    def z_desired(self, cMw, t) -> float:
        return float(self._zd(cMw, t)) if callable(self._zd) else float(self._zd)

    def depth(self, cMw, t) -> float:
        """Camera-frame depth z of the target (m)."""
        return float(to_camera(cMw, self.target.position(t))[2])

    def cost(self, cMw, t) -> float:
        """h_s = ½ (z − z_d)² (eq 2.14)."""
        return 0.5 * (self.depth(cMw, t) - self.z_desired(cMw, t)) ** 2

    def gradient(self, cMw, t) -> np.ndarray:
        """e2 = (z − z_d)(0, 0, −1, −y, x, 0), camera frame (z_d locally constant)."""
        x, y, z = to_camera(cMw, self.target.position(t))
        return (z - self.z_desired(cMw, t)) * np.array([0.0, 0.0, -1.0, -y, x, 0.0])

    def time_derivative(self, cMw, t) -> np.ndarray:
        """∂e2/∂t from the target's own velocity (camera fixed)."""
        x, y, z = to_camera(cMw, self.target.position(t))
        xd, yd, zd = cMw[:3, :3] @ self.target.velocity(t)
        err = z - self.z_desired(cMw, t)
        return zd * np.array([0.0, 0.0, -1.0, -y, x, 0.0]) + err * np.array(
            [0.0, 0.0, 0.0, -yd, xd, 0.0]
        )
