"""Control laws: visual tasks and the servo law (thesis §2.2–2.3).

Gains live in :mod:`servo.gains`, the priority cascade in :mod:`servo.redundancy`,
statuses in :mod:`servo.status`; this module re-exports them.

A :class:`VisualTask` is features + desired values + the choice of interaction
matrix (current ``L``, desired ``L*`` or mean ``½(L + L*)``, as ViSP's ``vpServo``)
+ a gain + a precision.  A :class:`Servo` turns it into a camera twist
``T = (v, ω)`` (camera frame, see :mod:`servo.se3`):

    T = −λ (W⁺ e1 + Σ_i P_i e2_i) − Σ_i P_i ∂e2_i/∂t − α W⁺ (∂s/∂t)_object      (thesis eq 2.13)

* ``e1 = s − s*`` (angles wrapped), ``W`` the chosen interaction matrix, ``W⁺`` its
  SVD pseudo-inverse (singular values below ``rcond·σ_max`` dropped);
* ``λ`` constant or adaptive, evaluated on ``‖W⁺ e1‖∞`` (ViSP's ``vpAdaptiveGain``);
* secondary tasks ``e2_i = w_i ∂h_i/∂r`` **cascaded by priority**: ``P_0 = I − W⁺W``
  and ``P_i = P_{i−1} − (P_{i−1} g_i)(P_{i−1} g_i)ᵀ / (g_iᵀ P_{i−1} g_i)``, so task i
  moves only in the null space of the primary task and of the tasks above it
  (first order: ``W P_i = 0`` and ``g_jᵀ P_i = 0`` for j < i);
* tracking: the target's own feature motion ``(∂s/∂t)_object`` is compensated with
  weight α ∈ [0, 1] (thesis §2.2.4.2; α = 1 exact, α < 1 leaves a lag on purpose);
* saturation: the whole twist is scaled by one factor when any |v_i| > v_max or
  |ω_i| > ω_max (ViSP's ``vpRobot::saturateVelocities``).

Statuses (:class:`TaskStatus`): CONVERGED when ``‖e1‖ < precision``; IMPOSSIBLE
when a feature is undefined (target behind the image plane, line through the
optical centre…; the twist is then zero), when image points leave the image by
more than ``margin`` or image lines miss it by more than ``margin``, when the
interaction matrix has lost rank and the error lies in the lost directions, or
(``Servo(stall_time=…)``, off by default) when ‖e1‖ made no 1 % progress for
``stall_time`` seconds; RUNNING otherwise.  Outputs never contain NaN.

Rank loss: the rank the task needs is that of L* when there is one (desired pose
cdMo or ``desired_interaction``), else the features' own generic rank
(:meth:`Feature.rank_hint <servo.features.Feature.rank_hint>`: 2 per point, 2 per
line, 3 for a sphere…, capped at 6) — never the first measured rank, which hides
a matrix rank-deficient from the start (two coincident points asked apart).  A
measured rank below it blocks the task when the part of e1 outside range(W),
``e1 − W W⁺ e1``, is above the precision and at least half of ‖e1‖: the law first
reduces what it can, then reports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .features import Feature, Point, Points, Stack
from .gains import AdaptiveGain, ConstantGain, as_gain
from .linalg import (
    CHOLESKY_PIVOT_RATIO,
    RCOND,
    cholesky_solve6,
    null_projector,
    pinv,
    pinv_small,
)
from .redundancy import SecondaryTask, Weighted, as_weighted, secondary_twist
from .status import ServoResult, TaskStatus

__all__ = [
    "TaskStatus",
    "ConstantGain",
    "AdaptiveGain",
    "VisualTask",
    "SecondaryTask",
    "Weighted",
    "Servo",
    "ServoResult",
    "pinv",
    "pinv_small",
    "saturate",
    "saturate_list",
]


# --------------------------------------------------------------------------- linear algebra
# ``pinv`` (SVD) and ``pinv_small`` (Cholesky fast path) live in :mod:`servo.linalg`, with
# the one threshold ``RCOND``; re-exported here under their historical names.


def saturate(twist: np.ndarray, v_max: float | None, w_max: float | None) -> np.ndarray:
    """Scale the whole twist by one factor so that |v_i| ≤ v_max and |ω_i| ≤ ω_max."""
    scale = 1.0
    if v_max is not None:
        m = float(np.max(np.abs(twist[:3])))
        if m > v_max:
            scale = max(scale, m / v_max)
    if w_max is not None:
        m = float(np.max(np.abs(twist[3:])))
        if m > w_max:
            scale = max(scale, m / w_max)
    return twist / scale if scale > 1.0 else twist


def saturate_list(v: list, v_max: float | None, w_max: float | None) -> list:
    """:func:`saturate` of a twist as a list of 6 floats, in floats (the fused step's:
    the same bits -- the maxima of absolute values are exact, ``m / v_max`` and each
    ``v_i / scale`` one IEEE division as numpy's --, without its ~10 numpy calls); a
    twist with a NaN or an infinity goes through :func:`saturate` itself (Python's
    ``max`` and numpy's differ on NaN)."""
    v0, v1, v2, w0, w1, w2 = v
    mv = max(abs(v0), abs(v1), abs(v2))
    mw = max(abs(w0), abs(w1), abs(w2))
    if not _isfinite(mv + mw):
        return saturate(np.array(v), v_max, w_max).tolist()
    scale = 1.0
    if v_max is not None and mv > v_max:
        scale = max(scale, mv / v_max)
    if w_max is not None and mw > w_max:
        scale = max(scale, mw / w_max)
    if scale > 1.0:
        return [v0 / scale, v1 / scale, v2 / scale, w0 / scale, w1 / scale, w2 / scale]
    return v


# --------------------------------------------------------------------------- task
_MODES = ("current", "desired", "mean")
_FUSED = (Points, Point)  # feature types with the fused scalar step (Servo.compute)
_RUNNING, _CONVERGED, _IMPOSSIBLE = TaskStatus.RUNNING, TaskStatus.CONVERGED, TaskStatus.IMPOSSIBLE
# bound once: the fused step reads them every call
_ndarray, _array, _isfinite, _sqrt = np.ndarray, np.array, math.isfinite, math.sqrt
_SHAPE44 = (4, 4)
_new_result = object.__new__
_TAN30 = math.tan(math.radians(30.0))


class VisualTask:
    """Features + desired values + interaction-matrix choice + gain + precision.

    ``desired`` is either the desired pose ``cdMo`` (4×4: s* and L* are computed
    there, as ViSP does with the desired depths) or the vector s* (then
    ``desired_interaction`` must be given for the "desired"/"mean" modes).
    ``precision`` is on ‖e‖ (converged when ``e·e < precision²``).  ``image`` is the
    image half-extent (x_max, y_max) in normalised coordinates (default: a 60°
    horizontal field of view at 4:3) and ``margin`` how far (normalised units)
    image points may go beyond it before the task is IMPOSSIBLE (``None``: no check).
    """

    def __init__(
        self,
        features: Feature | Sequence[Feature],
        desired,
        interaction: str = "current",
        gain=0.5,
        precision: float = 1e-2,
        margin: float | None = 0.5,
        image: tuple[float, float] = (_TAN30, 0.75 * _TAN30),
        desired_interaction: np.ndarray | None = None,
        rcond: float = RCOND,
    ):
        if isinstance(features, Feature):
            self.features = features
        else:
            self.features = Stack(list(features))
        if interaction not in _MODES:
            raise ValueError(f"interaction must be one of {_MODES}, got {interaction!r}")
        self.mode = interaction
        self.gain = as_gain(gain)
        if not (math.isfinite(precision) and precision > 0):
            raise ValueError(f"precision must be a finite number > 0, got {precision!r}")
        self.precision = float(precision)
        if margin is not None and not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be a number >= 0 or None, got {margin!r}")
        if not (len(image) == 2 and all(math.isfinite(v) and v > 0 for v in image)):
            raise ValueError(f"image must be the half-extent (x_max, y_max) > 0, got {image!r}")
        self.margin = None if margin is None else float(margin)
        self.image = (float(image[0]), float(image[1]))
        self._bounds = np.array(self.image) + (0.0 if margin is None else self.margin)
        self._xy_max = tuple(self._bounds.tolist())
        self.rcond = float(rcond)
        self.L_star: np.ndarray | None = None
        self._L_star_list: tuple | None = None  # (L_star, rows, point_rows): _L_star_cache
        self.expected_rank: int | None = None
        self.set_desired(desired, desired_interaction)

    def set_desired(self, desired, desired_interaction=None) -> None:
        """Change s* (and L*): a desired pose cdMo (4×4) or a vector s*."""
        d = np.asarray(desired, dtype=float)
        k = self.features.size
        if d.shape == (4, 4):
            self.s_star, self.L_star = self.features.value_and_interaction(d)
            self.s_star = np.array(self.s_star)
        elif d.shape == (k,):
            self.s_star = d.copy()
            if desired_interaction is not None:
                L = np.asarray(desired_interaction, dtype=float)
                if L.shape != (k, 6):
                    raise ValueError(f"desired_interaction must be ({k}, 6), got {L.shape}")
                self.L_star = L
        else:
            raise ValueError(
                f"desired must be a 4x4 pose cdMo or a vector of {k} feature values, "
                f"got shape {d.shape}"
            )
        if not np.all(np.isfinite(self.s_star)):
            raise ValueError("desired feature values must be finite")
        if self.mode != "current" and self.L_star is None:
            raise ValueError(
                f"interaction={self.mode!r} needs L*: give the desired pose cdMo "
                "or desired_interaction"
            )
        # Rank the task needs: measured on L* when there is one, else derived from the
        # features (2 per point, … capped at 6) -- not from the first measured rank,
        # which hides a matrix that is rank-deficient from the start.
        if self.L_star is not None:
            self.expected_rank = pinv(self.L_star, self.rcond)[1]
        else:
            self.expected_rank = int(self.features.rank_hint())
        self._Wpinv_const = None
        if self.mode == "desired":
            self._Wpinv_const = pinv_small(self.L_star, self.rcond)

    def _L_star_cache(self) -> tuple:
        """``(L*, L* as nested lists, point_rows)`` for the current ``L_star`` array
        (``point_rows``: :meth:`Points.point_rows_of` of it, for the fused mean step)."""
        hit = self._L_star_list
        if hit is None or hit[0] is not self.L_star:
            rows = self.L_star.tolist()
            hit = self._L_star_list = (self.L_star, rows, Points.point_rows_of(rows))
        return hit

    def error(self, s) -> np.ndarray:
        """e1 = s − s* (angles wrapped)."""
        return self.features.error(s, self.s_star)

    def matrix(self, L_current: np.ndarray) -> np.ndarray:
        """W: L (current), L* (desired) or ½(L + L*) (mean)."""
        if self.mode == "current":
            return L_current
        if self.mode == "desired":
            return self.L_star
        return 0.5 * (L_current + self.L_star)

    def out_of_image(self, pts: np.ndarray, lines: np.ndarray | None = None) -> str | None:
        """Reason string when image points (m, 2) leave the image by more than the margin,
        or image lines (m, 2) as (ρ, θ) miss it by more than the margin.

        A line ``x cos θ + y sin θ = ρ`` meets the rectangle [−a, a]×[−b, b] (the image
        grown by the margin) iff ``|ρ| ≤ a |cos θ| + b |sin θ|`` (the rectangle's support
        function in the direction θ; at most the half-diagonal ``√(a² + b²)``)."""
        if self.margin is None:
            return None
        xm, ym = self._bounds.tolist()
        if pts.size and any(abs(x) > xm or abs(y) > ym for x, y in pts.tolist()):
            return f"features outside the image beyond the margin ({self.margin})"
        if lines is not None and lines.size:
            for rho, th in lines.tolist():
                if abs(rho) > xm * abs(math.cos(th)) + ym * abs(math.sin(th)):
                    return f"line outside the image beyond the margin ({self.margin})"
        return None


# --------------------------------------------------------------------------- servo
class Servo:
    """Visual servoing law, thesis eq 2.13 with a priority cascade (see module docstring).

    ``secondary`` lists secondary tasks in priority order (highest first), each a
    :class:`SecondaryTask` or ``Weighted(task, weight)`` / ``(task, weight)``.
    ``cascade=False`` sums them all in the primary task's null space (the thesis).

    ``stall_time`` (s, default None = off): the task becomes IMPOSSIBLE ("no progress")
    when ‖e1‖ has not decreased by ``stall_progress`` (1 %) of its value at the last
    progress for ``stall_time`` seconds of the ``t`` given to :meth:`compute` -- the
    last-resort rule for tasks stuck at a non-zero error (a local minimum, a rank loss
    the rank test cannot see).  The clock restarts on :meth:`reset`, when s* changes
    or when ``t`` goes back.  Leave it off for tracking with α < 1, whose error
    settles on a lag on purpose.
    """

    def __init__(
        self,
        task: VisualTask,
        secondary: Sequence = (),
        alpha: float = 1.0,
        v_max: float | None = None,
        w_max: float | None = None,
        cascade: bool = True,
        stall_time: float | None = None,
        stall_progress: float = 0.01,
    ):
        if not isinstance(task, VisualTask):
            raise ValueError("Servo needs a VisualTask")
        if stall_time is not None and not (math.isfinite(stall_time) and stall_time > 0):
            raise ValueError(f"stall_time must be a number > 0 or None, got {stall_time!r}")
        if not (math.isfinite(stall_progress) and 0 < stall_progress < 1):
            raise ValueError(f"stall_progress must be in (0, 1), got {stall_progress!r}")
        self.stall_time = None if stall_time is None else float(stall_time)
        self.stall_progress = float(stall_progress)
        self.reset()
        if not (0.0 <= alpha <= 1.0):
            raise ValueError(f"alpha must be in [0, 1], got {alpha!r}")
        for name, v in (("v_max", v_max), ("w_max", w_max)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a number > 0 or None, got {v!r}")
        self.task = task
        self.secondary = [as_weighted(s) for s in secondary]
        self.alpha = float(alpha)
        self.v_max, self.w_max = v_max, w_max
        self.cascade = bool(cascade)

    def reset(self) -> None:
        """Forget the progress history of the stall rule."""
        self._stall_ref: float | None = None  # ‖e‖ at the last 1 % progress
        self._stall_t = 0.0  # when it was
        self._stall_s_star: np.ndarray | None = None  # s* it was measured for

    def _stalled(self, norm: float, t: float) -> bool:
        """Stall rule (see the class docstring): True when no progress for stall_time."""
        s_star = self.task.s_star
        if (
            self._stall_ref is None
            or s_star is not self._stall_s_star
            or t < self._stall_t
            or norm < (1.0 - self.stall_progress) * self._stall_ref
        ):
            self._stall_ref, self._stall_t, self._stall_s_star = norm, t, s_star
            return False
        return t - self._stall_t >= self.stall_time

    def compute(
        self,
        cMo: np.ndarray | list,
        t: float = 0.0,
        cMw: np.ndarray | None = None,
        v_obj: np.ndarray | None = None,
        dsdt: np.ndarray | None = None,
    ) -> ServoResult:
        """Twist for the camera at pose ``cMo`` (object/target in camera frame): a 4×4
        array, or its rows as lists of floats (``cMo.tolist()``, e.g.
        :func:`servo.se3.inv_rows`: the same result, no array made for the fused step).

        ``cMw`` (world in camera frame) is passed to the secondary tasks (default
        ``cMo``); ``v_obj`` is the target's twist in the camera frame (tracking,
        see :func:`servo.features.object_twist_in_camera`) or ``dsdt`` directly the
        feature motion it causes.

        **The fused step.**  The commonest step — image points (:class:`Points`,
        :class:`Point`), the current or mean interaction matrix, no secondary task, no
        tracking — runs in scalar code, written inline here (it is the camera law's
        per-step cost, thesis §2.2.3): projection, e1, the normal equations
        ``(WᵀW) x = Wᵀ e1`` and one Cholesky solve whose pivots are also the rank test
        (:func:`servo.linalg.pinv_small`'s: ``min r_ii > CHOLESKY_PIVOT_RATIO · max
        r_ii``), fused in :meth:`Points.least_squares` (current ``W = L``: the sums and
        :func:`servo.linalg.cholesky_solve6`'s solve written for the points' G) or
        :meth:`Points.normal_equations_mean` + :func:`~servo.linalg.cholesky_solve6`
        (mean ``W = ½(L + L*)``, the director's cameras); then ``x = W⁺ e1`` (full
        column rank) and ``T = −λ x`` (eq 2.13 without secondary terms).  No matrix
        and no pseudo-inverse is formed: the result's s and e1 are built on first
        access.  Same result as the general path below (checked by the tests), which
        decides when a point is behind the image plane, W is rank-deficient or
        ill-conditioned, or cMo is not finite.
        """
        task = self.task
        feats = task.features
        if (
            dsdt is None
            and v_obj is None
            and type(feats) in _FUSED
            and not self.secondary
            and ((type(cMo) is _ndarray and cMo.shape == _SHAPE44)
                 or (type(cMo) is list and len(cMo) == 4))
        ):
            if TYPE_CHECKING:  # type(feats) in _FUSED: Points or its subclass Point
                assert isinstance(feats, Points)
            rows = cMo.tolist() if type(cMo) is _ndarray else cMo
            mode = task.mode
            sol = None
            if mode == "current":
                sol = feats.least_squares(rows, task.s_star.tolist(), task._xy_max)
            elif mode == "mean":  # W = ½(L + L*): its normal equations summed row by row
                _, L_rows, point_rows = task._L_star_cache()
                values = []  # the image points, as the sums compute them (the result's s)
                ne = feats.normal_equations_mean(
                    rows, task.s_star.tolist(), L_rows, task._xy_max, values, point_rows
                )
                if ne is not None:
                    x = cholesky_solve6(ne[0], ne[1])
                    if x is not None:
                        sol = (*x, ne[2], ne[3])
            if sol is not None:
                x0, x1, x2, x3, x4, x5, lo, hi, e2, inside = sol
                # else the general path decides on the rank loss, validates cMo or reports
                # the non-finite twist
                if lo > CHOLESKY_PIVOT_RATIO * hi and _isfinite(e2 + x0 + x1 + x2 + x3 + x4 + x5):
                    gain = task.gain
                    if type(gain) is ConstantGain:  # λ does not depend on ‖W⁺e1‖∞
                        lam = gain.lam
                    else:
                        x_inf = max(abs(x0), abs(x1), abs(x2), abs(x3), abs(x4), abs(x5))
                        lam = float(gain(x_inf))
                    nl = -lam  # (−λ)·x_i: the floats of −λ x_i
                    v = [nl * x0, nl * x1, nl * x2, nl * x3, nl * x4, nl * x5]
                    if self.v_max is not None or self.w_max is not None:
                        v = saturate_list(v, self.v_max, self.w_max)
                    status, reason = _RUNNING, ""
                    if e2 < task.precision * task.precision:
                        status = _CONVERGED
                    elif not inside and task.margin is not None:
                        status = _IMPOSSIBLE
                        reason = f"features outside the image beyond the margin ({task.margin})"
                    else:
                        if task.expected_rank is None:
                            task.expected_rank = 6
                        if self.stall_time is not None and self._stalled(_sqrt(e2), float(t)):
                            status = _IMPOSSIBLE
                            reason = (
                                f"no progress: ‖e‖ did not decrease by "
                                f"{100 * self.stall_progress:g} % in {self.stall_time:g} s"
                            )
                    r = _new_result(_FusedResult)  # no __init__: the fields set here
                    r.twist = _array(v)
                    r.twist_list = v  # (the same floats: a caller moving by them)
                    r._source = (feats, rows, task.s_star)  # s and e1 built only if asked for
                    if mode == "mean":
                        r._values = values  # (project_rows' floats: not computed again)
                    r.status = status
                    r.reason = reason
                    r.gain = lam
                    r.secondary = {}
                    r._e2 = e2
                    return r
        cMo = np.asarray(cMo, dtype=float)
        if cMo.shape != (4, 4) or not math.isfinite(cMo.sum()):
            raise ValueError("cMo must be a finite 4x4 homogeneous matrix")
        s, Lc, bad, img = feats.evaluate(cMo)
        e = feats.error(s, task.s_star) if feats.angular else s - task.s_star
        if bad:
            return ServoResult(np.zeros(6), e, s, TaskStatus.IMPOSSIBLE, bad)

        W = task.matrix(Lc)
        if task.mode == "desired":
            Wp, rank = task._Wpinv_const
        else:
            Wp, rank = pinv_small(W, task.rcond)
        if task.expected_rank is None:  # a VisualTask subclass that did not set it
            task.expected_rank = rank
        x = Wp @ e
        lam = float(task.gain(max(map(abs, x.tolist()))))
        T = -lam * x
        if dsdt is None and v_obj is not None:  # (∂s/∂t)_object = −L v_obj
            dsdt = -(Lc @ np.asarray(v_obj, dtype=float).reshape(6))
        if dsdt is not None and self.alpha > 0.0:
            T = T - self.alpha * (Wp @ np.asarray(dsdt, dtype=float).reshape(-1))

        contrib = {}
        if self.secondary:
            P0 = null_projector(Wp, W)
            cMw_ = cMo if cMw is None else np.asarray(cMw, dtype=float)
            T2, contrib = secondary_twist(P0, self.secondary, cMw_, t, lam, self.cascade)
            T = T + T2
        T = saturate(T, self.v_max, self.w_max)
        if not math.isfinite(T @ T):
            return ServoResult(
                np.zeros(6), e, s, TaskStatus.IMPOSSIBLE, "non-finite twist", lam, rank
            )

        if e @ e < task.precision**2:
            return ServoResult(T, e, s, TaskStatus.CONVERGED, "", lam, rank, contrib)
        lines = feats.image_lines(cMo)
        off = task.out_of_image(img, lines if lines.size else None)
        if off:
            return ServoResult(T, e, s, TaskStatus.IMPOSSIBLE, off, lam, rank, contrib)
        if task.expected_rank is not None and rank < task.expected_rank:
            # blocking when the error's part outside range(W) is above the precision and
            # at least half of the error (a part the law cannot reduce, dominant)
            residual = e - W @ x
            r2 = residual @ residual
            if r2 > task.precision**2 and r2 >= 0.25 * (e @ e):
                reason = (
                    f"rank loss: interaction matrix rank {rank} < {task.expected_rank} "
                    "and the error lies in the lost directions"
                )
                return ServoResult(T, e, s, TaskStatus.IMPOSSIBLE, reason, lam, rank, contrib)
        if self.stall_time is not None and self._stalled(math.sqrt(e @ e), float(t)):
            reason = (
                f"no progress: ‖e‖ did not decrease by {100 * self.stall_progress:g} % "
                f"in {self.stall_time:g} s"
            )
            return ServoResult(T, e, s, TaskStatus.IMPOSSIBLE, reason, lam, rank, contrib)
        return ServoResult(T, e, s, TaskStatus.RUNNING, "", lam, rank, contrib)




class _FusedResult(ServoResult):
    """A :class:`ServoResult` of the fused step (:meth:`Servo.compute` sets its fields:
    ``twist``, ``status``, ``reason``, ``gain``, ``secondary``, and ``_source``, ``_e2``):
    same fields; the twist is an array at once (every caller reads it), the value s and
    the error e1 = s − s* are recomputed from the step's pose on first access
    (:meth:`Points.project_rows`, the same floats) — a caller reading only the twist does
    not pay for them."""

    _error = None  # class defaults: set on the instance only when computed or assigned
    _value: np.ndarray | None = None
    _values: list | None = None  # s as the mean step's sums computed it, when they did
    _source: tuple  # (Points, cMo rows, s*): s and e1 are recomputed on demand
    _e2: float  # ‖e1‖²
    twist_list: list  # the twist's 6 floats
    rank = 6

    def _get_error(self) -> np.ndarray:
        if self._error is None:
            self._error = self._get_value() - self._source[2]
        return self._error

    def _set_error(self, value) -> None:
        self._error = value

    def value_list(self) -> list[float]:
        """s as a list of floats (``value.tolist()``: the same floats, without making
        the array when it was not asked for; a new list)."""
        if self._value is not None:
            return self._value.tolist()
        if self._values is not None:
            return list(self._values)
        feats, rows, _ = self._source
        return feats.project_rows(rows)

    def _get_value(self) -> np.ndarray:
        if self._value is None:
            if self._values is not None:
                self._value = np.array(self._values)
            else:
                feats, rows, _ = self._source
                self._value = np.array(feats.project_rows(rows))
        return self._value

    def _set_value(self, value) -> None:
        self._value = value

    error = property(_get_error, _set_error)
    value = property(_get_value, _set_value)

    @property
    def error_norm(self) -> float:
        if self._error is not None:
            e = self._error
            return float(np.sqrt(e @ e))
        return math.sqrt(self._e2)
