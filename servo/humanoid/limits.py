"""Joint limits of a gaze chain — the two methods of the thesis (§3.3).

Both act on the chain's joint velocities ``q̇`` (n,), given the chain's limits
``lower``/``upper`` (rad or m).  Conventions: ``Δq = upper − lower``; the *critical
zone* of axis i is outside the activation thresholds ``[q̄_min, q̄_max]``
(thesis eq 3.9, ρ = 0.1 by default); an axis is *in difficulty* when it is in its
critical zone and the commanded velocity pushes it further toward the limit.

* :class:`GradientLimits` (Marchand 96, thesis eq 3.9–3.12): a secondary task
  ``e2 = ∂h/∂q`` of the cost ``h = β Σ s_i² / Δq_i``; the gaze servo projects it into
  the null space of the visual task (``q̇ = −λ (W⁺e1 + P e2)``, eq 3.6–3.7).  β must
  be tuned (thesis Fig 3.9: 0.1 too weak, 1 weak, 10 good).
* :class:`PerAxisLimits` (Chaumette & Marchand 2000, thesis eq 3.13–3.15): cut the
  velocity of the p axes in difficulty exactly, using the redundancy ``E`` (a basis of
  Ker W, n × n_r): ``q̇ ← q̇ + E b`` with ``F b = S``, ``F = E[K, :]`` (p × n_r),
  ``S = −q̇[K]``, ``b = F⁺ S``.  ``p > n_r`` (or F rank-deficient so the cut fails):
  the task is impossible.  No tuning; the velocities are not C² (sharp cut).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from servo.linalg import pinv

__all__ = ["GradientLimits", "PerAxisLimits", "LimitResult", "thresholds", "violation"]


#: rank thresholds of the cut's two equivalent forms, one decision: ``P[K, K]⁺`` with
#: 1e-10 (P[K, K] = F Fᵀ is a Gram matrix, P = E Eᵀ with E orthonormal) and ``F⁺`` with
#: √1e-10 = 1e-5 (σ(P[K, K]) = σ(F)²).  F = E[K, :] has rows of an orthonormal basis
#: (σ ≤ 1): a direction of F under 1e-5 σ_max is one the redundancy barely has, whose
#: exact cut would be a motion ≥ 1e5× the velocity it cuts.  (The minimum-norm
#: least-squares solve this replaces, ``np.linalg.lstsq`` with ``rcond=None``, dropped
#: only σ ≤ eps·max(p, n_r)·σ_max.)
_PKK_RCOND = 1e-10
_F_RCOND = math.sqrt(_PKK_RCOND)

_EMPTY = np.zeros(0, dtype=int)
_EMPTY.setflags(write=False)


def _check_rho(rho: float) -> float:
    rho = float(rho)
    if not (0.0 < rho < 0.5):
        raise ValueError(f"rho must be in (0, 1/2) (thesis eq 3.9), got {rho}")
    return rho


def thresholds(lower, upper, rho: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Activation thresholds ``q̄_min = q_min + ρΔq``, ``q̄_max = q_max − ρΔq`` (thesis eq 3.9)."""
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    d = hi - lo
    if np.any(d <= 0):
        raise ValueError("every joint needs lower < upper")
    return lo + rho * d, hi - rho * d


def violation(q, lower, upper) -> np.ndarray:
    """How far each joint is outside its limits (0 inside), same unit as q."""
    q = np.asarray(q, dtype=float)
    return np.maximum(0.0, np.maximum(np.asarray(lower) - q, q - np.asarray(upper)))


def _prepared(method, lower, upper):
    """Thresholds of eq 3.9 and Δq, cached per (lower, upper) arrays (fixed per chain)."""
    key = (id(lower), id(upper))
    hit = method._cache.get(key)
    if hit is not None and hit[0] is lower and hit[1] is upper:
        return hit[2]
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    qmin, qmax = thresholds(lo, hi, method.rho)
    val = (qmin, qmax, hi - lo, qmin.tolist(), qmax.tolist())
    if len(method._cache) > 64:
        method._cache.clear()
    method._cache[key] = (lower, upper, val)
    return val


@dataclass
class LimitResult:
    """What a limit method did to q̇ on one tick."""

    qdot: np.ndarray
    in_difficulty: np.ndarray  # indices (into the chain) of the axes cut
    impossible: bool = False
    reason: str = ""


class GradientLimits:
    """Joint-limit avoidance as a secondary task (Marchand 96; thesis eq 3.9–3.12).

    ``s_i = q_i − q̄_max,i`` above the upper threshold, ``q_i − q̄_min,i`` below the
    lower one, 0 between (eq 3.11); cost ``h = β Σ s_i² / Δq_i`` (eq 3.10); the
    secondary task is its gradient ``e2_i = 2 β s_i / Δq_i`` (eq 3.12).

    The thesis's stop rule (§3.3.3: "once every axis able to do the task has entered its
    limit zone the method is no longer valid, and the motion must be stopped") is
    :meth:`stop_rule`: the axes in their critical zone still pushed toward their limit
    after the gradient term, which the redundancy cannot stop (``p > n_r`` or the
    null space cannot cut them, the test of eq 3.14–3.15) — the gradient can then only
    lose against the visual task, so the task is impossible *before* an axis crosses.
    ``stop_rule=False`` gives the bare secondary task (axes may cross their limits).
    """

    kind = "gradient"

    def __init__(self, rho: float = 0.1, beta: float = 10.0, stop_rule: bool = True) -> None:
        self.rho = _check_rho(rho)
        self._cache: dict = {}
        self.beta = float(beta)
        if not (self.beta >= 0.0 and np.isfinite(self.beta)):
            raise ValueError(f"beta must be a finite number ≥ 0, got {beta}")
        self.use_stop_rule = bool(stop_rule)
        self._cut = PerAxisLimits(rho=self.rho)

    def _s(self, q, lower, upper):
        qmin, qmax, d, _, _ = _prepared(self, lower, upper)
        q = np.asarray(q, dtype=float)
        s = np.minimum(q - qmin, 0.0) + np.maximum(q - qmax, 0.0)
        return s, d

    def cost(self, q, lower, upper) -> float:
        """h_s = β Σ s_i² / Δq_i (thesis eq 3.10)."""
        s, d = self._s(q, lower, upper)
        return float(self.beta * np.sum(s * s / d))

    def gradient(self, q, lower, upper) -> np.ndarray:
        """e2 = ∂h_s/∂q = 2 β s / Δq (thesis eq 3.12)."""
        s, d = self._s(q, lower, upper)
        return 2.0 * self.beta * s / d

    def stop_rule(self, q, qdot, lower, upper, *, null_projector, n_r: int) -> LimitResult:
        """The thesis's stop rule for this method (§3.3.3): ``impossible`` when the axes
        in their critical zone that ``qdot`` (gradient term included) still drives toward
        their limit cannot be stopped by the redundancy — ``p > n_r``, or ``F b = S`` has
        no solution (eq 3.14–3.15's test, ``null_projector`` as in
        :meth:`PerAxisLimits.apply`).  ``qdot`` is returned unchanged: the gradient method
        does not cut axes, it only stops when it has lost."""
        qdot = np.asarray(qdot, dtype=float)
        if not self.use_stop_rule or not self._cut.any_in_zone(q, lower, upper):
            return LimitResult(qdot, _EMPTY)
        res = self._cut.apply(q, qdot, None, lower, upper, null_projector=null_projector, n_r=n_r)
        if res.impossible:
            return LimitResult(qdot, res.in_difficulty, True, res.reason)
        return LimitResult(qdot, _EMPTY)


class PerAxisLimits:
    """Per-axis gains cutting the axes in difficulty (thesis eq 3.13–3.15).

    :meth:`apply` takes the velocity the servo would command and the kernel basis E of
    the task matrix W and returns the velocity with every axis in difficulty cut to 0,
    obtained only through null-space motion (the visual task is unaffected).
    """

    kind = "per_axis"

    def __init__(self, rho: float = 0.1, tol: float = 1e-9) -> None:
        self.rho = _check_rho(rho)
        self._cache: dict = {}
        self.tol = float(tol)

    def any_in_zone(self, q, lower, upper) -> bool:
        """Whether any axis is in its critical zone (outside [q̄_min, q̄_max], eq 3.9)."""
        _, _, _, lo, hi = _prepared(self, lower, upper)
        return any(v >= b or v <= a for v, a, b in zip(np.asarray(q).tolist(), lo, hi))

    def difficulty(self, q, qdot, lower, upper) -> np.ndarray:
        """Indices of the axes in their critical zone moving toward their limit."""
        return np.flatnonzero(self._difficult(q, qdot, lower, upper))

    def _difficult(self, q, qdot, lower, upper) -> np.ndarray:
        qmin, qmax, _, _, _ = _prepared(self, lower, upper)
        q = np.asarray(q, dtype=float)
        return ((q >= qmax) & (qdot > self.tol)) | ((q <= qmin) & (qdot < -self.tol))

    def apply(
        self,
        q,
        qdot,
        E,
        lower,
        upper,
        *,
        null_projector: np.ndarray | Callable[[list[int]], np.ndarray] | None = None,
        n_r: int | None = None,
    ) -> LimitResult:
        """q̇ + E b with ``F b = S`` solved ``b = F⁺S`` (eq 3.14–3.15); p > n_r → impossible.

        ``E`` is a basis of Ker W (n × n_r).  Equivalently pass ``E=None`` with the null
        projector ``P = E Eᵀ`` and ``n_r``: then ``E b = P[:, K] P[K, K]⁺ S`` (same
        motion, since ``F⁺ = E[K]ᵀ (E[K] E[K]ᵀ)⁺``), no basis needed.  ``null_projector``
        may also be a function ``K ↦ P[:, K]`` (only those columns are then built).
        Cutting some axes can make others go toward their limits, so the set K of axes
        in difficulty grows until stable (at most n rounds).
        """
        qdot0 = np.asarray(qdot, dtype=float)
        q = np.asarray(q, dtype=float)
        if E is not None:
            E = np.asarray(E, dtype=float)
            n_r = E.shape[1] if E.ndim == 2 else 0
        elif null_projector is None or n_r is None:
            raise ValueError("give the kernel basis E, or null_projector and n_r")
        _, _, _, lo_l, hi_l = _prepared(self, lower, upper)
        # the few axes in their critical zone, as +1 (upper side) / −1 (lower side);
        # scalar tests on Python floats (a handful of axes: cheaper than array passes)
        side = {}
        for k, (v, a, b) in enumerate(zip(q.tolist(), lo_l, hi_l)):
            if v >= b:
                side[k] = 1.0
            elif v <= a:
                side[k] = -1.0
        if not side:
            return LimitResult(qdot0, _EMPTY)
        zone = list(side)
        tol = self.tol
        v0 = qdot0.tolist()

        def troubled(v) -> list[int]:
            return [k for k in zone if side[k] * v[k] > tol]

        K = troubled(v0)
        if not K:
            return LimitResult(qdot0, _EMPTY)
        scale = max(1.0, max(abs(v0[k]) for k in zone))
        out = qdot0
        for _ in range(len(zone)):
            if len(K) > n_r:
                return LimitResult(
                    np.zeros_like(qdot0),
                    np.array(K),
                    True,
                    f"{len(K)} axes at their limits but only {n_r} redundant: task impossible",
                )
            if E is not None:
                motion = E @ (pinv(E[K, :], _F_RCOND)[0] @ -qdot0[K])  # E F⁺ S
            else:
                PK = null_projector(K) if callable(null_projector) else null_projector[:, K]
                if len(K) == 1:
                    k = K[0]
                    pkk = float(PK[k, 0])
                    motion = PK[:, 0] * (-v0[k] / pkk) if pkk > 1e-12 else None
                else:
                    PKK = PK[K, :]
                    motion = PK @ (pinv(PKK, _PKK_RCOND)[0] @ -qdot0[K])
            out = qdot0 + motion if motion is not None else qdot0.copy()
            ol = out.tolist()
            if max(abs(ol[k]) for k in K) > 1e-9 * scale:
                return LimitResult(
                    np.zeros_like(qdot0),
                    np.array(K),
                    True,
                    "the redundancy cannot stop the axes at their limits: task impossible",
                )
            for k in K:
                out[k] = 0.0
                ol[k] = 0.0
            more = [k for k in troubled(ol) if k not in K]
            if not more:
                return LimitResult(out, np.array(K))
            K = sorted(K + more)
        return LimitResult(out, np.array(K))  # pragma: no cover - the loop returns
