"""Path following: h_s = ½ α ‖C(t)‖² (thesis §2.4, eq 2.16).

C(t) is a point moving along a curve (typically a :class:`servo.spline.SplineTravel`
along a TCB spline, Annex C), expressed in the camera frame: h_s is the squared
distance from the camera centre to the moving point. Since c = ᶜC moves as
ċ = −v − ω × c under the camera twist and c · (ω × c) = 0, the gradient has a
translation part only:

    e2 = ∂h_s/∂r = α (−c, 0, 0, 0)          ∂e2/∂t = −α (ᶜR_w Ċ_w(t), 0, 0, 0)

so T = −λ P e2 pulls the camera toward the point and the feed-forward term of the law
(−P ∂e2/∂t) makes it keep up with the moving point.
"""

from __future__ import annotations

import numpy as np

from servo.secondary import Trajectory, to_camera


class PathFollowing:
    """Follow a point moving along a path — thesis eq 2.16.

    ``path``: anything with ``position(t)`` and ``velocity(t)`` (a
    :class:`servo.spline.SplineTravel`, a :class:`servo.secondary.Trajectory`), or a
    callable t → world point.
    """

    def __init__(self, path, alpha: float = 1.0, name: str = "path") -> None:
        if not (np.isfinite(alpha) and alpha > 0):
            raise ValueError(f"alpha must be positive, got {alpha!r}")
        if not (hasattr(path, "position") and hasattr(path, "velocity")):
            path = Trajectory.of(path)
        self.path = path
        self.alpha = float(alpha)
        self.name = name

    def offset(self, cMw, t) -> np.ndarray:
        """c: the path point in the camera frame (m)."""
        return to_camera(cMw, self.path.position(t))

    def cost(self, cMw, t) -> float:
        c = self.offset(cMw, t)
        return 0.5 * self.alpha * float(c @ c)

    def gradient(self, cMw, t) -> np.ndarray:
        return np.concatenate([-self.alpha * self.offset(cMw, t), np.zeros(3)])

    def time_derivative(self, cMw, t) -> np.ndarray:
        cdot = cMw[:3, :3] @ np.asarray(self.path.velocity(t), dtype=float)
        return np.concatenate([-self.alpha * cdot, np.zeros(3)])
