"""Eyelids: an opening level in [0, 1], random blinking, and a guided mode.

Thesis §6.2.1 (THESIS.md §2.3): the gaze layer exposes the eyelids as an opening
level 0..1 with either **random blinking at an adjustable frequency** or a
**guided** level (half-closed lids give a sulky look).

Human figures used for the defaults (documented here, once):

* spontaneous blink rate ≈ 17 blinks/min at rest, ≈ 26/min in conversation
  (Bentivoglio et al. 1997, *Mov. Disord.* 12:1028) — :data:`REST_BLINKS_PER_MIN`,
  :data:`CONVERSATION_BLINKS_PER_MIN`;
* a blink closes faster than it opens: down phase ≈ 70–100 ms, lids shut ≈ 30–50 ms,
  up phase ≈ 150–250 ms (Evinger et al. 1991, *Invest. Ophthalmol.* 32:387) —
  :class:`BlinkShape`.

Blinks are a **jittered clock**: the n-th blink of a run of period T = 60 / rate
starts at n T + j_n, j_n drawn uniformly in ±0.35 T (never closer than the
refractory time to the previous one), so a minute holds the requested number of
blinks within one (±6 % at 17/min; a renewal process of exponential gaps would
give ±25 %, one standard deviation, which an animator sees as "it blinks 12/min"
-- issue 9 measured exactly that).  A blink triggered by the gaze
(:meth:`Eyelids.blink`, e.g. at a large gaze shift: Evinger et al. 1994, *Exp.
Brain Res.* 100:337, gaze-evoked blinks) happens when the clock's next blink is
due within T/2 and takes its place: blinks gather at gaze shifts, the rate stays
the configured one.
All randomness comes from the seeded :class:`numpy.random.Generator` given to
the constructor: same seed, same dt sequence → the same lids bit for bit.

Pose convention (for renderers): angles are the elevation of each lid margin
above the optical axis, in radians, in the ``eyes`` optical frame (z forward,
x right, y down); a lid rotates about the eyes' x axis, positive = up. The
upper lid also follows part of the eyes' vertical rotation (lid–eye coupling),
so a character looking down lowers its lids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REST_BLINKS_PER_MIN = 17.0
CONVERSATION_BLINKS_PER_MIN = 26.0

#: Guided presets: name → opening level.
PRESETS = {"open": 1.0, "wide": 1.0, "relaxed": 0.8, "sulky": 0.5, "sleepy": 0.3, "closed": 0.0}


@dataclass(frozen=True)
class BlinkShape:
    """Timing of one blink, seconds: close, hold shut, open (close < open)."""

    close_s: float = 0.08
    shut_s: float = 0.04
    open_s: float = 0.20

    def __post_init__(self) -> None:
        for name in ("close_s", "shut_s", "open_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"BlinkShape.{name} must be a finite duration >= 0, got {v!r}")
        if not self.close_s < self.open_s:
            raise ValueError("a blink closes faster than it opens: need close_s < open_s")

    @property
    def total_s(self) -> float:
        return self.close_s + self.shut_s + self.open_s

    def closure(self, t: float) -> float:
        """Closure fraction (0 open … 1 shut) ``t`` seconds after blink onset.

        Smooth (cosine) ramps: the lid starts and stops gently; the down ramp lasts
        ``close_s``, the up ramp ``open_s``."""
        if t < 0.0 or t >= self.total_s:
            return 0.0
        if t < self.close_s:
            return 0.5 - 0.5 * np.cos(np.pi * t / self.close_s)
        t -= self.close_s
        if t < self.shut_s:
            return 1.0
        t -= self.shut_s
        return 0.5 + 0.5 * np.cos(np.pi * t / self.open_s)


@dataclass(frozen=True)
class LidPose:
    """Lid margins' elevation above the optical axis (rad, + up, about eyes' x)."""

    upper: float
    lower: float


class Eyelids:
    """Eyelid state: a guided base opening, modulated by random blinks.

    ``opening`` is 1 for wide open, 0 for shut. In *random* mode blinks start at
    ``rate_per_min`` on average; in *guided* mode (:meth:`guide`) the base level
    is set by the caller (e.g. 0.5 = sulky) and blinking may continue or stop.
    The base level moves toward its target at most ``lid_speed`` per second so a
    guided change is a motion, not a jump.
    """

    # Lid margin elevations (deg) for the open and shut lids; lids meet at -8°.
    UPPER_OPEN_DEG = 35.0
    LOWER_OPEN_DEG = -30.0
    MEET_DEG = -8.0
    #: fraction of the eyes' pitch the upper lid follows (lid–eye coupling)
    UPPER_FOLLOWS_PITCH = 0.7

    def __init__(
        self,
        rng: np.random.Generator,
        rate_per_min: float = REST_BLINKS_PER_MIN,
        shape: BlinkShape | None = None,
        refractory_s: float = 0.6,
        lid_speed: float = 2.0,
    ) -> None:
        if not isinstance(rng, np.random.Generator):
            raise TypeError("Eyelids needs a seeded numpy.random.Generator (np.random.default_rng)")
        self.rng = rng
        self.shape = shape or BlinkShape()
        if not (np.isfinite(refractory_s) and refractory_s >= self.shape.total_s):
            raise ValueError(
                f"refractory_s must be >= one blink ({self.shape.total_s:.2f} s), "
                f"got {refractory_s!r}"
            )
        if not (np.isfinite(lid_speed) and lid_speed > 0.0):
            raise ValueError(f"lid_speed must be > 0 (opening units per second), got {lid_speed!r}")
        self.refractory_s = float(refractory_s)
        self.lid_speed = float(lid_speed)
        self.time = 0.0
        self.base = 1.0
        self.target = 1.0
        self.blinking = True
        self.blinks = 0
        self._blink_start: float | None = None
        self._clock0 = 0.0  # the clock's origin (reset by set_rate)
        self._slot = 0  # index of the clock's next blink
        self.set_rate(rate_per_min)
        self._next_blink = self._draw_gap()

    # -- control --------------------------------------------------------------------
    def set_rate(self, rate_per_min: float) -> None:
        """Mean blink rate (blinks per minute); 0 stops random blinking."""
        rate = float(rate_per_min)
        if not np.isfinite(rate) or rate < 0.0:
            raise ValueError(f"blink rate must be a finite number >= 0, got {rate_per_min!r}")
        if rate > 0.0 and 60.0 / rate <= self.refractory_s:
            raise ValueError(
                f"blink rate {rate:g}/min is too fast for a {self.refractory_s:g} s refractory "
                f"period (max {60.0 / self.refractory_s:.0f}/min)"
            )
        self.rate_per_min = rate
        self._clock0, self._slot = self.time, 0
        if hasattr(self, "_next_blink"):
            self._next_blink = self._draw_gap()

    def guide(self, level: float | str, blinking: bool = True) -> None:
        """Guided mode: the lids go to ``level`` (0..1 or a preset name such as
        ``"sulky"``) and stay there; ``blinking`` keeps or stops random blinks."""
        if isinstance(level, str):
            if level not in PRESETS:
                raise ValueError(f"unknown eyelid preset {level!r}; known: {sorted(PRESETS)}")
            level = PRESETS[level]
        level = float(level)
        if not (np.isfinite(level) and 0.0 <= level <= 1.0):
            raise ValueError(f"eyelid opening must be in [0, 1], got {level!r}")
        self.target = level
        self.blinking = bool(blinking)

    def release(self) -> None:
        """Back to random mode: lids wide open, random blinking on."""
        self.guide(1.0, blinking=True)

    def blink(self, force: bool = False) -> bool:
        """A gaze-evoked blink now (e.g. at a large gaze shift), when the clock's next
        blink is due within half a period: it takes that one's place (the rate stays
        the configured one).  ``force``: blink now whatever the clock (an extra
        blink; so is any blink without random blinking).  Returns whether the lids
        started a blink."""
        if self._blink_start is not None:
            return False
        due = self._next_blink - self.time < 0.5 * self._period()
        if not (due or force or self.rate_per_min <= 0.0 or not self.blinking):
            return False
        self._start_blink(replaces=due)
        return True

    # -- simulation -----------------------------------------------------------------
    def step(self, dt: float) -> float:
        """Advance by ``dt`` seconds; return the opening level in [0, 1]."""
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite time > 0, got {dt!r}")
        self.time += dt
        delta = self.target - self.base
        # min(max()) on floats is np.clip bit for bit (bounds not NaN; every tick)
        self.base += float(min(max(delta, -self.lid_speed * dt), self.lid_speed * dt))
        if self._blink_start is not None and self.time - self._blink_start >= self.shape.total_s:
            self._blink_start = None
        if self._blink_start is None and self.time >= self._next_blink:
            if self.blinking and self.rate_per_min > 0.0:
                self._start_blink(replaces=True)
            else:
                self._slot += 1
                self._next_blink = self._draw_gap()
        return self.opening

    @property
    def closure(self) -> float:
        """Blink closure now (0 no blink … 1 shut)."""
        if self._blink_start is None:
            return 0.0
        return float(self.shape.closure(self.time - self._blink_start))

    @property
    def opening(self) -> float:
        """Opening level in [0, 1] = guided base × (1 − blink closure)."""
        return float(min(max(self.base * (1.0 - self.closure), 0.0), 1.0))  # np.clip

    def pose(self, eye_pitch: float = 0.0) -> LidPose:
        """Lid margins (rad, + up) for the current opening; ``eye_pitch`` is the
        eyes' elevation (rad, + up) that the upper lid partly follows."""
        return self.pose_for(self.opening, eye_pitch)

    @classmethod
    def pose_for(cls, opening: float, eye_pitch: float = 0.0) -> LidPose:
        """Lid angles for an opening level: open angles at 1, meeting at 0."""
        if not (np.isfinite(opening) and 0.0 <= opening <= 1.0):
            raise ValueError(f"opening must be in [0, 1], got {opening!r}")
        if not np.isfinite(eye_pitch):
            raise ValueError("eye_pitch must be finite")
        meet = np.radians(cls.MEET_DEG)
        follow = cls.UPPER_FOLLOWS_PITCH * float(eye_pitch) * opening
        upper = meet + opening * (np.radians(cls.UPPER_OPEN_DEG) - meet) + follow
        lower = meet + opening * (np.radians(cls.LOWER_OPEN_DEG) - meet)
        return LidPose(upper=float(max(upper, lower)), lower=float(lower))

    # -- internals ------------------------------------------------------------------
    def _start_blink(self, replaces: bool = True) -> None:
        self._blink_start = self.time
        self.blinks += 1
        if replaces:
            self._slot += 1
            self._next_blink = self._draw_gap()
        self._next_blink = max(self._next_blink, self.time + self.refractory_s)

    def _period(self) -> float:
        return 60.0 / self.rate_per_min if self.rate_per_min > 0.0 else float("inf")

    def _draw_gap(self) -> float:
        """The clock's next blink onset (absolute time): slot n at t0 + (n + 1) T +
        U(-0.35 T, 0.35 T), at least the refractory time after the last onset."""
        if self.rate_per_min <= 0.0:
            return float("inf")
        T = self._period()
        t = self._clock0 + (self._slot + 1) * T + float(self.rng.uniform(-0.35, 0.35)) * T
        last = self._blink_start if self._blink_start is not None else -np.inf
        return max(t, last + self.refractory_s, self.time)
