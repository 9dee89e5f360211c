"""Locomotion driven by the gaze task (thesis §3.5, eq 3.25–3.28).

Two parts, as in the thesis:

1. **Root translation velocities from a secondary task** (§3.5.1, eq 3.25–3.26):
   :class:`DistanceKeeping` is the cost ``h = ½ (‖V(t) − H‖ − d)²`` (or, with a
   vector ``d``, ``h = ½ ‖d − (V(t) − H)‖²``) of the horizontal offset between the
   target V and the humanoid H; its gradient lives on the root translation joints
   only (``e2 = (∂h/∂x, ∂h/∂y, ∂h/∂z, 0, …)``), so the gaze servo's null-space
   projection makes it move the body without disturbing the image task.

2. **A locomotion module** (§3.5.2) turning the requested root velocity into leg
   motion: :class:`Locomotion`. Four directional walk cycles (forward, backward,
   side-step left, side-step right — :data:`CYCLES`, made here procedurally) are
   blended toward the requested direction (eq 3.27), the blend's mean speed
   (eq 3.28) is time-warped to the requested speed, and small requests are
   filtered out (dead zone + low-pass). Walking is a *disturbance* for the gaze
   servo, which re-synchronises from the body every tick (thesis Fig 3.3).

How a cycle becomes joint angles (our construction; the thesis used motion
capture blended by quaternions): a cycle is a footstep pattern — duration Δt_i,
displacement Δp_i of the body per cycle, swing height, stance width, duty factor
β (fraction of the cycle a foot is on the ground; right foot swings in
[β, 1), left foot half a cycle later; both on the ground in the two double-support
windows). A foot on the ground is **anchored in the world** where it landed; a
swinging foot travels from its lift-off point to the landing point predicted from
the current velocity (under its hip, half a stance ahead) along a minimum-jerk
path with a sine lift. The URDF's leg joints (hip Z/X/Y, knee Z, ankle Z/X) are
solved every tick on the foot frames, feet kept flat: in closed form (Kajita's
construction, :meth:`Locomotion._solve_leg_analytic`), by damped Gauss–Newton IK
(Pinocchio) only where the closed form does not apply. Because stance feet are
world-anchored, feet do not slide: the skate (horizontal world speed of a stance
foot, :func:`foot_skate`) is only the IK residual, and is measured, not assumed.

Conventions: human.urdf axes (X forward, Y up, Z right, see
:mod:`servo.humanoid.model`); the locomotion owns ``root_x``, ``root_y``, ``root_z``
(world translation; ``root_y`` carries the pelvis height: lowered just enough for
the feet to stay within reach — a pelvis bob — and a 1 cm crouch at mid-stance) and
the twelve leg joints; directions of walking are local to the body (forward, left),
rotated by ``root_yaw``. Velocities in m/s, times in s.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from servo.linalg import dls_solve

__all__ = [
    "WalkCycle",
    "CYCLES",
    "blend_cycles",
    "Locomotion",
    "LocomotionInfo",
    "DistanceKeeping",
    "foot_skate",
    "root_velocity_request",
]

LEG_JOINTS = ("hip_Z", "hip_X", "hip_Y", "knee_Z", "ankle_Z", "ankle_X")
SIDES = ("right", "left")
#: phase offset of each foot in the cycle (right swings first in [β, 1))
PHASE_OFFSET = {"right": 0.0, "left": 0.5}
#: m, how far the smooth pelvis curve may stay above the reach-driven crouch
#: (Locomotion._smooth_crouch): the legs reach 0.985 of their length at the need, about
#: 13 mm short of straight
CROUCH_SLACK = 0.008


@dataclass(frozen=True)
class WalkCycle:
    """One directional walk cycle (one step of each foot).

    ``direction`` is (forward, left) in the body's ground plane (unit);
    ``stride_m`` the body displacement per cycle Δp_i; ``period_s`` its duration
    Δt_i; ``lift_m`` the swing foot's peak height; ``width_m`` extra half-width of
    the stance (side-steps walk wider so the feet never meet)."""

    name: str
    direction: tuple[float, float]
    stride_m: float
    period_s: float
    lift_m: float
    width_m: float = 0.0

    @property
    def displacement(self) -> np.ndarray:
        """Δp_i: body displacement over one cycle, (forward, left) metres."""
        return self.stride_m * np.asarray(self.direction, dtype=float)

    @property
    def speed(self) -> float:
        return self.stride_m / self.period_s


#: The four cardinal cycles, in angular order (forward, left, backward, right).
CYCLES: tuple[WalkCycle, ...] = (
    WalkCycle("forward", (1.0, 0.0), stride_m=0.80, period_s=0.90, lift_m=0.06),
    WalkCycle("side_left", (0.0, 1.0), stride_m=0.30, period_s=1.00, lift_m=0.04, width_m=0.06),
    WalkCycle("backward", (-1.0, 0.0), stride_m=0.50, period_s=0.90, lift_m=0.04),
    WalkCycle("side_right", (0.0, -1.0), stride_m=0.30, period_s=1.00, lift_m=0.04, width_m=0.06),
)


@dataclass(frozen=True)
class Blend:
    """Result of eq 3.27–3.28 for one requested velocity."""

    i: int
    j: int
    k: float  # weight of cycle i (1 − k for cycle j)
    K: float  # time-warp ratio: requested speed / blended mean speed (eq 3.28)
    speed: float  # blended mean speed v (eq 3.28)
    period_s: float  # warped cycle duration actually used
    lift_m: float
    width_m: float


def blend_cycles(
    v_local, cycles: tuple[WalkCycle, ...] = CYCLES, period_range=(0.55, 1.6)
) -> Blend:
    """Blend the two cycles adjacent to the requested direction (thesis eq 3.27–3.28).

    ``v_local`` = (forward, left) requested velocity (m/s, non-zero). The cycles i, j
    bracketing its direction get weights k, 1 − k chosen so that the blended
    displacement ``k Δp_i + (1 − k) Δp_j`` points along the request (eq 3.27, with the
    weights taken in displacement space so the walk goes exactly where asked). The
    blended motion's mean speed is eq 3.28:
    ``v = ‖k Δp_i + (1 − k) Δp_j‖ / (k Δt_i + (1 − k) Δt_j)``, and ``K = ‖v_d‖ / v``
    is the time-warp. We split K between cadence and stride (``period = Δt / √K``,
    clamped to ``period_range``) so a slow walk takes shorter, not only slower, steps.
    """
    v0, v1 = np.asarray(v_local, dtype=float).reshape(2).tolist()
    return _blend(v0, v1, cycles, _cycle_table(cycles), period_range)


def _cycle_table(cycles: tuple[WalkCycle, ...]) -> tuple:
    """Per cycle: (direction angle, displacement Δp_i as two floats), for :func:`_blend`."""
    return tuple((math.atan2(c.direction[1], c.direction[0]), c.stride_m * c.direction[0],
                  c.stride_m * c.direction[1]) for c in cycles)


def _blend(v0: float, v1: float, cycles, table, period_range) -> Blend:
    """:func:`blend_cycles` on two floats, the cycles' angles and displacements given
    (``table``, :func:`_cycle_table`): scalar arithmetic, once per walking tick."""
    speed_d = math.hypot(v0, v1)
    if not math.isfinite(speed_d) or speed_d <= 0.0:
        raise ValueError("blend_cycles needs a non-zero, finite requested velocity")
    ang = math.atan2(v1, v0)
    n = len(cycles)
    two_pi = 2 * math.pi
    for i in range(n):
        j = (i + 1) % n
        a0 = table[i][0]
        span = (table[j][0] - a0) % two_pi
        rel = (ang - a0) % two_pi
        if rel <= span + 1e-12:
            break
    else:  # pragma: no cover - cycles cover the circle
        raise ValueError("cycles do not cover all directions")
    ci, cj = cycles[i], cycles[j]
    _, di0, di1 = table[i]
    _, dj0, dj1 = table[j]
    # k di + (1-k) dj parallel to v: cross((k di + (1-k) dj), v) = 0
    ci_x = di0 * v1 - di1 * v0
    cj_x = dj0 * v1 - dj1 * v0
    denom = ci_x - cj_x
    k = 1.0 if abs(denom) < 1e-15 else min(max(-cj_x / denom, 0.0), 1.0)
    dt = k * ci.period_s + (1 - k) * cj.period_s
    speed = math.hypot(k * di0 + (1 - k) * dj0, k * di1 + (1 - k) * dj1) / dt  # eq 3.28
    K = speed_d / speed
    period = min(max(dt / math.sqrt(K), period_range[0]), period_range[1])
    # the frozen dataclass filled at once (once per walking tick; no __post_init__)
    b = object.__new__(Blend)
    b.__dict__.update(
        i=i,
        j=j,
        k=k,
        K=K,
        speed=speed,
        period_s=period,
        lift_m=k * ci.lift_m + (1 - k) * cj.lift_m,
        width_m=k * ci.width_m + (1 - k) * cj.width_m,
    )
    return b


def _min_jerk(w: float) -> float:
    w = min(max(w, 0.0), 1.0)
    return w * w * w * (10.0 - 15.0 * w + 6.0 * w * w)


@dataclass
class _Foot:
    side: str
    world: tuple[float, float, float]  # current target of the foot frame origin (world)
    stance: bool = True
    liftoff: tuple[float, float, float] = (0.0, 0.0, 0.0)
    landing: bool = False


@dataclass(frozen=True)
class LocomotionInfo:
    walking: bool
    phase: float
    stance: dict[str, bool]
    root_velocity: np.ndarray  # world, m/s (what the body actually does)
    blend: Blend | None
    ik_residual_m: float

class Locomotion:
    """Turns a requested root velocity into walking legs (thesis §3.5.2).

    ``step(q_full, v_request, dt)`` takes the full configuration and the root
    velocity the gaze servo asks for (world, 3-vector; the vertical part is
    ignored), and returns ``(q_new, info)`` with the root translation and both legs
    written. Requests below ``v_min`` (m/s) after the low-pass of time constant
    ``smoothing_s`` are filtered out: the body stands still (after finishing the
    steps that bring its feet back under the hips). The pelvis is lowered
    (``root_y``) so every foot stays within ``reach`` × leg length of its hip, with
    at least ``crouch_m``; it moves at most ``crouch_rate`` m/s. A swinging foot
    lands at least ``min_foot_gap`` (m, ankle to ankle, across the body) on its own
    side of the planted one. ``leg_ik``: ``"analytic"`` (closed form, exact on every
    reachable target within the joint limits and on targets just beyond the straight
    leg; the iterations only as fallback, counted in :attr:`ik_fallbacks`) or
    ``"iterative"`` (damped Gauss–Newton only, for comparison).
    """

    def __init__(
        self,
        humanoid,
        cycles: tuple[WalkCycle, ...] = CYCLES,
        duty: float = 0.62,
        v_min: float = 0.06,
        smoothing_s: float = 0.3,
        crouch_m: float = 0.01,
        max_speed: float = 1.2,
        reach: float = 0.985,
        crouch_rate: float = 0.5,
        min_foot_gap: float = 0.12,
        leg_ik: str = "analytic",
    ) -> None:
        if not (0.5 < duty < 0.9):
            raise ValueError(f"duty factor must be in (0.5, 0.9) (double support), got {duty}")
        for name, val in (("v_min", v_min), ("smoothing_s", smoothing_s), ("crouch_m", crouch_m)):
            if not (np.isfinite(val) and val >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {val!r}")
        self.h = humanoid
        self.model = humanoid.model
        self.data = self.model.createData()
        # a scaled body (load_humanoid(scale=s)) walks with strides, lifts and stance
        # widths in proportion to its legs: the same gait, a longer or shorter step
        s = float(getattr(humanoid, "scale", 1.0))
        if s != 1.0:
            cycles = tuple(dataclasses.replace(c, stride_m=c.stride_m * s, lift_m=c.lift_m * s,
                                               width_m=c.width_m * s) for c in cycles)
            min_foot_gap *= s
        self.cycles = cycles
        self.duty = float(duty)
        self.v_min = float(v_min)
        self.smoothing_s = float(smoothing_s)
        self.crouch_m = float(crouch_m)
        self.max_speed = float(max_speed)
        if not (0.5 < reach < 1.0):
            raise ValueError(f"reach must be in (0.5, 1) (fraction of the leg length), got {reach}")
        self.reach = float(reach)
        if not (np.isfinite(min_foot_gap) and min_foot_gap >= 0.0):
            raise ValueError(f"min_foot_gap must be a distance >= 0 (m), got {min_foot_gap!r}")
        self.min_foot_gap = float(min_foot_gap)
        self.crouch_rate = float(crouch_rate)
        if leg_ik not in ("analytic", "iterative"):
            raise ValueError(f"leg_ik must be 'analytic' or 'iterative', got {leg_ik!r}")
        self.leg_ik = leg_ik
        #: leg solves that fell back to the iterations (a target out of the closed
        #: form's reach, or its solution outside the joint limits), since construction
        self.ik_fallbacks = 0
        try:
            self.root_q = np.array([humanoid.q_index(n) for n in ("root_x", "root_y", "root_z")])
            self.yaw_q = humanoid.q_index("root_yaw")
            self.legs = {
                s: np.array([humanoid.q_index(f"{s}_{j}") for j in LEG_JOINTS]) for s in SIDES
            }
            self.legs_v = {
                s: np.array([humanoid.v_index(f"{s}_{j}") for j in LEG_JOINTS]) for s in SIDES
            }
        except ValueError as exc:
            raise ValueError(
                f"Locomotion needs root_x/y/z, root_yaw and the legs' {LEG_JOINTS} joints: {exc}"
            ) from exc
        self.foot_fid = {s: self.model.getFrameId(f"{s}_foot") for s in SIDES}
        self.lower = self.model.lowerPositionLimit
        self.upper = self.model.upperPositionLimit
        self.up = np.asarray(humanoid.up, dtype=float)
        self.forward = np.asarray(humanoid.forward, dtype=float)
        # feet relative to the pelvis at standing (root at 0, legs straight)
        q0 = humanoid.q_neutral.copy()
        pin.framesForwardKinematics(self.model, self.data, q0)
        self.rest = {s: self.data.oMf[self.foot_fid[s]].translation.copy() for s in SIDES}
        self.foot_rot0 = {s: self.data.oMf[self.foot_fid[s]].rotation.copy() for s in SIDES}
        self.ground = float(self.rest["right"] @ self.up)  # foot frame height when standing
        hips = {s: self.model.getJointId(f"{s}_hip_Z") for s in SIDES}
        self.hip_offset = {s: self.data.oMi[hips[s]].translation.copy() for s in SIDES}
        self.leg_length = float(np.linalg.norm(self.hip_offset["right"] - self.rest["right"]))
        self.hip_height0 = float((self.hip_offset["right"] - self.rest["right"]) @ self.up)
        self._left0 = np.cross(self.up, self.forward)
        self._right0 = -self._left0
        self._geo = {s: self._leg_geometry(s) for s in SIDES}
        # the hips' parent (the root) posed by a model of its supporting joints only
        self._parent_fk = self._parent_model()
        self._nq = int(self.model.nq)
        # the closed form's constants as Python floats (scalar arithmetic, no numpy)
        self._hip_xyz = {s: tuple(self._geo[s][2].tolist()) if self._geo[s] else None
                         for s in SIDES}
        self._limits = {s: (self.lower[self.legs[s]].tolist(), self.upper[self.legs[s]].tolist())
                        for s in SIDES}
        # what the legs' IK reads of q: the joints carrying the hips (root, pelvis) and
        # the legs' own (the iterative fallback's warm start); a tick with the same
        # values and foot targets as the last one gives the same legs (standing still)
        hips_q = {int(self.model.joints[j].idx_q) for s in SIDES
                  for j in self.model.supports[self.model.parents[hips[s]]] if j > 0}
        self._legs_key_i = np.array(sorted(
            hips_q | {int(i) for s in SIDES for i in np.atleast_1d(self.legs[s])}))
        self._legs_memo: tuple | None = None  # (key, leg values, residual, fallbacks)
        #: the last step kept the legs of the step before (same root, legs and foot
        #: targets: no kinematics, no IK)
        self.reused_legs = False
        #: the last step's root velocity (world, m/s) as three floats: its info's
        #: ``root_velocity`` before it is an array
        self.root_velocity_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
        up, fwd = self.up.tolist(), self.forward.tolist()
        self._up, self._fwd0 = tuple(up), tuple(fwd)
        self._left0t, self._right0t = tuple(self._left0.tolist()), tuple(self._right0.tolist())
        self._rest_t = {s: tuple(self.rest[s].tolist()) for s in SIDES}
        self._hip_off_t = {s: tuple(self.hip_offset[s].tolist()) for s in SIDES}
        self._foot_rot0_t = {s: tuple(self.foot_rot0[s].ravel().tolist()) for s in SIDES}
        self._root_i = tuple(int(i) for i in self.root_q)
        self._leg_slice = {s: slice(int(self.legs[s][0]), int(self.legs[s][0]) + 6)
                           if np.array_equal(self.legs[s], np.arange(self.legs[s][0],
                                                                     self.legs[s][0] + 6))
                           else None for s in SIDES}
        self._cycle_table = _cycle_table(self.cycles)
        self.reset()

    # -- state ----------------------------------------------------------------------
    def reset(self) -> None:
        self.phase = 0.0
        self.walking = False
        self._vf = (0.0, 0.0)  # the low-passed request (forward, left), m/s
        self.crouch = 0.0
        #: (step phase, its greatest need, where, its least need, the last step's
        #: (greatest, where, least)) of _smooth_crouch; None: not walking
        self._crouch_steps: tuple | None = None
        self.feet: dict[str, _Foot] | None = None
        self._blend: Blend | None = None

    @property
    def v_filtered(self) -> np.ndarray:
        """The low-passed requested velocity (forward, left), m/s."""
        return np.array(self._vf)

    def _yaw_rotation(self, yaw: float) -> tuple[float, ...]:
        """The body's yaw rotation about ``up`` (Rodrigues), 9 floats row by row."""
        ux, uy, uz = self._up
        c, s = math.cos(yaw), math.sin(yaw)
        C = 1.0 - c
        return (c + ux * ux * C, ux * uy * C - uz * s, ux * uz * C + uy * s,
                uy * ux * C + uz * s, c + uy * uy * C, uy * uz * C - ux * s,
                uz * ux * C - uy * s, uz * uy * C + ux * s, c + uz * uz * C)

    @staticmethod
    def _rot(R, v) -> tuple[float, float, float]:
        x, y, z = v
        return (R[0] * x + R[1] * y + R[2] * z, R[3] * x + R[4] * y + R[5] * z,
                R[6] * x + R[7] * y + R[8] * z)

    def _rest_world(self, root, side: str, width: float, R) -> tuple[float, float, float]:
        """Where the foot stands when under its hip (world, on the ground): its rest
        offset turned with the body, ``width`` more to its own side, below the root."""
        px, py, pz = self._rot(R, self._rest_t[side])
        lx, ly, lz = self._rot(R, self._right0t)  # forward × up: right, body frame
        w = width if side == "right" else -width
        return self._ground((px + w * lx + root[0], py + w * ly + root[1],
                             pz + w * lz + root[2]))

    def _local_u(self, side: str, phase: float) -> float:
        return (phase + PHASE_OFFSET[side]) % 1.0

    # -- the tick -------------------------------------------------------------------
    def step(self, q_full, v_request, dt: float,
             legs: bool = True) -> tuple[np.ndarray, LocomotionInfo]:
        """Advance the walk by ``dt`` for the requested root velocity (world m/s).
        ``legs=False``: the legs are posed by someone else this tick (a seated pose):
        the feet, the root and the phase advance, the legs' joints are left as they are.

        Vectors are handled as Python floats (3-vectors as tuples, the yaw rotation as
        9 floats): the per-call overhead of numpy on 3-vectors was most of a tick."""
        if type(q_full) is np.ndarray and q_full.dtype == np.float64:
            q = q_full.copy()  # (np.array(q_full, dtype=float, copy=True), a cheaper call)
        else:
            q = np.array(q_full, dtype=float, copy=True)
        ql = q.tolist() if q.shape == (self._nq,) else None
        # a finite sum: every value finite (else numpy says, a sum may overflow)
        if ql is None or not (math.isfinite(sum(ql)) or np.isfinite(q).all()):
            raise ValueError(f"q_full must be a finite ({self.model.nq},) configuration")
        if (type(v_request) is tuple and len(v_request) == 3 and type(v_request[0]) is float
                and type(v_request[1]) is float and type(v_request[2]) is float):
            vx, vy, vz = v_request  # three floats (the humanoid agent's)
        else:
            v_req = np.asarray(v_request, dtype=float).reshape(-1)
            vx, vy, vz = v_req.tolist() if v_req.shape == (3,) else (math.nan,) * 3
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(vz)):
            raise ValueError("v_request must be a finite 3-vector (world m/s)")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a finite time > 0, got {dt!r}")
        dt = float(dt)
        R = self._yaw_rotation(ql[self.yaw_q])
        fwd = self._rot(R, self._fwd0)
        left = self._rot(R, self._left0t)  # up × (R f) = R (up × f): R turns about up
        if self.feet is None:
            pin.framesForwardKinematics(self.model, self.data, q)
            self.feet = {
                s: _Foot(s, self._ground(
                    tuple(self.data.oMf[self.foot_fid[s]].translation.tolist())))
                for s in SIDES
            }
        feet = self.feet
        duty = self.duty
        # 1. filter the request: horizontal, dead zone, low-pass, speed cap
        l0 = vx * fwd[0] + vy * fwd[1] + vz * fwd[2]
        l1 = vx * left[0] + vy * left[1] + vz * left[2]
        sp = math.hypot(l0, l1)
        if sp > self.max_speed:
            l0, l1 = l0 * (self.max_speed / sp), l1 * (self.max_speed / sp)
        if sp < self.v_min:
            l0 = l1 = 0.0
        a = dt / (self.smoothing_s + dt)
        f0, f1 = self._vf
        f0, f1 = f0 + a * (l0 - f0), f1 + a * (l1 - f1)
        self._vf = (f0, f1)
        speed = math.hypot(f0, f1)
        # 2. start / stop
        if not self.walking and speed >= self.v_min:
            self.walking = True
            # the leading foot (toward a side-step, else the right) lifts first,
            # the other one stays planted through the first half cycle
            lead = "left" if f1 > 0.3 * abs(f0) else "right"
            self.phase = (duty - PHASE_OFFSET[lead]) % 1.0 - 1e-9
            for f in feet.values():
                f.stance = True
        blend = self._blend
        if speed > 1e-6:
            blend = _blend(f0, f1, self.cycles, self._cycle_table, (0.55, 1.6))
            self._blend = blend
        iroot = self._root_i
        root = (ql[iroot[0]], ql[iroot[1]], ql[iroot[2]])
        if self.walking and speed < self.v_min and self._settled(root, R):
            self.walking = False
        width = blend.width_m if blend is not None else 0.0
        # 3. phase, lift-off and landing events
        period = blend.period_s if blend is not None else self.cycles[0].period_s
        if self.walking:
            old = self.phase
            self.phase = (self.phase + dt / period) % 1.0
            for f in feet.values():
                u0, u1 = self._local_u(f.side, old), self._local_u(f.side, self.phase)
                if f.stance and u0 < duty <= u1:
                    f.stance, f.liftoff = False, f.world
                elif not f.stance and u1 < u0:  # wrapped: landing (swing completes below)
                    f.stance, f.landing = True, True
            vw = (f0 * fwd[0] + f1 * left[0], f0 * fwd[1] + f1 * left[1],
                  f0 * fwd[2] + f1 * left[2])
        else:
            vw = (0.0, 0.0, 0.0)
        # 4. root: translation follows the (filtered) request; the pelvis height
        #    (crouch) is set after the feet, below
        root = (root[0] + vw[0] * dt, root[1] + vw[1] * dt, root[2] + vw[2] * dt)
        ux, uy, uz = self._up
        # 5. swing feet: lift-off → predicted landing, min-jerk with a sine lift
        if self.walking:
            swing_T = (1.0 - duty) * period
            for f in feet.values():
                if f.stance and not f.landing:
                    continue
                if f.landing:  # touch-down tick: end the swing exactly on its target
                    w, f.landing = 1.0, False
                else:
                    w = (self._local_u(f.side, self.phase) - duty) / (1.0 - duty)
                ahead = (1.0 - w) * swing_T + 0.5 * duty * period
                rx, ry, rz = self._rest_world(root, f.side, width, R)
                land = self._keep_apart((rx + vw[0] * ahead, ry + vw[1] * ahead,
                                         rz + vw[2] * ahead), f.side, R)
                lift = blend.lift_m if blend is not None else 0.0
                o = f.liftoff
                d0, d1, d2 = land[0] - o[0], land[1] - o[1], land[2] - o[2]
                lift *= min(1.0, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) / 0.15)
                mj = _min_jerk(w)
                gx, gy, gz = self._ground((o[0] + mj * d0, o[1] + mj * d1, o[2] + mj * d2))
                h = lift * math.sin(math.pi * w)
                f.world = (gx + h * ux, gy + h * uy, gz + h * uz)
        # 6. pelvis height: as high as the feet allow (knees nearly straight at
        #    mid-stance, lower in double support — the pelvis "bob" of a human walk)
        target_crouch = self._needed_crouch(root, R) if self.walking else 0.0
        if self.walking:  # (smooth: a human's pelvis curve, not a drop per heel strike)
            target_crouch = self._smooth_crouch(target_crouch)
        else:
            self._crouch_steps = None
        rate = self.crouch_rate * dt
        self.crouch += min(max(target_crouch - self.crouch, -rate), rate)
        h = root[0] * ux + root[1] * uy + root[2] * uz + self.crouch
        q[iroot[0]], q[iroot[1]], q[iroot[2]] = root[0] - h * ux, root[1] - h * uy, \
            root[2] - h * uz
        # 7. legs by IK on the foot targets (feet flat: the standing foot's orientation
        #    turned with the body)
        resid = 0.0
        memo_key = None
        oMp = None  # the hips' parent pose, rows of its 4×4 (None: in self.data)
        self.reused_legs = False
        if legs:
            memo_key = (q[self._legs_key_i].tobytes(), R,
                        tuple([f.world for f in feet.values()]), self.leg_ik)
            memo = self._legs_memo
            if memo is not None and memo[0] == memo_key:  # the same IK as last tick
                q[self._legs_key_i] = memo[1]
                resid = memo[2]
                self.ik_fallbacks += memo[3]
                legs = False
                self.reused_legs = True
            else:  # the hips' parents
                pk = self._parent_fk
                if pk is None:
                    pin.forwardKinematics(self.model, self.data, q)
                else:
                    pin.forwardKinematics(pk[0], pk[1], q[pk[2]])
                    # one conversion for both legs (their rotation and translation
                    # each were two per leg): the same floats
                    oMp = pk[4].homogeneous.tolist()
        fallbacks = self.ik_fallbacks
        for f in feet.values() if legs else ():
            Rf = self._foot_rot0_t[f.side]
            Rw = (R[0] * Rf[0] + R[1] * Rf[3] + R[2] * Rf[6],
                  R[0] * Rf[1] + R[1] * Rf[4] + R[2] * Rf[7],
                  R[0] * Rf[2] + R[1] * Rf[5] + R[2] * Rf[8],
                  R[3] * Rf[0] + R[4] * Rf[3] + R[5] * Rf[6],
                  R[3] * Rf[1] + R[4] * Rf[4] + R[5] * Rf[7],
                  R[3] * Rf[2] + R[4] * Rf[5] + R[5] * Rf[8],
                  R[6] * Rf[0] + R[7] * Rf[3] + R[8] * Rf[6],
                  R[6] * Rf[1] + R[7] * Rf[4] + R[8] * Rf[7],
                  R[6] * Rf[2] + R[7] * Rf[5] + R[8] * Rf[8])
            r = (self._leg_closed_form(q, f.side, Rw, f.world, oMp)
                 if self.leg_ik == "analytic" else None)
            if r is None:
                self.ik_fallbacks += 1
                r = self._solve_leg(q, f.side, pin.SE3(np.array(Rw).reshape(3, 3),
                                                       np.array(f.world)))
            resid = max(resid, r)
        if legs:
            self._legs_memo = (memo_key, q[self._legs_key_i], resid,  # (a copy)
                               self.ik_fallbacks - fallbacks)
        self.root_velocity_xyz = vw
        # the frozen dataclass filled at once (its __init__ sets each field through
        # object.__setattr__, the larger part of its cost; it has no __post_init__)
        info = object.__new__(LocomotionInfo)
        info.__dict__.update(
            walking=self.walking,
            phase=self.phase,
            stance={s: f.stance for s, f in feet.items()},
            root_velocity=np.array(vw),
            blend=blend,
            ik_residual_m=resid,
        )
        return q, info

    def _smooth_crouch(self, need: float) -> float:
        """The pelvis lowering of a walk as the smooth curve of a human's: the body's
        vertical excursion in walking is close to a sinusoid at the step frequency,
        lowest in double support, highest at mid-stance (Saunders, Inman & Eberhart
        1953, "The major determinants in normal and pathological gait", J Bone Joint
        Surg 35-A: 543-558; Gard, Miff & Kuo 2004, Hum Mov Sci 22: 597-610).  The
        reach-driven ``need`` alone jumped 26 mm in two ticks at each heel strike
        (16 m/s^2 down, more than gravity gives a falling body).  So each step's
        extremes of ``need`` (its least, and its greatest with the step phase where it
        came) give the next step's curve ``lo + (hi - lo)(1 + cos 2 pi (psi - psi_hi)) / 2``,
        psi = the step's phase (two steps a cycle); never less than ``need`` minus
        :data:`CROUCH_SLACK` (the legs then reach their targets within their length:
        ``reach`` < 1 keeps that margin).  The first step of a walk is ``need``."""
        psi = (2.0 * self.phase) % 1.0
        st = self._crouch_steps
        if st is None or psi < st[0]:  # a new step: the one that ended is the model
            st = (psi, need, psi, need, None if st is None else st[1:4])
        _, hi, psi_hi, lo, model = st
        if need > hi:
            hi, psi_hi = need, psi
        self._crouch_steps = (psi, hi, psi_hi, min(lo, need), model)
        if model is None:
            return need
        hi, psi_hi, lo = model
        smooth = lo + (hi - lo) * 0.5 * (1.0 + math.cos(2.0 * math.pi * (psi - psi_hi)))
        return max(smooth, need - CROUCH_SLACK)

    def _needed_crouch(self, root, R) -> float:
        """Pelvis lowering (m) that keeps every foot target within ``reach`` × leg
        length of its hip, and at least the nominal walking crouch."""
        ux, uy, uz = self._up
        h = root[0] * ux + root[1] * uy + root[2] * uz
        bx, by, bz = root[0] - h * ux, root[1] - h * uy, root[2] - h * uz
        need = self.crouch_m
        reach = self.reach * self.leg_length
        for f in self.feet.values():
            ox, oy, oz = self._rot(R, self._hip_off_t[f.side])
            wx, wy, wz = f.world
            dx, dy, dz = wx - (bx + ox), wy - (by + oy), wz - (bz + oz)
            lift = (wx * ux + wy * uy + wz * uz) - self.ground
            du = dx * ux + dy * uy + dz * uz
            dx, dy, dz = dx - du * ux, dy - du * uy, dz - du * uz
            dh2 = min(dx * dx + dy * dy + dz * dz, 0.99 * reach * reach)
            hip_height = math.sqrt(reach * reach - dh2) + lift  # above the ground level
            need = max(need, self.hip_height0 - hip_height)
        return float(need)

    def _keep_apart(self, land, side: str, R):
        """Keep a landing point on its own side of the other (planted) foot, at least
        ``min_foot_gap`` across: feet never cross nor collide, even when the request
        turns round mid-step. The swing path (lift-off → landing) then stays on that
        side too (both ends do, and the planted foot does not move)."""
        other = self.feet["left" if side == "right" else "right"].world
        rx, ry, rz = self._rot(R, self._right0t)
        sign = 1.0 if side == "right" else -1.0
        gap = ((land[0] - other[0]) * rx + (land[1] - other[1]) * ry
               + (land[2] - other[2]) * rz) * sign
        if gap < self.min_foot_gap:
            k = (self.min_foot_gap - gap) * sign
            land = (land[0] + k * rx, land[1] + k * ry, land[2] + k * rz)
        return land

    def _ground(self, p):
        """``p`` (3 floats) moved along ``up`` onto the feet's ground level."""
        ux, uy, uz = self._up
        h = p[0] * ux + p[1] * uy + p[2] * uz - self.ground
        return (p[0] - h * ux, p[1] - h * uy, p[2] - h * uz)

    def _settled(self, root, R) -> bool:
        """Both feet down and back under their hips (within 2 cm)."""
        if not all(f.stance for f in self.feet.values()):
            return False
        for f in self.feet.values():
            rx, ry, rz = self._rest_world(root, f.side, 0.0, R)
            wx, wy, wz = f.world
            if math.sqrt((wx - rx) ** 2 + (wy - ry) ** 2 + (wz - rz) ** 2) >= 0.02:
                return False
        return True

    # -- leg IK ---------------------------------------------------------------------------
    def solve_leg(self, q: np.ndarray, side: str, target, kinematics: bool = True) -> float:
        """Put the ``side`` leg's foot frame on ``target`` (a ``pin.SE3`` or a 4×4 world
        pose) by writing the leg's six joints of ``q`` in place; returns the remaining
        position error (m).  Closed form (:meth:`_solve_leg_analytic`) when the leg's
        structure allows it, the target is within reach (or at most
        :attr:`STRAIGHT_LEG_M` beyond the straight leg) and the solution is within the
        joint limits; otherwise the damped Gauss–Newton iterations (:meth:`_solve_leg`,
        least squares, clipped; counted in :attr:`ik_fallbacks`).
        ``kinematics=False``: the caller has already run ``pin.forwardKinematics`` on
        ``self.data`` for this root pose."""
        if side not in SIDES:
            raise ValueError(f"side must be one of {SIDES}, got {side!r}")
        if not isinstance(target, pin.SE3):
            target = pin.SE3(np.asarray(target, dtype=float))
        if kinematics:
            pin.forwardKinematics(self.model, self.data, q)
        r = self._solve_leg_analytic(q, side, target) if self.leg_ik == "analytic" else None
        if r is None:
            self.ik_fallbacks += 1
            r = self._solve_leg(q, side, target)
        return r

    # -- analytic leg IK ------------------------------------------------------------------
    def _parent_model(self):
        """``(model, data, q slice, joint, data.oMi[joint])`` of the joints carrying both
        hips' parent (the root: x, y, z, yaw) -- ``pin.buildReducedModel`` with every
        other joint locked -- or None (the legs' parents differ, no closed form, the joints' q not
        side by side).  Its forward kinematics pose the parent by the same products as
        the whole body's (the same placements and joints in the same order: the same
        bits, tests/test_humanoid_locomotion.py) over 4 joints, not 43: a walking tick
        needs no other joint's placement before its legs' closed forms."""
        parents = {g[1] for g in self._geo.values() if g is not None}
        if len(parents) != 1 or None in self._geo.values():
            return None
        (p,) = parents
        m = self.model
        keep = [j for j in m.supports[p] if j > 0]
        idx = [m.joints[j].idx_q + k for j in keep for k in range(m.joints[j].nq)]
        if not idx or idx != list(range(idx[0], idx[0] + len(idx))):
            return None
        lock = [j for j in range(1, m.njoints) if j not in keep]
        reduced = pin.buildReducedModel(m, lock, pin.neutral(m))
        if reduced.njoints != len(keep) + 1 or reduced.names[len(keep)] != m.names[p]:
            return None
        data = reduced.createData()
        # data.oMi[joint] is a reference into data, updated in place by every forward
        # kinematics: kept (each indexing through the bindings costs about a µs)
        return reduced, data, slice(idx[0], idx[0] + len(idx)), len(keep), data.oMi[len(keep)]

    def _leg_geometry(self, side: str):
        """The leg's closed-form parameters when its structure allows it, else None.

        Needed (human.urdf's legs): hip joints Z, X, Y through one point, the knee about
        Z, the ankle Z then X through one point, every joint frame unrotated, the thigh
        and shank along −Y, the foot frame on the ankle.  Returns the axis signs
        ``σ`` (q_i turns about σ_i times its coordinate axis), the hip offset in the
        hip's parent frame and the thigh and shank lengths."""
        m = self.model
        want = ("z", "x", "y", "z", "z", "x")
        signs, trans = [], []
        for name, ax in zip(LEG_JOINTS, want, strict=True):
            jid = m.getJointId(f"{side}_{name}")
            j = m.joints[jid]
            short = j.shortname()
            if short == f"JointModelR{ax.upper()}":
                sign = 1.0
            elif short == "JointModelRevoluteUnaligned":
                a = np.asarray(j.extract().axis, dtype=float)
                e = np.zeros(3)
                e["xyz".index(ax)] = 1.0
                if abs(abs(a @ e) - 1.0) > 1e-12:
                    return None
                sign = float(np.sign(a @ e))
            else:
                return None
            M = m.jointPlacements[jid]
            if not np.allclose(M.rotation, np.eye(3), atol=1e-12):
                return None
            signs.append(sign)
            trans.append(np.array(M.translation))
        t = trans
        thigh, shank = t[3], t[4]
        if (np.abs(t[1]).max() > 1e-12 or np.abs(t[2]).max() > 1e-12 or np.abs(t[5]).max() > 1e-12
                or abs(thigh[0]) + abs(thigh[2]) > 1e-12 or abs(shank[0]) + abs(shank[2]) > 1e-12
                or thigh[1] >= 0 or shank[1] >= 0):  # fmt: skip
            return None
        f = m.frames[self.foot_fid[side]]
        if f.parentJoint != m.getJointId(f"{side}_ankle_X") or not np.allclose(
            f.placement.homogeneous, np.eye(4), atol=1e-12
        ):
            return None
        return tuple(signs), m.parents[m.getJointId(f"{side}_hip_Z")], t[0], -thigh[1], -shank[1]

    #: a target beyond the straight leg's reach by at most this (m) is solved in closed
    #: form with the knee straight, the leg pointing at it and the foot's orientation
    #: exact (the nearest reachable ankle position along the hip-ankle line: the
    #: remaining distance is reported); a standing body's legs are straight, so such
    #: targets are the common case, not the exception (farther: the iterations)
    STRAIGHT_LEG_M = 0.01
    #: a closed-form joint value this close beyond its limit (rad) is clipped onto it
    #: (rounding at a limit: a seated pose puts the ankle exactly there)
    LIMIT_TOL = 1e-7

    def _solve_leg_analytic(self, q: np.ndarray, side: str, target: pin.SE3) -> float | None:
        """Closed-form IK of one leg (in place): the foot frame onto ``target``.

        In the hip's frame, with p the ankle and R_t the foot orientation, the chain is
        ``p = Rz(θ1) Rx(θ2) Ry(θ3) (a + Rz(−θ4) b)`` (a, b the thigh and shank, both
        along −y; the knee turns about −z) and ``R_t = Rz(θ1) Rx(θ2) Ry(θ3) Rz(−θ4)
        Rz(θ5) Rx(θ6)`` (axis signs of the URDF folded in).  Then (Kajita's
        construction, Kajita et al., *Introduction to Humanoid Robotics* §2.5): the knee
        from the hip–ankle distance, ``‖p‖² = L1² + L2² + 2 L1 L2 cos θ4``; the ankle
        from the hip seen in the foot frame, ``r = −R_tᵀ p = −Rx(θ6)ᵀ Rz(θ5)ᵀ v`` with
        ``v = Rz(θ4)a + b`` in the shank's xy plane: θ6 = atan2(−r_z, r_y) (two
        branches), then θ5 turns the result onto −v; the hip from ``R_t Rx(θ6)ᵀ
        Rz(θ5)ᵀ Rz(θ4) = Rz(θ1) Rx(θ2) Ry(θ3)`` (Z-X-Y angles).  A target up to
        :attr:`STRAIGHT_LEG_M` beyond the reach ``L1 + L2`` is moved onto it along the
        hip–ankle line (knee straight).  Scalar arithmetic throughout (3×3 products
        written out: a few µs, where numpy's per-call overhead costs tens).

        Returns the remaining position error (m), or None when a joint would leave its
        limits (beyond :attr:`LIMIT_TOL`) or the target is out of reach (the caller
        then iterates)."""
        return self._leg_closed_form(q, side, tuple(target.rotation.ravel().tolist()),
                                     tuple(target.translation.tolist()))

    def _leg_closed_form(self, q: np.ndarray, side: str, Rw, T,
                         oMp: list | None = None) -> float | None:
        """:meth:`_solve_leg_analytic` on floats: the target's rotation ``Rw`` (9, row
        by row) and translation ``T`` (3), world; ``oMp`` the hip's parent's pose, the
        rows of its 4×4 as nested lists (default: ``self.data``'s, after forward
        kinematics)."""
        geo = self._geo[side]
        if geo is None:
            return None
        (s1, s2, s3, s4, s5, s6), parent, hip, L1, L2 = geo
        if oMp is None:
            oMp = self.data.oMi[parent].homogeneous.tolist()
        (p00, p01, p02, ox), (p10, p11, p12, oy), (p20, p21, p22, oz), _ = oMp
        tx, ty, tz = T[0] - ox, T[1] - oy, T[2] - oz
        hx, hy, hz = self._hip_xyz[side]
        # p = Rpᵀ (target − origin) − hip;  Rt = Rpᵀ R_target
        px0 = p00 * tx + p10 * ty + p20 * tz - hx
        py0 = p01 * tx + p11 * ty + p21 * tz - hy
        pz0 = p02 * tx + p12 * ty + p22 * tz - hz
        w00, w01, w02, w10, w11, w12, w20, w21, w22 = Rw
        r00 = p00 * w00 + p10 * w10 + p20 * w20
        r01 = p00 * w01 + p10 * w11 + p20 * w21
        r02 = p00 * w02 + p10 * w12 + p20 * w22
        r10 = p01 * w00 + p11 * w10 + p21 * w20
        r11 = p01 * w01 + p11 * w11 + p21 * w21
        r12 = p01 * w02 + p11 * w12 + p21 * w22
        r20 = p02 * w00 + p12 * w10 + p22 * w20
        r21 = p02 * w01 + p12 * w11 + p22 * w21
        r22 = p02 * w02 + p12 * w12 + p22 * w22
        px, py, pz = px0, py0, pz0
        d2 = px * px + py * py + pz * pz
        reach = L1 + L2
        if d2 > reach * reach:  # beyond the straight leg: onto its reach, if near
            d = math.sqrt(d2)
            if d - reach > self.STRAIGHT_LEG_M:
                return None
            k = reach / d
            px, py, pz = px * k, py * k, pz * k
            d2 = reach * reach
        c4 = (d2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        if c4 < -1.0:
            return None  # nearer than the folded knee allows
        c4 = min(c4, 1.0)
        t4 = math.acos(c4)  # knee about −z: θ4 ≥ 0 bends it backward
        sn4 = math.sin(t4)
        v0, v1 = L1 * sn4, -L1 * c4 - L2  # v = Rz(θ4) a + b (z = 0)
        # r = −Rtᵀ p
        q0 = -(r00 * px + r10 * py + r20 * pz)
        q1 = -(r01 * px + r11 * py + r21 * pz)
        q2 = -(r02 * px + r12 * py + r22 * pz)
        lo, hi = self._limits[side]
        tol = self.LIMIT_TOL
        iq = self.legs[side]
        psi0 = math.atan2(-q2, q1)  # Rx(ψ) r has no z component (two branches)
        a_v = math.atan2(-v1, -v0)
        for psi in (psi0, psi0 - math.copysign(math.pi, psi0)):
            cp, sp = math.cos(psi), math.sin(psi)
            t5 = a_v - math.atan2(cp * q1 - sp * q2, q0)  # Rz(θ5) w = −v
            t5 = math.atan2(math.sin(t5), math.cos(t5))
            # hip: R123 = Rt Rx(−ψ) Rz(θ4 − θ5), Z-X-Y angles (|θ2| ≤ π/2 branch);
            # M = Rx(−ψ) Rz(g) = [[cg, −sg, 0], [cp sg, cp cg, sp], [−sp sg, −sp cg, cp]]
            g = t4 - t5
            cg, sg = math.cos(g), math.sin(g)
            m10, m11, m20, m21 = cp * sg, cp * cg, -sp * sg, -sp * cg
            a01 = -r00 * sg + r01 * m11 + r02 * m21
            a11 = -r10 * sg + r11 * m11 + r12 * m21
            a20 = r20 * cg + r21 * m10 + r22 * m20
            a21 = -r20 * sg + r21 * m11 + r22 * m21
            a22 = r21 * sp + r22 * cp
            b = math.asin(max(-1.0, min(1.0, a21)))
            a = math.atan2(-a01, a11)
            c = math.atan2(-a20, a22)
            # joint values: q_i = angle / σ_i (σ = ±1); the bend θ4 is about −z
            sol = [s1 * a, s2 * b, s3 * c, -s4 * t4, s5 * t5, s6 * psi]
            ok, clipped = True, False
            for i in range(6):
                x = sol[i]
                if x < lo[i]:
                    if x < lo[i] - tol:
                        ok = False
                        break
                    sol[i], clipped = lo[i], True
                elif x > hi[i]:
                    if x > hi[i] + tol:
                        ok = False
                        break
                    sol[i], clipped = hi[i], True
            if not ok:
                continue
            # both branches are exact by construction (Rz(θ5) Rx(ψ) r = −v gives
            # p = R123 (a + Rz(−θ4) b), and Rz(a) Rx(b) Ry(c) = R123 for |b| < π/2);
            # a value clipped onto its limit, or the hip at b = ±π/2 (the Z-X-Y angles'
            # singularity), is checked by the forward chain of the final values: the
            # ankle Rh (a + Rz(−θ4) b) and the foot Rh Rz(θ5 − θ4) Rx(ψ) on the target's
            if clipped or abs(a21) > 1.0 - 1e-9:
                err, resid = self._leg_fk_error(
                    sol, geo, (px, py, pz), (px0, py0, pz0),
                    (r00, r01, r02, r10, r11, r12, r20, r21, r22))
                if err > 1e-9 + 10.0 * tol:
                    continue
            else:  # the distance moved onto the reach (0 when within it)
                dx, dy, dz = px0 - px, py0 - py, pz0 - pz
                resid = math.sqrt(dx * dx + dy * dy + dz * dz)
            sl = self._leg_slice[side]
            if sl is not None:
                q[sl] = sol
            else:
                q[iq] = sol
            return resid
        return None

    @staticmethod
    def _leg_fk_error(sol, geo, p, p_target, rt) -> tuple[float, float]:
        """(largest error of the leg's forward chain at the joint values ``sol`` against
        the solved ankle ``p`` and foot orientation ``rt``, distance of its ankle to the
        target's ``p_target``), in the hip's frame (see :meth:`_solve_leg_analytic`)."""
        (s1, s2, s3, s4, s5, s6), _parent, _hip, L1, L2 = geo
        a, b, c, t4, t5, psi = (s1 * sol[0], s2 * sol[1], s3 * sol[2], -s4 * sol[3],
                                s5 * sol[4], s6 * sol[5])
        ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), \
            math.cos(c), math.sin(c)
        # Rh = Rz(a) Rx(b) Ry(c)
        h00, h01, h02 = ca * cc - sa * sb * sc, -sa * cb, ca * sc + sa * sb * cc
        h10, h11, h12 = sa * cc + ca * sb * sc, ca * cb, sa * sc - ca * sb * cc
        h20, h21, h22 = -cb * sc, sb, cb * cc
        c4, sn4 = math.cos(t4), math.sin(t4)
        u0, u1 = -L2 * sn4, -L1 - L2 * c4  # a + Rz(−θ4) b (z = 0)
        ax, ay, az = h00 * u0 + h01 * u1, h10 * u0 + h11 * u1, h20 * u0 + h21 * u1
        err = max(abs(ax - p[0]), abs(ay - p[1]), abs(az - p[2]))
        # the foot: Rh Rz(g) Rx(ψ), g = θ5 − θ4
        g = t5 - t4
        cg, sg, cp, sp = math.cos(g), math.sin(g), math.cos(psi), math.sin(psi)
        # Rz(g) Rx(ψ) = [[cg, −sg cp, sg sp], [sg, cg cp, −cg sp], [0, sp, cp]]
        n00, n01, n02 = cg, -sg * cp, sg * sp
        n10, n11, n12 = sg, cg * cp, -cg * sp
        n20, n21, n22 = 0.0, sp, cp
        f = (h00 * n00 + h01 * n10 + h02 * n20, h00 * n01 + h01 * n11 + h02 * n21,
             h00 * n02 + h01 * n12 + h02 * n22,
             h10 * n00 + h11 * n10 + h12 * n20, h10 * n01 + h11 * n11 + h12 * n21,
             h10 * n02 + h11 * n12 + h12 * n22,
             h20 * n00 + h21 * n10 + h22 * n20, h20 * n01 + h21 * n11 + h22 * n21,
             h20 * n02 + h21 * n12 + h22 * n22)
        for x, y in zip(f, rt):
            e = abs(x - y)
            if e > err:
                err = e
        dx, dy, dz = ax - p_target[0], ay - p_target[1], az - p_target[2]
        return err, math.sqrt(dx * dx + dy * dy + dz * dz)

    def _solve_leg(self, q: np.ndarray, side: str, target: pin.SE3, iters: int = 12) -> float:
        """Damped Gauss–Newton IK of one leg's foot frame onto ``target`` (in place).

        Each iteration is one compiled Pinocchio pass over the foot's supporting joints
        only (``computeFrameJacobian``, LOCAL: the Jacobian and, in ``data.iMf[0]``, the
        foot's world placement — not the whole body's joints and frames), then the 6×6
        step ``dq = −Jᵀ (J Jᵀ + 10⁻⁸ I)⁻¹ log6(target⁻¹ · oMf)`` on the leg's six joints
        (:func:`servo.linalg.dls_solve`, λ = 10⁻⁴),
        clipped to their limits; warm-started from the previous tick, it converges in a
        few iterations.  Returns the remaining position error (m)."""
        fid = self.foot_fid[side]
        iq, iv = self.legs[side], self.legs_v[side]
        knee = iq[3]
        lo, hi = self.lower[iq], self.upper[iq]
        model, data = self.model, self.data
        oMf = None
        for it in range(iters):
            J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
            oMf = data.iMf[0]
            err = pin.log6(target.actInv(oMf)).vector
            if float(err @ err) < 1e-18:
                break
            if it == 0 and q[knee] < 0.05:  # a straight knee is singular: bent guess
                q[knee] = 0.1
                oMf = None
                continue
            Jl = J[:, iv]
            dq = dls_solve(Jl, err, 1e-4)  # λ² = 1e-8: one Cholesky (servo.linalg)
            q[iq] = np.minimum(np.maximum(q[iq] - dq, lo), hi)
            oMf = None
        if oMf is None:  # the last iteration moved the leg: its foot placement
            pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)
            oMf = data.iMf[0]
        return float(np.linalg.norm(oMf.translation - target.translation))

    def forget_legs(self) -> None:
        """Drop the kept legs: the next step solves them (kinematics and IK) again."""
        self._legs_memo = None


def foot_skate(humanoid, q_prev, q_new, dt: float, stance: dict[str, bool], data=None) -> float:
    """Horizontal world speed (m/s) of the feet in stance between two configurations,
    by Pinocchio forward kinematics of the ``{side}_foot`` frames (max over the
    stance feet; 0 if none is in stance). Feet "visibly slide" above ~1 cm/s.
    ``stance``: the feet on the ground over the whole interval (in stance at both
    ends — the touch-down tick still belongs to the swing).
    ``data``: a ``model.createData()`` to reuse (optional)."""
    model = humanoid.model
    data = model.createData() if data is None else data
    up = np.asarray(humanoid.up, dtype=float)
    worst = 0.0
    pos = []
    for q in (q_prev, q_new):
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        pos.append({s: data.oMf[model.getFrameId(f"{s}_foot")].translation.copy() for s in SIDES})
    for s in SIDES:
        if stance.get(s, False):
            d = pos[1][s] - pos[0][s]
            d = d - (d @ up) * up
            worst = max(worst, float(np.linalg.norm(d)) / dt)
    return worst


class DistanceKeeping:
    """Secondary task keeping the body at a distance from a target (thesis eq 3.25–3.26).

    ``h = ½ (‖V − H‖ − d)²`` on the ground plane (V the target, H the root position;
    a scalar ``d``), or ``h = ½ ‖d − (V − H)‖²`` for a vector ``d`` (the thesis's
    literal form: keep a given offset). ``e2(q)`` is ∂h/∂q over a chain's joints:
    non-zero only on ``root_x``, ``root_y``, ``root_z`` (eq 3.26), with ``weight``
    scaling it. Since ∂H/∂root = I, ∂h/∂H = −(‖V−H‖ − d)(V−H)/‖V−H‖ (scalar d).
    ``saturation_m`` optionally clips the distance error (see :meth:`_sat`).
    """

    ROOT = ("root_x", "root_y", "root_z")

    name = "distance_keeping"

    def __init__(self, humanoid, chain, target, distance, weight: float = 1.0, saturation_m=None):
        self.h = humanoid
        if saturation_m is not None and not (np.isfinite(saturation_m) and saturation_m > 0):
            raise ValueError(f"saturation_m must be > 0 (m) or None, got {saturation_m!r}")
        self.saturation_m = None if saturation_m is None else float(saturation_m)
        self.chain = chain
        names = list(chain.joint_names)
        missing = [n for n in self.ROOT if n not in names]
        if missing:
            raise ValueError(
                f"distance keeping needs the root translation joints in the chain "
                f"(use the '13dof' chain); {chain.name!r} lacks {missing}"
            )
        self.cols = np.array([names.index(n) for n in self.ROOT])
        self.root_q = np.array([humanoid.q_index(n) for n in self.ROOT])
        self.up = np.asarray(humanoid.up, dtype=float)
        self.set_target(target)
        d = np.asarray(distance, dtype=float)
        if d.shape not in ((), (3,)) or not np.all(np.isfinite(d)):
            raise ValueError("distance must be a finite scalar (m) or a 3-vector offset")
        if d.shape == () and float(d) < 0:
            raise ValueError("distance must be >= 0")
        self.distance = d
        self.weight = float(weight)

    def set_target(self, target) -> None:
        """A fixed 3D point (world) or a function of time t → point (a moving ball)."""
        if callable(target):
            self._target_fn = target
            self.target = self._point(target(0.0))
        else:
            self._target_fn = None
            self.target = self._point(target)

    @staticmethod
    def _point(p) -> np.ndarray:
        t = np.asarray(p, dtype=float).reshape(-1)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError("target must be a finite 3D point (world)")
        return t

    def at(self, t: float) -> None:
        """Move a time-varying target to time t."""
        if self._target_fn is not None:
            self.target = self._point(self._target_fn(t))

    def _offset(self, q_full) -> np.ndarray:
        return self._offset_root(np.asarray(q_full, dtype=float)[self.root_q])

    def _offset_root(self, root) -> np.ndarray:
        off = self.target - root
        return off - (off @ self.up) * self.up  # ground plane

    def cost(self, q_full) -> float:
        off = self._offset(q_full)
        if self.distance.shape == ():
            return 0.5 * (float(np.linalg.norm(off)) - float(self.distance)) ** 2
        return 0.5 * float(np.sum((self.distance - off) ** 2))

    def gradient_root(self, q_full) -> np.ndarray:
        """∂h/∂H (3,), world axes (eq 3.26)."""
        return self._gradient_offset(self._offset(q_full))

    def _gradient_offset(self, off) -> np.ndarray:
        if self.distance.shape == ():
            r = float(np.linalg.norm(off))
            if r < 1e-9:
                return np.zeros(3)
            return -self._sat(r - float(self.distance)) * off / r
        g = self.distance - off  # ∂/∂H of ½‖d − (V − H)‖² = (d − (V − H))
        g = g - (g @ self.up) * self.up
        n = float(np.linalg.norm(g))
        return g if n < 1e-12 else g * (self._sat(n) / n)

    def _sat(self, x: float) -> float:
        """The distance error, clipped to ±saturation_m when set: far targets are
        approached at a bounded requested speed (λ·weight·saturation_m) while the
        gain near the goal stays stiff (small lag behind a moving target)."""
        if self.saturation_m is None:
            return x
        return float(np.clip(x, -self.saturation_m, self.saturation_m))

    def e2(self, q_full) -> np.ndarray:
        """e2 over the chain's joints (n,): the weighted gradient on the root columns."""
        out = np.zeros(self.chain.n)
        out[self.cols] = self.weight * self.gradient_root(q_full)
        return out

    __call__ = e2

    def gradient(self, q, chain, t: float) -> np.ndarray:
        """The :class:`~servo.humanoid.gaze.JointTask` form: ``q`` are the chain's joint
        values (the root translations among them), the target taken at time t."""
        if chain is not self.chain and list(chain.joint_names) != list(self.chain.joint_names):
            raise ValueError("distance keeping was built for another chain")
        self.at(t)
        root = np.asarray(q, dtype=float)[self.cols]
        out = np.zeros(self.chain.n)
        out[self.cols] = self.weight * self._gradient_offset(self._offset_root(root))
        return out


def root_velocity_request(chain, qdot_chain) -> np.ndarray:
    """The root translation velocity (world, m/s) inside a chain's joint velocities."""
    names = list(chain.joint_names)
    out = np.zeros(3)
    for k, n in enumerate(("root_x", "root_y", "root_z")):
        if n in names:
            out[k] = float(np.asarray(qdot_chain)[names.index(n)])
    return out
