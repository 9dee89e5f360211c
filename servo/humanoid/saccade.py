"""Ballistic saccades on the main sequence, evaluated analytically (thesis §3.6.1).

A servo integrated at the engine's tick (40 ms at 25 Hz) cannot move the eyes as
fast as a human: a 20° saccade lasts ≈ 70 ms, less than two ticks.  So the eyes are
not servoed: a saccade is a **ballistic profile** of the gaze direction, a closed-form
function of time evaluated wherever it is needed (at the tick, and at a finer step
for the recording) -- the head is servoed separately, more slowly, and the eye
angles are solved at every instant for the gaze direction in the head's frame, which
is the vestibulo-ocular reflex: while the head turns, the eyes counter-rotate and the
gaze stays on its target.

Human figures (written once here):

* **main sequence** ``D = D0 + k·A``: D0 = 20–30 ms, k = 2.2–2.7 ms/deg (Carpenter
  1988, *Movements of the Eyes*; Baloh et al. 1975).  Defaults: 25 ms + 2.4 ms/deg
  (a 20° saccade: 73 ms);
* the **velocity profile** is the parabola ``v(x) = 6 x (1 − x) A / D`` (position
  ``s(x) = 3x² − 2x³``, x = (t − t0)/D): peak ``1.5 A / D`` -- 10°: 306 °/s, 20°:
  411 °/s, 30°: 463 °/s (Bahill et al. 1975: 300–500 °/s).  The human peak velocity
  saturates (≈ 500 °/s, the main sequence's knee): from the amplitude where 1.5 A/D
  would pass :attr:`MainSequence.peak_cap_deg_s` (480 °/s, ≈ 34.5° with the
  defaults) the profile is a plateau at the cap with raised-cosine ramps
  (:func:`profile` with ``ramp`` r = 1 − A/(D·cap): its mean is (1 − r) of its peak).
  A velocity criterion (30 °/s, eye trackers) cuts ≈ 2 % of D at each end for a 20°
  saccade, so measured durations read ≈ D minus a few ms.

Eye angles (:mod:`servo.humanoid.model`): in the head frame (the ``eyes`` frame with
both eye joints at 0; camera axes x right, y down, z forward) the optical axis at
``eye_yaw`` ψ (+ left) and ``eye_pitch`` θ (+ up) is
``d = (−sin ψ cos θ, −sin θ, cos ψ cos θ)`` -- checked against Pinocchio in
``tests/test_saccades.py``; :func:`eye_angles` inverts it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MainSequence", "Saccade", "profile", "profile_rate", "eye_angles", "slerp"]


@dataclass(frozen=True)
class MainSequence:
    """Duration of a saccade from its amplitude: ``D = intercept_s + slope_s_per_deg·A``."""

    intercept_s: float = 0.025
    slope_s_per_deg: float = 0.0024
    peak_cap_deg_s: float = 480.0

    def __post_init__(self) -> None:
        for name in ("intercept_s", "slope_s_per_deg", "peak_cap_deg_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"MainSequence.{name} must be a finite number > 0, got {v!r}")

    def duration(self, amplitude_deg: float) -> float:
        """D (s) of a saccade of ``amplitude_deg`` (main sequence, Carpenter 1988)."""
        return self.intercept_s + self.slope_s_per_deg * abs(float(amplitude_deg))

    def ramp(self, amplitude_deg: float) -> float:
        """The profile's ramp share r (0: the parabola; module docstring)."""
        a = abs(float(amplitude_deg))
        mean = a / self.duration(a)
        if 1.5 * mean <= self.peak_cap_deg_s:
            return 0.0
        return min(0.5, max(0.0, 1.0 - mean / self.peak_cap_deg_s))

    def peak_velocity(self, amplitude_deg: float) -> float:
        """Peak angular speed (deg/s): 1.5 A / D, at most the cap."""
        a = abs(float(amplitude_deg))
        r = self.ramp(a)
        return (1.5 if r == 0.0 else 1.0 / (1.0 - r)) * a / self.duration(a)


def profile(x: float, ramp: float = 0.0) -> float:
    """Share of the amplitude covered at x = (t − t0)/D (0 before, 1 after): ``3x² −
    2x³`` (``ramp`` 0), else a plateau with raised-cosine ramps over ``ramp`` of D at
    each end (module docstring)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if ramp <= 0.0:
        return x * x * (3.0 - 2.0 * x)
    if x > 0.5:
        return 1.0 - profile(1.0 - x, ramp)
    peak = 1.0 / (1.0 - ramp)
    if x < ramp:
        return peak * (0.5 * x - ramp / (2.0 * math.pi) * math.sin(math.pi * x / ramp))
    return peak * (x - 0.5 * ramp)


def profile_rate(x: float, ramp: float = 0.0) -> float:
    """d profile / dx: the velocity profile in units of A / D (0 outside [0, 1])."""
    if not 0.0 < x < 1.0:
        return 0.0
    if ramp <= 0.0:
        return 6.0 * x * (1.0 - x)
    peak = 1.0 / (1.0 - ramp)
    y = min(x, 1.0 - x)
    return peak * (0.5 - 0.5 * math.cos(math.pi * y / ramp)) if y < ramp else peak


def slerp(u0: np.ndarray, u1: np.ndarray, p: float) -> np.ndarray:
    """Great-circle interpolation of unit vectors (p = 0 → u0, 1 → u1); antipodal
    vectors (no unique circle) go straight to u1."""
    c = float(u0 @ u1)
    if c > 1.0 - 1e-12 or p >= 1.0:
        return u1
    if c < -1.0 + 1e-9:
        return u1 if p >= 0.5 else u0
    th = math.acos(c)
    s = math.sin(th)
    return (math.sin((1.0 - p) * th) / s) * u0 + (math.sin(p * th) / s) * u1


def eye_angles(R_head: np.ndarray, direction: np.ndarray) -> tuple[float, float]:
    """``(eye_yaw, eye_pitch)`` (rad) pointing the optical axis along ``direction``
    (a unit vector in the frame of ``R_head``, the eyes frame's rotation with both eye
    joints at 0) -- the inverse of the module docstring's d(ψ, θ)."""
    d = R_head.T @ direction
    pitch = math.asin(max(-1.0, min(1.0, -float(d[1]))))
    yaw = math.atan2(-float(d[0]), float(d[2]))
    return yaw, pitch


class Saccade:
    """One ballistic gaze shift from the direction ``g0`` toward a (possibly moving)
    target, starting at ``t0`` with amplitude ``amplitude_deg`` (the angle to the
    target at onset, which fixes the duration by the main sequence).

    :meth:`direction` ``(t, g_target)`` is the gaze at time t given the target's
    direction then: ``slerp(g0, g_target, profile((t − t0)/D))`` -- it lands on a
    moving target, and after the saccade it is the target's direction (pursuit).

    ``reach_deg`` (≤ the amplitude): how far the eyes can go in their orbits (a
    target beyond their range, the head carries the rest after the saccade -- a
    large gaze shift).  The saccade then covers ``reach_deg`` of the way on the main
    sequence of that amplitude."""

    __slots__ = ("t0", "g0", "amplitude_deg", "duration", "ramp", "share")

    def __init__(self, t0: float, g0: np.ndarray, amplitude_deg: float,
                 sequence: MainSequence | None = None, reach_deg: float | None = None):
        self.t0 = float(t0)
        self.g0 = np.asarray(g0, dtype=float) / max(float(np.linalg.norm(g0)), 1e-12)
        self.amplitude_deg = float(amplitude_deg)
        a = self.amplitude_deg if reach_deg is None else min(float(reach_deg), self.amplitude_deg)
        self.share = a / self.amplitude_deg if self.amplitude_deg > 1e-9 else 1.0
        seq = sequence or MainSequence()
        self.duration = seq.duration(a)
        self.ramp = seq.ramp(a)

    @property
    def end(self) -> float:
        return self.t0 + self.duration

    def in_flight(self, t: float) -> bool:
        return self.t0 < t < self.end

    def progress(self, t: float) -> float:
        """The profile's share covered at t (0 before the onset, 1 after the end)."""
        return profile((t - self.t0) / self.duration, self.ramp)

    def direction(self, t: float, g_target: np.ndarray) -> np.ndarray:
        p = profile((t - self.t0) / self.duration, self.ramp)
        if p >= 1.0:
            return g_target
        return slerp(self.g0, g_target, p * self.share)
