"""Gains λ of the control law (thesis §2.2.3; ViSP ``vpAdaptiveGain``).

A gain is a callable ``λ(x)`` of ``x = ‖W⁺ e‖∞`` (1/s).  :class:`ConstantGain`
gives the exponential decrease ``ė = −λ e``; :class:`AdaptiveGain` is large near
convergence (fast final approach) and small for large errors (no violent start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["ConstantGain", "AdaptiveGain", "as_gain"]


@dataclass(frozen=True)
class ConstantGain:
    """λ(x) = λ (1/s): exponential decrease of the error, ė = −λ e."""

    lam: float = 0.5

    def __post_init__(self):
        if not (math.isfinite(self.lam) and self.lam >= 0):
            raise ValueError(f"gain must be a finite number >= 0, got {self.lam!r}")

    def __call__(self, x: float) -> float:
        return self.lam


@dataclass(frozen=True)
class AdaptiveGain:
    """λ(x) = (λ0 − λ∞) exp(−λ'0 x / (λ0 − λ∞)) + λ∞ (ViSP ``vpAdaptiveGain``).

    λ0 is the gain at x = 0 (near convergence), λ∞ the gain for large errors and
    λ'0 the slope at 0 (λ'(0) = −λ'0); x is ``‖W⁺ e‖∞``.
    """

    lam0: float = 4.0
    lam_inf: float = 0.4
    slope0: float = 30.0

    def __post_init__(self):
        for name in ("lam0", "lam_inf", "slope0"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"AdaptiveGain.{name} must be a finite number >= 0, got {v!r}")
        if self.lam0 < self.lam_inf:
            # λ0 − λ∞ < 0 turns exp(−λ'0 x/(λ0 − λ∞)) into a growing exponential: a
            # negative, then overflowing gain
            raise ValueError(
                f"AdaptiveGain needs lam0 >= lam_inf (the gain at convergence is the "
                f"largest), got lam0={self.lam0!r} < lam_inf={self.lam_inf!r}"
            )

    def __call__(self, x: float) -> float:
        a = self.lam0 - self.lam_inf
        if abs(a) < 1e-12:
            return self.lam_inf
        return a * math.exp(-self.slope0 * x / a) + self.lam_inf


def as_gain(g):
    """A gain from a number (constant) or any callable λ(x)."""
    if callable(g):
        return g
    try:
        return ConstantGain(float(g))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"gain must be a number or a callable λ(x), got {g!r}") from exc
