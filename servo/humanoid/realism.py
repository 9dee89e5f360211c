"""Realism of the gaze motion (thesis §3.6, eq 3.29–3.30; §1.10 of THESIS.md).

* **Least-effort rest posture** (eq 3.29–3.30): the secondary task
  ``h = ½ α Σ (q_i − q_i^rest)²``, ``e2 = α (q − q^rest)`` with ``q^rest`` the
  mid-range of each joint's limits — :class:`RestPosture`, a joint-space term the
  :class:`~servo.humanoid.gaze.GazeServo` projects into the null space of the
  visual task, so a long tracking keeps a natural posture instead of drifting
  (Fig 3.21).
* **Eye–head coordination and the vestibulo-ocular reflex** (§3.6.1):
  :class:`EyeHeadCoordinator`. A gaze shift is a *saccade*: the eyes lead (the
  head is weighted out of the solution, or given only its human share), then the
  VOR re-centres the eyes in the null space of the gaze task while the head
  carries the gaze — the image error stays ≈ 0 while the head moves (Robinson
  1964, thesis Fig 3.20).
* **Human statistics of gaze shifts** (documented here, once):

  - saccade *main sequence*: duration ≈ 20–30 ms + 2.2–2.7 ms per degree
    (Carpenter 1988, *Movements of the Eyes*; Baloh et al. 1975), *as measured*
    with a velocity criterion (gaze faster than 30°/s, :func:`saccade_durations`).
    Our shifts follow a minimum-jerk profile whose planned span D(A) includes its
    slow start and end, which such a criterion does not count; the planned defaults
    of :class:`SaccadeParams` (30 ms + 2.6 ms/deg) therefore measure ≈ 24 ms +
    2.4 ms/deg, inside the human ranges (checked in the tests and the ``eye_head``
    experiment);
  - eye-in-head within ≈ ±35° (the customary oculomotor range; Guitton & Volle
    1987) — the eyes' share of a shift is capped there;
  - the head takes a growing share of shifts above ≈ 20° (Freedman & Sparks 1997:
    head contribution ≈ 0 below ≈ 20°, slope ≈ 0.6 above) — :func:`head_share`;
  - angular speeds capped at human limits: eye ≤ 700°/s (main-sequence
    saturation), neck ≤ 300°/s, trunk ≤ 60°/s — :class:`HumanSpeedLimits`,
    applied by scaling the whole velocity (the gain is reduced, the direction kept).

Angles: the **gaze** is the world direction of the eyes' optical axis (z of the
``eyes`` frame); eye-in-head angles are the ``eye_yaw`` / ``eye_pitch`` joints
(positive = left / up, :mod:`servo.humanoid.model`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from servo.features import Point
from servo.humanoid.gaze import GazeServo, PointInfo
from servo.humanoid.model import EYE_JOINTS, ROOT_JOINTS
from servo.law import TaskStatus
from servo.linalg import null_projector, pinv
from servo.se3 import inv

#: rank threshold of the saccade split's ``(H Wm^½)⁺``: √1e-9 ≈ 3.2e-5, the decision the
#: split has made since its first version on the Gram matrix ``G = H Wm Hᵀ`` with
#: ``rcond = 1e-9`` (σ(G) = σ(H Wm^½)²; no reason was recorded for 1e-9), kept.  It only
#: matters for a degenerate view: over the shifts of ``tools/experiments/eye_head.py``
#: (``shift`` at 5, 20, 40, 60 and 90°, 1 s at dt = 1 ms) σ_min/σ_max of ``H Wm^½``
#: stays ≥ 0.97, and this form's ``H⁺_w`` equals the Gram form's within 7e-16 (relative).
_SPLIT_RCOND = math.sqrt(1e-9)

__all__ = [
    "RestPosture",
    "SaccadeParams",
    "HumanSpeedLimits",
    "head_share",
    "cap_speeds",
    "human_paced_step",
    "EyeHeadCoordinator",
    "GazeShiftInfo",
    "gaze_direction",
    "saccade_durations",
    "fit_main_sequence",
]


# ----------------------------------------------------------------- rest posture
class RestPosture:
    """Least-effort posture, thesis eq 3.29–3.30: ``e2 = α (q − q^rest)``.

    ``rest``: ``"mid"`` (the thesis: mid-range of each joint's limits), ``"zero"``
    (the URDF's neutral, upright for human.urdf), or an array over the chain's
    joints. ``joints``: the names the term acts on (default every rotation of the
    chain; root translations are never "postures"). ``alpha`` sets how strongly the
    body is pulled back (1/s once multiplied by the servo's gain).

    It is a :class:`~servo.humanoid.gaze.JointTask`: ``gradient(q, chain, t)``.
    Restricted to the eyes (:meth:`vor`) it is the thesis's vestibulo-ocular reflex
    (§3.6.3: a rest posture "defined only for the eyes"): in the null space of the
    gaze task the eyes return to centre and the neck carries the gaze.
    """

    @classmethod
    def vor(cls, alpha: float = 2.0) -> RestPosture:
        """The VOR term of thesis §3.6.3: eyes pulled to centre (0), nothing else."""
        return cls(alpha=alpha, rest="zero", joints=EYE_JOINTS, name="vor")

    def __init__(
        self,
        alpha: float = 0.5,
        rest: str | Sequence[float] = "mid",
        joints: Sequence[str] | None = None,
        name: str = "rest_posture",
    ) -> None:
        alpha = float(alpha)
        if not (np.isfinite(alpha) and alpha >= 0.0):
            raise ValueError(f"alpha must be a finite number >= 0, got {alpha!r}")
        if isinstance(rest, str) and rest not in ("mid", "zero"):
            raise ValueError(f"rest must be 'mid', 'zero' or an array, got {rest!r}")
        self.alpha = alpha
        self.rest = rest
        self.joints = None if joints is None else tuple(joints)
        self.name = name

    def rest_of(self, chain) -> np.ndarray:
        """q^rest over the chain's joints."""
        if isinstance(self.rest, str):
            if self.rest == "mid":
                r = 0.5 * (np.asarray(chain.lower) + np.asarray(chain.upper))
            else:
                r = np.zeros(chain.n)
        else:
            r = np.asarray(self.rest, dtype=float).reshape(-1)
            if r.shape != (chain.n,) or not np.all(np.isfinite(r)):
                raise ValueError(f"rest must have {chain.n} finite entries for {chain.name!r}")
        return np.where(self.mask(chain), r, 0.0)

    def mask(self, chain) -> np.ndarray:
        names = list(chain.joint_names)
        if self.joints is None:
            return np.array([n not in ROOT_JOINTS[:3] for n in names])
        unknown = [j for j in self.joints if j not in names]
        if unknown:
            raise ValueError(f"rest posture joints {unknown} are not in chain {chain.name!r}")
        return np.array([n in self.joints for n in names])

    def gradient(self, q, chain, t: float = 0.0) -> np.ndarray:
        """e2 = ∂h/∂q = α (q − q^rest) on the selected joints, 0 elsewhere (eq 3.30)."""
        q = np.asarray(q, dtype=float).reshape(-1)
        m = self.mask(chain)
        return np.where(m, self.alpha * (q - self.rest_of(chain)), 0.0)

    def cost(self, q, chain) -> float:
        """h = ½ α Σ (q_i − q_i^rest)² (eq 3.29)."""
        q = np.asarray(q, dtype=float).reshape(-1)
        d = np.where(self.mask(chain), q - self.rest_of(chain), 0.0)
        return 0.5 * self.alpha * float(d @ d)

    def distance(self, q, chain) -> float:
        """‖q − q^rest‖ (rad) over the selected joints: the "distance to rest"."""
        q = np.asarray(q, dtype=float).reshape(-1)
        return float(np.linalg.norm(np.where(self.mask(chain), q - self.rest_of(chain), 0.0)))


# ----------------------------------------------------------------- human statistics
@dataclass(frozen=True)
class SaccadeParams:
    """Gaze-shift timing and split (human figures, see the module docstring).

    ``duration = intercept_s + slope_s_per_deg × amplitude`` is the planned span of
    the minimum-jerk profile (see the module docstring for how it measures); the head's share of the
    shift is 0 below ``head_threshold_deg`` and grows with ``head_slope`` above;
    the eyes never take more than ``eye_range_deg`` of a shift."""

    intercept_s: float = 0.030
    slope_s_per_deg: float = 0.0026
    head_threshold_deg: float = 20.0
    head_slope: float = 0.6
    eye_range_deg: float = 35.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"SaccadeParams.{name} must be a finite number >= 0, got {v!r}")
        if self.eye_range_deg <= 0 or self.head_slope > 1:
            raise ValueError("eye_range_deg must be > 0 and head_slope <= 1")

    def duration(self, amplitude_deg: float) -> float:
        """Main sequence: D = D0 + d·A (s)."""
        return self.intercept_s + self.slope_s_per_deg * abs(float(amplitude_deg))


def head_share(amplitude_deg: float, params: SaccadeParams, eye_range_deg: float | None = None):
    """Fraction of a gaze shift carried by the head *during* the shift.

    0 below the threshold, ``head_slope (A − A0) / A`` above, and never less than
    what keeps the eyes within their range: ``1 − eye_range / A``."""
    A = abs(float(amplitude_deg))
    if A <= 1e-9:
        return 0.0
    rng = (
        params.eye_range_deg if eye_range_deg is None else min(eye_range_deg, params.eye_range_deg)
    )
    share = params.head_slope * max(0.0, A - params.head_threshold_deg) / A
    return float(np.clip(max(share, 1.0 - rng / A), 0.0, 1.0))


@dataclass(frozen=True)
class HumanSpeedLimits:
    """Peak angular speeds (deg/s) of a human: eyes, neck, trunk (module docstring)."""

    eye_deg_s: float = 700.0
    neck_deg_s: float = 300.0
    trunk_deg_s: float = 60.0
    translation_m_s: float = 1.5

    def __post_init__(self) -> None:
        for name in ("eye_deg_s", "neck_deg_s", "trunk_deg_s", "translation_m_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ValueError(f"HumanSpeedLimits.{name} must be a finite number > 0, got {v!r}")

    def for_chain(self, chain) -> np.ndarray:
        """Per-joint caps (rad/s or m/s) over a chain's joints, also ≤ the URDF's."""
        caps = []
        for n in chain.joint_names:
            if n in EYE_JOINTS:
                c = np.radians(self.eye_deg_s)
            elif n in ROOT_JOINTS[:3]:
                c = self.translation_m_s
            elif any(k in n.lower() for k in ("cervical", "neck", "head")):
                c = np.radians(self.neck_deg_s)
            else:
                c = np.radians(self.trunk_deg_s)
            caps.append(c)
        return np.minimum(np.array(caps), np.asarray(chain.velocity_limit, dtype=float))


def cap_speeds(qdot, caps) -> np.ndarray:
    """Scale the whole joint velocity by one factor so |q̇_i| ≤ cap_i (the gain is
    capped; the direction of motion — hence the task — is kept)."""
    qdot = np.asarray(qdot, dtype=float)
    m = float(np.max(np.abs(qdot) / np.asarray(caps, dtype=float))) if qdot.size else 0.0
    return qdot / m if m > 1.0 else qdot


def human_paced_step(servo, q_full, dt: float, t: float, speeds: HumanSpeedLimits | None = None):
    """One :meth:`GazeServo.step` with its joint speeds capped to human limits.

    The servo's own step only respects the URDF's velocity limits; this re-applies
    its velocity ``info.qdot`` scaled by :func:`cap_speeds` (one factor for the whole
    chain: a lower gain, same direction, thesis §3.6 "gains capped to human angular
    speed limits"). Returns ``(q_new, status, info)`` like the servo."""
    chain = servo.chain  # (a tick does not change it: a transition's is set when made)
    caps = _chain_caps(speeds or _DEFAULT_SPEEDS, chain)
    floats = _CAPS_FLOATS.get(id(caps))
    if floats is not None and floats[0] is not caps:
        floats = None
    lean: PointInfo | None = None
    if floats is not None and type(servo) is GazeServo:
        # a lean tick (the head's point and line) then makes no configuration and
        # gives its velocities and starting joint values as lists (made here, below)
        q_new, status, info = servo.step(q_full, dt, t, build=False)
        if q_new is None and isinstance(info, PointInfo):
            lean = info
    else:
        q_new, status, info = servo.step(q_full, dt, t)
    q0 = ql = None
    if lean is not None:  # (both lists always made by such a tick)
        ql, q0 = lean.qdot_list(), lean.q_start
    else:
        qd = info.qdot
    if lean is not None or (
            floats is not None and type(qd) is np.ndarray
            and qd.dtype == np.float64 and qd.shape == caps.shape
            and type(q_full) is np.ndarray and q_full.dtype == np.float64
            and q_full.ndim == 1):
        # the same arithmetic on Python floats (every head tick; numpy's calls cost more
        # than the numbers): the caps all > 0, the limits none ±0 (np.clip on arrays
        # and min/max differ only on a tie of signed zeros), NaN kept as numpy keeps it
        cl = floats[1]  # type: ignore[index]
        if ql is None:
            ql = qd.tolist()
        r = [abs(v) / c for v, c in zip(ql, cl)]
        m = max(r) if r else 0.0
        if m > 1.0 and not math.isnan(sum(r)):  # np.max: NaN if any is NaN
            ql = [v / m for v in ql]
        lo_l, hi_l, _ = chain._lists
        if q0 is None:
            q0 = chain._q_pick(q_full.tolist()) if len(ql) > 1 else chain.get(q_full).tolist()
        qc = [min(max(a + v * dt, lo), hi) for a, v, lo, hi in zip(q0, ql, lo_l, hi_l)]
        qdot_l = [(c - a) / dt for c, a in zip(qc, q0)]
        if type(info) is PointInfo:
            info.set_qdot_list(qdot_l, q0, qc)  # made into an array when read
        else:
            info.qdot = np.array(qdot_l)
        out = q_full.copy()
        out[chain.q_index] = qc
        return out, status, info
    qdot = cap_speeds(qd, caps)
    q0 = chain.get(q_full)
    q_chain = np.clip(q0 + qdot * dt, chain.lower, chain.upper)
    info.qdot = (q_chain - q0) / dt
    return chain.set(q_full, q_chain), status, info


_DEFAULT_SPEEDS = HumanSpeedLimits()
#: (limits, id(chain)) -> (chain, its caps): a gaze servo's caps, computed once
_CAPS: dict = {}
#: id(caps) -> (caps, as floats) when human_paced_step may use floats (see there)
_CAPS_FLOATS: dict = {}
#: [(speeds, chain, caps)] of the last _chain_caps call
_LAST_CAPS: list = [None]


def _chain_caps(speeds: HumanSpeedLimits, chain) -> np.ndarray:
    """:meth:`HumanSpeedLimits.for_chain`, remembered per chain (the chain is kept
    with its caps, so an id is never mistaken for another chain's); the last answer
    first, by identity (hashing the frozen limits costs more than the rest)."""
    last = _LAST_CAPS[0]
    if last is not None and last[0] is speeds and last[1] is chain:
        return last[2]
    caps = _chain_caps_kept(speeds, chain)
    _LAST_CAPS[0] = (speeds, chain, caps)
    return caps


def _chain_caps_kept(speeds: HumanSpeedLimits, chain) -> np.ndarray:
    hit = _CAPS.get((speeds, id(chain)))
    if hit is not None and hit[0] is chain:
        return hit[1]
    if len(_CAPS) > 256:
        _CAPS.clear()
    caps = speeds.for_chain(chain)
    caps.setflags(write=False)
    _CAPS[(speeds, id(chain))] = (chain, caps)
    if len(_CAPS_FLOATS) > 256:
        _CAPS_FLOATS.clear()
    if (caps.ndim == 1 and bool(np.all(caps > 0.0))
            and not bool(np.any(chain.lower == 0.0) or np.any(chain.upper == 0.0))):
        _CAPS_FLOATS[id(caps)] = (caps, caps.tolist())  # human_paced_step's float path
    return caps


# ----------------------------------------------------------------- eye–head
def gaze_direction(oMeyes) -> np.ndarray:
    """World direction of the optical axis (z of the eyes frame)."""
    return np.asarray(oMeyes, dtype=float)[:3, 2].copy()


def _angle(a, b) -> float:
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))


def _slerp(u0, u1, p, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Great-circle interpolation of unit vectors; for opposite vectors the circle
    goes round the ``up`` axis (a turn, not a somersault)."""
    u0 = np.asarray(u0, dtype=float)
    u1 = np.asarray(u1, dtype=float)
    th = _angle(u0, u1)
    if th < 1e-9:
        return u1.copy()
    axis = np.cross(u0, u1)
    n = float(np.linalg.norm(axis))
    if n < 1e-9:  # opposite directions: turn about up (or any axis ⟂ u0)
        axis = np.asarray(up, dtype=float) - (np.dot(up, u0)) * u0
        if np.linalg.norm(axis) < 1e-9:
            axis = np.cross(u0, (1.0, 0.0, 0.0) if abs(u0[0]) < 0.9 else (0.0, 0.0, 1.0))
        n = float(np.linalg.norm(axis))
    k = axis / n
    a = p * th  # Rodrigues: rotate u0 about k by a
    return u0 * np.cos(a) + np.cross(k, u0) * np.sin(a) + k * np.dot(k, u0) * (1 - np.cos(a))


def _min_jerk(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


@dataclass(frozen=True)
class GazeShiftInfo:
    """One tick of :class:`EyeHeadCoordinator`."""

    status: TaskStatus  # RUNNING, CONVERGED (gaze on target, eyes centred), IMPOSSIBLE
    phase: str  # "saccade", "vor" (head catching up, eyes re-centring) or "fixation"
    gaze_error_rad: float  # angle between the optical axis and the real target
    image_error: float  # ‖s − s*‖ of the (virtual) target
    qdot: np.ndarray
    amplitude_deg: float
    duration_s: float
    head_share: float
    reason: str = ""


class EyeHeadCoordinator:
    """Gaze shifts with eyes leading and the VOR (thesis §3.6.1, Fig 3.20).

    Law (thesis eq 3.4–3.8 with a weighted pseudo-inverse): with H = L·J(q) of a
    point feature on a *virtual target* and ``Wm = diag(w)`` joint weights,
    ``H⁺_w = Wm Hᵀ (H Wm Hᵀ)⁺`` — computed as ``Wm^½ (H Wm^½)⁺`` (the same matrix:
    ``A⁺ = Aᵀ (A Aᵀ)⁺`` for any A, Penrose 1955, with ``A = H Wm^½``) by
    :func:`servo.linalg.pinv` (threshold :data:`_SPLIT_RCOND`), whose 2-row closed form
    builds ``A Aᵀ = H Wm Hᵀ`` itself (handed G, it would build ``G Gᵀ``: the condition
    number squared) — and

        q̇ = −H⁺_w (λ e1 + ∂s/∂t) − λ_v (I − H⁺_w H) e2_vor

    * during a saccade (duration D(A), main sequence) the virtual target travels
      from the current gaze line to the target along a great circle with a
      minimum-jerk profile (a polar interpolation around the eyes, cf. §3.4.2.3),
      its known motion ∂s/∂t is fed forward, the eyes have weight 1, the neck the
      weight giving it its human :func:`head_share`, the trunk 0; the VOR is off
      (suppressed during saccades, as in humans);
    * afterwards the target is the real one, every joint has weight 1 and the VOR
      term ``e2 = (q_eye − 0)`` on the eye joints (a rest posture on the eyes only,
      thesis §3.6.3) turns the eyes back to centre in the null space of the gaze
      task: the head carries the gaze, the image error stays ≈ 0.

    Speeds are capped to :class:`HumanSpeedLimits`. ``step`` reads the full body's
    q and returns ``(q_new, info)``; ``info.status`` is CONVERGED once the gaze is
    within ``precision_deg`` of the target with the eyes re-centred, IMPOSSIBLE (no
    motion, a reason) when the target ends up behind the eyes — beyond what the
    chain can turn to.
    """

    def __init__(
        self,
        humanoid,
        chain="5dof",
        gain: float = 60.0,
        vor_gain: float = 6.0,
        params: SaccadeParams | None = None,
        speeds: HumanSpeedLimits | None = None,
        precision_deg: float = 0.5,
    ) -> None:
        self.h = humanoid
        self.precision = float(np.radians(precision_deg))
        self.chain = humanoid.chain(chain) if isinstance(chain, str) else chain
        names = list(self.chain.joint_names)
        missing = [j for j in EYE_JOINTS if j not in names]
        if missing:
            raise ValueError(f"eye–head coordination needs the eye joints; chain lacks {missing}")
        for nm, g in (("gain", gain), ("vor_gain", vor_gain)):
            if not (np.isfinite(g) and g >= 0):
                raise ValueError(f"{nm} must be a finite number >= 0, got {g!r}")
        self.gain = float(gain)
        self.vor_gain = float(vor_gain)
        self.params = params or SaccadeParams()
        self.caps = (speeds or HumanSpeedLimits()).for_chain(self.chain)
        self.is_eye = np.array([n in EYE_JOINTS for n in names])
        self.is_neck = np.array(
            [any(k in n.lower() for k in ("cervical", "neck", "head")) for n in names]
        )
        lim = np.degrees(np.minimum(np.abs(self.chain.lower), self.chain.upper)[self.is_eye])
        self.eye_range_deg = float(0.95 * lim.min())
        self.target: np.ndarray | None = None
        self._plan: tuple[float, np.ndarray, np.ndarray, float, float, float] | None = None

    def look_at(self, target, q_full, t: float) -> float:
        """Start a gaze shift to the 3D point ``target`` (world) at time t; returns
        its amplitude (deg)."""
        p = np.asarray(target, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError("target must be a finite 3D point (world)")
        oMe = self.h.eyes_pose(q_full)
        d = p - oMe[:3, 3]
        dist = float(np.linalg.norm(d))
        if dist < 1e-6:
            raise ValueError("target at the eyes' centre: no gaze direction")
        u0, u1 = gaze_direction(oMe), d / dist
        A = float(np.degrees(_angle(u0, u1)))
        D = self.params.duration(A)
        share = head_share(A, self.params, self.eye_range_deg)
        self.target = p
        self._plan = (float(t), u0, u1, dist, D, share)
        return A

    def _virtual(self, t: float, eye_pos: np.ndarray) -> np.ndarray:
        t0, u0, u1, dist, D, _ = self._plan
        p = _min_jerk((t - t0) / D) if D > 0 else 1.0
        return eye_pos + dist * _slerp(u0, u1, p, self.h.up)

    def step(self, q_full, dt: float, t: float):
        """One tick at time t (after which the body is at t + dt)."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0, got {dt!r}")
        if self._plan is None:
            raise ValueError("call look_at(target, q, t) before step")
        chain = self.chain
        t0, u0, u1, dist, D, share = self._plan
        oMe, J = chain.pose_and_jacobian(q_full)
        c = oMe[:3, 3]
        cMw = inv(oMe)  # [Rᵀ, −Rᵀ c]
        in_saccade = t < t0 + D
        if in_saccade:
            p_now = self._virtual(t, c)
            p_next = self._virtual(t + dt, c)
        else:
            p_now = p_next = self.target
        feat = Point(p_now)
        gaze_err = _angle(gaze_direction(oMe), self.target - c)
        A = float(np.degrees(_angle(u0, u1)))
        why = feat.degeneracy(cMw)
        if why:  # the (virtual) target went behind the eyes: out of the chain's reach
            info = GazeShiftInfo(
                TaskStatus.IMPOSSIBLE,
                "stopped",
                gaze_err,
                0.0,
                np.zeros(chain.n),
                A,
                D,
                share,
                why,
            )
            return np.array(q_full, dtype=float, copy=True), info
        s, L = feat.value_and_interaction(cMw)
        dsdt = (Point(p_next).value(cMw) - s) / dt
        H = L @ J
        if in_saccade:
            r = min(share, 0.999)
            w = np.where(self.is_eye, 1.0, np.where(self.is_neck, r / (1.0 - r), 0.0))
        else:
            w = np.ones(chain.n)
        sw = np.sqrt(w)  # Wm^½
        Hwp = sw[:, None] * pinv(H * sw, _SPLIT_RCOND)[0]  # Wm^½ (H Wm^½)⁺ = Wm Hᵀ (H Wm Hᵀ)⁺
        qdot = -Hwp @ (self.gain * s + dsdt)
        phase = "saccade"
        if not in_saccade:
            q = chain.get(q_full)
            e2 = np.where(self.is_eye, q, 0.0)
            P = null_projector(Hwp, H)  # eq 2.12
            qdot = qdot - self.vor_gain * (P @ e2)
            phase = "vor" if float(np.max(np.abs(q[self.is_eye]))) > np.radians(1.0) else "fixation"
        qdot = cap_speeds(qdot, self.caps)
        q_old = chain.get(q_full)
        q_new = np.clip(q_old + qdot * dt, chain.lower, chain.upper)
        if not in_saccade and gaze_err > self.precision and np.any(q_new != q_old + qdot * dt):
            # joints at their limits: does what is left still turn the gaze to the target?
            progress = float(s @ (H @ (q_new - q_old)))
            if progress > -1e-12 * max(float(s @ s), 1e-12):
                info = GazeShiftInfo(
                    TaskStatus.IMPOSSIBLE,
                    "stopped",
                    gaze_err,
                    float(np.linalg.norm(s)),
                    np.zeros(chain.n),
                    A,
                    D,
                    share,
                    "every joint able to turn the gaze to the target is at its limit",
                )
                return np.array(q_full, dtype=float, copy=True), info
        out = chain.set(q_full, q_new)
        status = (
            TaskStatus.CONVERGED
            if phase == "fixation" and gaze_err < self.precision
            else TaskStatus.RUNNING
        )
        info = GazeShiftInfo(status, phase, gaze_err, float(np.linalg.norm(s)), qdot, A, D, share)
        return out, info


# ----------------------------------------------------------------- measuring saccades
def saccade_durations(times, gaze_dirs, threshold_deg_s: float = 30.0) -> list[float]:
    """Durations (s) of the gaze movements in a recording: intervals where the gaze's
    angular speed exceeds ``threshold_deg_s`` (the usual velocity criterion of eye
    trackers). ``gaze_dirs`` (m, 3) world unit vectors at ``times`` (m,)."""
    t = np.asarray(times, dtype=float)
    g = np.asarray(gaze_dirs, dtype=float)
    if len(t) < 2 or g.shape != (len(t), 3):
        raise ValueError("need matching times (m,) and gaze directions (m, 3), m >= 2")
    ang = np.array([_angle(a, b) for a, b in zip(g[:-1], g[1:])])
    speed = np.degrees(ang) / np.diff(t)
    moving = speed > threshold_deg_s
    out, start = [], None
    for k, m in enumerate(moving):
        if m and start is None:
            start = k
        if not m and start is not None:
            out.append(float(t[k] - t[start]))
            start = None
    if start is not None:
        out.append(float(t[-1] - t[start]))
    return out


def fit_main_sequence(amplitudes_deg, durations_s) -> tuple[float, float]:
    """Least-squares line duration = intercept + slope · amplitude; returns
    (intercept ms, slope ms/deg)."""
    A = np.asarray(amplitudes_deg, dtype=float)
    D = np.asarray(durations_s, dtype=float) * 1000.0
    if A.shape != D.shape or A.size < 2:
        raise ValueError("need at least two (amplitude, duration) pairs")
    slope, intercept = np.polyfit(A, D, 1)
    return float(intercept), float(slope)


def float_caps_cached() -> int:
    """How many speed-cap vectors :func:`human_paced_step` holds as floats (its float
    path; 0: the numpy path runs next)."""
    return len(_CAPS_FLOATS)


def clear_float_caps() -> None:
    """Forget the float caps: the next :func:`human_paced_step` takes the numpy path
    for those caps (the two paths give the same bits; tests compare them)."""
    _CAPS_FLOATS.clear()
