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
servo corrects.  Chains and tasks are switchable at run time: at once
(:meth:`GazeServo.set_chain`, :meth:`GazeServo.set_task`) or smoothly over a period τ
(:meth:`GazeServo.transition_to`, thesis §3.4 eq 3.16–3.24: chain blend, feature morph
with embeddings, 3D virtual target in body-polar coordinates), run inside
:meth:`GazeServo.step` with the same limits, secondary terms and statuses.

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

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin

from servo.features import MIN_DEPTH, Feature, Line, Point, Points, Sphere, Stack
from servo.humanoid.limits import _PKK_RCOND, GradientLimits, PerAxisLimits
from servo.humanoid.limits import _prepared as _limits_prepared
from servo.humanoid.model import _LOCAL, Chain, Humanoid, HumanoidError
from servo.humanoid.transitions import BodyFrame, ChainSwitch, blend_weight, polar_interpolate
from servo.law import TaskStatus
from servo.linalg import (
    CHOLESKY_PIVOT_RATIO,
    RCOND,
    cascade_step,
    null_projector,
    pinv,
    pinv_damped,
    rank,
)
from servo.se3 import inv

__all__ = [
    "GazeTask",
    "GazeServo",
    "JointTask",
    "look_at_point",
    "look_from_distance",
    "look_with_axis",
    "look_at_rectangle",
    "PointLine",
    "TaskStatus",
]

_frame_jacobian = pin.computeFrameJacobian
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


class PointLine(Stack):
    """``Stack([Point(point), Line(point, direction)])`` — a point and a line through it
    (``look_with_axis``'s feature, the humanoid head's task: thesis §3.2) — built cheaply
    (the head's task makes one per tick): the two features are made only when a generic
    method asks for them; :meth:`GazeServo.step` reads the point and the direction
    directly (its lean point-and-line tick, :meth:`GazeServo._step_point_line`)."""

    size = 4
    angular = (3,)

    @classmethod
    def examples(cls):
        return {"point_line": cls([0.1, -0.2, 0.1], [1.0, 0.3, 0.2])}

    def __init__(self, point, direction):
        if (type(point) is tuple and type(direction) is tuple and len(point) == 3
                and len(direction) == 3):  # (the head's feature, every tick: floats)
            px, py, pz = point
            ux, uy, uz = direction
            if not (type(px) is float and type(py) is float and type(pz) is float
                    and type(ux) is float and type(uy) is float and type(uz) is float):
                px, py, pz = float(px), float(py), float(pz)
                ux, uy, uz = float(ux), float(uy), float(uz)
        else:
            px, py, pz = (float(v) for v in point)
            ux, uy, uz = (float(v) for v in direction)
        nu = math.sqrt(ux * ux + uy * uy + uz * uz)
        if not math.isfinite(px + py + pz + nu):
            raise ValueError(f"PointLine needs finite 3-vectors, got {point!r}, {direction!r}")
        if nu < 1e-12:
            raise ValueError("Line direction must be non-zero")
        self._p = (px, py, pz)
        self._d = (ux, uy, uz)  # as given (Line normalises its own copy)
        self._u = (ux / nu, uy / nu, uz / nu)
        self._features: list | None = None

    @property
    def features(self) -> list:  # type: ignore[override]
        if self._features is None:
            self._features = [Point(self._p), Line(self._p, self._d)]
        return self._features

    @features.setter
    def features(self, value) -> None:  # pragma: no cover - Stack.__init__ is not called
        self._features = list(value)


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
        lambda t: PointLine(fn(t), a),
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
    cMw = inv(wMc)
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
    alpha: float | None = None  # the transition's blend weight α(v), None out of one


class PointInfo(StepInfo):
    """The :class:`StepInfo` of a :meth:`GazeServo._step_point` or
    :meth:`GazeServo._step_point_line` tick, whose ``error`` and ``qdot`` arrays are
    made from the tick's floats when first read (most ticks are never asked) and then
    kept: ``error`` from (e0, e1[, e2, e3]), ``qdot`` from the coefficients of
    ``q̇_j = c0 H[0, j] + c1 H[1, j]`` (axis k cut to 0) unless the tick gave the list.
    Assigning either works as on a StepInfo.  :attr:`q_start`: the chain's joint values
    the tick started from (a list), when the tick was asked without its configuration
    (:func:`servo.humanoid.realism.human_paced_step` makes its own), ``_q1`` the
    values it then gave them (see :meth:`joint_values`)."""

    __slots__ = ("_e", "_raw_e", "_qd", "_raw_qd", "_q0", "_q1")

    def __init__(self, e: tuple, err: float, qd, cut: np.ndarray, chain: str,
                 rank: int = 2) -> None:
        self._e: np.ndarray | None = None
        self._qd: np.ndarray | None = None
        self._raw_e = e
        self._raw_qd = qd  # a list of floats or (c0, c1, H[0], H[1], k)
        self._q0: list | None = None
        self._q1: list | None = None
        self.error_norm = err
        self.rank = rank
        self.reason = ""
        self.cut = cut
        self.clamped = _NONE
        self.chain = chain
        self.alpha = None

    @property  # type: ignore[override]
    def error(self) -> np.ndarray:
        if self._e is None:
            self._e = np.array(self._raw_e)
        return self._e

    @error.setter
    def error(self, value) -> None:
        self._e = value

    @property  # type: ignore[override]
    def qdot(self) -> np.ndarray:
        if self._qd is None:
            qd = self._raw_qd
            if type(qd) is tuple:
                c0, c1, h0, h1, k = qd
                qd = [c0 * u + c1 * w for u, w in zip(h0, h1)]
                if k >= 0:
                    qd[k] = 0.0
            self._qd = np.array(qd)
        return self._qd

    @qdot.setter
    def qdot(self, value) -> None:
        self._qd = value

    def qdot_list(self) -> list | None:
        """The tick's joint velocities as the list of floats it made, if it made one
        and ``qdot`` was not assigned (else None: read ``qdot``)."""
        qd = self._raw_qd
        return qd if self._qd is None and type(qd) is list else None

    def set_qdot_list(self, qd: list, q0=None, q1=None) -> None:
        """``qdot`` set to ``np.array(qd)``, made when first read; ``q0``, ``q1``: the
        chain's joint values before and after the tick (:meth:`joint_values`)."""
        self._qd, self._raw_qd = None, qd
        self._q0, self._q1 = q0, q1

    @property
    def q_start(self) -> list | None:
        """The chain's joint values the tick started from (a list), when it was asked
        without its configuration (``GazeServo.step(..., build=False)``); else None."""
        return self._q0

    def joint_values(self) -> tuple | None:
        """``(before, after)``: the chain's joint values (Python floats, in the chain's
        order) the tick started from and gave them -- every other joint of the
        configuration unchanged --, when known (else None)."""
        if self._q0 is None or self._q1 is None:
            return None
        return self._q0, self._q1


@dataclass(slots=True)
class _Solution:
    q_new: np.ndarray | list  # the chain's new joint values
    qdot: np.ndarray
    rank: int
    cut: np.ndarray
    clamped: np.ndarray


@dataclass(slots=True)
class _Stop:
    reason: str
    rank: int = 0
    cut: np.ndarray | None = None


@dataclass
class _Transition:
    """A running :meth:`GazeServo.transition_to` (old task / chain, None if unchanged)."""

    old_task: GazeTask | None
    old_chain: Chain | None
    tau: float
    steepness: float
    path: str | None
    body: BodyFrame | None
    t_start: float | None
    switch: ChainSwitch | None = None


def _as_task(task) -> GazeTask:
    if not isinstance(task, GazeTask):
        raise TypeError("task must be a GazeTask (see look_at_point & co)")
    return task


def _evaluate(task: GazeTask, oMe: np.ndarray, t: float, dt: float, want_ds: bool):
    """``(e1, L, ds)`` of ``task`` seen by the eyes at ``oMe`` — e1 = s − s* (eq 2.6 &
    Annex B), L its interaction matrix, ``ds`` the rate of s due to the target's own motion
    (``(s(t + dt) − s(t)) / dt``, eq 2.10–2.11) when ``want_ds`` — or the reason the
    feature is undefined (a string)."""
    desired = task.desired
    feature = task.feature_at(t)
    if type(feature) is Point:  # lean path for the commonest task (eq 2.6)
        # Rᵀ (p − o): the point in the eyes, as Python floats (scalar maths is cheaper)
        (r00, r01, r02, ox), (r10, r11, r12, oy), (r20, r21, r22, oz), _ = oMe.tolist()
        px, py, pz = feature._xyz[0]
        dx, dy, dz = px - ox, py - oy, pz - oz
        Z = r02 * dx + r12 * dy + r22 * dz
        if Z <= MIN_DEPTH:
            return "target behind the image plane (point depth <= 0)"
        iz = 1.0 / Z
        x = (r00 * dx + r10 * dy + r20 * dz) * iz
        y = (r01 * dx + r11 * dy + r21 * dz) * iz
        d0, d1 = desired.tolist()
        s = (x, y)  # made an array only if the tracking term needs it
        L = np.array(
            (
                (-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y),
                (0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x),
            )
        )
        e1 = np.array((x - d0, y - d1))
        cMw = None
    else:
        cMw = _inverse_pose(oMe)
        why = feature.degeneracy(cMw)
        if why:
            return why
        s, L = feature.value_and_interaction(cMw)
        e1 = feature.error(s, desired)
    ds = None
    if want_ds:
        if cMw is None:
            cMw = _inverse_pose(oMe)
        if type(s) is tuple:
            s = np.array(s)
        ds = feature.error(task.feature_at(t + dt).value(cMw), s) / dt
    return e1, L, ds


def _inverse_pose(oMe: np.ndarray) -> np.ndarray:
    """cMw = oMe⁻¹ (:func:`servo.se3.inv`, the one pose inverse)."""
    return inv(oMe)


def embedding(k1: int, k2: int) -> tuple[np.ndarray, np.ndarray]:
    """Linear maps ``(E1, E2)`` taking features of sizes k1 and k2 into a common one
    (thesis §3.4.2.2): the identity for the same size; a point (2) into 4 coincident
    points (8: ``s`` tiled, the 2×6 L stacked 4 times — eq 3.21–3.22, what
    :func:`~servo.humanoid.transitions.point_as_points` builds) or into a sphere of
    radius 0 (5: centre = the point, moments and their rows 0 — eq 3.24,
    :func:`~servo.humanoid.transitions.point_as_sphere`).  The same map applies to s,
    s*, e = s − s*, ∂s/∂t and the rows of L."""
    if k1 == k2:
        eye = np.eye(k1)
        return eye, eye
    if k1 == 2 or k2 == 2:
        k = max(k1, k2)
        E = np.tile(np.eye(2), (k // 2, 1)) if k == 8 else np.zeros((k, 2))
        if k != 8:
            E[:2, :2] = np.eye(2)
        return (E, np.eye(k)) if k1 == 2 else (np.eye(k), E)
    raise ValueError(f"cannot embed a feature of size {k1} into one of size {k2}")


def _kind(task: GazeTask, t: float = 0.0) -> tuple[str, int]:
    f = task.feature_at(t)
    if type(f) is Point:
        return "point", 2
    if isinstance(f, Sphere):
        return "sphere", 5
    if type(f) is Points and f.points.shape[0] == 4:
        return "points4", 8
    return type(f).__name__, int(np.asarray(task.desired).size)


def _check_morphable(old: GazeTask, new: GazeTask, embed: str, path: str | None) -> None:
    """Refuse, with a clear message, the transitions the thesis has no morph for."""
    k1, n1 = _kind(old)
    k2, n2 = _kind(new)
    if path is not None:
        if {k1, k2} - {"point", "sphere"}:
            raise ValueError(
                f"path={path!r} moves a 3D target: both tasks must look at a point or a "
                f"sphere, got {k1} -> {k2}"
            )
        return
    if k1 == k2 and n1 == n2:
        return
    ok = {frozenset(("point", "points4")), frozenset(("point", "sphere"))}
    if embed == "none" or frozenset((k1, k2)) not in ok:
        raise ValueError(
            f"cannot morph a {k1} task into a {k2} task: same-type features morph "
            "(eq 3.17–3.20); a point embeds in 4 points or a sphere (embed='auto')"
        )


def _centre_radius(feature) -> tuple[np.ndarray, float]:
    if isinstance(feature, Sphere):
        return feature.center, feature.radius
    return feature.points[0], 0.0


def _virtual_target(old: GazeTask, new: GazeTask, t: float, alpha: float, path: str, body):
    """The transition's 3D virtual target at weight α (thesis §3.4.2.3): centres
    interpolated in body-polar coordinates (``path="polar"``, Fig 3.14b) or on a straight
    line (``"linear"``), radius ``α r1 + (1 − α) r2`` (a point is a sphere of radius 0,
    eq 3.24); desired features morphed (eq 3.18, embedded)."""
    f1, f2 = old.feature_at(t), new.feature_at(t)
    c1, r1 = _centre_radius(f1)
    c2, r2 = _centre_radius(f2)
    if path == "polar":
        c = polar_interpolate(c1, c2, alpha, body)
    else:
        c = alpha * c1 + (1.0 - alpha) * c2
    d1, d2 = np.asarray(old.desired, float), np.asarray(new.desired, float)
    if d1.size == 2 and d2.size == 2:
        return Point(c), alpha * d1 + (1.0 - alpha) * d2
    E1, E2 = embedding(d1.size, d2.size)
    return Sphere(c, alpha * r1 + (1.0 - alpha) * r2), alpha * (E1 @ d1) + (1.0 - alpha) * (
        E2 @ d2
    )


def _gain_fn(gain) -> Callable[[float], float]:
    if callable(gain):
        return gain
    g = float(gain)
    if not (np.isfinite(g) and g >= 0):
        raise ValueError(f"gain must be a finite number >= 0, got {gain!r}")

    def constant(x: float) -> float:
        return g

    constant._constant = g  # type: ignore[attr-defined]  # read by _point_constants
    return constant


class GazeServo:
    """Drive a chain so the eyes see ``task`` (thesis eq 3.4–3.8 and §3.3).

    ``gain`` λ (1/s, float or ``servo.law`` gain of ‖e1‖); ``limits``: None,
    :class:`GradientLimits` or :class:`PerAxisLimits`; ``secondary``: joint-space terms
    in priority order (below the limit term); ``compensation`` α ∈ [0, 1] of the target's
    own motion (§2.2.4.2); ``respect_velocity_limits`` scales q̇ uniformly into the
    URDF's velocity limits; ``hard_limits`` clamps any joint that would cross its
    position limit (a last guard — turn it off to measure a method alone);
    ``transition_damping`` μ0 of the damped pseudo-inverse of a task morph
    (:meth:`transition_to`, see :func:`_pinv_morph`).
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
        rank_tol: float = RCOND,
        stall_time: float | None = 1.0,
        transition_damping: float = 0.1,
    ) -> None:
        self.humanoid = humanoid
        self._thresholds_for: tuple | None = None
        self._point_const: tuple | None = None  # see _point_constants
        self._transition: _Transition | None = None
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
        if not (math.isfinite(transition_damping) and 0.0 <= transition_damping < 1.0):
            raise ValueError(f"transition_damping must be in [0, 1), got {transition_damping}")
        self.transition_damping = float(transition_damping)
        if stall_time is not None and not stall_time > 0:
            raise ValueError(f"stall_time must be > 0 or None, got {stall_time}")
        self.stall_time = stall_time
        #: ticks served by the lean point-and-line path (:meth:`_step_point_line`);
        #: the others took the general one (a test compares the two)
        self.lean_ticks = 0

    # -- run-time switches --------------------------------------------------------------
    def set_chain(self, chain: Chain | str) -> None:
        """Switch the chain (a name or a :class:`Chain`) — takes effect next tick.  An
        instant switch (the joint velocities may jump); :meth:`transition_to` blends."""
        self.chain = self._as_chain(chain)
        self._transition = None
        self._reset_progress()

    def set_task(self, task: GazeTask) -> None:
        """Switch the task at once (the joint velocities may jump); :meth:`transition_to`
        morphs the features instead."""
        self.task = _as_task(task)
        self._transition = None
        self._reset_progress()

    def _as_chain(self, chain: Chain | str) -> Chain:
        c = chain if isinstance(chain, Chain) else self.humanoid.chain(chain)
        if not isinstance(c, Chain) or c.humanoid is not self.humanoid:
            raise HumanoidError(
                "chain must be a name, a list of joint names or a Chain of this humanoid"
            )
        return c

    def transition_to(
        self,
        task: GazeTask | None = None,
        chain: Chain | str | None = None,
        tau: float = 1.0,
        embed: str = "auto",
        *,
        path: str | None = None,
        body: BodyFrame | None = None,
        steepness: float = 10.0,
        t_start: float | None = None,
    ) -> None:
        """Go smoothly to another task and/or chain over ``tau`` seconds (thesis §3.4).

        The blend weight α(v) (:func:`~servo.humanoid.transitions.blend_weight`, a sigmoid
        from 1 at ``t_start`` — default: the next :meth:`step`'s time — to 0 at
        ``t_start + tau``) is applied inside :meth:`step`, where joint limits, secondary
        terms and statuses act as on any tick:

        * **chain switch** (eq 3.16): each chain solves the task (its own limits,
          secondary terms, guard) and ``q̇ = α q̇1 ⊕ (1 − α) q̇2`` blends them on the
          joints they share (:class:`~servo.humanoid.transitions.ChainSwitch`); the old
          chain's joints fade out.  Each solution keeps its chain within its limits, so
          the blend (a convex combination) does too when the chains share limits;
        * **task morph** (``path=None``, eq 3.17–3.20): features, desired features and
          interaction matrices are interpolated, ``q̇ = −λ H3⁺ (P3 − P3*)``, H3 = L3·J.
          Different feature types are first embedded (``embed="auto"``; ``"none"``
          refuses them): a point in 4 coincident points (eq 3.21–3.22) or in a sphere of
          radius 0 (eq 3.24), either way round;
        * **3D virtual target** (``path="polar"``, §3.4.2.3, Fig 3.14; ``"linear"`` for
          comparison): both tasks look at a point or a sphere; the target itself moves
          from the old one to the new one in body-polar coordinates about ``body``
          (default: the chain's base joint, the body's up and forward axes), radius
          interpolated; ``steepness`` ≈ 2 makes α almost a ramp (a near-constant lag).

        Statuses: RUNNING during the transition (IMPOSSIBLE when the destination cannot
        be served: e.g. the virtual target behind the image plane, every axis of the
        new chain at its limits); the old chain being stuck does not stop a switch (that
        is often why one switches).  ``info.alpha`` reports α, ``info.error`` the error
        the servo regulates (the morphed one).  A transition started while another runs
        starts from the running one's destination.  ``tau = 0`` is an instant switch.
        """
        if task is None and chain is None:
            raise ValueError("transition_to needs a task, a chain or both")
        if embed not in ("auto", "none"):
            raise ValueError(f"embed must be 'auto' or 'none', got {embed!r}")
        if path not in (None, "polar", "linear"):
            raise ValueError(f"path must be None, 'polar' or 'linear', got {path!r}")
        tau = float(tau)
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"transition period tau must be a finite number >= 0, got {tau}")
        blend_weight(0.0, 0.0, 1.0, steepness)  # validates steepness
        if t_start is not None and not math.isfinite(t_start):
            raise ValueError(f"t_start must be finite, got {t_start}")
        if body is not None and not isinstance(body, BodyFrame):
            raise TypeError("body must be a servo.humanoid.transitions.BodyFrame")
        new_task = self.task if task is None else _as_task(task)
        new_chain = self.chain if chain is None else self._as_chain(chain)
        m = self.humanoid.model
        if new_chain is not self.chain and m.nq != m.nv:  # pragma: no cover - our models
            raise HumanoidError("a chain switch blends velocities: needs nq == nv")
        if task is not None:
            _check_morphable(self.task, new_task, embed, path)
        old_task, old_chain = self.task, self.chain
        self.task, self.chain = new_task, new_chain
        self._reset_progress()
        if tau == 0.0:
            self._transition = None
            return
        self._transition = _Transition(
            old_task=old_task if task is not None else None,
            old_chain=old_chain if new_chain is not old_chain else None,
            tau=tau,
            steepness=float(steepness),
            path=path,
            body=body,
            t_start=None if t_start is None else float(t_start),
        )

    def virtual_target(self, t: float) -> tuple[np.ndarray, float] | None:
        """``(centre, radius)`` of the 3D virtual target a ``path=`` transition looks at,
        at time t (§3.4.2.3; radius 0: a point), or None out of such a transition."""
        tr = self._transition
        if tr is None or tr.path is None or tr.t_start is None or tr.body is None:
            return None
        alpha = blend_weight(t, tr.t_start, tr.tau, tr.steepness)
        f, _ = _virtual_target(tr.old_task, self.task, t, alpha, tr.path, tr.body)
        return _centre_radius(f)

    @property
    def in_transition(self) -> bool:
        """Whether a transition started by :meth:`transition_to` is still running."""
        return self._transition is not None

    def _reset_progress(self) -> None:
        self._best_err = math.inf
        self._since_best = 0.0

    # -- one tick -----------------------------------------------------------------------
    def step(
        self, q_full: np.ndarray, dt: float, t: float = 0.0, build: bool = True
    ) -> tuple[np.ndarray, TaskStatus, StepInfo]:
        """One control tick: read the body's q, return (new q, status, info).
        ``build`` False: a lean point-and-line tick returns no new configuration (None)
        but its :class:`PointInfo` with :attr:`PointInfo.q_start` and the joint
        velocities as a list (:func:`~servo.humanoid.realism.human_paced_step`, which
        makes its own configuration from them); every other tick is as with True."""
        return self._step(q_full, dt, t, build)

    def _step(self, q_full, dt: float, t: float, build: bool):
        """:meth:`step`."""
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt}")
        tr = self._transition
        if tr is not None:
            if tr.t_start is None:
                tr.t_start = float(t)
            alpha = blend_weight(t, tr.t_start, tr.tau, tr.steepness)
            if alpha == 0.0:
                self._transition = tr = None
                self._reset_progress()
        if tr is None:
            res = self._step_fused(q_full, dt, t, build)
            if res is not None:
                return res
            return self._step_plain(q_full, dt, t)
        return self._step_transition(q_full, dt, t, tr, alpha)

    def _step_fused(self, q_full, dt, t, build=True):
        """The commonest ticks on Python floats: looking at one point
        (:meth:`_step_point`) or at a point and a line through it
        (:meth:`_step_point_line`).  None — nothing changed, the general path decides
        and reports — in every other case."""
        task = self.task
        feature = task.feature_at(t)
        if type(feature) is Point:
            if task.moving and self.compensation > 0.0:
                return None
            return self._step_point(feature, q_full, dt)
        if type(feature) is PointLine:
            r = self._step_point_line(feature, q_full, dt, t, build)
            if r is not None:
                self.lean_ticks += 1
            return r
        return None

    def _point_constants(self) -> tuple:
        """What :meth:`_step_point` reads every tick, gathered once per (limits, chain,
        gain, Pinocchio data): the chain's indices, limits and inverse velocity limits,
        the activation thresholds q̄_min, q̄_max of eq 3.9 as Python floats, Pinocchio's
        model, data and its ``iMf[0]`` (updated in place by every Jacobian call, see
        :meth:`Humanoid._eyes_rows_and_jacobian`), the gain when it is a constant."""
        chain, h = self.chain, self.humanoid
        per_axis, lo_t, hi_t = self._zone_lists(chain)
        data = h.data
        h._eyes_rows_and_jacobian(h.q_neutral)  # makes h._iMf0 this data's
        lo_l, hi_l, inv_v = chain._lists
        gain = self.gain
        const = getattr(gain, "_constant", None)
        val = (
            self.limits, chain, gain, data,  # the key
            h.model, h._iMf0[1], h.eyes_frame_id, h._nq,
            chain._v_pick, chain.q_index, chain._q_pick, chain.name, chain.n,
            lo_t, hi_t, None if per_axis is None else per_axis.tol,
            lo_l, hi_l, inv_v, const,
        )  # fmt: skip
        self._point_const = val
        return val

    def _step_point(self, feature: Point, q_full, dt):
        """Look at one point — no tracking term, no secondary term, no limits or the
        per-axis method, nothing unusual — in one method on Python floats: Pinocchio's
        eyes Jacobian and pose (one call), the point in the eyes and its interaction rows
        (eq 2.6), ``H = L·J`` (eq 3.5, one product), then the joint velocities as
        :meth:`_lean_velocity` computes them (eq 3.6, 3.9, 3.14; its two passes over the
        joints, written here inline with the constants of :meth:`_point_constants`).
        The same tick as :meth:`_step_plain` (tested tick by tick); None — and nothing
        is changed, the general path decides and reports — in every other case (a bad q,
        the target behind the eyes, rank loss, two axes to cut, a hard limit reached,
        the stall rule firing)."""
        if self.secondary or self._limit_term is not None or not self.hard_limits:
            return None
        if type(q_full) is not np.ndarray or q_full.dtype != np.float64:
            return None
        K = self._point_const
        if (
            K is None
            or K[0] is not self.limits
            or K[1] is not self.chain
            or K[2] is not self.gain
            or K[3] is not self.humanoid.data
        ):
            K = self._point_constants()
        (
            _, chain, gain, data, model, iMf, fid, nq, pick_v, qi, pick, name, n,
            lo_t, hi_t, ptol, lo_l, hi_l, inv_v, lam,
        ) = K  # fmt: skip
        ql = q_full.tolist()
        if len(ql) != nq or q_full.ndim != 1 or not math.isfinite(sum(ql)):
            return None  # the general path validates q and says what is wrong
        J = _frame_jacobian(model, data, q_full, fid, _LOCAL)
        # Rᵀ (p − o): the point in the eyes (oMe = [R, o] = iMf[0]), x = X/Z, y = Y/Z
        (r00, r01, r02, ox), (r10, r11, r12, oy), (r20, r21, r22, oz), _ = (
            iMf.homogeneous.tolist()
        )
        px, py, pz = feature._xyz[0]
        dx, dy, dz = px - ox, py - oy, pz - oz
        Z = r02 * dx + r12 * dy + r22 * dz
        if Z <= MIN_DEPTH:
            return None
        iz = 1.0 / Z
        x = (r00 * dx + r10 * dy + r20 * dz) * iz
        y = (r01 * dx + r11 * dy + r21 * dz) * iz
        task = self.task
        d0, d1 = task.desired.tolist()
        e0, e1_ = x - d0, y - d1
        err = math.sqrt(e0 * e0 + e1_ * e1_)
        precision = task.precision
        progress = err < 0.99 * self._best_err or err < precision or task.moving
        if (
            not progress
            and self.stall_time is not None
            and self._since_best + dt > self.stall_time
        ):
            return None  # the stall rule stops the task: the general path reports it
        L = np.array(  # eq 2.6's two rows, built flat (cheaper than nested)
            (
                -iz, 0.0, x * iz, x * y, -(1.0 + x * x), y,
                0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x,
            )
        )  # fmt: skip
        L.shape = (2, 6)
        h0, h1 = L.dot(J).tolist()  # eq 3.5, then the chain's columns
        h0, h1, q = pick_v(h0), pick_v(h1), pick(ql)
        # pass 1: G = H Hᵀ and the axes in their critical zone (eq 3.9) together
        a = b = c = 0.0
        zone = None  # [(axis, +1 above q̄_max / −1 below q̄_min), ...]
        if lo_t is None:
            for u, w in zip(h0, h1):
                a += u * u
                b += u * w
                c += w * w
        else:
            k = 0
            for u, w, v, lo_k, hi_k in zip(h0, h1, q, lo_t, hi_t):
                a += u * u
                b += u * w
                c += w * w
                if v >= hi_k:
                    if zone is None:
                        zone = [(k, 1.0)]
                    else:
                        zone.append((k, 1.0))
                elif v <= lo_k:
                    if zone is None:
                        zone = [(k, -1.0)]
                    else:
                        zone.append((k, -1.0))
                k += 1
        det = a * c - b * b
        half = 0.5 * (a + c)
        lmax = half + math.sqrt(max(0.0, half * half - det))
        tol = self.rank_tol
        if not (lmax > 0 and math.isfinite(lmax) and det > (tol * tol) * lmax * lmax):
            return None  # rank < 2: the general path (SVD) decides
        i = 1.0 / det
        g00, g01, g11 = c * i, -b * i, a * i
        nlam = -float(gain(err)) if lam is None else -lam  # −λ
        # q̇ = −λ W⁺ e1 = Hᵀ (−λ G⁻¹ e1) (eq 3.6): q̇_j = c0 H[0, j] + c1 H[1, j]
        c0 = nlam * (g00 * e0 + g01 * e1_)
        c1 = nlam * (g01 * e0 + g11 * e1_)
        cut = _NONE
        k = -1
        if zone is not None:
            scale = 1.0  # max(1, max |q̇_j| over the zone)
            qk = 0.0
            for j, sj in zone:
                v = c0 * h0[j] + c1 * h1[j]
                if sj * v > ptol:  # in difficulty: driven further toward its limit
                    if k >= 0:
                        return None  # two axes to cut: the general loop
                    k, qk = j, v
                v = abs(v)
                if v > scale:
                    scale = v
            if k >= 0:
                if n - 2 < 1:
                    return None
                hk0, hk1 = h0[k], h1[k]
                w0, w1 = g00 * hk0 + g01 * hk1, g01 * hk0 + g11 * hk1  # G⁻¹ H[:, k]
                pkk = 1.0 - (hk0 * w0 + hk1 * w1)  # P[k, k] = 1 − (W⁺H)[k, k]
                if not pkk > 1e-12:
                    return None
                f = -qk / pkk
                if abs(qk + pkk * f) > 1e-9 * scale:
                    return None
                # q̇ + P[:, k] f, P[:, k] = e_k − Hᵀ G⁻¹ H[:, k] (eq 3.14): the same
                # form with c − f G⁻¹ H[:, k]; axis k lands on 0 (set below)
                c0 -= w0 * f
                c1 -= w1 * f
                for j, sj in zone:
                    if j != k and sj * (c0 * h0[j] + c1 * h1[j]) > ptol:
                        return None  # cutting k drives another axis: the general loop
                cut = _one_axis(k)
        # pass 2: max |q̇_j| / v_max,j and q + q̇ dt inside the limits (q̇ itself, the
        # same floats, is made only if the info is read)
        q_new = []
        append_q = q_new.append
        m = 0.0
        inside = True
        for u, w, v, iv, lo, hi in zip(h0, h1, q, inv_v, lo_l, hi_l):
            d = c0 * u + c1 * w
            v += d * dt
            if v > hi or v < lo:
                inside = False
            append_q(v)
            d = abs(d) * iv
            if d > m:
                m = d
        if k >= 0:
            q_new[k] = q[k]
        qd = (c0, c1, h0, h1, k)
        if m > 1.0 and self.respect_velocity_limits:
            qd = [(c0 * u + c1 * w) / m for u, w in zip(h0, h1)]
            if k >= 0:
                qd[k] = 0.0
            q_new = []
            append_q = q_new.append
            for v, d, lo, hi in zip(q, qd, lo_l, hi_l):
                v += d * dt
                if v > hi or v < lo:
                    return None  # the hard-limit guard: general path
                append_q(v)
        elif not inside:
            return None  # the hard-limit guard: general path
        if progress:
            self._best_err, self._since_best = err, 0.0
        else:
            self._since_best += dt
        out = q_full.copy()
        out[qi] = q_new
        status = TaskStatus.CONVERGED if err < precision else TaskStatus.RUNNING
        return out, status, PointInfo((e0, e1_), err, qd, cut, name)

    def _step_point_line(self, feature: PointLine, q_full, dt, t, build=True):
        """The humanoid head's tick — a point and the line through it (:class:`PointLine`,
        rank 3), at most one secondary term, no limit method, no tracking term — on
        Python floats and a few small products.  The line passes through the point, so
        its image passes through the point's: ``ρ ≡ x cos θ + y sin θ``, hence the ρ row
        of L is ``L_ρ = c L_x + s L_y + k L_θ`` (c, s = cos θ, sin θ, k = y c − x s) and
        ``H = A B`` with ``B`` the x, y, θ rows of H (3 × n, full rank) and A (4 × 3,
        full column rank).  So ``H⁺ = B⁺ A⁺`` (eq 3.6's W⁺ without an SVD):
        ``A⁺ e1 = v − a (a·v) / (1 + ‖a‖²)``, ``v = Aᵀ e1``, a = (c, s, k)
        (Sherman–Morrison), ``B⁺ = Bᵀ G⁻¹``, G = B Bᵀ by one 3 × 3 Cholesky
        factorisation, and the null projector ``P = I − B⁺B`` (eq 3.6–3.8:
        ``q̇ = −λ (Bᵀ G⁻¹ (A⁺e1 − B e2) + e2)``).  The same tick as the general path
        (tested tick by tick); None — nothing changed, the general path decides — in
        every other case (a degenerate feature, G's pivots below
        ``CHOLESKY_PIVOT_RATIO`` of the largest: the SVD decides the rank, a hard limit
        reached, a bad secondary term, the stall rule firing)."""
        task = self.task
        if task.moving and self.compensation > 0.0:
            return None
        if self.limits is not None or len(self.secondary) > 1 or not self.hard_limits:
            return None
        h = self.humanoid
        if type(q_full) is not np.ndarray or q_full.dtype != np.float64:
            return None
        ql = q_full.tolist()
        if len(ql) != h._nq or q_full.ndim != 1 or not math.isfinite(sum(ql)):
            return None
        rows, J = h._eyes_rows_and_jacobian(q_full)
        (r00, r01, r02, ox), (r10, r11, r12, oy), (r20, r21, r22, oz), _ = rows
        px, py, pz = feature._p
        dx, dy, dz = px - ox, py - oy, pz - oz
        # the point in the eyes, Rᵀ (p − o), and the line's direction, Rᵀ u
        X = r00 * dx + r10 * dy + r20 * dz
        Y = r01 * dx + r11 * dy + r21 * dz
        Z = r02 * dx + r12 * dy + r22 * dz
        if Z <= MIN_DEPTH:
            return None
        ux, uy, uz = feature._u
        u0 = r00 * ux + r10 * uy + r20 * uz
        u1 = r01 * ux + r11 * uy + r21 * uz
        u2 = r02 * ux + r12 * uy + r22 * uz
        # the plane of the line and the optical centre: n = P × u (Annex B)
        n0, n1, n2 = Y * u2 - Z * u1, Z * u0 - X * u2, X * u1 - Y * u0
        r2 = n0 * n0 + n1 * n1
        r = math.sqrt(r2)
        if math.sqrt(r2 + n2 * n2) < 1e-9 or r < 1e-9 * max(1.0, abs(n2)):
            return None  # Line's degeneracies: the general path reports them
        iz = 1.0 / Z
        x, y = X * iz, Y * iz
        rho, theta = -n2 / r, math.atan2(n1, n0)
        d0, d1, d2, d3 = task.desired.tolist()
        e0, e1_, e2_ = x - d0, y - d1, rho - d2
        e3 = math.pi - (math.pi - (theta - d3)) % (2.0 * math.pi)  # wrapped (−π, π]
        err = math.sqrt(e0 * e0 + e1_ * e1_ + e2_ * e2_ + e3 * e3)
        precision = task.precision
        progress = err < 0.99 * self._best_err or err < precision or task.moving
        if (
            not progress
            and self.stall_time is not None
            and self._since_best + dt > self.stall_time
        ):
            return None  # the stall rule stops the task: the general path reports it
        # L's x, y (eq 2.6) and θ rows (Line: θ̇ = g·ṅ, g = (−n1, n0, 0)/r², ṅ = [u]× v
        # + [n]× ω; a row times [a]× is the row × a)
        g0, g1 = -n1 / r2, n0 / r2
        L = np.array(
            (
                -iz, 0.0, x * iz, x * y, -(1.0 + x * x), y,
                0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x,
                g1 * u2, -g0 * u2, g0 * u1 - g1 * u0, g1 * n2, -g0 * n2, g0 * n1 - g1 * n0,
            )
        )  # fmt: skip
        L.shape = (3, 6)
        chain = self.chain
        B = L.dot(J.take(chain.v_index, axis=1))  # x, y, θ rows of H = L·J (eq 3.5)
        (a00, a01, a02), (_, a11, a12), (_, _, a22) = B.dot(B.T).tolist()  # G = B Bᵀ
        # Cholesky G = C Cᵀ; pivots compared as pinv_small does (else the SVD decides)
        if not a00 > 0.0:
            return None
        c00 = math.sqrt(a00)
        c10, c20 = a01 / c00, a02 / c00
        t11 = a11 - c10 * c10
        if not t11 > 0.0:
            return None
        c11 = math.sqrt(t11)
        c21 = (a12 - c20 * c10) / c11
        t22 = a22 - c20 * c20 - c21 * c21
        if not t22 > 0.0:
            return None
        c22 = math.sqrt(t22)
        if not min(c00, c11, c22) > CHOLESKY_PIVOT_RATIO * max(c00, c11, c22):
            return None
        # A⁺ e1 (A: rows x → (1,0,0), y → (0,1,0), ρ → (c, s, k), θ → (0,0,1))
        cs, sn = n0 / r, n1 / r
        k = y * cs - x * sn
        v0, v1, v2 = e0 + cs * e2_, e1_ + sn * e2_, e3 + k * e2_
        f = (cs * v0 + sn * v1 + k * v2) / (1.0 + cs * cs + sn * sn + k * k)
        w0, w1, w2 = v0 - f * cs, v1 - f * sn, v2 - f * k
        e2 = None
        if self.secondary:
            term = self.secondary[0]
            e2 = term.gradient(q_full.take(chain.q_index), chain, t)
            if type(e2) is not np.ndarray or e2.dtype != np.float64:
                e2 = np.asarray(e2, dtype=float)
            # a finite sum (np.add.reduce: e2.sum() without its wrapper), tested after a
            # finite sum of squares, which implies it (np.dot is the cheaper call)
            if e2.shape != (chain.n,) or (not math.isfinite(e2.dot(e2))
                                          and not math.isfinite(float(np.add.reduce(e2)))):
                return None  # the general path says what is wrong with it
            b0, b1, b2 = B.dot(e2).tolist()
            w0, w1, w2 = w0 - b0, w1 - b1, w2 - b2
        # G⁻¹ (A⁺e1 − B e2): forward then back substitution
        z0 = w0 / c00
        z1 = (w1 - c10 * z0) / c11
        z2 = (w2 - c20 * z0 - c21 * z1) / c22
        z2 = z2 / c22
        z1 = (z1 - c21 * z2) / c11
        z0 = (z0 - c10 * z1 - c20 * z2) / c00
        lam = float(self.gain(err))
        # q̇ = −λ (Bᵀ z + e2), capped, and q + q̇ dt: elementwise on Python floats (the
        # same operations in the same order as numpy's ``+=``, ``*=``, ``/``)
        nlam = -lam
        qd = B.T.dot((z0, z1, z2)).tolist()
        if e2 is not None:
            qd = [(v + w) * nlam for v, w in zip(qd, e2.tolist())]
        else:
            qd = [v * nlam for v in qd]
        lo_l, hi_l, inv_v = chain._lists
        if self.respect_velocity_limits and qd:  # _velocity_scaled
            m = max(abs(v) * w for v, w in zip(qd, inv_v))
            if m > 1.0:
                qd = [v / m for v in qd]
        q_l = chain._q_pick(ql)
        q_new = [a_ + v * dt for a_, v in zip(q_l, qd)]
        if any(v > b or v < a_ for v, a_, b in zip(q_new, lo_l, hi_l)):
            return None  # the hard-limit guard: general path
        if progress:
            self._best_err, self._since_best = err, 0.0
        else:
            self._since_best += dt
        status = TaskStatus.CONVERGED if err < precision else TaskStatus.RUNNING
        info = PointInfo((e0, e1_, e2_, e3), err, qd, _NONE, chain.name, 3)
        if not build:
            info._q0 = q_l
            return None, status, info
        out = q_full.copy()
        out[chain.q_index] = q_new
        return out, status, info

    def _step_plain(self, q_full, dt, t):
        chain = self.chain
        q_full = np.asarray(q_full, dtype=float)
        oMe, J = chain.pose_and_jacobian(q_full)  # validates q_full (shape, finite)
        ev = _evaluate(self.task, oMe, t, dt, self.compensation > 0.0 and self.task.moving)
        if isinstance(ev, str):
            return self._stop(q_full, ev)
        e1, L, ds = ev
        err = math.sqrt(float(e1 @ e1))
        precision = self.task.precision
        if err < 0.99 * self._best_err or err < precision or self.task.moving:
            self._best_err, self._since_best = err, 0.0
        else:
            self._since_best += dt
            if self.stall_time is not None and self._since_best > self.stall_time:
                why = f"no progress for {self.stall_time:g} s: the chain cannot reach the target"
                return self._stop(q_full, why, e1)
        sol = self._solve(chain, q_full, J, e1, L, ds, err, precision, t, dt)
        if isinstance(sol, _Stop):
            return self._stop(q_full, sol.reason, e1, sol.rank, sol.cut)
        out = q_full.copy()
        out[chain.q_index] = sol.q_new
        status = TaskStatus.CONVERGED if err < precision else TaskStatus.RUNNING
        info = StepInfo(e1, err, sol.rank, sol.qdot, "", sol.cut, sol.clamped, chain.name)
        return out, status, info

    def _step_transition(self, q_full, dt, t, tr: _Transition, alpha: float):
        """A tick of a transition (thesis eq 3.16–3.24): the morphed (or virtual) task,
        solved on the chain(s), blended."""
        chain = self.chain
        h = self.humanoid
        q_full = np.asarray(q_full, dtype=float)
        oMe, J_full = h.eyes_pose_and_jacobian(q_full)  # validates q_full
        task, old = self.task, tr.old_task
        want_ds = self.compensation > 0.0
        if old is None:  # chain switch only
            ev = _evaluate(task, oMe, t, dt, want_ds and task.moving)
            if isinstance(ev, str):
                return self._stop(q_full, ev)
            e3, L3, ds3 = ev
        elif tr.path is not None:  # 3D virtual target (§3.4.2.3)
            if tr.body is None:
                tr.body = self._default_body(q_full)
            feature, desired = _virtual_target(old, task, t, alpha, tr.path, tr.body)
            vt = GazeTask("transition", lambda _t: feature, desired, task.precision, True)
            ev = _evaluate(vt, oMe, t, dt, False)
            if isinstance(ev, str):
                return self._stop(q_full, f"transition: {ev}")
            e3, L3, ds3 = ev
        else:  # feature morph, embedding the smaller feature (eq 3.17–3.24)
            ev1 = _evaluate(old, oMe, t, dt, want_ds and old.moving)
            ev2 = _evaluate(task, oMe, t, dt, want_ds and task.moving)
            if isinstance(ev2, str):
                return self._stop(q_full, f"transition: {ev2}")
            e2, L2, ds2 = ev2
            if isinstance(ev1, str):  # the old target became invalid: go on the new one
                e3, L3, ds3 = e2, L2, ds2
            else:
                e1, L1, ds1 = ev1
                E1, E2 = embedding(e1.size, e2.size)
                e3 = alpha * (E1 @ e1) + (1.0 - alpha) * (E2 @ e2)  # P3 − P3* (eq 3.17–3.18)
                L3 = alpha * (E1 @ L1) + (1.0 - alpha) * (E2 @ L2)  # eq 3.19
                ds3 = None
                if ds1 is not None or ds2 is not None:
                    z1 = np.zeros(e1.size) if ds1 is None else ds1
                    z2 = np.zeros(e2.size) if ds2 is None else ds2
                    ds3 = alpha * (E1 @ z1) + (1.0 - alpha) * (E2 @ z2)
        err = math.sqrt(float(e3 @ e3))
        precision = task.precision
        # a morph grows new directions of H3 from 0 (the embedded rows, scaled by 1 − α)
        # and fades old ones: damped pseudo-inverse, μ = μ0 σ_max √(α(1 − α))
        mu = 0.0 if old is None else self.transition_damping * math.sqrt(alpha * (1.0 - alpha))
        sol = self._solve(
            chain, q_full, J_full[:, chain.v_index], e3, L3, ds3, err, precision, t, dt, mu
        )
        if isinstance(sol, _Stop):
            return self._stop(q_full, sol.reason, e3, sol.rank, sol.cut, alpha)
        out = q_full.copy()
        if tr.old_chain is None:
            out[chain.q_index] = sol.q_new
            qdot = sol.qdot
        else:  # eq 3.16: q̇ = α q̇1 ⊕ (1 − α) q̇2 on the full body
            c1 = tr.old_chain
            old_sol = self._solve(
                c1, q_full, J_full[:, c1.v_index], e3, L3, ds3, err, precision, t, dt, mu
            )
            qdot1 = np.zeros(c1.n) if isinstance(old_sol, _Stop) else old_sol.qdot
            if tr.switch is None:
                tr.switch = ChainSwitch(c1, chain, tr.t_start, tr.tau)
            v = tr.switch.blend(qdot1, sol.qdot, t, h.model.nv, alpha=alpha)
            out += v * dt  # nq == nv: every joint is 1-DoF (model.py)
            qdot = v[chain.v_index]
        info = StepInfo(
            e3, err, sol.rank, qdot, "", sol.cut, sol.clamped, chain.name, alpha
        )
        return out, TaskStatus.RUNNING, info

    def _default_body(self, q_full) -> BodyFrame:
        """Body-polar centre: the origin of the chain's first joint (its base)."""
        h = self.humanoid
        jid = h.joint_id(self.chain.joint_names[0])
        name = h.model.frames[h.model.getFrameId(h.model.names[jid])].name
        centre = h.frame_pose(q_full, name)[:3, 3]
        return BodyFrame.make(centre, h.up, h.forward)

    def _solve_lean(self, chain, q_full, J, e1, L, err, dt):
        """:meth:`_solve` for the commonest tick — a 2-row task (one image point), no
        secondary term, no limits or the per-axis method cutting at most one axis, no
        hard limit reached — on Python floats (:meth:`_lean_velocity`).  Same result as
        the general path (tested); None — the general path decides — in every other
        case."""
        h0, h1 = (L @ J).tolist()  # eq 3.5
        e0, e1_ = e1.tolist()
        lean = self._lean_velocity(chain, q_full[chain.q_index].tolist(), h0, h1, e0, e1_, err, dt)
        if lean is None:
            return None
        q_new, qd, cut = lean
        # q_new stays a list: the caller writes it into the body's q in one assignment
        return _Solution(q_new, np.array(qd), 2, cut, _NONE)

    def _lean_velocity(self, chain, q, h0, h1, e0, e1_, err, dt, gram=None):
        """The lean tick's joint velocities on Python floats (no array is built): the
        rows ``h0, h1`` of H = L·J (eq 3.5), the error ``(e0, e1_)``, the chain's joint
        values ``q`` (a list); ``gram`` the entries ``(a, b, c)`` of ``G = H Hᵀ`` when
        the caller has them.  ``W⁺e1 = Hᵀ G⁻¹ e1`` (eq 3.6, the closed form of
        :func:`servo.linalg.pinv`), the null-projector column of the cut axis
        ``P[:, k] = e_k − Hᵀ G⁻¹ H[:, k]`` and eq 3.14 for it, the velocity scaling and
        the limit test (the general path's lean solve; :meth:`_step_point`, the look-at
        tick, has the same two passes inline).  Written as two passes over
        the joints: (1) G and the axes in their critical zone (eq 3.9, which depend on q
        only); then, every velocity being ``q̇_j = c0 H[0, j] + c1 H[1, j]`` — the cut of
        eq 3.14 only changes the two coefficients, ``c ← c − f G⁻¹ H[:, k]`` — (2) q̇,
        max |q̇|/v_max and q + q̇ dt with the limit test (redone only when the velocity
        limits scale q̇).  ``(q_new, q̇, cut)`` (lists, ``cut`` an index array), or None
        when the general path must decide (rank < 2, more than one axis to cut, a hard
        limit reached, the guard off)."""
        if not self.hard_limits:
            return None  # the method-alone stop rule: general path
        per_axis, lo_t, hi_t = self._zone_lists(chain)
        side = None
        if gram is None:
            a = b = c = 0.0
            if per_axis is None:
                for u, w in zip(h0, h1):
                    a += u * u
                    b += u * w
                    c += w * w
            else:  # pass 1: G = H Hᵀ and the critical zones (eq 3.9) together
                k = 0
                for u, w, v, lo_k, hi_k in zip(h0, h1, q, lo_t, hi_t):
                    a += u * u
                    b += u * w
                    c += w * w
                    if v >= hi_k:
                        if side is None:
                            side = {}
                        side[k] = 1.0
                    elif v <= lo_k:
                        if side is None:
                            side = {}
                        side[k] = -1.0
                    k += 1
        else:
            a, b, c = gram
            if per_axis is not None:
                for k, (v, lo_k, hi_k) in enumerate(zip(q, lo_t, hi_t)):
                    if v >= hi_k:
                        if side is None:
                            side = {}
                        side[k] = 1.0
                    elif v <= lo_k:
                        if side is None:
                            side = {}
                        side[k] = -1.0
        det = a * c - b * b
        half = 0.5 * (a + c)
        lmax = half + math.sqrt(max(0.0, half * half - det))
        tol = self.rank_tol
        if not (lmax > 0 and math.isfinite(lmax) and det > (tol * tol) * lmax * lmax):
            return None  # rank < 2: the general path (SVD) decides
        i = 1.0 / det
        g00, g01, g11 = c * i, -b * i, a * i
        nlam = -float(self.gain(err))  # −λ
        # q̇ = −λ W⁺ e1 = Hᵀ (−λ G⁻¹ e1): q̇_j = c0 H[0, j] + c1 H[1, j]
        c0 = nlam * (g00 * e0 + g01 * e1_)
        c1 = nlam * (g01 * e0 + g11 * e1_)
        cut = _NONE
        k = -1
        if side:
            ptol = per_axis.tol
            scale = 1.0  # max(1, max |q̇_j| over the zone)
            qk = 0.0
            for j, sj in side.items():
                v = c0 * h0[j] + c1 * h1[j]
                if sj * v > ptol:  # in difficulty: driven further toward its limit
                    if k >= 0:
                        return None  # two axes to cut: the general loop
                    k, qk = j, v
                v = abs(v)
                if v > scale:
                    scale = v
            if k >= 0:
                if chain.n - 2 < 1:
                    return None
                hk0, hk1 = h0[k], h1[k]
                w0, w1 = g00 * hk0 + g01 * hk1, g01 * hk0 + g11 * hk1  # G⁻¹ H[:, k]
                pkk = 1.0 - (hk0 * w0 + hk1 * w1)  # P[k, k] = 1 − (W⁺H)[k, k]
                if not pkk > 1e-12:
                    return None
                f = -qk / pkk
                if abs(qk + pkk * f) > 1e-9 * scale:
                    return None
                # q̇ + P[:, k] f, P[:, k] = e_k − Hᵀ G⁻¹ H[:, k] (eq 3.14): the same
                # form with c − f G⁻¹ H[:, k]; axis k lands on 0 (set below)
                c0 -= w0 * f
                c1 -= w1 * f
                for j, sj in side.items():
                    if j != k and sj * (c0 * h0[j] + c1 * h1[j]) > ptol:
                        return None  # cutting k drives another axis: the general loop
                cut = _one_axis(k)
        lo_l, hi_l, inv_v = chain._lists
        # pass 2: q̇, max |q̇_j| / v_max,j and q + q̇ dt inside the limits
        qd = []
        q_new = []
        append, append_q = qd.append, q_new.append
        m = 0.0
        inside = True
        for u, w, v, iv, lo, hi in zip(h0, h1, q, inv_v, lo_l, hi_l):
            d = c0 * u + c1 * w
            append(d)
            v += d * dt
            if v > hi or v < lo:
                inside = False
            append_q(v)
            d = abs(d) * iv
            if d > m:
                m = d
        if k >= 0:
            qd[k] = 0.0
            q_new[k] = q[k]
        if self.respect_velocity_limits and m > 1.0:
            qd = [v / m for v in qd]
            q_new = []
            append_q = q_new.append
            for v, d, lo, hi in zip(q, qd, lo_l, hi_l):
                v += d * dt
                if v > hi or v < lo:
                    return None  # the hard-limit guard: general path
                append_q(v)
        elif not inside:
            return None  # the hard-limit guard: general path
        return q_new, qd, cut

    def _zone_lists(self, chain: Chain) -> tuple[PerAxisLimits | None, list, list]:
        """``(per-axis method or None, its activation thresholds q̄_min, q̄_max (eq 3.9) on
        ``chain`` as Python floats)``, kept for the last (limits, chain) pair: the lean
        tick reads them every tick."""
        hit = self._thresholds_for
        if hit is not None and hit[0] is self.limits and hit[1] is chain:
            return hit[2]
        per_axis = self._per_axis
        if per_axis is None:
            val = (None, None, None)
        else:
            _, _, _, lo_t, hi_t = _limits_prepared(per_axis, chain.lower, chain.upper)
            val = (per_axis, lo_t, hi_t)
        self._thresholds_for = (self.limits, chain, val)
        return val

    def _solve(self, chain, q_full, J, e1, L, ds, err, precision, t, dt, mu=0.0):
        """The chain's joint velocities for the task (e1, L): eq 3.5–3.8 with the
        secondary terms, the joint-limit method and the hard-limit guard.  ``_Stop`` when
        the task is impossible on this chain."""
        if mu == 0.0 and ds is None and L.shape[0] == 2 and not self._terms:
            sol = self._solve_lean(chain, q_full, J, e1, L, err, dt)
            if sol is not None:
                return sol
        n = chain.n
        q = q_full[chain.q_index]
        H = L @ J  # eq 3.5

        tol = self.rank_tol
        # W⁺ (eq 3.6; damped during a morph); P = I − W⁺W built when needed
        Wp, r = _pinv(H, tol) if mu == 0.0 else _pinv_morph(H, tol, mu)
        Pn = None

        lam = float(self.gain(err))
        qdot = -lam * (Wp @ e1)
        if ds is not None and r:
            qdot -= self.compensation * (Wp @ ds)

        # secondary terms, cascaded by priority in the null space (eq 3.6–3.7):
        # term i moves in P_i; P_{i+1} = P_i − p pᵀ/‖p‖², p = P_i e2_i (a gradient term
        # is a one-dimensional task that lower terms must not undo).
        terms = self._terms
        if terms and r < n:
            P = Pn = null_projector(Wp, H)
            last = len(terms) - 1
            for i, term in enumerate(terms):
                e2 = np.asarray(term.gradient(q, chain, t), dtype=float)
                if e2.shape != (n,) or not np.isfinite(e2).all():
                    raise ValueError(f"secondary term {term.name!r} gave a bad e2 {e2.shape}")
                pe = P @ e2
                qdot -= lam * pe
                if i < last:
                    P = cascade_step(P, e2, pe)

        def null_columns(K):  # P[:, K] = (I − W⁺W)[:, K], only the columns needed
            if len(K) == 1:
                col = Wp @ H[:, K[0]]
                col *= -1.0
                col[K[0]] += 1.0
                return col[:, None]
            PK = -(Wp @ H[:, K])
            PK[K, range(len(K))] += 1.0
            return PK

        cut = _NONE
        if self._limit_term is not None:
            if TYPE_CHECKING:  # a limit term is made for GradientLimits only (__init__)
                assert isinstance(self.limits, GradientLimits)
            # the gradient method's stop rule (thesis §3.3.3): axes in their critical zone
            # still driven toward their limit that the redundancy cannot stop
            res = self.limits.stop_rule(
                q,
                qdot,
                chain.lower,
                chain.upper,
                null_projector=null_columns if Pn is None else Pn,
                n_r=n - r,
            )
            if res.impossible:
                names = ", ".join(chain.joint_names[k] for k in res.in_difficulty)
                why = f"gradient method's stop rule: {res.reason} ({names})"
                return _Stop(why, r, res.in_difficulty)
        per_axis = self._per_axis
        if per_axis is not None:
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
                return _Stop(f"{res.reason} ({names})", r, res.in_difficulty)
            qdot, cut = res.qdot, res.in_difficulty

        lo_l, hi_l, inv_v = chain._lists
        if self.respect_velocity_limits:
            qdot = _velocity_scaled(qdot, inv_v)

        clamped = _NONE
        q_new = q + qdot * dt
        if self.hard_limits:
            if any(v > b or v < a for v, a, b in zip(q_new.tolist(), lo_l, hi_l)):
                # The thesis's stop rule at the hard limits: an axis about to cross lands
                # on its limit, the rest of its motion is redone in the null space (as the
                # per-axis method, eq 3.14, but at the limit itself); when that is not
                # possible the axes able to serve the task are all at their limits.
                if Pn is None:
                    Pn = null_projector(Wp, H)
                qdot, clamped, ok = _hard_limit_guard(
                    q, qdot, Pn, n - r, chain.lower, chain.upper, dt
                )
                if not ok and err >= precision:
                    names = ", ".join(chain.joint_names[k] for k in clamped)
                    reason = "every axis able to serve the task is at its limit: " + names
                    return _Stop(reason, r, cut)
                if self.respect_velocity_limits:
                    qdot = _velocity_scaled(qdot, inv_v)
                q_new = np.clip(q + qdot * dt, chain.lower, chain.upper)  # rounding only
        else:
            # method alone: still stop when no free axis can serve the task any more
            blocked = ((q >= chain.upper - 1e-9) & (qdot > 0)) | (
                (q <= chain.lower + 1e-9) & (qdot < 0)
            )
            if blocked.any() and err >= precision:
                serving = np.abs(H).max(axis=0) > 1e-9 * max(1.0, float(np.abs(H).max()))
                free = serving & ~blocked
                if not free.any() or _rank(H[:, free], tol) < r:
                    names = ", ".join(chain.joint_names[k] for k in np.flatnonzero(blocked))
                    reason = "every axis able to serve the task is at its limit: " + names
                    return _Stop(reason, r, cut)
        return _Solution(q_new, qdot, r, cut, clamped)

    @property
    def _terms(self) -> list:
        if isinstance(self.limits, GradientLimits):
            return [self._limit_term, *self.secondary]
        return self.secondary

    @property
    def _per_axis(self) -> PerAxisLimits | None:
        return self.limits if isinstance(self.limits, PerAxisLimits) else None

    def _stop(self, q_full, reason, e1=None, rank=0, cut=None, alpha=None):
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
            alpha,
        )
        return np.array(q_full, dtype=float, copy=True), TaskStatus.IMPOSSIBLE, info


@functools.lru_cache(maxsize=64)
def _one_axis(k: int) -> np.ndarray:
    """The read-only index array ``[k]`` (the lean tick's one cut axis), made once."""
    a = np.array([k])
    a.setflags(write=False)
    return a


def _velocity_scaled(qdot: np.ndarray, inv_vmax) -> np.ndarray:
    """Scale q̇ uniformly (direction kept) so every |q̇_i| ≤ its velocity limit
    (``inv_vmax``: the inverse limits, an array or a list of floats)."""
    if not qdot.size:
        return qdot
    m = max(abs(v) * w for v, w in zip(qdot.tolist(), inv_vmax))
    return qdot / m if m > 1.0 else qdot


def _hard_limit_guard(q, qdot, P, n_r, lower, upper, dt):
    """``(q̇', axes landed on a limit, ok)``: axes that would cross a limit during dt move
    exactly onto it, the difference being made up by null-space motion
    ``P[:, K] P[K, K]⁺ S`` (the form of eq 3.14 with the limit as target); not ok when
    p > n_r or the null space cannot do it (the task needs those axes).

    ``P[K, K]⁺`` by :func:`servo.linalg.pinv` with ``rcond = 1e-10``: P is a symmetric
    projector, so ``P[K, K] = P[:, K]ᵀ P[:, K]`` is a Gram matrix whose singular values
    are those of ``P[:, K]`` squared — 1e-10 drops the null-space directions below
    1e-5 σ_max of ``P[:, K]`` (RCOND's order; RCOND itself would be 1e-12 here): the
    threshold of :class:`servo.humanoid.limits.PerAxisLimits`' solve of the same form
    (``limits._PKK_RCOND``)."""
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
        out = qdot + P[:, K] @ (pinv(PKK, _PKK_RCOND)[0] @ S)  # 1e-10: see above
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
    """``(W⁺, rank)`` of the task matrix W = H (thesis eq 3.6): :func:`servo.linalg.pinv`."""
    return pinv(H, tol)


def _pinv_morph(H: np.ndarray, tol: float, mu_rel: float) -> tuple[np.ndarray, int]:
    """Damped ``(W⁺, rank)`` for a task morph (thesis eq 3.20's H3⁺, made continuous).

    A morph's H3 = L3·J gains directions whose singular value grows from 0 (the embedded
    rows weigh 1 − α: the 4 coincident points spreading, a sphere's size) or loses them
    (α → 0).  An exact pseudo-inverse commands the full velocity along such a direction
    the tick it crosses the rank threshold — a velocity jump.  Damping,
    ``σ / (σ² + μ²)`` with ``μ = mu_rel · σ_max`` (``mu_rel = μ0 √(α(1 − α))``, 0 at both
    ends: the first and last ticks are the exact pseudo-inverse), makes that velocity
    grow smoothly, since σ/μ → 0 as α → 1 or 0 (:func:`servo.linalg.pinv_damped`).
    """
    return pinv_damped(H, mu_rel, tol)


def _rank(A: np.ndarray, tol: float) -> int:
    return rank(A, tol)
