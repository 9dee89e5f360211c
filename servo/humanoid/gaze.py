"""Gaze servo: image-space tasks on a humanoid's chain (thesis §3.2, eq 3.4–3.8).

The eyes are a camera carried by the chain.  With ``J(q)`` the eyes-frame Jacobian
(LOCAL, twist (v, ω), :mod:`servo.humanoid.model`) and ``L`` the interaction matrix
of the features (:mod:`servo.features`, camera frame x right, y down, z forward)::

    ṡ = H q̇ + ∂s/∂t,   H = L · J(q)                     (eq 3.4–3.5)
    e  = W⁺ e1 + P e2,  e1 = s − s*,  W = H,  P = I − W⁺W  (eq 3.6, 3.8 with C = I)
    q̇ = −λ e − α W⁺ ∂s/∂t                               (eq 3.7; tracking, §2.2.4.2)

Secondary joint-space terms (``e2`` over the chain's joints: joint-limit gradient, rest
posture, …) are **cascaded by priority**: term i is projected into the null space of the
visual task and of the terms above it (``P_i = P_{i−1} − p pᵀ/‖p‖²`` with
``p = P_{i−1} e2_{i−1}``: a gradient term is a one-dimensional task).  Joint limits:
:class:`~servo.humanoid.limits.GradientLimits` is the first secondary term;
:class:`~servo.humanoid.limits.PerAxisLimits` cuts the axes in difficulty last, through
the kernel of W (eq 3.13–3.15; the columns ``P[:, K]`` of the null projector stand for
``E F⁺``, so no basis is built).

The servo keeps no copy of the body: every :meth:`GazeServo.step` reads the full body's
configuration (the internal model is re-synchronised every tick, thesis Fig 3.3), so
other motions (walking, gestures) that move shared joints act as disturbances the
servo corrects.  Chains and tasks are switchable at run time.

Statuses (``servo.law.TaskStatus``): RUNNING; CONVERGED when ``‖e1‖ < precision``
(the servo keeps correcting: a tracking task stays converged); IMPOSSIBLE when the
target is behind the image plane (or the feature is degenerate), when every axis able
to serve the task is at its limit (the hard-limit guard: an axis about to cross lands on
its limit and the rest of its motion is redone in the null space; when that cannot be
done the task needs those axes — thesis §3.3.3's stop rule), when the per-axis method
has more axes in difficulty than redundant ones (p > n_r), or when a static task has
made no progress for ``stall_time``.  An IMPOSSIBLE step does not move.  Never NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from servo.features import MIN_DEPTH, Feature, Line, Point, Points, Sphere, Stack
from servo.humanoid.limits import GradientLimits, PerAxisLimits
from servo.humanoid.model import Chain, Humanoid, HumanoidError
from servo.law import TaskStatus

__all__ = [
    "GazeTask",
    "GazeServo",
    "JointTask",
    "look_at_point",
    "look_from_distance",
    "look_with_axis",
    "look_at_rectangle",
    "TaskStatus",
]

_NONE = np.zeros(0, dtype=int)
_NONE.setflags(write=False)
Target = np.ndarray | Sequence[float] | Callable[[float], np.ndarray]


def _target_fn(target: Target, what: str) -> tuple[Callable[[float], np.ndarray], bool]:
    """A time → 3-vector function and whether it moves."""
    if callable(target):
        return (lambda t: np.asarray(target(t), dtype=float)), True
    p = np.asarray(target, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{what} must be a finite 3-vector or a function of time, got {target!r}")
    return (lambda t: p), False


@dataclass
class GazeTask:
    """A visual task for the eyes: features at time t and their desired values s*."""

    name: str
    feature_at: Callable[[float], Feature]
    desired: np.ndarray
    precision: float = 1e-3
    moving: bool = False

    def __post_init__(self) -> None:
        self.desired = np.asarray(self.desired, dtype=float)
        if not (np.isfinite(self.precision) and self.precision > 0):
            raise ValueError(f"precision must be > 0, got {self.precision}")


def look_at_point(target: Target, precision: float = 1e-3) -> GazeTask:
    """Centre a 3D point in the eyes' image: s = (x, y), s* = (0, 0) (thesis eq 2.6)."""
    fn, moving = _target_fn(target, "target")
    if not moving:
        f = Point(fn(0.0))
        return GazeTask("look_at_point", lambda t: f, np.zeros(2), precision, False)
    return GazeTask("look_at_point", lambda t: Point(fn(t)), np.zeros(2), precision, True)


def look_from_distance(
    center: Target, radius: float, distance: float, precision: float = 1e-3
) -> GazeTask:
    """Look at a sphere, centred and seen as from ``distance`` metres (thesis §3.2: the
    monitor; ellipse feature of Annex B).  s* is the sphere's ellipse when it sits on the
    optical axis at that depth."""
    if not (radius > 0 and distance > radius):
        raise ValueError(f"need radius > 0 and distance > radius, got {radius}, {distance}")
    fn, moving = _target_fn(center, "center")
    desired = Sphere((0.0, 0.0, distance), radius).value(np.eye(4))
    if not moving:
        f = Sphere(fn(0.0), radius)
        return GazeTask("look_from_distance", lambda t: f, desired, precision, False)
    return GazeTask("look_from_distance", lambda t: Sphere(fn(t), radius), desired, precision, True)


def look_with_axis(target: Target, axis: Sequence[float], precision: float = 1e-3) -> GazeTask:
    """Centre a point and see the world ``axis`` through it as the image's vertical
    (up in the world = up in the image): a point + a line, rank 3 — "keep the head
    upright" (thesis §3.2).  s* = (0, 0, ρ=0, θ=0)."""
    a = np.asarray(axis, dtype=float)
    if a.shape != (3,) or not np.isfinite(a).all() or np.linalg.norm(a) < 1e-9:
        raise ValueError(f"axis must be a non-zero 3-vector, got {axis!r}")
    fn, moving = _target_fn(target, "target")
    # Desired: target on the optical axis, world axis along −y (image up).
    desired = np.concatenate(
        [np.zeros(2), Line((0.0, 0.0, 1.0), (0.0, -1.0, 0.0)).value(np.eye(4))]
    )
    return GazeTask(
        "look_with_axis",
        lambda t: Stack([Point(fn(t)), Line(fn(t), a)]),
        desired,
        precision,
        moving,
    )


def look_at_rectangle(corners, distance: float, precision: float = 1e-3) -> GazeTask:
    """Look at a painting: 4 corner points (8×6, rank 6; thesis §3.2).

    ``corners`` (4, 3) in world frame, ordered top-left, top-right, bottom-right,
    bottom-left *as the viewer sees them*.  s* is their image when the eyes face the
    rectangle's centre, upright, from ``distance`` metres.
    """
    c = np.asarray(corners, dtype=float)
    if c.shape != (4, 3) or not np.isfinite(c).all():
        raise ValueError(f"corners must be a (4, 3) array, got shape {c.shape}")
    if not distance > 0:
        raise ValueError(f"distance must be > 0, got {distance}")
    x = c[1] - c[0]
    y = c[3] - c[0]
    if np.linalg.norm(x) < 1e-9 or np.linalg.norm(y) < 1e-9:
        raise ValueError("rectangle corners must be distinct")
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    if np.linalg.norm(z) < 1e-9:
        raise ValueError("rectangle corners are collinear")
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    centre = c.mean(axis=0)
    wMc = np.eye(4)
    wMc[:3, :3] = np.column_stack([x, y, z])
    wMc[:3, 3] = centre - distance * z
    cMw = np.linalg.inv(wMc)
    feature = Points(c)
    return GazeTask("look_at_rectangle", lambda t: feature, feature.value(cMw), precision)


class JointTask(Protocol):
    """A secondary joint-space term: e2 (n,) over the chain's joints (thesis eq 3.6)."""

    name: str

    def gradient(self, q: np.ndarray, chain: Chain, t: float) -> np.ndarray: ...


@dataclass
class _LimitTerm:
    """GradientLimits seen as a joint-space secondary term."""

    limits: GradientLimits
    name: str = "joint_limits"

    def gradient(self, q, chain, t):
        return self.limits.gradient(q, chain.lower, chain.upper)


@dataclass(slots=True)
class StepInfo:
    """What one tick of the servo did (for logs, plots and the behaviour layer).

    ``error`` e1 = s − s*, ``rank`` of H, ``qdot`` the chain's joint velocities applied,
    ``reason`` why the task is impossible (else ""), ``cut`` the axes stopped by the
    per-axis method, ``clamped`` the axes stopped by the hard-limit guard.
    """

    error: np.ndarray
    error_norm: float
    rank: int
    qdot: np.ndarray
    reason: str
    cut: np.ndarray
    clamped: np.ndarray
    chain: str


def _gain_fn(gain) -> Callable[[float], float]:
    if callable(gain):
        return gain
    g = float(gain)
    if not (np.isfinite(g) and g >= 0):
        raise ValueError(f"gain must be a finite number >= 0, got {gain!r}")
    return lambda x: g


class GazeServo:
    """Drive a chain so the eyes see ``task`` (thesis eq 3.4–3.8 and §3.3).

    ``gain`` λ (1/s, float or ``servo.law`` gain of ‖e1‖); ``limits``: None,
    :class:`GradientLimits` or :class:`PerAxisLimits`; ``secondary``: joint-space terms
    in priority order (below the limit term); ``compensation`` α ∈ [0, 1] of the target's
    own motion (§2.2.4.2); ``respect_velocity_limits`` scales q̇ uniformly into the
    URDF's velocity limits; ``hard_limits`` clamps any joint that would cross its
    position limit (a last guard — turn it off to measure a method alone).
    """

    def __init__(
        self,
        humanoid: Humanoid,
        chain: Chain | str,
        task: GazeTask,
        gain=2.0,
        *,
        limits: GradientLimits | PerAxisLimits | None = None,
        secondary: Sequence[JointTask] = (),
        compensation: float = 0.0,
        respect_velocity_limits: bool = True,
        hard_limits: bool = True,
        rank_tol: float = 1e-6,
        stall_time: float | None = 1.0,
    ) -> None:
        self.humanoid = humanoid
        self.set_chain(chain)
        self.set_task(task)
        self.gain = _gain_fn(gain)
        if limits is not None and not isinstance(limits, GradientLimits | PerAxisLimits):
            raise TypeError("limits must be GradientLimits, PerAxisLimits or None")
        self.limits = limits
        self._limit_term = _LimitTerm(limits) if isinstance(limits, GradientLimits) else None
        self.secondary = list(secondary)
        if not 0.0 <= compensation <= 1.0:
            raise ValueError(f"compensation must be in [0, 1], got {compensation}")
        self.compensation = float(compensation)
        self.respect_velocity_limits = respect_velocity_limits
        self.hard_limits = hard_limits
        self.rank_tol = float(rank_tol)
        if stall_time is not None and not stall_time > 0:
            raise ValueError(f"stall_time must be > 0 or None, got {stall_time}")
        self.stall_time = stall_time

    # -- run-time switches --------------------------------------------------------------
    def set_chain(self, chain: Chain | str) -> None:
        """Switch the chain (a name or a :class:`Chain`) — takes effect next tick."""
        c = chain if isinstance(chain, Chain) else self.humanoid.chain(chain)
        if not isinstance(c, Chain) or c.humanoid is not self.humanoid:
            raise HumanoidError(
                "chain must be a name, a list of joint names or a Chain of this humanoid"
            )
        self.chain = c
        self._reset_progress()

    def set_task(self, task: GazeTask) -> None:
        if not isinstance(task, GazeTask):
            raise TypeError("task must be a GazeTask (see look_at_point & co)")
        self.task = task
        self._reset_progress()

    def _reset_progress(self) -> None:
        self._best_err = math.inf
        self._since_best = 0.0

    # -- one tick -----------------------------------------------------------------------
    def step(
        self, q_full: np.ndarray, dt: float, t: float = 0.0
    ) -> tuple[np.ndarray, TaskStatus, StepInfo]:
        """One control tick: read the body's q, return (new q, status, info)."""
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt}")
        chain = self.chain
        n = chain.n
        q_full = np.asarray(q_full, dtype=float)
        oMe, J = chain.pose_and_jacobian(q_full)  # validates q_full (shape, finite)
        q = q_full[chain.q_index]
        R = oMe[:3, :3]
        desired = self.task.desired

        feature = self.task.feature_at(t)
        if type(feature) is Point:  # lean path for the commonest task (eq 2.6)
            # Rᵀ (p − o): the point in the eyes, as Python floats (scalar maths is cheaper)
            X, Y, Z = ((feature.points[0] - oMe[:3, 3]) @ R).tolist()
            if Z <= MIN_DEPTH:
                return self._stop(q_full, "target behind the image plane (point depth <= 0)")
            iz = 1.0 / Z
            x, y = X * iz, Y * iz
            s = np.array((x, y))
            L = np.array(
                (
                    (-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y),
                    (0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x),
                )
            )
            e1 = s - desired
            cMw = None
        else:
            cMw = np.empty((4, 4))
            cMw[:3, :3] = R.T
            cMw[:3, 3] = -R.T @ oMe[:3, 3]
            cMw[3] = (0.0, 0.0, 0.0, 1.0)
            why = feature.degeneracy(cMw)
            if why:
                return self._stop(q_full, why)
            s, L = feature.value_and_interaction(cMw)
            e1 = feature.error(s, desired)
        err = math.sqrt(float(e1 @ e1))
        precision = self.task.precision
        if err < 0.99 * self._best_err or err < precision or self.task.moving:
            self._best_err, self._since_best = err, 0.0
        else:
            self._since_best += dt
            if self.stall_time is not None and self._since_best > self.stall_time:
                why = f"no progress for {self.stall_time:g} s: the chain cannot reach the target"
                return self._stop(q_full, why, e1)
        H = L @ J  # eq 3.5

        Wp, r = _pinv(H, self.rank_tol)  # W⁺ (eq 3.6); P = I − W⁺W built when needed
        Pn = None

        lam = float(self.gain(err))
        qdot = -lam * (Wp @ e1)
        if self.compensation > 0.0 and self.task.moving and r:
            if cMw is None:
                cMw = np.linalg.inv(oMe)
            s_next = self.task.feature_at(t + dt).value(cMw)
            qdot -= self.compensation * (Wp @ (feature.error(s_next, s) / dt))

        # secondary terms, cascaded by priority in the null space (eq 3.6–3.7):
        # term i moves in P_i; P_{i+1} = P_i − p pᵀ/‖p‖², p = P_i e2_i (a gradient term
        # is a one-dimensional task that lower terms must not undo).
        terms = self._terms
        if terms and r < n:
            P = Pn = np.eye(n) - Wp @ H
            last = len(terms) - 1
            for i, term in enumerate(terms):
                e2 = np.asarray(term.gradient(q, chain, t), dtype=float)
                if e2.shape != (n,) or not np.isfinite(e2).all():
                    raise ValueError(f"secondary term {term.name!r} gave a bad e2 {e2.shape}")
                pe = P @ e2
                qdot -= lam * pe
                if i < last:
                    npe = float(pe @ pe)
                    if npe > 1e-24:
                        P = P - np.outer(pe, pe) / npe

        cut = _NONE
        per_axis = self._per_axis
        if per_axis is not None:

            def null_columns(K):  # P[:, K] = (I − W⁺W)[:, K], only the columns needed
                if len(K) == 1:
                    col = Wp @ H[:, K[0]]
                    col *= -1.0
                    col[K[0]] += 1.0
                    return col[:, None]
                PK = -(Wp @ H[:, K])
                PK[K, range(len(K))] += 1.0
                return PK

            res = per_axis.apply(
                q,
                qdot,
                None,
                chain.lower,
                chain.upper,
                null_projector=null_columns if Pn is None else Pn,
                n_r=n - r,
            )
            if res.impossible:
                names = ", ".join(chain.joint_names[k] for k in res.in_difficulty)
                return self._stop(q_full, f"{res.reason} ({names})", e1, r, res.in_difficulty)
            qdot, cut = res.qdot, res.in_difficulty

        if self.respect_velocity_limits:
            qdot = _velocity_scaled(qdot, chain._inv_velocity_limit)

        clamped = _NONE
        q_new = q + qdot * dt
        if self.hard_limits:
            if np.count_nonzero(q_new > chain.upper) or np.count_nonzero(q_new < chain.lower):
                # The thesis's stop rule at the hard limits: an axis about to cross lands
                # on its limit, the rest of its motion is redone in the null space (as the
                # per-axis method, eq 3.14, but at the limit itself); when that is not
                # possible the axes able to serve the task are all at their limits.
                if Pn is None:
                    Pn = np.eye(n) - Wp @ H
                qdot, clamped, ok = _hard_limit_guard(
                    q, qdot, Pn, n - r, chain.lower, chain.upper, dt
                )
                if not ok and err >= precision:
                    names = ", ".join(chain.joint_names[k] for k in clamped)
                    reason = "every axis able to serve the task is at its limit: " + names
                    return self._stop(q_full, reason, e1, r, cut)
                if self.respect_velocity_limits:
                    qdot = _velocity_scaled(qdot, chain._inv_velocity_limit)
                q_new = np.clip(q + qdot * dt, chain.lower, chain.upper)  # rounding only
        else:
            # method alone: still stop when no free axis can serve the task any more
            blocked = ((q >= chain.upper - 1e-9) & (qdot > 0)) | (
                (q <= chain.lower + 1e-9) & (qdot < 0)
            )
            if blocked.any() and err >= precision:
                serving = np.abs(H).max(axis=0) > 1e-9 * max(1.0, float(np.abs(H).max()))
                free = serving & ~blocked
                if not free.any() or _rank(H[:, free], self.rank_tol) < r:
                    names = ", ".join(chain.joint_names[k] for k in np.flatnonzero(blocked))
                    reason = "every axis able to serve the task is at its limit: " + names
                    return self._stop(q_full, reason, e1, r, cut)

        out = q_full.copy()
        out[chain.q_index] = q_new
        status = TaskStatus.CONVERGED if err < precision else TaskStatus.RUNNING
        info = StepInfo(e1, err, r, qdot, "", cut, clamped, chain.name)
        return out, status, info

    @property
    def _terms(self) -> list:
        if isinstance(self.limits, GradientLimits):
            return [self._limit_term, *self.secondary]
        return self.secondary

    @property
    def _per_axis(self) -> PerAxisLimits | None:
        return self.limits if isinstance(self.limits, PerAxisLimits) else None

    def _stop(self, q_full, reason, e1=None, rank=0, cut=None):
        """An IMPOSSIBLE tick: nothing moves, the reason is reported."""
        e1 = np.zeros(self.task.desired.shape) if e1 is None else e1
        info = StepInfo(
            e1,
            float(np.linalg.norm(e1)),
            rank,
            np.zeros(self.chain.n),
            reason,
            _NONE if cut is None else cut,
            _NONE,
            self.chain.name,
        )
        return np.array(q_full, dtype=float, copy=True), TaskStatus.IMPOSSIBLE, info


def _velocity_scaled(qdot: np.ndarray, inv_vmax: np.ndarray) -> np.ndarray:
    """Scale q̇ uniformly (direction kept) so every |q̇_i| ≤ its velocity limit."""
    m = float(np.maximum.reduce(np.abs(qdot) * inv_vmax)) if qdot.size else 0.0
    return qdot / m if m > 1.0 else qdot


def _hard_limit_guard(q, qdot, P, n_r, lower, upper, dt):
    """``(q̇', axes landed on a limit, ok)``: axes that would cross a limit during dt move
    exactly onto it, the difference being made up by null-space motion
    ``P[:, K] P[K, K]⁺ S`` (the form of eq 3.14 with the limit as target); not ok when
    p > n_r or the null space cannot do it (the task needs those axes)."""
    q_next = q + qdot * dt
    mask = (q_next > upper) | (q_next < lower)
    if not mask.any():
        return qdot, _NONE, True
    scale = max(1.0, float(np.abs(qdot).max()))
    out = qdot
    K = _NONE
    for _ in range(len(q)):
        K = np.flatnonzero(mask)
        if K.size > n_r:
            return qdot, K, False
        v_K = (np.clip(q_next[K], lower[K], upper[K]) - q[K]) / dt
        S = v_K - qdot[K]
        PKK = P[np.ix_(K, K)]
        out = qdot + P[:, K] @ (np.linalg.pinv(PKK, rcond=1e-10) @ S)
        if np.abs(out[K] - v_K).max() > 1e-9 * scale:
            return qdot, K, False
        out[K] = v_K
        q_next = q + out * dt
        more = ((q_next > upper + 1e-12) | (q_next < lower - 1e-12)) & ~mask
        if not more.any():
            return out, K, True
        mask |= more
    return out, K, True  # pragma: no cover - the loop returns


def _pinv(H: np.ndarray, tol: float) -> tuple[np.ndarray, int]:
    """``(W⁺, rank)`` of the task matrix W = H (thesis eq 3.6).

    SVD pseudo-inverse, singular values ``σ ≤ tol·σ_max`` treated as zero (as
    ``servo.law.pinv``).  A 2-row W of full rank (one image point: the look-at task)
    takes the closed form ``W⁺ = Wᵀ (W Wᵀ)⁻¹`` — same result, no LAPACK call.
    Never NaN: a zero or non-finite H gives W⁺ = 0, rank 0.
    """
    k, n = H.shape
    if k == 2 and n >= 2:
        G = (H @ H.T).tolist()
        a, b, c = G[0][0], G[0][1], G[1][1]
        det = a * c - b * b
        half = 0.5 * (a + c)
        lmax = half + math.sqrt(max(0.0, half * half - det))
        if lmax > 0 and math.isfinite(lmax) and det > (tol * tol) * lmax * lmax:
            # eigenvalues of W Wᵀ are σ²: λmin = det/λmax > tol² λmax ⇔ σmin > tol σmax
            i = 1.0 / det
            return H.T @ np.array(((c * i, -b * i), (-b * i, a * i))), 2
    if not np.isfinite(H).all():
        return np.zeros((n, k)), 0
    U, S, Vt = np.linalg.svd(H, full_matrices=False)
    if S.size == 0 or S[0] <= 0.0:
        return np.zeros((n, k)), 0
    r = int(np.count_nonzero(S > tol * S[0]))
    return (Vt[:r].T / S[:r]) @ U[:, :r].T, r


def _rank(A: np.ndarray, tol: float) -> int:
    if A.size == 0:
        return 0
    S = np.linalg.svd(A, compute_uv=False)
    return int(np.count_nonzero(S > tol * S[0])) if S[0] > 0 else 0
