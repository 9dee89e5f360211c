"""Secondary tasks: costs h_s whose gradient e2 = ∂h_s/∂r is projected into the null
space of the primary task (thesis §2.3, eq 2.12–2.13).

Every task is a small class following :class:`SecondaryTask`:

* ``cost(cMw, t) -> float``: h_s for the camera pose ``cMw`` (the world frame in the
  camera frame, see :mod:`servo.se3`) at time t (s).
* ``gradient(cMw, t) -> (6,)``: e2 = ∂h_s/∂r in the camera frame, twist order (v, ω).
  Convention (checked by finite differences in the tests): for a camera twist T held
  during dt, ``cMw ← exp_se3(−T, dt) · cMw`` and ``dh_s/dt = e2 · T`` (camera-induced
  part). A controller that applies T = −λ P e2 therefore makes h_s decrease.
* ``time_derivative(cMw, t) -> (6,)``: ∂e2/∂t at a fixed camera pose (motion of the
  scene or of the reference); zeros when static.

One file per task: :mod:`distance` (eq 2.14), :mod:`path` (eq 2.16),
:mod:`obstacles` (eq 2.17–2.19), :mod:`occlusion` (§2.5.2, eq 2.20–2.23),
:mod:`lighting` (eq 2.24–2.29). :class:`WeightedSum` fuses several of them into one
(thesis §2.5.3.4); cascading by priority is the controller's job (``servo.law``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from servo.se3 import exp_se3, inv, transform_points

__all__ = [
    "SecondaryTask",
    "Trajectory",
    "WeightedSum",
    "camera_position",
    "to_camera",
    "numeric_gradient",
    "moved",
]


@runtime_checkable
class SecondaryTask(Protocol):
    name: str

    def cost(self, cMw: np.ndarray, t: float) -> float: ...

    def gradient(self, cMw: np.ndarray, t: float) -> np.ndarray: ...

    def time_derivative(self, cMw: np.ndarray, t: float) -> np.ndarray: ...


def camera_position(cMw: np.ndarray) -> np.ndarray:
    """World coordinates of the camera centre: −Rᵀ t of ``cMw``."""
    return inv(cMw)[:3, 3]


#: camera-frame coordinates of world point(s) ``p_w`` ((3,) or (n, 3)): ``to_camera(cMw,
#: p_w)`` is :func:`servo.se3.transform_points` (the one point transform) under the
#: secondary tasks' name
to_camera = transform_points


def moved(cMw: np.ndarray, twist, dt: float = 1.0) -> np.ndarray:
    """Pose after the camera applied ``twist`` during ``dt``: exp_se3(−T, dt) · cMw."""
    return exp_se3(-np.asarray(twist, dtype=float), dt) @ cMw


def numeric_gradient(cost: Callable[[np.ndarray], float], cMw: np.ndarray,
                     eps: float = 1e-6) -> np.ndarray:
    """Central finite difference of ``cost`` along the six camera twist directions.

    Returns g with g_k = (h(moved(cMw, +eps e_k)) − h(moved(cMw, −eps e_k))) / 2 eps,
    i.e. ∂h/∂r in the convention of this package.
    """
    g = np.zeros(6)
    for k in range(6):
        e = np.zeros(6)
        e[k] = eps
        g[k] = (cost(moved(cMw, e)) - cost(moved(cMw, -e))) / (2 * eps)
    return g


class Trajectory:
    """A world point that may move: constant, or position(t) with optional velocity(t).

    ``Trajectory(p)`` is fixed; ``Trajectory(f)`` with ``f(t) -> (3,)`` moves; its velocity
    is ``velocity(t)`` if given, else a central difference of f (step 1e-4 s).
    """

    def __init__(self, position, velocity: Callable[[float], np.ndarray] | None = None) -> None:
        if callable(position):
            self._f = position
            self._fixed = None
        else:
            p = np.asarray(position, dtype=float)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise ValueError(f"a target position must be a finite 3-vector, got {position!r}")
            self._fixed = p
            self._f = None
        self._v = velocity

    @classmethod
    def of(cls, x):
        """``x`` itself when it already has ``position(t)`` and ``velocity(t)``, else wrapped."""
        if hasattr(x, "position") and hasattr(x, "velocity"):
            return x
        return cls(x)

    def position(self, t: float) -> np.ndarray:
        if self._fixed is not None:
            return self._fixed
        return np.asarray(self._f(t), dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        if self._fixed is not None:
            return np.zeros(3)
        if self._v is not None:
            return np.asarray(self._v(t), dtype=float)
        h = 1e-4
        return (np.asarray(self._f(t + h)) - np.asarray(self._f(t - h))) / (2 * h)


class WeightedSum:
    """Fusion of several secondary tasks into one: h = Σ w_k h_k (thesis §2.5.3.4).

    Weights may be numbers or callables ``w(cMw, t)`` (e.g. a risk-dependent gain); a
    callable weight is treated as locally constant in the gradient (as the thesis does
    with its risk-driven α).
    """

    def __init__(self, tasks: Sequence[SecondaryTask], weights: Sequence | None = None,
                 name: str = "fusion") -> None:
        self.tasks = list(tasks)
        self.weights = list(weights) if weights is not None else [1.0] * len(self.tasks)
        if len(self.weights) != len(self.tasks):
            raise ValueError("WeightedSum needs one weight per task")
        self.name = name

    def _w(self, k: int, cMw, t) -> float:
        w = self.weights[k]
        return float(w(cMw, t)) if callable(w) else float(w)

    def cost(self, cMw, t):
        return float(sum(self._w(k, cMw, t) * s.cost(cMw, t) for k, s in enumerate(self.tasks)))

    def gradient(self, cMw, t):
        return sum((self._w(k, cMw, t) * s.gradient(cMw, t) for k, s in enumerate(self.tasks)),
                   np.zeros(6))

    def time_derivative(self, cMw, t):
        return sum((self._w(k, cMw, t) * s.time_derivative(cMw, t)
                    for k, s in enumerate(self.tasks)), np.zeros(6))
