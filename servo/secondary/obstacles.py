"""Obstacle avoidance: h_s = β Σ_i 1 / (2 ‖C − O_i‖²) (thesis eq 2.17–2.19).

C is the camera centre and O_i the point of obstacle i closest to it (boxes and
spheres: :mod:`servo.scene`). In the camera frame C = 0 and o_i = ᶜO_i, so
h_s = β Σ 1 / (2 ‖o_i‖²). The closest point slides on the obstacle as the camera
moves, but since it minimises the distance its own motion does not change ‖C − O_i‖
to first order (envelope theorem, convex obstacles), hence

    e2 = ∂h_s/∂r = β Σ_i (o_i / ‖o_i‖⁴, 0, 0, 0)

(translation only: rotating the camera about its centre changes no distance). The
law's −λ e2 pushes the camera away from each obstacle, harder as it gets closer.

``influence``: obstacles farther than this (m) are ignored (the thesis sums over the
obstacles "near" the camera); ``min_distance`` clamps ‖o_i‖ so that a camera inside an
obstacle gets a large finite push instead of a NaN.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from servo.scene import SceneQuery
from servo.secondary import camera_position, to_camera


class ObstacleAvoidance:
    """Repulsion from the scene's obstacles — thesis eq 2.17–2.19."""

    def __init__(self, scene: SceneQuery, beta: float = 1.0, influence: float = np.inf,
                 min_distance: float = 1e-3, ignore: Iterable[str] = (),
                 name: str = "obstacles") -> None:
        if not (np.isfinite(beta) and beta > 0):
            raise ValueError(f"beta must be positive, got {beta!r}")
        if not influence > 0 or not min_distance > 0:
            raise ValueError("influence and min_distance must be positive")
        self.scene = scene
        self.beta = float(beta)
        self.influence = float(influence)
        self.min_distance = float(min_distance)
        self.ignore = tuple(ignore)
        self.name = name

    def closest(self, cMw) -> np.ndarray:
        """The O_i in the camera frame, (k, 3)."""
        c = camera_position(cMw)
        pts = [cp.point for cp in self.scene.closest_points(c, self.influence)
               if cp.name not in self.ignore]
        if not pts:
            return np.zeros((0, 3))
        return to_camera(cMw, np.array(pts))

    def cost(self, cMw, t) -> float:
        o = self.closest(cMw)
        if o.shape[0] == 0:
            return 0.0
        d2 = np.maximum(np.sum(o * o, axis=1), self.min_distance**2)
        return float(self.beta * np.sum(0.5 / d2))

    def gradient(self, cMw, t) -> np.ndarray:
        o = self.closest(cMw)
        g = np.zeros(6)
        if o.shape[0]:
            d2 = np.maximum(np.sum(o * o, axis=1), self.min_distance**2)
            g[:3] = self.beta * np.sum(o / (d2 * d2)[:, None], axis=0)
        return g

    def time_derivative(self, cMw, t) -> np.ndarray:
        """Zeros: obstacles are treated as static between ticks."""
        return np.zeros(6)
