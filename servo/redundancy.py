"""Redundancy: secondary tasks in the primary task's null space, cascaded by priority (§2.3).

The thesis's law (eq 2.13) for one secondary cost h with gradient e2 = ∂h/∂r:

    T = −λ (W⁺ e1 + P e2) − P ∂e2/∂t,      P = I − W⁺ W.

With several secondary tasks the thesis sums them (compatibility not guaranteed).
Here they are **cascaded by priority** (Siciliano–Slotine / Baerlocher 98 for
gradient tasks): task i uses the projector ``P_{i−1}`` onto the null space of the
primary task and of tasks 1…i−1, then takes one direction away from the tasks
below it,

    P_i = P_{i−1} − (P_{i−1} g_i)(P_{i−1} g_i)ᵀ / (g_iᵀ P_{i−1} g_i),

so that to first order ``W P_i = 0`` and ``g_jᵀ P_i = 0`` for every j ≤ i: a task
never disturbs the primary task nor a task of higher priority.  The cascade step and
its threshold are :func:`servo.linalg.cascade_step` (shared with the gaze servo).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .linalg import cascade_step

__all__ = ["SecondaryTask", "Weighted", "as_weighted", "secondary_twist"]


@runtime_checkable
class SecondaryTask(Protocol):
    """A cost h_s whose gradient is descended in the primary task's null space (§2.3).

    ``cMw`` is the world frame in the camera frame; ``gradient`` is e2 = ∂h_s/∂r (6,)
    in the camera frame, twist order (v, ω); ``time_derivative`` is ∂e2/∂t at a fixed
    camera pose (zeros when the scene is static).
    """

    name: str

    def cost(self, cMw: np.ndarray, t: float) -> float: ...

    def gradient(self, cMw: np.ndarray, t: float) -> np.ndarray: ...

    def time_derivative(self, cMw: np.ndarray, t: float) -> np.ndarray: ...


@dataclass
class Weighted:
    """A secondary task with its weight: e2 = weight · ∂h/∂r."""

    task: SecondaryTask
    weight: float = 1.0


def as_weighted(s) -> Weighted:
    """``Weighted``, ``(task, weight)`` or a bare task (weight 1)."""
    if isinstance(s, Weighted):
        return s
    if isinstance(s, tuple) and len(s) == 2:
        return Weighted(s[0], float(s[1]))
    if all(hasattr(s, m) for m in ("gradient", "time_derivative")):
        return Weighted(s, 1.0)
    raise ValueError(f"not a secondary task: {s!r}")


def _finite6(a) -> np.ndarray:
    v = np.asarray(a, dtype=float).reshape(6)
    return np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0)


def secondary_twist(
    P0: np.ndarray,
    tasks: Sequence[Weighted],
    cMw: np.ndarray,
    t: float,
    lam: float,
    cascade: bool = True,
) -> tuple[np.ndarray, dict]:
    """Σ_i (−λ P_i e2_i − P_i ∂e2_i/∂t) with the cascade above (or P_i = P0 when
    ``cascade`` is False, the thesis's sum).  Returns the twist and each task's part."""
    total = np.zeros(6)
    parts = {}
    P = P0
    for item in tasks:
        g = item.weight * _finite6(item.task.gradient(cMw, t))
        gd = item.weight * _finite6(item.task.time_derivative(cMw, t))
        Pi = P if cascade else P0
        Pg = Pi @ g
        c = -lam * Pg - Pi @ gd
        parts[getattr(item.task, "name", type(item.task).__name__)] = c
        total = total + c
        if cascade:
            P = cascade_step(P, g, Pg)
    return total, parts
