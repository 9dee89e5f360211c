"""The humanoid agent: an actor's gaze, walk and eyelids (thesis §3.2-3.6, §6.2.1).

An agent runs its tasks in two slots, ``gaze`` and ``walk``, which run together;
every task reports, after each :meth:`HumanoidAgent.step`, a status (``running`` /
``done`` / ``impossible``), an error and a reason (:class:`director.shots.base.Report`),
copied by the bridge into the behaviours' task handles.

Conventions, written once here: humanoids (Pinocchio, :mod:`servo.humanoid.model`)
live in the human.urdf frame (X forward, Y up, Z right); the world is z up.
``H2W_R`` maps one to the other: (x, y, z)_humanoid -> (x, -z, y + ground
offset)_world.  A story ``heading`` (deg, counter-clockwise about world z from +x)
is ``root_yaw`` (rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from director.shots.base import DONE, IMPOSSIBLE, RUNNING, Report
from director.world import H2W_R  # noqa: F401 - the convention, read from here (report, tests)
from servo.features import Line
from servo.humanoid.eyelids import Eyelids
from servo.humanoid.gaze import GazeServo, GazeTask, PointLine, look_at_point
from servo.humanoid.locomotion import Locomotion
from servo.humanoid.model import (
    HUMAN_CHAINS,
    HUMAN_GAZE_RANGES_DEG,
    Humanoid,
    load_humanoid,
)
from servo.humanoid.realism import HumanSpeedLimits, RestPosture, human_paced_step
from servo.humanoid.saccade import MainSequence, Saccade, eye_angles
from servo.law import TaskStatus

#: height of human.urdf's foot frame above the sole of foot_mesh.STL (m), measured at
#: the neutral pose; checked in tests/test_director_engine.py (soles on z = 0)
SOLE_BELOW_FOOT_FRAME = 0.0765

#: stature of human.urdf at scale 1 (soles to the top of the skull, standing, m): the
#: ``skull`` point of :data:`director.framing.REST`; an actor's story ``height`` scales
#: the model by height / HUMAN_STATURE (checked in tests/test_grocery_sizes.py)
HUMAN_STATURE = 1.787


def actor_scale(spec) -> float:
    """The body scale of a story actor (its ``height`` key, else 1)."""
    height = getattr(spec, "height", None)
    return 1.0 if height is None else float(height) / HUMAN_STATURE


def actor_humanoid(spec) -> Humanoid:
    """A Pinocchio humanoid sized for a story actor (own model and data)."""
    return load_humanoid(scale=actor_scale(spec))


# humanoid (X fwd, Y up, Z right) -> world (x, y, z up): director.world.H2W_R


def _eye_angles(r00, r01, r02, r10, r11, r12, r20, r21, r22, x, y, z) -> tuple[float, float]:
    """:func:`servo.humanoid.saccade.eye_angles` on floats: the head's rotation R (rows)
    and a direction (x, y, z) in its parent's frame -> (eye_yaw, eye_pitch), rad."""
    dx = r00 * x + r10 * y + r20 * z  # Rᵀ direction
    dy = r01 * x + r11 * y + r21 * z
    dz = r02 * x + r12 * y + r22 * z
    return math.atan2(-dx, dz), math.asin(max(-1.0, min(1.0, -dy)))


def _float_list(v) -> list:
    """``np.asarray(v, dtype=float).tolist()``, without the call for a float64 array
    (the target functions' answer every tick)."""
    if type(v) is not np.ndarray or v.dtype != np.float64:
        v = np.asarray(v, dtype=float)
    return v.tolist()


def _to_humanoid_direction(line_fn: Callable) -> Callable[[float], tuple]:
    """t -> ``H2W_Rᵀ line_fn(t)`` (a world direction in the humanoid frame) on floats:
    ``(x + 0.0, z + 0.0, 0.0 - y)``, the matrix product's bits
    (tests/test_humanoid_agent_floats.py) without numpy's per-call cost (the product
    cost 11.6 µs a call in the running museum against 2.9 µs for ``line_fn`` itself:
    ``time.thread_time_ns`` around each call, 451 calls, load 3.6)."""

    def direction(tt: float) -> tuple:
        x, y, z = _float_list(line_fn(tt))
        return (x + 0.0, z + 0.0, 0.0 - y)

    return direction


class BodyRest:
    """Least effort with a say per joint (thesis eq 3.29-3.30, weighted): ``e2 = w (q -
    0)`` over the head servo's chain, the weights heavy on the trunk and light on the
    neck, so that in the null space of the head task the trunk returns upright and the
    neck carries the gaze ("the torso stays upright while looking").

    The null-space motion settles where the weighted efforts balance: trading trunk
    flexion for neck flexion stops when ``w_trunk q_trunk ≈ w_neck q_neck``, so the
    trunk keeps ``w_neck / w_trunk`` of the neck's angle -- 1/25 here (a 35 deg neck
    flexion leaves the trunk ≈ 1.5 deg forward; the weights were 6, 2.5, 0.6 before:
    ≈ 25 %, a trunk bent 8-10 deg at every look down).  The twist of the thorax weighs
    less, so a look far to the side turns the shoulders a little too.  ``λ w dt`` stays
    below 1 (λ = 6/s, dt = 0.04 s): the pull does not overshoot."""

    name = "body_rest"

    #: weights by joint-name prefix, the first match wins (the rest are 1)
    WEIGHTS = {"middle_lumbar": 4.0, "middle_thoracic_Y": 1.5, "middle_thoracic": 4.0,
               "middle_cervical": 0.16}

    def __init__(self, chain):
        self.w = np.array([next((v for k, v in self.WEIGHTS.items() if n.startswith(k)), 1.0)
                           for n in chain.joint_names])

    def gradient(self, q, chain, t: float) -> np.ndarray:
        if type(q) is not np.ndarray:  # (an array: w q as it is, the same product)
            q = np.asarray(q, dtype=float)
        return self.w * q


class HumanoidAgent:
    """A humanoid actor: Pinocchio configuration q, a gaze servo (10-DoF chain, thesis
    §3.2), a locomotion module (§3.5) and eyelids (§6.2.1).  Two task slots: ``gaze``
    and ``walk``.

    ``realistic_gaze`` (default True): every new gaze target is a gaze shift -- a
    ballistic **saccade** of the eyes on the main sequence
    (:class:`~servo.humanoid.saccade.Saccade`, evaluated analytically: a 20° shift takes
    ≈ 70 ms, under two ticks), the **head following** more slowly (its own servo, on
    the trunk and neck only, its target moved over :meth:`head_duration`), the eye
    angles solved in the head's frame at every instant (the **vestibulo-ocular
    reflex**: the eyes counter-rotate while the head turns, the gaze stays on target).
    The head's task keeps the world's vertical vertical in its image (a point + the
    vertical line through it, thesis §3.2 ``look_with_axis``: no head roll, Donders'
    law) and its null space pulls the trunk upright (:class:`BodyRest`); joint speeds
    are capped at human limits (:func:`~servo.humanoid.realism.human_paced_step`).
    See :meth:`set_gaze`.  False: the plain 10-DoF servo of thesis §3.2 with an instant
    switch of target (kept as the reference the tests compare against).

    Recording at a finer step (:attr:`eye_fine`, recorded as the signal
    ``ACTOR.eye_fine`` by the engine): while a saccade is in flight during a tick, the
    eye angles at :attr:`FINE` sub-steps of the tick (5 ms at 25 Hz), so that
    ``director report RUN --gaze`` measures durations finer than a tick."""

    kind = "actor"
    STAND_HEIGHT = 0.0  # filled from the model: pelvis height above the soles

    def __init__(self, name: str, humanoid: Humanoid, position, heading_deg: float,
                 rng: np.random.Generator, eyelids="open", blink_rate: float = 17.0,
                 params: dict | None = None, walk_speed: float = 0.9,
                 realistic_gaze: bool = True):
        self.name = name
        self.h = humanoid
        self.params = dict(params or {})
        self.loco = Locomotion(humanoid)
        self.scale = float(getattr(humanoid, "scale", 1.0))
        # soles on z = 0 (the foot mesh scales with the body)
        self.ground = -self.loco.ground + SOLE_BELOW_FOOT_FRAME * self.scale
        self.q = humanoid.q_neutral.copy()
        x, y = float(position[0]), float(position[1])
        self.q[humanoid.q_index("root_x")] = x
        self.q[humanoid.q_index("root_z")] = -y
        self.q[humanoid.q_index("root_yaw")] = math.radians(heading_deg)
        self.yaw_i = humanoid.q_index("root_yaw")
        self.root_i = np.array([humanoid.q_index(n) for n in ("root_x", "root_y", "root_z")])
        self._root_l = tuple(self.root_i.tolist())
        self.gaze: GazeServo | None = None
        self.gaze_task = None
        self.gaze_handle = None
        self.gaze_target = None
        self.gaze_report = Report()
        self.walk_goal: Callable[[float], np.ndarray] | None = None  # t -> world point
        self.walk_stop = 0.25
        self.walk_follow = False
        # callable t -> world velocity of a followed target
        self.walk_goal_vel: Callable[[float], np.ndarray] | None = None
        self.walk_handle = None
        self.walk_report = Report()
        self.walk_speed = float(self.params.get("speed", walk_speed))
        self.eyelids = Eyelids(rng, rate_per_min=blink_rate)
        if eyelids != "open":
            self.eyelids.guide(eyelids)
        self.opening = 1.0
        self.speed = 0.0
        self.velocity = np.zeros(3)
        self._pose_cache: tuple[int, np.ndarray] | None = None
        self._eyes_cache: tuple[tuple, np.ndarray] | None = None
        self._eye_pitch_i: int | None = None  # (lids(): looked up once)
        self.realistic_gaze = bool(realistic_gaze)
        self.speeds = HumanSpeedLimits()
        self.head_servo: GazeServo | None = None  # the head's servo (realistic gaze)
        self.saccade: Saccade | None = None
        # (t0, tau, head direction at t0 as three floats)
        self._head_shift: tuple[float, float, tuple] = (0.0, 1.0, (0.0, 0.0, 0.0))
        # the eyes' centre (humanoid frame, three floats) at the last step
        self._eye_pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._eye_i = (humanoid.q_index("eye_yaw"), humanoid.q_index("eye_pitch"))
        self._eye_lim = humanoid.q_limits(("eye_yaw", "eye_pitch"))
        self._eye_lim_f = (tuple(self._eye_lim[0].tolist()), tuple(self._eye_lim[1].tolist()))
        self._head_pose_cache: tuple[bytes, list] | None = None
        self._centre_cache: tuple[tuple, np.ndarray] | None = None  # head()'s, for q
        self._feet_cache: tuple[bytes, np.ndarray] | None = None  # feet's, for q
        # the eyes' centre does not move with the eye joints (head())
        self._centre_fixed = humanoid.eyes_centre_ignores_eye_joints()
        self.eye_fine = np.zeros(1 + 2 * self.FINE)
        self._gaze_fn: Callable[[float], np.ndarray] | None = None
        self._gaze_f: Callable[[float], tuple] | None = None  # the same, as floats
        self._precision = 1e-3
        self._eye0 = (0.0, 0.0)  # the eye angles at the saccade's onset
        # the head's horizon line (set_gaze's line_fn)
        self._line_fn: Callable[[float], tuple] | None = None
        self._horizon_pending = False
        self._head_rest: tuple[list, list] | None = None  # (q, target) at rest, as lists
        self._time = 0.0  # the time of the next step (a gaze shift set now starts then)
        self._gaze_memo: dict = {}  # set_gaze's target per time, within one gaze step
        #: the legs are posed by a scripted pose (seated: director.scenario_prims), not by
        #: the locomotion's IK on feet the pose has taken off the ground
        self.legs_posed = False

    # -- frames -----------------------------------------------------------------
    def to_world(self, p_h: np.ndarray) -> np.ndarray:
        """``H2W_R p + (0, 0, ground)``, i.e. (x, −z, y + ground), on floats."""
        x, y, z = _float_list(p_h)
        return np.array((x, 0.0 - z, y + self.ground))

    def to_humanoid(self, p_w) -> np.ndarray:
        """``H2W_Rᵀ (p − (0, 0, ground))``, i.e. (x, z − ground, −y), on floats."""
        x, y, z = _float_list(p_w)
        return np.array((x, z - self.ground, 0.0 - y))

    @property
    def root(self) -> np.ndarray:
        """World position of the pelvis."""
        q = self.q
        i, j, k = self._root_l
        return np.array((float(q[i]), 0.0 - float(q[k]), float(q[j]) + self.ground))

    @property
    def feet(self) -> np.ndarray:
        """World position of the feet's centre on the ground (a copy; kept for q's bits:
        the cameras, the zones and the boxes ask for it several times a tick)."""
        q = self.q
        key = q.tobytes()
        c = self._feet_cache
        if c is None or c[0] != key:
            i, _, k = self._root_l
            c = self._feet_cache = (key, np.array((float(q[i]), 0.0 - float(q[k]), 0.0)))
        return c[1].copy()

    def centre(self) -> np.ndarray:
        """The body's centre for cameras (chest height)."""
        return self.feet + np.array([0.0, 0.0, 1.25])

    def head(self) -> np.ndarray:
        """World position of the eyes' centre (a copy).  The eyes turn about it (the
        eyes frame and the eye pitch joint sit on the eye yaw joint's origin: checked
        when the agent is made, :attr:`_centre_fixed`), so it is the head pose's origin
        at q with the eyes at 0 (:meth:`_head_pose`, kept for the head's joints: the
        gaze step's target 30 m ahead of the eyes then costs no forward kinematics).
        The same bits as the eyes' own pose: the eye joints multiply a zero translation
        (exact zeros, whatever their rotation), tested on 60 000 random configurations
        in tests/test_humanoid_agent_floats.py."""
        key = (self.q.tobytes(), self.ground)
        c = self._eyes_cache
        if c is not None and c[0] == key:
            return c[1][:3, 3].copy()
        if self._centre_fixed:
            c = self._centre_cache  # (asked several times a tick: kept for q's bits)
            if c is None or c[0] != key:
                rows = self._head_pose(self._head_q(self.q))
                c = self._centre_cache = (key, np.array(
                    (rows[0][3], 0.0 - rows[2][3], rows[1][3] + self.ground)))
            return c[1].copy()
        self.eyes_pose()
        return self._eyes_cache[1][:3, 3].copy()

    def eyes_pose(self) -> np.ndarray:
        """World pose of the eyes (camera convention: x right, y down, z forward).
        Kept for the configuration's and the ground's bits (every camera's shot, the
        capsules and the gaze ask for it several times a tick); a copy is returned."""
        key = (self.q.tobytes(), self.ground)
        if self._eyes_cache is not None and self._eyes_cache[0] == key:
            return self._eyes_cache[1].copy()
        (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z), _ = (
            self.h.eyes_pose(self.q).tolist())
        # [H2W_R R, to_world(p)] built at once: H2W_R R is (row 0 + 0.0, 0.0 - row 2,
        # row 1 + 0.0), numpy's product bit for bit (tests/test_humanoid_agent_floats.py)
        out = np.array(((r00 + 0.0, r01 + 0.0, r02 + 0.0, x),
                        (0.0 - r20, 0.0 - r21, 0.0 - r22, 0.0 - z),
                        (r10 + 0.0, r11 + 0.0, r12 + 0.0, y + self.ground),
                        (0.0, 0.0, 0.0, 1.0)))
        self._eyes_cache = (key, out)
        return out.copy()

    def heading(self) -> float:
        return float(self.q[self.yaw_i])

    # -- tasks ------------------------------------------------------------------
    def set_gaze(self, target_fn, precision: float, handle, t: float | None = None,
                 line_fn=None) -> None:
        """Look at a world point (a function of time): thesis eq 2.6 on the eyes.

        With realistic gaze (the default, thesis §3.6) a new target starts a gaze shift
        at ``t`` (default: the next step's time): a saccade from where the eyes look now
        (:meth:`_shift`), the head following over :meth:`head_duration`.

        ``line_fn`` (t -> a horizontal world direction): the head's task is then the
        point and *the horizontal line through it along that direction* seen as the
        image's horizontal through its centre -- the horizon as a line feature (thesis
        §6.2.3, Fig 6.5's "horizon"); by default the line is the world's vertical
        through the point, seen vertical (``look_with_axis``).  Either keeps the head's
        roll at 0."""
        self._line_fn = None if line_fn is None else _to_humanoid_direction(line_fn)
        if self.gaze_handle is not None and self.gaze_handle is not handle:
            self.gaze_handle.cancel()
        now = self._time if t is None else float(t)

        memo = self._gaze_memo = {}

        def fn_f(tt):
            # the target in the humanoid frame (to_humanoid, as floats), remembered per
            # time within one gaze step (_gaze_step clears it: the world may move
            # between steps); the realistic gaze asks for it up to a dozen times a tick
            p = memo.get(tt)
            if p is None:
                x, y, z = _float_list(target_fn(tt))
                p = memo[tt] = (x, z - self.ground, 0.0 - y)
            return p

        def fn(tt):  # the same, a (read-only) array
            p = np.array(fn_f(tt))
            p.setflags(write=False)
            return p

        self._gaze_f = fn_f

        if self.realistic_gaze:
            self._shift(fn, now)
        else:
            task = look_at_point(fn, precision)
            if self.gaze is None:
                # least effort (thesis eq 3.29-3.30): upright body in the null space
                self.gaze = GazeServo(self.h, "10dof", task, gain=2.5,
                                      secondary=[RestPosture(alpha=1.0, rest="zero")])
            else:
                self.gaze.set_task(task)
        self.gaze_target = target_fn
        self._gaze_fn = fn
        self._precision = float(precision)
        self.gaze_handle = handle
        self.gaze_report = Report()

    #: gain of the head's servo (1/s): it tracks the head's moving virtual target
    HEAD_GAIN = 6.0
    #: the head's chain: trunk and neck (the eyes are solved analytically)
    HEAD_JOINTS = HUMAN_CHAINS["10dof"][:-2]
    #: sub-steps per tick of :attr:`eye_fine`
    FINE = 8
    #: the main sequence of the saccades (servo.humanoid.saccade)
    SEQUENCE = MainSequence()

    #: the gaze's joint ranges (deg): a person's trunk and neck for a gaze task, in the
    #: sign convention written in servo.humanoid.model (``*_Z`` flexion positive
    #: forward) -- the URDF's own allow a 45 deg backward and 180 deg forward bend of
    #: the lumbar spine alone
    GAZE_RANGES_DEG = HUMAN_GAZE_RANGES_DEG

    def gaze_chain(self):
        """The head servo's chain (:data:`HEAD_JOINTS`) within :data:`GAZE_RANGES_DEG`."""
        c = self.h.chain(self.HEAD_JOINTS)
        lo, hi = c.lower.copy(), c.upper.copy()
        for i, n in enumerate(c.joint_names):
            if n in self.GAZE_RANGES_DEG:
                lo[i], hi[i] = (math.radians(v) for v in self.GAZE_RANGES_DEG[n])
        return c.with_limits(lo, hi)

    @staticmethod
    def head_duration(amplitude_deg: float) -> float:
        """The head's part of a gaze shift (s): 0.15 s + 7 ms/deg, at least 0.25 s --
        slower than the saccade (the head's inertia; Freedman & Sparks 1997 report head
        movements of 200-600 ms for 20-80° gaze shifts)."""
        return max(0.25, 0.15 + 0.007 * abs(float(amplitude_deg)))

    #: gaze shifts from this amplitude (deg) trigger a blink (Evinger et al. 1994:
    #: gaze-evoked blinks; the eyelids keep their configured rate)
    BLINK_SHIFT_DEG = 30.0

    def _head_q(self, q) -> np.ndarray:
        """q with both eye joints at 0: its ``eyes`` frame is the head's frame."""
        qh = np.array(q, dtype=float)
        qh[self._eye_i[0]] = qh[self._eye_i[1]] = 0.0
        return qh

    def _head_virtual(self, t: float) -> np.ndarray:
        """The head task's target at t (humanoid frame): the gaze target seen from the
        eyes, its direction moved from the head's direction at the shift's start to the
        target's over the head's duration (minimum jerk), at the target's distance."""
        return np.array(self._head_virtual_f(t))

    def _head_virtual_f(self, t: float) -> tuple[float, float, float]:
        """:meth:`_head_virtual` on Python floats (the head's feature, every head tick):
        the norm, the division, :func:`~servo.humanoid.saccade.slerp` and the sums in
        numpy's order of operations, the same bits (a 3-vector's dot product and norm
        on floats are numpy's: tests/test_humanoid_agent_floats.py)."""
        t0, tau, h0 = self._head_shift
        px, py, pz = self._gaze_f(t)
        ex, ey, ez = self._eye_pos
        dx, dy, dz = px - ex, py - ey, pz - ez
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r < 1e-6:
            return px, py, pz
        x = min(max((t - t0) / tau, 0.0), 1.0)
        s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
        u1 = (dx / r, dy / r, dz / r)
        u1 = self._reach_f(*u1) or u1
        # slerp(h0, u1, s)
        h0x, h0y, h0z = h0
        c = h0x * u1[0] + h0y * u1[1] + h0z * u1[2]
        if c > 1.0 - 1e-12 or s >= 1.0:
            u = u1
        elif c < -1.0 + 1e-9:
            u = u1 if s >= 0.5 else (h0x, h0y, h0z)
        else:
            th = math.acos(c)
            sn = math.sin(th)
            a, b = math.sin((1.0 - s) * th) / sn, math.sin(s * th) / sn
            u = (a * h0x + b * u1[0], a * h0y + b * u1[1], a * h0z + b * u1[2])
        # on its way the head stays within its reach too: the great circle between two
        # directions far apart (a look from one side to the other, the body turning)
        # dips below the head's lowest elevation
        if s < 1.0:
            u = self._reach_f(*u) or u
        return ex + r * u[0], ey + r * u[1], ez + r * u[2]

    #: the head's reach (deg) about the body's vertical -- trunk twist 30 + neck 75
    #: (GAZE_RANGES_DEG), less a margin: a gaze target beyond it is looked at with the
    #: head at its edge and the eyes (+-28 deg in their orbits) taking the rest.  Aiming
    #: the head itself out of its reach left its task unreachable: the servo then pulled
    #: every joint to its limit, the trunk leaning sideways and the head rolling
    #: (issue 9: Donders/Listing, the torso upright while looking)
    HEAD_AZIMUTH_DEG = 95.0
    #: the head's lowest elevation (deg) facing forward: a look further down is the
    #: eyes' (up to their -28 deg in the orbit: 68 deg below the horizon in all), as a
    #: person looking at a shelf, a counter or a phone lowers the eyes and flexes the
    #: neck rather than folding over.  Aiming the head itself lower put its task out of
    #: the neck's and trunk's ranges (HUMAN_GAZE_RANGES_DEG): the trunk bent to its
    #: limit, and the head's servo, its axes at their limits, stopped the gaze as
    #: impossible though the eyes could have taken up the rest (issue 10: the shop's
    #: search then never converged on a low spot of the shelf, so never saw the cookies)
    HEAD_MIN_ELEVATION_DEG = -40.0
    #: turned far round, the neck's flexion axis is twisted with it: looking down there
    #: would bend the trunk sideways -- the head pitches less, the eyes more.  The
    #: head's lowest elevation (deg): HEAD_MIN_ELEVATION_DEG up to TURNED_FROM_DEG of
    #: azimuth, then rising linearly to TURNED_MIN_ELEVATION_DEG at HEAD_AZIMUTH_DEG
    TURNED_FROM_DEG = 60.0
    TURNED_MIN_ELEVATION_DEG = -15.0

    def _head_reach(self, u: np.ndarray) -> np.ndarray:
        """A unit direction (humanoid frame) brought within the head's reach
        (:data:`HEAD_AZIMUTH_DEG`, :data:`TURNED_MIN_ELEVATION_DEG`) about the body's
        heading; a direction within it is returned as it is."""
        w = self._reach_f(*u.tolist())
        return u if w is None else np.array(w)

    def _reach_f(self, ux: float, uy: float, uz: float) -> tuple[float, float, float] | None:
        """:meth:`_head_reach` on floats: the direction brought within reach, or None
        when it is within it."""
        yaw = float(self.q[self.yaw_i])
        cy, sy = math.cos(yaw), math.sin(yaw)
        # the body's forward (cos, 0, -sin) and left (-sin, 0, -cos): X fwd, Y up, Z right
        fw, lf = ux * cy - uz * sy, -ux * sy - uz * cy
        az = math.atan2(lf, fw)
        el = math.asin(max(-1.0, min(1.0, uy)))
        amax = math.radians(self.HEAD_AZIMUTH_DEG)
        a0 = math.radians(self.TURNED_FROM_DEG)
        e0 = math.radians(self.HEAD_MIN_ELEVATION_DEG)
        e1 = math.radians(self.TURNED_MIN_ELEVATION_DEG)
        w = min(1.0, max(0.0, (abs(az) - a0) / (amax - a0)))
        elo = e0 + w * (e1 - e0)
        if abs(az) <= amax and el >= elo:
            return None
        az = min(max(az, -amax), amax)
        w = min(1.0, max(0.0, (abs(az) - a0) / (amax - a0)))
        elo = e0 + w * (e1 - e0)
        el = max(el, elo)
        ce = math.cos(el)
        f, lt = ce * math.cos(az), ce * math.sin(az)
        return (f * cy - lt * sy, math.sin(el), -f * sy - lt * cy)

    def _shift(self, fn, t: float) -> None:
        """Start a gaze shift to the target ``fn`` (humanoid frame) at time ``t``."""
        self._gaze_fn = fn
        oMe = self.h.eyes_pose(self.q)
        e, g0 = oMe[:3, 3], oMe[:3, 2].copy()
        self._eye_pos = tuple(e.tolist())
        d = np.asarray(fn(t), dtype=float) - e
        u = d / max(float(np.linalg.norm(d)), 1e-12)
        amp = math.degrees(math.acos(float(np.clip(g0 @ u, -1.0, 1.0))))
        if amp >= self.BLINK_SHIFT_DEG:  # large gaze shifts come with a blink
            self.eyelids.blink()
        Mh = self.h.eyes_pose(self._head_q(self.q))
        h0 = Mh[:3, 2].copy()
        # how far the eyes can go toward the target in their orbits (the head is slow)
        yaw, pitch = eye_angles(Mh[:3, :3], u)
        lo, hi = self._eye_lim
        yaw, pitch = min(max(yaw, lo[0]), hi[0]), min(max(pitch, lo[1]), hi[1])
        cp = math.cos(pitch)
        g1 = Mh[:3, :3] @ np.array([-math.sin(yaw) * cp, -math.sin(pitch), math.cos(yaw) * cp])
        reach = math.degrees(math.acos(float(np.clip(g0 @ g1, -1.0, 1.0))))
        self.saccade = Saccade(t, g0, amp, self.SEQUENCE, reach_deg=reach)
        self._eye0 = (float(self.q[self._eye_i[0]]), float(self.q[self._eye_i[1]]))
        head_amp = math.degrees(math.acos(float(np.clip(h0 @ u, -1.0, 1.0))))
        self._head_shift = (float(t), self.head_duration(head_amp), tuple(h0.tolist()))
        self._head_rest = None
        # the head moves with the world's vertical seen vertical; a horizon line
        # takes over once its target has arrived (_gaze_step: both agree there)
        task = self._vertical_task()
        self._horizon_pending = self._line_fn is not None
        if self.head_servo is None:
            chain = self.gaze_chain()
            self.head_servo = GazeServo(self.h, chain, task, gain=self.HEAD_GAIN,
                                  secondary=[BodyRest(chain)], stall_time=None)
        else:
            self.head_servo.set_task(task)

    #: s* of the head's tasks: the point at the centre, the line through it seen
    #: vertical (``look_with_axis``, thesis §3.2) or horizontal (the horizon)
    _VERTICAL = np.concatenate([np.zeros(2), Line((0.0, 0.0, 1.0), (0.0, -1.0, 0.0))
                                .value(np.eye(4))])
    _HORIZONTAL = np.concatenate([np.zeros(2), Line((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
                                  .value(np.eye(4))])

    def _line_task(self, name: str, direction_fn, desired) -> GazeTask:
        """The head's task: the virtual target (a point) and the line through it along
        ``direction_fn(t)`` -- :func:`~servo.humanoid.gaze.look_with_axis` with the
        feature built once per time (the servo asks for it more than once a tick)."""
        virtual = self._head_virtual_f
        memo: list = [None, None]

        def feature(t):
            if memo[0] != t:
                p = virtual(t)
                memo[0], memo[1] = t, PointLine(p, direction_fn(t))
            return memo[1]

        return GazeTask(name, feature, desired, 1e-3, True)

    def _vertical_task(self) -> GazeTask:
        """The world's vertical through the head's target, seen vertical: no roll."""
        up = tuple(np.asarray(self.h.up, dtype=float).tolist())  # PointLine reads floats
        return self._line_task("look_with_axis", lambda t: up, self._VERTICAL)

    def _horizon_task(self) -> GazeTask:
        """The head's task for the horizon: the virtual target (a point) and the
        horizontal line through it (``servo.features.Line``), s* = the point at the
        centre, the line the image's horizontal through it (rank 3)."""
        return self._line_task("look_at_horizon", self._line_fn, self._HORIZONTAL)

    def _head_pose(self, qh: np.ndarray) -> list:
        """The eyes frame's pose (nested lists, rows of the 4×4) at a head configuration
        ``qh`` (eyes at 0), remembered for the last ``qh`` (its bits): a head at rest
        costs no forward kinematics.  (Keyed by the whole of ``qh``, one call, not by the
        joints carrying the eyes alone: picking them out cost a second numpy call at
        each of the three or four asks a tick, and a tick that moves the legs or the
        arms mostly moves the root too -- the museum's 1000 ticks make 1351 eyes
        Jacobians against 1346, the night grocery's 3172 ticks 16674 against 16135.)"""
        key = qh.tobytes()
        if self._head_pose_cache is not None and self._head_pose_cache[0] == key:
            return self._head_pose_cache[1]
        # the pose with its Jacobian (the same pass over the joints): the head servo's
        # step at this qh then reads both again (Humanoid._eyes_rows_and_jacobian keeps
        # them for qh's bits)
        q = self.h._check_q(qh)
        rows = self.h._eyes_rows_and_jacobian(q, key if q is qh else None)[0]
        self._head_pose_cache = (key, rows)
        return rows

    def _eyes_at(self, qh: np.ndarray, t: float) -> tuple[float, float, float]:
        """(eye_yaw, eye_pitch, gaze error in rad) at time t for the head
        configuration ``qh`` (eyes at 0): the saccade's direction in the head's frame,
        within the eyes' limits.  Scalar arithmetic (:func:`eye_angles` written out)."""
        (r00, r01, r02, ex), (r10, r11, r12, ey), (r20, r21, r22, ez), _ = self._head_pose(qh)
        gx, gy, gz = self._gaze_f(t)
        dx, dy, dz = gx - ex, gy - ey, gz - ez
        n = math.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = (dx / n, dy / n, dz / n) if n > 1e-9 else (r02, r12, r22)
        sac = self.saccade
        (ylo, plo), (yhi, phi) = self._eye_lim_f
        if sac is not None and sac.share < 1.0 and t < sac.end:
            # a target beyond the eyes' range: the eyes go on the main sequence to their
            # limit toward it (in the orbit), the head carrying the gaze on from there
            yaw, pitch = _eye_angles(r00, r01, r02, r10, r11, r12, r20, r21, r22, ux, uy, uz)
            yaw = min(max(yaw, ylo), yhi)
            pitch = min(max(pitch, plo), phi)
            p = sac.progress(t)
            yaw = self._eye0[0] + p * (yaw - self._eye0[0])
            pitch = self._eye0[1] + p * (pitch - self._eye0[1])
        else:
            gx, gy, gz = ux, uy, uz
            if sac is not None and sac.progress(t) < 1.0:
                gx, gy, gz = sac.direction(t, np.array((ux, uy, uz))).tolist()
            yaw, pitch = _eye_angles(r00, r01, r02, r10, r11, r12, r20, r21, r22, gx, gy, gz)
            yaw = min(max(yaw, ylo), yhi)
            pitch = min(max(pitch, plo), phi)
        cp = math.cos(pitch)
        ax, ay, az = -math.sin(yaw) * cp, -math.sin(pitch), math.cos(yaw) * cp
        c = ((r00 * ax + r01 * ay + r02 * az) * ux + (r10 * ax + r11 * ay + r12 * az) * uy
             + (r20 * ax + r21 * ay + r22 * az) * uz)
        err = math.acos(max(-1.0, min(1.0, c)))
        return yaw, pitch, err

    def drop_gaze(self, handle) -> None:
        if self.gaze_handle is handle:
            self.gaze_handle = None
            self.gaze_target = None

    def set_walk(self, goal_fn, stop: float, follow: bool, handle, goal_vel=None) -> None:
        """Walk to ``goal_fn(t)`` and stop ``stop`` m from it (``follow``: never done;
        ``goal_vel``, the followed target's velocity, is fed forward so the follower
        keeps pace at about ``stop`` m instead of lagging behind)."""
        if self.walk_handle is not None and self.walk_handle is not handle:
            self.walk_handle.cancel()
        self.walk_goal, self.walk_stop, self.walk_follow = goal_fn, stop, follow
        self.walk_goal_vel = goal_vel if follow else None
        self.walk_handle = handle
        self.walk_report = Report()

    def drop_walk(self, handle) -> None:
        if self.walk_handle is handle:
            self.walk_handle = None
            self.walk_goal = None

    # -- one tick ---------------------------------------------------------------
    def _turn(self, direction_w, dt: float, rate: float = 1.6) -> None:
        want = math.atan2(direction_w[1], direction_w[0])
        cur = self.q.item(self.yaw_i)  # (a float: numpy's scalar, the same arithmetic)
        d = (want - cur + math.pi) % (2 * math.pi) - math.pi
        # min(max()) is np.clip bit for bit on floats (the bounds are not NaN)
        self.q[self.yaw_i] = cur + float(min(max(d, -rate * dt), rate * dt))

    def step(self, t: float, dt: float) -> None:
        """One tick: the walk (or the body turning toward a gaze target far to the
        side), the locomotion, the gaze, the eyelids.  Vectors on Python floats (2- and
        3-vectors were numpy calls of a microsecond each): a 2-norm is
        ``sqrt(x x + y y)``, ``H2W_R v`` is ``(x + 0.0, 0.0 - z, y + 0.0)`` and
        ``H2W_Rᵀ v`` is ``(x + 0.0, z + 0.0, 0.0 - y)`` -- numpy's results bit for bit,
        signed zeros included (checked in tests/test_humanoid_agent_floats.py)."""
        self._time = t
        # the configuration recorded at t (_turn edits self.q), kept for the eyes' fine
        # sub-steps of a saccade in flight during this tick (_gaze_step), else None
        sac = self.saccade
        q_start = (self.q.copy() if sac is not None and sac.t0 < t + dt and sac.end > t
                   else None)
        vx = vy = vz = 0.0  # the requested world velocity
        walking = self.walk_goal is not None and not (
            self.walk_handle is not None and self.walk_handle.suspended)
        if walking and self.walk_goal is not None:
            g0, g1 = _float_list(self.walk_goal(t))[:2]
            q = self.q
            i, _, k = self._root_l
            d0, d1 = g0 - float(q[i]), g1 - (0.0 - float(q[k]))  # goal - feet
            dist = math.sqrt(d0 * d0 + d1 * d1)
            self.walk_report.error = dist
            if dist > self.walk_stop:
                u0, u1 = d0 / dist, d1 / dist
                yaw = self.heading()
                align = max(0.0, u0 * math.cos(yaw) + u1 * math.sin(yaw))
                ff, cap = 0.0, self.walk_speed
                if self.walk_goal_vel is not None:  # keep pace with a moving target
                    w0, w1 = np.asarray(self.walk_goal_vel(t)).tolist()[:2]
                    ff = max(0.0, float(w0 * u0 + w1 * u1))
                    cap = max(self.walk_speed, min(1.3 * self.walk_speed, ff + 0.2))
                speed = min(cap, 0.8 * (dist - self.walk_stop) + 0.15 + ff) * align ** 2
                vx, vy, vz = u0 * speed, u1 * speed, 0.0 * speed
                self._turn((u0, u1), dt)
            elif self.walk_report.status == RUNNING and not self.walk_follow:
                self.walk_report.status = DONE
        elif self.gaze_target is not None and (self.gaze or self.head_servo) is not None:
            # standing: turn the body toward a gaze target far to the side
            g0, g1 = _float_list(self.gaze_target(t))[:2]
            q = self.q
            i, _, k = self._root_l
            d0, d1 = g0 - float(q[i]), g1 - (0.0 - float(q[k]))  # target - feet
            n = math.sqrt(d0 * d0 + d1 * d1)
            if n > 0.3:
                yaw = self.heading()
                u0, u1 = d0 / n, d1 / n
                c = u0 * math.cos(yaw) + u1 * math.sin(yaw)
                if math.acos(float(min(max(c, -1), 1))) > math.radians(35):
                    self._turn((u0, u1), dt, rate=1.0)
        q, info = self.loco.step(self.q, (vx + 0.0, vz + 0.0, 0.0 - vy), dt,
                                 legs=not self.legs_posed)
        w0, w1, w2 = self.loco.root_velocity_xyz  # info.root_velocity's floats
        v0, v1 = w0 + 0.0, 0.0 - w2
        self.velocity = np.array((v0, v1, w1 + 0.0))
        self.speed = math.sqrt(v0 * v0 + v1 * v1)
        q[self.yaw_i] = self.q[self.yaw_i]
        self.q = q
        self.eye_fine[0] = 0.0
        self._gaze_memo.clear()  # the target may follow this body (glance_down): moved
        if self.gaze_target is not None and not (
                self.gaze_handle is not None and self.gaze_handle.suspended):
            if self.realistic_gaze:
                self._gaze_step(t, dt, q_start)
            else:
                q, status, ginfo = self.gaze.step(self.q, dt, t + dt)
                self.q = np.asarray(q, dtype=float)
                self._gaze_status(status, float(ginfo.error_norm), ginfo.reason)
        self.opening = self.eyelids.step(dt)
        self._time = t + dt

    def _gaze_status(self, status, error: float, reason: str = "") -> None:
        self.gaze_report.error = error
        if status is TaskStatus.IMPOSSIBLE:
            if self.gaze_report.status == RUNNING:
                self.gaze_report.status = IMPOSSIBLE
                self.gaze_report.reason = reason
        elif status is TaskStatus.CONVERGED and self.gaze_report.status == RUNNING:
            self.gaze_report.status = DONE

    def _gaze_step(self, t: float, dt: float, q_start: np.ndarray | None) -> None:
        """One tick of the realistic gaze (class docstring): the head's servo on q with
        the eyes at 0, then the eyes from the saccade at t + dt (and at the sub-steps
        of the tick while it is in flight, :attr:`eye_fine`: the body interpolated
        linearly from ``q_start``, the configuration recorded at t, to the new one --
        what ``director report --gaze`` reconstructs; ``q_start`` None: no saccade in
        flight this tick).  (``step`` has cleared the
        targets remembered: the world, other actors and objects, moved since.)"""
        qh0 = self._head_q(self.q)
        rows = self._head_pose(qh0)
        self._eye_pos = (rows[0][3], rows[1][3], rows[2][3])
        t0, tau, _ = self._head_shift
        if t < t0 + tau and self._head_behind(rows, t):
            # the body turned faster than the head followed: its target went behind the
            # head's image plane, where the head's servo cannot act (its task is
            # impossible there, nothing moves) -- the shift goes on from where the head
            # looks now
            h_now = np.array((rows[0][2], rows[1][2], rows[2][2]))
            d = np.asarray(self._gaze_fn(t), dtype=float) - np.array(self._eye_pos)
            u = self._head_reach(d / max(float(np.linalg.norm(d)), 1e-12))
            amp = math.degrees(math.acos(float(np.clip(h_now @ u, -1.0, 1.0))))
            self._head_shift = (float(t), self.head_duration(amp),
                                (rows[0][2], rows[1][2], rows[2][2]))
        if self._horizon_pending and t >= self._head_shift[0] + self._head_shift[1]:
            self._horizon_pending = False
            self.head_servo.set_task(self._horizon_task())
        # a head at rest on a still target, the body not moved since: nothing to servo
        # (the common case of a long fixation; the eyes still follow the target)
        # (lists compared as np.array_equal compares: by value, NaN unequal)
        idle = (self._head_rest is not None and t >= self._head_shift[0] + self._head_shift[1]
                and qh0.tolist() == self._head_rest[0]
                and list(self._gaze_f(t)) == self._head_rest[1])
        if idle:
            q1, hstatus, hreason = qh0, TaskStatus.CONVERGED, ""
        else:
            q1, hstatus, hinfo = human_paced_step(self.head_servo, qh0, dt, t, self.speeds)
            hreason = hinfo.reason  # (q1: a float array, human_paced_step's copy)
            # at rest when the head's image error is below 2e-3 (0.1 deg: the eyes,
            # solved exactly, take it up) and it moved less than 1e-4 rad this tick
            rest = False
            if hinfo.error_norm < 2e-3:
                moved = getattr(hinfo, "joint_values", None)
                moved = moved() if moved is not None else None
                if moved is not None:  # the chain's values before and after, floats
                    # (the other joints unchanged: np.abs(q1 - qh0).max() < 1e-4 on
                    # floats; NaN not at rest, as numpy's max makes it NaN)
                    rest = all(abs(b - a) < 1e-4 for a, b in zip(*moved))
                else:
                    rest = float(np.abs(q1 - qh0).max()) < 1e-4
            self._head_rest = (q1.tolist(), list(self._gaze_f(t + dt))) if rest else None
        sac = self.saccade
        if q_start is not None:  # a saccade in flight this tick (step)
            n = self.FINE
            fine = self.eye_fine
            qs = self._head_q(q_start)
            for i in range(1, n + 1):
                ts = t + dt * i / n
                yaw, pitch, _ = self._eyes_at(qs + (q1 - qs) * (i / n), ts)
                fine[2 * i - 1], fine[2 * i] = yaw, pitch
            fine[0] = 1.0
            yaw, pitch = float(fine[-2]), float(fine[-1])
            err = self._eyes_at(q1, t + dt)[2]
        else:
            yaw, pitch, err = self._eyes_at(q1, t + dt)
        q1[self._eye_i[0]], q1[self._eye_i[1]] = yaw, pitch
        self.q = q1
        landed = sac is None or t + dt >= sac.end
        if landed and err < self._precision:
            status = TaskStatus.CONVERGED
        elif (landed and (hstatus is TaskStatus.IMPOSSIBLE or self._head_rest is not None)
              and self._eyes_at_limit(yaw, pitch)):
            # the gaze is impossible only when the eyes, at their limit in the orbit,
            # cannot take up what the head (stopped, or at rest at its reach) leaves:
            # a head stopped with the eyes still free is no reason to give up
            status = TaskStatus.IMPOSSIBLE
            hreason = hreason or "the target is beyond the eyes' reach with the head at its own"
        else:
            status = TaskStatus.RUNNING
        self._gaze_status(status, math.tan(min(err, 1.5)), hreason)

    def _head_behind(self, rows, t: float) -> bool:
        """Whether the head's target at ``t`` is less than 0.1 of its distance in front
        of the head's image plane (``rows``: the head's pose)."""
        hx, hy, hz = self._head_virtual_f(t)
        ex, ey, ez = self._eye_pos
        v0, v1, v2 = hx - ex, hy - ey, hz - ez
        depth = rows[0][2] * v0 + rows[1][2] * v1 + rows[2][2] * v2
        return depth < 0.1 * math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)

    def _eyes_at_limit(self, yaw: float, pitch: float) -> bool:
        """Whether an eye angle is at its limit (within 1e-6 rad)."""
        (ylo, plo), (yhi, phi) = self._eye_lim_f
        return (yaw <= ylo + 1e-6 or yaw >= yhi - 1e-6
                or pitch <= plo + 1e-6 or pitch >= phi - 1e-6)

    def lids(self) -> np.ndarray:
        """(opening, upper lid angle, lower lid angle) -- :mod:`servo.humanoid.eyelids`
        (``pose_for``, in floats: recorded every tick for every actor)."""
        i = self._eye_pitch_i
        if i is None:
            i = self._eye_pitch_i = self.h.q_index("eye_pitch")
        pitch = float(self.q[i])
        opening = self.opening
        L = self.eyelids
        if not (math.isfinite(opening) and 0.0 <= opening <= 1.0 and math.isfinite(pitch)):
            p = L.pose_for(opening, pitch)  # its error message
            return np.array([opening, p.upper, p.lower])
        meet = math.radians(L.MEET_DEG)
        upper = (meet + opening * (math.radians(L.UPPER_OPEN_DEG) - meet)
                 + L.UPPER_FOLLOWS_PITCH * pitch * opening)
        lower = meet + opening * (math.radians(L.LOWER_OPEN_DEG) - meet)
        return np.array([opening, max(upper, lower), lower])

    # -- read-only views (for checks and tests) ---------------------------------------
    #: s* of the head's task seen vertical (:data:`_VERTICAL`)
    VERTICAL = _VERTICAL

    def head_q(self, q) -> np.ndarray:
        """``q`` with both eye joints at 0: its ``eyes`` frame is the head's frame."""
        return self._head_q(q)

    @property
    def head_rest(self):
        """``(q, target)`` of the head at rest on a still target, else None."""
        return self._head_rest
