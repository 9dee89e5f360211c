"""Kochanek–Bartels (TCB) splines and travelling along them (thesis Annex C).

A TCB spline interpolates keys P_0 … P_n. Each segment C_i(u), u ∈ [0, 1], between
P_i and P_{i+1} is a cubic Hermite curve (eq C.1)::

    C_i(u) = [u³ u² u 1] · H · [P_i, P_{i+1}, DD_i, DS_{i+1}]ᵀ
    H = [[2, -2, 1, 1], [-3, 3, -2, -1], [0, 0, 1, 0], [1, 0, 0, 0]]

with, at every key, an *incoming* tangent DS_i (end of segment i−1) and an *outgoing*
tangent DD_i (start of segment i) set by the key's tension t, continuity c and bias b
(eq C.2, C.3)::

    DS_i = (1−t)(1−c)(1+b)/2 · (P_i − P_{i−1}) + (1−t)(1+c)(1−b)/2 · (P_{i+1} − P_i)
    DD_i = (1−t)(1+c)(1+b)/2 · (P_i − P_{i−1}) + (1−t)(1−c)(1−b)/2 · (P_{i+1} − P_i)

t = c = b = 0 is the Catmull–Rom spline; c = 0 gives DS_i = DD_i (tangent continuity).
The end keys of an open curve use phantom keys P_{−1} = 2P_0 − P_1 and
P_{n+1} = 2P_n − P_{n−1}.

Timing. Segment i is given a duration N_i (Kochanek's "number of frames" on the
segment; by default proportional to its chord length). The curve's global parameter
s ∈ [0, 1] spends the fraction N_i / ΣN of itself on segment i. Since the speed on
either side of key i is DS_i / N_{i−1} and DD_i / N_i, unequal durations make the
speed jump; Kochanek's rescaling (Annex C, last equation)::

    DS_i ← DS_i · 2 N_{i−1} / (N_{i−1} + N_i)      DD_i ← DD_i · 2 N_i / (N_{i−1} + N_i)

makes both sides move at (DS_i or DD_i) · 2 / (N_{i−1} + N_i), so with c = 0 the speed is
continuous across keys.

:class:`SplineTravel` moves a point along the curve over a travel time, with a linear
or an ease-in/ease-out reparametrisation of time (Annex C, Fig C.2), optionally by arc
length (constant speed on the curve whatever the spacing of the keys), and lets the
travel time be changed while running without any jump in position.

Units: keys in metres (any dimension ≥ 1), time in seconds.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

HERMITE = np.array(
    [[2.0, -2.0, 1.0, 1.0], [-3.0, 3.0, -2.0, -1.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
)
"""Hermite basis matrix of thesis eq C.1 (rows: u³, u², u, 1)."""

_ARC_SAMPLES = 256


def _clip01(x: float) -> float:
    """``float(np.clip(x, 0.0, 1.0))`` of a float in plain float arithmetic: the same
    value (-0.0 and NaN kept, as numpy keeps them), without its ~5 us of call machinery."""
    if x != x:
        return x
    x = 0.0 if x < 0.0 else x
    return 1.0 if x > 1.0 else x


def _per_key(value, n_keys: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n_keys, float(arr))
    if arr.shape != (n_keys,):
        raise ValueError(f"{name} must be a scalar or one value per key ({n_keys}), "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def tcb_tangents(
    prev: np.ndarray, here: np.ndarray, nxt: np.ndarray, t: float, c: float, b: float
) -> tuple[np.ndarray, np.ndarray]:
    """Incoming and outgoing tangents (DS_i, DD_i) of one key — thesis Annex C, eq C.2, C.3."""
    d_in = here - prev
    d_out = nxt - here
    ds = 0.5 * (1 - t) * ((1 - c) * (1 + b) * d_in + (1 + c) * (1 - b) * d_out)
    dd = 0.5 * (1 - t) * ((1 + c) * (1 + b) * d_in + (1 - c) * (1 - b) * d_out)
    return ds, dd


class TCBSpline:
    """A Kochanek–Bartels spline through ``points`` (thesis Annex C).

    ``tension``, ``continuity``, ``bias``: scalars or one value per key, each in [−1, 1].
    ``durations``: per-segment durations N_i (> 0); ``"chord"`` (default) makes them
    proportional to the distance between consecutive keys, ``"uniform"`` makes them equal.
    ``speed_correction``: apply Kochanek's rescaling 2N_i/(N_{i−1}+N_i) of the tangents.
    ``closed``: the curve loops back to its first key.
    """

    def __init__(
        self,
        points: Sequence[Sequence[float]] | np.ndarray,
        tension: float | Sequence[float] = 0.0,
        continuity: float | Sequence[float] = 0.0,
        bias: float | Sequence[float] = 0.0,
        *,
        durations: str | Sequence[float] = "chord",
        speed_correction: bool = True,
        closed: bool = False,
    ) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] < 1:
            raise ValueError(f"points must be an (n ≥ 2, d) array of keys, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("points must be finite")
        n_keys = pts.shape[0]
        self.points = pts
        self.closed = bool(closed)
        self.tension = _per_key(tension, n_keys, "tension")
        self.continuity = _per_key(continuity, n_keys, "continuity")
        self.bias = _per_key(bias, n_keys, "bias")
        for name, arr in (("tension", self.tension), ("continuity", self.continuity),
                          ("bias", self.bias)):
            if np.any(np.abs(arr) > 1):
                raise ValueError(f"{name} values must lie in [-1, 1]")
        n_seg = n_keys if self.closed else n_keys - 1
        seg_end = np.roll(pts, -1, axis=0)[:n_seg]
        chords = np.linalg.norm(seg_end - pts[:n_seg], axis=1)
        if isinstance(durations, str):
            if durations == "chord":
                if np.any(chords <= 1e-12):
                    raise ValueError("two consecutive keys coincide: chord durations undefined")
                dur = chords.copy()
            elif durations == "uniform":
                dur = np.ones(n_seg)
            else:
                raise ValueError(
                    f"durations must be 'chord', 'uniform' or a list, got {durations!r}")
        else:
            dur = np.asarray(durations, dtype=float)
            if dur.shape != (n_seg,) or not np.all(np.isfinite(dur)) or np.any(dur <= 0):
                raise ValueError(f"durations must be {n_seg} positive numbers")
        self.durations = dur
        self._knots = np.concatenate([[0.0], np.cumsum(dur)]) / dur.sum()
        self.speed_correction = bool(speed_correction)
        self._ds, self._dd = self._tangents()
        # per-segment Hermite coefficient matrices: C_i(u) = [u³ u² u 1] @ coef[i]
        geo = np.stack(
            [pts[:n_seg], seg_end, self._dd[:n_seg], np.roll(self._ds, -1, axis=0)[:n_seg]], axis=1
        )
        self._coef = np.einsum("ij,sjd->sid", HERMITE, geo)
        #: the coefficients and knots as float lists (:meth:`point`) of a curve in 3-D
        #: (einsum sums the four terms of a 1-D curve in another order: numpy decides)
        self._coef_f = self._coef.tolist() if pts.shape[1] == 3 else None
        self._knots_f = self._knots.tolist()
        self._build_arclength()

    # --------------------------------------------------------------- construction
    def _tangents(self) -> tuple[np.ndarray, np.ndarray]:
        pts, n = self.points, self.points.shape[0]
        if self.closed:
            prev, nxt = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
        else:
            prev = np.vstack([2 * pts[0] - pts[1], pts[:-1]])
            nxt = np.vstack([pts[1:], 2 * pts[-1] - pts[-2]])
        ds = np.empty_like(pts)
        dd = np.empty_like(pts)
        for i in range(n):
            ds[i], dd[i] = tcb_tangents(
                prev[i], pts[i], nxt[i], self.tension[i], self.continuity[i], self.bias[i]
            )
        if self.speed_correction:
            dur = self.durations
            for i in range(n):
                if self.closed:
                    n_in, n_out = dur[i - 1], dur[i % len(dur)]
                elif i == 0:
                    n_in = n_out = dur[0]
                elif i == n - 1:
                    n_in = n_out = dur[-1]
                else:
                    n_in, n_out = dur[i - 1], dur[i]
                ds[i] *= 2 * n_in / (n_in + n_out)
                dd[i] *= 2 * n_out / (n_in + n_out)
        return ds, dd

    def _build_arclength(self) -> None:
        s = np.linspace(0.0, 1.0, _ARC_SAMPLES * self.n_segments + 1)
        p = self.evaluate(s)
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        self._arc_s = s
        self._arc_len = np.concatenate([[0.0], np.cumsum(steps)])
        self._length = float(self._arc_len[-1])  # (:attr:`length`, read every step)
        # the table as float lists for :meth:`_parameter_at_length_f` (numpy's interp
        # of one value), when its lengths strictly increase (else np.interp decides)
        self._arc_f = (self._arc_len.tolist(), s.tolist()) if bool(
            np.all(steps > 0.0)) else None

    # ----------------------------------------------------------------- queries
    @property
    def n_segments(self) -> int:
        return self._coef.shape[0]

    @property
    def dim(self) -> int:
        return self.points.shape[1]

    @property
    def knots(self) -> np.ndarray:
        """Global parameter value s of each key (0 … 1)."""
        return self._knots.copy()

    @property
    def length(self) -> float:
        """Arc length of the curve (m), from a dense polyline (256 chords per segment)."""
        return self._length

    def tangents(self) -> tuple[np.ndarray, np.ndarray]:
        """(DS, DD): incoming and outgoing tangents per key, after speed correction."""
        return self._ds.copy(), self._dd.copy()

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.clip(s, 0.0, 1.0)
        seg = np.clip(np.searchsorted(self._knots, s, side="right") - 1, 0, self.n_segments - 1)
        width = self._knots[seg + 1] - self._knots[seg]
        u = (s - self._knots[seg]) / width
        return seg, u

    def point(self, s: float) -> list[float]:
        """The point at one global parameter ``s`` (clamped to [0, 1]) as floats: what
        :meth:`evaluate` gives, in plain float arithmetic -- the same operations in the
        same order (the segment by bisection as ``searchsorted(side="right") - 1``,
        ``u = (s - knot) / width``, ``u**3``, ``u*u`` as numpy's square, and
        einsum's sum ``0 + b0 c0 + b1 c1 + b2 c2 + b3 c3``), so the same bits
        (tests/test_servo_spline.py compares them); a curve in 3-D (numpy's path
        otherwise)."""
        if self._coef_f is None:
            return self.evaluate(np.float64(s)).tolist()
        s = float(s)
        if not math.isfinite(s):
            raise ValueError("spline parameter must be finite")
        s = _clip01(s)
        k = self._knots_f
        seg = bisect_right(k, s) - 1
        last = len(self._coef_f) - 1
        seg = 0 if seg < 0 else last if seg > last else seg
        u = (s - k[seg]) / (k[seg + 1] - k[seg])
        b0, b1 = u**3, u * u
        (a0, a1, a2), (c0, c1, c2), (d0, d1, d2), (f0, f1, f2) = self._coef_f[seg]
        return [0.0 + b0 * a0 + b1 * c0 + u * d0 + 1.0 * f0,
                0.0 + b0 * a1 + b1 * c1 + u * d1 + 1.0 * f1,
                0.0 + b0 * a2 + b1 * c2 + u * d2 + 1.0 * f2]

    def evaluate(self, s) -> np.ndarray:
        """Point(s) at global parameter s ∈ [0, 1] (clamped); eq C.1 on the right segment."""
        if type(s) is float and self._coef_f is not None:  # one parameter: the same bits
            return np.array(self.point(s))
        s_arr = np.asarray(s, dtype=float)
        if not np.all(np.isfinite(s_arr)):
            raise ValueError("spline parameter must be finite")
        seg, u = self._locate(np.atleast_1d(s_arr))
        basis = np.stack([u**3, u**2, u, np.ones_like(u)], axis=1)
        out = np.einsum("ni,nid->nd", basis, self._coef[seg])
        return out[0] if s_arr.ndim == 0 else out

    def derivative(self, s) -> np.ndarray:
        """dC/ds at global parameter s (units: metres per unit of s)."""
        s_arr = np.asarray(s, dtype=float)
        seg, u = self._locate(np.atleast_1d(s_arr))
        basis = np.stack([3 * u**2, 2 * u, np.ones_like(u), np.zeros_like(u)], axis=1)
        width = self._knots[seg + 1] - self._knots[seg]
        out = np.einsum("ni,nid->nd", basis, self._coef[seg]) / width[:, None]
        return out[0] if s_arr.ndim == 0 else out

    def arclength(self, s) -> np.ndarray | float:
        """Arc length from the start to parameter s (m)."""
        out = np.interp(np.asarray(s, dtype=float), self._arc_s, self._arc_len)
        return float(out) if np.ndim(out) == 0 else out

    def parameter_at_length(self, length) -> np.ndarray | float:
        """Inverse of :meth:`arclength`: the parameter s where the arc length equals ``length``."""
        if type(length) is float and self._arc_f is not None:
            return self._parameter_at_length_f(length)
        out = np.interp(np.asarray(length, dtype=float), self._arc_len, self._arc_s)
        return float(out) if np.ndim(out) == 0 else out

    def _parameter_at_length_f(self, x: float) -> float:
        """``np.interp(x, arc_len, arc_s)`` of one float on strictly increasing lengths,
        as numpy computes it (``arr_interp``: the left / right values outside, the
        table's value on a sample or the last one, else ``slope * (x - x_j) + y_j``
        with ``slope = (y_j+1 - y_j) / (x_j+1 - x_j)``, the other end when that is NaN)."""
        xs, ys = self._arc_f
        if x != x:
            return x
        n = len(xs)
        j = bisect_right(xs, x) - 1
        if j < 0:
            return ys[0]
        if j >= n - 1:
            return ys[-1]
        if xs[j] == x:
            return ys[j]
        slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
        out = slope * (x - xs[j]) + ys[j]
        if out != out:
            out = slope * (x - xs[j + 1]) + ys[j + 1]
            if out != out and ys[j] == ys[j + 1]:
                out = ys[j]
        return out


# ------------------------------------------------------------------- timing
@dataclass(frozen=True)
class Linear:
    """Linear reparametrisation u = τ (Annex C: t = n / N)."""

    def __call__(self, tau: float) -> float:
        return _clip01(float(tau))

    def rate(self, tau: float) -> float:
        return 1.0 if 0.0 <= tau <= 1.0 else 0.0


@dataclass(frozen=True)
class EaseInOut:
    """Ease-in / ease-out reparametrisation (Annex C, Fig C.2 'slow-in/slow-out').

    Trapezoidal speed profile: the speed ramps up linearly over the first ``ease_in``
    fraction of the travel time, is constant, then ramps down over the last ``ease_out``
    fraction. u(τ) is C¹, u(0) = 0, u(1) = 1, u'(0) = u'(1) = 0 when both are > 0.
    """

    ease_in: float = 0.3
    ease_out: float = 0.3
    #: the cruise speed, set once by ``__post_init__`` (not compared, hashed or shown)
    _v: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a, b = self.ease_in, self.ease_out
        if not (0 <= a <= 1 and 0 <= b <= 1 and a + b <= 1):
            raise ValueError("ease_in and ease_out must be in [0, 1] with ease_in + ease_out ≤ 1")
        object.__setattr__(self, "_v", 1.0 / (1.0 - 0.5 * (a + b)))

    @property
    def _vmax(self) -> float:
        return self._v

    def __call__(self, tau: float) -> float:
        a, b, v = self.ease_in, self.ease_out, self._v
        tau = _clip01(float(tau))
        if tau < a:
            return 0.5 * v * tau * tau / a
        if tau <= 1.0 - b:
            return v * (tau - 0.5 * a)
        r = 1.0 - tau
        return 1.0 - 0.5 * v * r * r / b

    def rate(self, tau: float) -> float:
        a, b, v = self.ease_in, self.ease_out, self._vmax
        if tau < 0.0 or tau > 1.0:
            return 0.0
        if tau < a:
            return v * tau / a
        if tau <= 1.0 - b:
            return v
        return v * (1.0 - tau) / b


class SplineTravel:
    """A point travelling along a :class:`TCBSpline` over ``duration`` seconds.

    Progress τ ∈ [0, 1] grows linearly with time; ``timing`` maps it to the curve's
    progress u (``Linear()`` or ``EaseInOut(...)``); with ``by_arclength`` u is the fraction
    of the arc length travelled (constant speed whatever the spacing of the keys),
    otherwise it is the spline's own parameter s.

    :meth:`set_duration` changes the total travel time while running: τ is continuous at
    the change, so the position does not jump (the speed changes).
    """

    def __init__(
        self,
        spline: TCBSpline,
        duration: float,
        timing: Linear | EaseInOut | None = None,
        *,
        start_time: float = 0.0,
        by_arclength: bool = True,
    ) -> None:
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"travel duration must be positive seconds, got {duration}")
        self.spline = spline
        self.timing = timing if timing is not None else Linear()
        self.by_arclength = bool(by_arclength)
        self._t0 = float(start_time)
        self._tau0 = 0.0
        self._rate = 1.0 / float(duration)  # dτ/dt
        self._start = float(start_time)

    @property
    def end_time(self) -> float:
        return self._t0 + (1.0 - self._tau0) / self._rate

    def progress(self, t: float) -> float:
        """τ(t) ∈ [0, 1]."""
        return _clip01(float(self._tau0 + (t - self._t0) * self._rate))

    def set_duration(self, duration: float, t_now: float) -> None:
        """Make the whole travel last ``duration`` s (counted from its start) from ``t_now`` on.

        A duration already elapsed at ``t_now`` is refused (ValueError): the point would
        have to jump to the end.
        """
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"travel duration must be positive seconds, got {duration}")
        tau_now = self.progress(t_now)
        remaining = duration - (t_now - self._start)
        if remaining <= 0 and tau_now < 1.0:
            raise ValueError(
                f"duration {duration} s is already elapsed at t={t_now}: the point would jump"
            )
        self._t0, self._tau0 = float(t_now), tau_now
        self._rate = (1.0 - tau_now) / remaining if tau_now < 1.0 else 1.0

    def _s_of_u(self, u: float) -> float:
        if self.by_arclength:
            return float(self.spline.parameter_at_length(u * self.spline.length))
        return u

    def position(self, t: float) -> np.ndarray:
        """Point on the curve at time t (m)."""
        return np.array(self.position_f(t))

    def position_f(self, t: float) -> list[float]:
        """:meth:`position` as floats (the same bits: :meth:`TCBSpline.point`).
        :meth:`progress`, :meth:`EaseInOut.__call__`, :meth:`_s_of_u` and
        :meth:`TCBSpline.parameter_at_length`'s float path written in (a camera on rails
        asks every step)."""
        tau = _clip01(float(self._tau0 + (t - self._t0) * self._rate))
        tm = self.timing
        if type(tm) is EaseInOut:  # EaseInOut.__call__ written in (tau is clipped)
            a, v = tm.ease_in, tm._v
            if tau < a:
                u = 0.5 * v * tau * tau / a
            elif tau <= 1.0 - tm.ease_out:
                u = v * (tau - 0.5 * a)
            else:
                r = 1.0 - tau
                u = 1.0 - 0.5 * v * r * r / tm.ease_out
        else:
            u = tm(tau)
        sp = self.spline
        if not self.by_arclength:
            return sp.point(u)
        x = u * sp._length
        if type(x) is float and sp._arc_f is not None:
            return sp.point(sp._parameter_at_length_f(x))
        return sp.point(float(sp.parameter_at_length(x)))

    def velocity(self, t: float) -> np.ndarray:
        """d position / dt at time t (m/s); zero before the start and after the end."""
        tau_raw = self._tau0 + (t - self._t0) * self._rate
        if tau_raw < 0.0 or tau_raw > 1.0:
            return np.zeros(self.spline.dim)
        u = self.timing(tau_raw)
        du_dt = self.timing.rate(tau_raw) * self._rate
        s = self._s_of_u(u)
        d = self.spline.derivative(s)
        if self.by_arclength:
            speed = float(np.linalg.norm(d))
            if speed < 1e-12:
                return np.zeros(self.spline.dim)
            # ds/du = L / |dC/ds|
            return d * (self.spline.length / speed) * du_dt
        return d * du_dt
