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
from servo.humanoid.eyelids import Eyelids
from servo.humanoid.gaze import GazeServo, look_at_point
from servo.humanoid.locomotion import Locomotion
from servo.humanoid.model import Humanoid
from servo.humanoid.realism import (
    HumanSpeedLimits,
    RestPosture,
    SaccadeParams,
    human_paced_step,
)
from servo.humanoid.transitions import BodyFrame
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
    from servo.humanoid.model import load_humanoid

    return load_humanoid(scale=actor_scale(spec))


# humanoid (X fwd, Y up, Z right) -> world (x, y, z up)
H2W_R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class EyeLead:
    """The joint-space secondary term of a realistic gaze shift (thesis §3.6.1-3.6.3),
    one :class:`~servo.humanoid.gaze.JointTask` in the gaze servo's null space:

    * during the shift (``tau`` s from its start) it holds the neck and trunk where
      they were, ``e2 = alpha_hold (q - q_hold)`` on those joints: the gaze task is
      then served by the eyes -- **the eyes lead** (a saccade; at their limits the
      hard-limit guard hands the rest to the neck);
    * then, over ``fade`` s (a cosine), the hold gives way to the vestibulo-ocular
      reflex, ``e2 = alpha_vor q_eye`` (a rest posture of the eyes only, §3.6.3): in
      the null space of the gaze task the eyes return to centre while **the head
      follows** and carries the gaze, the image error staying ~0.

    The weights change smoothly in time, so the joint velocities never jump."""

    name = "eye_lead"

    def __init__(self, chain, alpha_hold: float = 1.0, alpha_vor: float = 0.5,
                 fade: float = 0.3):
        names = list(chain.joint_names)
        self.is_eye = np.array([n in ("eye_yaw", "eye_pitch") for n in names])
        self.is_body = np.array([n not in ("eye_yaw", "eye_pitch", "root_x", "root_y",
                                           "root_z") for n in names]) & ~self.is_eye
        self.alpha_hold, self.alpha_vor, self.fade = alpha_hold, alpha_vor, fade
        self.q_hold = np.zeros(len(names))
        self.t0, self.tau = -math.inf, 0.0
        self.chain = chain

    def shift(self, q_full, t: float, tau: float) -> None:
        """A gaze shift starts at ``t`` and lasts ``tau`` s: hold the body as it is."""
        self.q_hold = self.chain.get(q_full).copy()
        self.t0, self.tau = float(t), float(tau)

    def weight(self, t: float) -> float:
        """1 while the eyes lead, then a cosine down to 0 (the VOR's share is 1 - w)."""
        x = (t - self.t0 - self.tau) / self.fade
        if x <= 0.0:
            return 1.0 if t >= self.t0 else 0.0
        if x >= 1.0:
            return 0.0
        return 0.5 + 0.5 * math.cos(math.pi * x)

    def gradient(self, q, chain, t: float) -> np.ndarray:
        w = self.weight(t)
        q = np.asarray(q, dtype=float)
        hold = np.where(self.is_body, self.alpha_hold * (q - self.q_hold), 0.0)
        vor = np.where(self.is_eye, self.alpha_vor * q, 0.0)
        return w * hold + (1.0 - w) * vor


class HumanoidAgent:
    """A humanoid actor: Pinocchio configuration q, a gaze servo (10-DoF chain, thesis
    §3.2), a locomotion module (§3.5) and eyelids (§6.2.1).  Two task slots: ``gaze``
    and ``walk``.

    ``realistic_gaze`` (default True): every new gaze target is a gaze shift --
    a polar transition of the target (§3.4.2.3), the eyes leading, the head following
    and the eyes re-centring (:class:`EyeLead`, §3.6), joint speeds capped at human
    limits (:func:`~servo.humanoid.realism.human_paced_step`); see :meth:`set_gaze`.
    False: the plain servo of thesis §3.2 with an instant switch of target (kept as
    the reference the tests compare against)."""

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
        self.realistic_gaze = bool(realistic_gaze)
        self.speeds = HumanSpeedLimits()
        self.lead: EyeLead | None = None
        self._time = 0.0  # the time of the next step (a gaze shift set now starts then)

    # -- frames -----------------------------------------------------------------
    def to_world(self, p_h: np.ndarray) -> np.ndarray:
        return H2W_R @ p_h + np.array([0.0, 0.0, self.ground])

    def to_humanoid(self, p_w) -> np.ndarray:
        return H2W_R.T @ (np.asarray(p_w, dtype=float) - np.array([0.0, 0.0, self.ground]))

    @property
    def root(self) -> np.ndarray:
        """World position of the pelvis."""
        return self.to_world(self.q[self.root_i])

    @property
    def feet(self) -> np.ndarray:
        r = self.root
        return np.array([r[0], r[1], 0.0])

    def centre(self) -> np.ndarray:
        """The body's centre for cameras (chest height)."""
        return self.feet + np.array([0.0, 0.0, 1.25])

    def head(self) -> np.ndarray:
        return self.eyes_pose()[:3, 3]

    def eyes_pose(self) -> np.ndarray:
        """World pose of the eyes (camera convention: x right, y down, z forward)."""
        oMe = self.h.eyes_pose(self.q)
        out = np.eye(4)
        out[:3, :3] = H2W_R @ oMe[:3, :3]
        out[:3, 3] = self.to_world(oMe[:3, 3])
        return out

    def heading(self) -> float:
        return float(self.q[self.yaw_i])

    # -- tasks ------------------------------------------------------------------
    def set_gaze(self, target_fn, precision: float, handle, t: float | None = None) -> None:
        """Look at a world point (a function of time): thesis eq 2.6 on the eyes.

        With realistic gaze (the default, thesis §3.4 and §3.6) a new target is a
        *gaze shift*, never a jump: :meth:`GazeServo.transition_to` with
        ``path="polar"`` moves a virtual target from the old target to the new one
        round the eyes (eq 3.16-3.24, Fig 3.14b) over :meth:`shift_duration`; during
        the shift the eyes lead (:class:`EyeLead` holds the neck and trunk in the null
        space), then the head follows while the vestibulo-ocular reflex re-centres
        the eyes (§3.6.3); joint speeds are capped at human limits
        (:func:`~servo.humanoid.realism.human_paced_step`).  The first gaze of an actor
        shifts from where its eyes look (3 m along the optical axis)."""
        if self.gaze_handle is not None and self.gaze_handle is not handle:
            self.gaze_handle.cancel()
        now = self._time if t is None else float(t)

        def fn(tt):
            return self.to_humanoid(target_fn(tt))

        task = look_at_point(fn, precision)
        if self.gaze is None:
            if self.realistic_gaze:
                oMe = self.h.eyes_pose(self.q)
                here = oMe[:3, 3] + 3.0 * oMe[:3, 2]
                start = look_at_point(here, precision)
                chain = self.gaze_chain()
                self.lead = EyeLead(chain)
                sec = [self.lead, RestPosture(alpha=1.0, rest="zero")]
                self.gaze = GazeServo(self.h, chain, start, gain=self.GAZE_GAIN,
                                      secondary=sec)
            else:
                # least effort (thesis eq 3.29-3.30): upright body in the null space
                self.gaze = GazeServo(self.h, self.gaze_chain(), task, gain=2.5,
                                      secondary=[RestPosture(alpha=1.0, rest="zero")])
        elif not self.realistic_gaze:
            self.gaze.set_task(task)
        if self.realistic_gaze:
            self._shift(task, fn, now)
        self.gaze_target = target_fn
        self.gaze_handle = handle
        self.gaze_report = Report()

    #: the gaze's joint ranges (deg; human.urdf's 10dof chain, Z = flexion, negative
    #: forward; X = lateral bend; Y = twist): looking moves the trunk a little and the
    #: neck within its ranges of motion (flexion 50, extension 40, rotation 75, lateral
    #: 30) -- the URDF's own allow a 45 deg forward bend of the lumbar spine alone, an
    #: actor looking at the counter in front of her bent over it from the waist
    GAZE_RANGES_DEG = {"middle_lumbar_Z": (-10, 6), "middle_lumbar_X": (-6, 6),
                       "middle_thoracic_Z": (-10, 6), "middle_thoracic_X": (-6, 6),
                       "middle_thoracic_Y": (-30, 30), "middle_cervical_Z": (-50, 40),
                       "middle_cervical_X": (-30, 30), "middle_cervical_Y": (-75, 75)}

    def gaze_chain(self):
        """The 10dof gaze chain with :data:`GAZE_RANGES_DEG` (eyes: the model's)."""
        c = self.h.chain("10dof")
        lo, hi = c.lower.copy(), c.upper.copy()
        for i, n in enumerate(c.joint_names):
            if n in self.GAZE_RANGES_DEG:
                lo[i], hi[i] = (math.radians(v) for v in self.GAZE_RANGES_DEG[n])
        return c.with_limits(lo, hi)

    #: gain of the realistic gaze servo (1/s): lambda dt = 0.24 at 25 Hz is smooth;
    #: 10 (0.4) already overshoots in a 30 deg shift (tests/test_director_actors.py)
    GAZE_GAIN = 6.0

    @staticmethod
    def shift_duration(amplitude_deg: float) -> float:
        """The gaze shift's period tau (s): 2.5 x the saccade main sequence
        (:class:`~servo.humanoid.realism.SaccadeParams`: 30 ms + 2.6 ms/deg), at least
        0.2 s -- the sigmoid blend of :meth:`GazeServo.transition_to` then moves the
        virtual target at most ~2.5 A / tau ~ 330 deg/s (steepness 10), within the
        eyes' 700 deg/s."""
        return max(0.2, 2.5 * SaccadeParams().duration(amplitude_deg))

    #: gaze shifts from this amplitude (deg) trigger a blink (Evinger et al. 1994:
    #: gaze-evoked blinks; the eyelids keep their configured rate)
    BLINK_SHIFT_DEG = 30.0

    def _shift(self, task, fn, t: float) -> None:
        """Start a gaze shift to ``task`` at time ``t`` (see :meth:`set_gaze`)."""
        oMe = self.h.eyes_pose(self.q)
        e = oMe[:3, 3]
        old = self.gaze.task.feature_at(t).points[0]  # type: ignore[attr-defined]  # a Point
        new = np.asarray(fn(t), dtype=float)
        u0, u1 = old - e, new - e
        cos = float(u0 @ u1 / max(np.linalg.norm(u0) * np.linalg.norm(u1), 1e-12))
        amp = math.degrees(math.acos(float(np.clip(cos, -1.0, 1.0))))
        if amp >= self.BLINK_SHIFT_DEG:  # large gaze shifts come with a blink
            self.eyelids.blink()
        tau = self.shift_duration(amp)
        body = BodyFrame.make(e, self.h.up, oMe[:3, 2] - (oMe[:3, 2] @ self.h.up) * self.h.up
                              if abs(float(oMe[:3, 2] @ self.h.up)) < 0.99 else self.h.forward)
        self.gaze.transition_to(task, tau=tau, path="polar", body=body, t_start=t)
        self.lead.shift(self.q, t, tau)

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
    def _turn(self, direction_w: np.ndarray, dt: float, rate: float = 1.6) -> None:
        want = math.atan2(direction_w[1], direction_w[0])
        cur = self.q[self.yaw_i]
        d = (want - cur + math.pi) % (2 * math.pi) - math.pi
        self.q[self.yaw_i] = cur + float(np.clip(d, -rate * dt, rate * dt))

    def step(self, t: float, dt: float) -> None:
        self._time = t
        v_w = np.zeros(3)
        walking = self.walk_goal is not None and not (
            self.walk_handle is not None and self.walk_handle.suspended)
        if walking and self.walk_goal is not None:
            goal = np.asarray(self.walk_goal(t), dtype=float)
            d = goal[:2] - self.feet[:2]
            dist = float(np.linalg.norm(d))
            self.walk_report.error = dist
            if dist > self.walk_stop:
                u = d / dist
                fwd = np.array([math.cos(self.heading()), math.sin(self.heading())])
                align = max(0.0, float(u @ fwd))
                ff, cap = 0.0, self.walk_speed
                if self.walk_goal_vel is not None:  # keep pace with a moving target
                    ff = max(0.0, float(np.asarray(self.walk_goal_vel(t))[:2] @ u))
                    cap = max(self.walk_speed, min(1.3 * self.walk_speed, ff + 0.2))
                speed = min(cap, 0.8 * (dist - self.walk_stop) + 0.15 + ff) * align ** 2
                v_w = np.array([u[0], u[1], 0.0]) * speed
                self._turn(np.array([u[0], u[1]]), dt)
            elif self.walk_report.status == RUNNING and not self.walk_follow:
                self.walk_report.status = DONE
        elif self.gaze_target is not None and self.gaze is not None:
            # standing: turn the body toward a gaze target far to the side
            g = np.asarray(self.gaze_target(t), dtype=float)[:2] - self.feet[:2]
            if np.linalg.norm(g) > 0.3:
                fwd = np.array([math.cos(self.heading()), math.sin(self.heading())])
                u = g / np.linalg.norm(g)
                if math.acos(float(np.clip(u @ fwd, -1, 1))) > math.radians(35):
                    self._turn(u, dt, rate=1.0)
        v_h = H2W_R.T @ v_w
        q, info = self.loco.step(self.q, v_h, dt)
        self.velocity = H2W_R @ np.asarray(info.root_velocity, dtype=float)
        self.speed = float(np.linalg.norm(self.velocity[:2]))
        q[self.yaw_i] = self.q[self.yaw_i]
        self.q = q
        if self.gaze_target is not None and not (
                self.gaze_handle is not None and self.gaze_handle.suspended):
            if self.realistic_gaze:
                q, status, ginfo = human_paced_step(self.gaze, self.q, dt, t, self.speeds)
            else:
                q, status, ginfo = self.gaze.step(self.q, dt, t + dt)
            self.q = np.asarray(q, dtype=float)
            self.gaze_report.error = float(ginfo.error_norm)
            if status is TaskStatus.IMPOSSIBLE:
                if self.gaze_report.status == RUNNING:
                    self.gaze_report.status = IMPOSSIBLE
                    self.gaze_report.reason = ginfo.reason
            elif status is TaskStatus.CONVERGED and self.gaze_report.status == RUNNING:
                self.gaze_report.status = DONE
        self.opening = self.eyelids.step(dt)
        self._time = t + dt

    def lids(self) -> np.ndarray:
        """(opening, upper lid angle, lower lid angle) -- :mod:`servo.humanoid.eyelids`."""
        pitch = float(self.q[self.h.q_index("eye_pitch")])
        p = self.eyelids.pose_for(self.opening, pitch)
        return np.array([self.opening, p.upper, p.lower])
