"""Agents: every camera and every humanoid of a story, with its active servo tasks.

An agent runs one *motion* task at a time (a camera shot; a humanoid has two slots,
``gaze`` and ``walk``, which run together).  Every task reports, after each
:meth:`step`, a status (``running`` / ``done`` / ``impossible``), an error (the norm of
its image error e1 = s - s*) and a reason; the bridge (:mod:`director.bridge`) copies
them into the behaviour's task handles.  A task that is done keeps servoing (a
converged shot stays converged while its target moves); a camera that is not live
keeps servoing too, so a cut shows a settled shot (seed §5.2.2.2).

Conventions, written once here (the world's are in :mod:`director.world`):

* camera twists T = (v, omega) are in the camera frame (x right, y down, z forward),
  m/s and rad/s; the camera moves by ``wMc <- wMc @ exp_se3(T, dt)``
  (:mod:`servo.se3`, :mod:`servo.features`);
* **level cameras** (thesis Annex A): after every step of a task that does not
  constrain the roll (point features: pursuit, pan, look-at), the camera is
  re-levelled: its side axis x is kept parallel to the ground, x = z x up;
* humanoids (Pinocchio, :mod:`servo.humanoid.model`) live in the human.urdf frame
  (X forward, Y up, Z right); the world is z up.  ``H2W`` maps one to the other:
  (x, y, z)_humanoid -> (x, -z, y + ground offset)_world.  A story ``heading`` (deg,
  counter-clockwise about world z from +x) is ``root_yaw`` (rad).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from director.world import Camera, Quad, World, inverse_pose, look_at
from servo.features import Line, Point, Points, Stack, object_twist_in_camera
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
from servo.law import Servo, TaskStatus, VisualTask
from servo.se3 import exp_se3
from servo.secondary import Trajectory
from servo.secondary.distance import DistanceTask
from servo.secondary.occlusion import ImageOcclusion
from servo.spline import EaseInOut, SplineTravel, TCBSpline

RUNNING, DONE, IMPOSSIBLE = "running", "done", "impossible"
UP = np.array([0.0, 0.0, 1.0])

#: height of human.urdf's foot frame above the sole of foot_mesh.STL (m), measured at
#: the neutral pose; checked in tests/test_director_engine.py (soles on z = 0)
SOLE_BELOW_FOOT_FRAME = 0.0765

# humanoid (X fwd, Y up, Z right) -> world (x, y, z up)
H2W_R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


class AgentError(ValueError):
    """A behaviour asked an agent for something that cannot be (bad name, bad point)."""


def level(wMc: np.ndarray) -> np.ndarray:
    """Re-level a camera (thesis Annex A): keep its optical axis z, make its side axis
    x = z x up parallel to the ground, y = z x x (no roll).  A vertical optical axis
    keeps its current side axis."""
    z = wMc[:3, 2]
    x = np.cross(z, UP)
    n = np.linalg.norm(x)
    if n < 1e-6:
        return wMc
    x = x / n
    out = wMc.copy()
    out[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    return out


def rotate_toward(wMc: np.ndarray, target: np.ndarray, w_max: float, dt: float,
                  gain: float = 2.0) -> tuple[np.ndarray, float]:
    """Turn a level camera toward ``target`` (pan and tilt only, no translation):
    angular speed ``gain * angle`` capped at ``w_max``.  Returns (pose, remaining angle)."""
    eye = wMc[:3, 3]
    d = np.asarray(target, dtype=float) - eye
    n = np.linalg.norm(d)
    if n < 1e-9:
        return wMc, 0.0
    d = d / n
    z = wMc[:3, 2]
    angle = math.acos(float(np.clip(z @ d, -1.0, 1.0)))
    if angle < 1e-9:
        return level(wMc), 0.0
    step = min(angle, gain * angle * dt, w_max * dt)
    axis = np.cross(z, d)
    if np.linalg.norm(axis) < 1e-9:
        axis = wMc[:3, 1]
    axis = axis / np.linalg.norm(axis)
    z_new = pin.AngleAxis(step, axis).matrix() @ z
    pose, _ = look_at(eye, eye + z_new, previous_right=wMc[:3, 0])
    return pose, angle - step


# --------------------------------------------------------------------------- camera tasks


@dataclass
class Report:
    """What a task says after a step (copied into the behaviour's task handle)."""

    status: str = RUNNING
    error: float = 0.0
    reason: str = ""
    features: list = field(default_factory=list)  # current image points (pixels)
    desired: list = field(default_factory=list)  # desired image points (pixels)


class CameraTask:
    """Base of the camera tasks: ``step(cam, world, t, dt) -> new pose``."""

    kind = "task"
    level = True

    def __init__(self) -> None:
        self.report = Report()
        self.twist = np.zeros(6)
        self._done = False

    def begin(self, cam: Camera, world: World, t: float) -> None:
        """Called once when the task becomes the camera's active task."""

    def step(self, cam: Camera, world: World, t: float, dt: float) -> np.ndarray:
        raise NotImplementedError

    def finish(self, error: float = 0.0) -> None:
        self._done = True
        self.report.status = DONE
        self.report.error = error

    def fail(self, reason: str, error: float = 0.0) -> None:
        self.report.status = IMPOSSIBLE
        self.report.reason = reason
        self.report.error = error


def _pixels(cam: Camera, s: np.ndarray) -> list:
    """Normalised image coordinates (x, y, x, y, ...) -> pixel [[u, v], ...]."""
    f = cam.focal_px
    pts = np.asarray(s, dtype=float).reshape(-1, 2)
    return [[float(cam.width / 2 + f * x), float(cam.height / 2 + f * y)] for x, y in pts]


class Placement(CameraTask):
    """look-at / look-from placement (thesis Annex A): the camera jumps to ``eye``
    looking at ``target`` (a function of time), then keeps looking at it from there."""

    kind = "placement"

    def __init__(self, eye_fn, target_fn):
        super().__init__()
        self.eye_fn, self.target_fn = eye_fn, target_fn
        self.eye = None

    def begin(self, cam, world, t):
        self.eye = np.asarray(self.eye_fn(t), dtype=float)

    def step(self, cam, world, t, dt):
        pose, ok = look_at(self.eye, self.target_fn(t), previous_right=cam.pose[:3, 0])
        if not ok:
            self.fail("degenerate placement: the eye is on the target or straight above it")
        elif not self._done:
            self.finish()
        return pose


class FeatureServo(CameraTask):
    """A visual servo of the camera on features of the world (thesis eq 2.13).

    ``make(world, t)`` returns (feature, cdMw or s*, v_obj world velocity or None);
    the feature is given in the world frame, so ``cMo`` is ``cMw``.  Optional
    secondary tasks (distance, occlusion) act in the null space.  Before servoing, an
    *aim* phase pans the camera toward ``aim_fn(t)`` when it is outside the view cone.
    ``converge_done`` marks the task done at convergence; ``timeout`` (s) without
    convergence makes it impossible ("no convergence").
    """

    kind = "servo"

    def __init__(self, make, aim_fn=None, gain=1.2, secondary=(), interaction="current",
                 precision=0.01, v_max=1.2, w_max=0.9, converge_done=True, timeout=20.0,
                 level_roll=True, duration: float | None = None, margin=None,
                 hold: float = 0.0, dsdt_fn=None):
        super().__init__()
        self.make = make
        self.dsdt_fn = dsdt_fn  # (cMw, t) -> the features' motion due to the targets'
        self.aim_fn = aim_fn
        self.gain, self.secondary, self.interaction = gain, list(secondary), interaction
        self.precision, self.v_max, self.w_max = precision, v_max, w_max
        self.converge_done, self.timeout, self.level = converge_done, timeout, level_roll
        self.duration = duration
        self.margin = margin
        self.hold = float(hold)
        self._converged_at = None
        self.t0 = None
        self.aiming = aim_fn is not None
        self.servo: Servo | None = None

    def begin(self, cam, world, t):
        self.t0 = t

    def _aim(self, cam, t, dt):
        target = self.aim_fn(t)
        half = math.radians(cam.fov) / 2 * 0.7
        d = target - cam.pose[:3, 3]
        ang = math.acos(float(np.clip(cam.pose[:3, 2] @ d / max(np.linalg.norm(d), 1e-9),
                                      -1, 1)))
        if ang < half:
            self.aiming = False
            return None
        pose, _ = rotate_toward(cam.pose, target, self.w_max, dt)
        return pose

    def step(self, cam, world, t, dt):
        if self.report.status == IMPOSSIBLE:
            self.twist = np.zeros(6)
            return cam.pose
        feature, desired, v_obj = self.make(world, t)
        if self.servo is None or self.servo.task.features is not feature:
            ratio = cam.width / cam.height
            ty = math.tan(math.radians(cam.fov) / 2)
            task = VisualTask(feature, desired, interaction=self.interaction, gain=self.gain,
                              precision=self.precision, margin=self.margin,
                              image=(ty * ratio, ty))
            self.servo = Servo(task, self.secondary, alpha=1.0, v_max=self.v_max,
                               w_max=self.w_max)
        elif np.shape(desired) != (4, 4):
            self.servo.task.set_desired(desired)
        if self.aiming:
            pose = self._aim(cam, t, dt)
            if pose is not None:  # panning toward the target: the error is only read
                self.twist = np.zeros(6)
                e = self.servo.task.error(feature.value(inverse_pose(cam.pose)))
                self.report.error = float(np.sqrt(e @ e))
                return pose
        cMw = inverse_pose(cam.pose)
        v = None
        if v_obj is not None:
            v = object_twist_in_camera(cMw, v_obj)
        dsdt = self.dsdt_fn(cMw, t) if self.dsdt_fn is not None else None
        res = self.servo.compute(cMw, t, cMw=cMw, v_obj=v, dsdt=dsdt)
        self.report.error = res.error_norm
        self.report.features = _pixels(cam, res.value)
        self.report.desired = _pixels(cam, self.servo.task.s_star)
        if res.status is TaskStatus.IMPOSSIBLE:
            self.fail(res.reason, res.error_norm)
            self.twist = np.zeros(6)
            return cam.pose
        self.twist = res.twist
        pose = cam.pose @ exp_se3(res.twist, dt)
        if self.level:
            pose = level(pose)
        if not self._done:
            elapsed = t - self.t0
            if self.duration is not None:
                if elapsed + dt >= self.duration - 1e-9:
                    self.finish(res.error_norm)
            elif res.status is TaskStatus.CONVERGED and self.converge_done:
                if self._converged_at is None:
                    self._converged_at = t
                if t + dt - self._converged_at >= self.hold - 1e-9:
                    self.finish(res.error_norm)
            elif self.timeout is not None and elapsed > self.timeout:
                self.fail(f"no convergence in {self.timeout:g} s", res.error_norm)
        return pose


class Pan(CameraTask):
    """Pan over a list of points (rotation only, level): each one is centred, held
    ``hold`` seconds, then the next; done after the last."""

    kind = "pan"

    def __init__(self, target_fns, hold=1.5, w_max=0.8):
        super().__init__()
        self.targets, self.hold, self.w_max = list(target_fns), hold, w_max
        self.k, self.since = 0, None

    def step(self, cam, world, t, dt):
        target = self.targets[self.k](t)
        pose, rest = rotate_toward(cam.pose, target, self.w_max, dt, gain=4.0)
        self.report.error = rest
        if rest < math.radians(0.5):
            self.since = t if self.since is None else self.since
            if t - self.since >= self.hold:
                if self.k < len(self.targets) - 1:
                    self.k, self.since = self.k + 1, None
                elif not self._done:
                    self.finish(rest)
        return pose


class Rails(CameraTask):
    """A camera on rails: its position follows a Kochanek--Bartels spline through
    ``points`` in ``duration`` seconds (ease in / out), looking at ``target_fn`` (or
    along the rails); done at the end of the rails."""

    kind = "rails"

    def __init__(self, points, duration, target_fn=None):
        super().__init__()
        self.spline = TCBSpline(np.asarray(points, dtype=float))
        self.duration = duration
        self.target_fn = target_fn
        self.travel = None

    def begin(self, cam, world, t):
        self.travel = SplineTravel(self.spline, self.duration, EaseInOut(), start_time=t)

    def step(self, cam, world, t, dt):
        p = self.travel.position(t + dt)
        if self.target_fn is not None:
            target = self.target_fn(t + dt)
        else:
            v = self.travel.velocity(t + dt)
            target = p + (v if np.linalg.norm(v) > 1e-9 else cam.pose[:3, 2])
        pose, _ = look_at(p, target, previous_right=cam.pose[:3, 0])
        if t + dt >= self.travel.end_time - 1e-9 and not self._done:
            self.finish()
        return pose


# --------------------------------------------------------------------------- camera agent


class CameraAgent:
    """A camera and its active task (one at a time: a new shot replaces the old)."""

    kind = "camera"

    def __init__(self, camera: Camera, world: World):
        self.name = camera.name
        self.camera = camera
        self.world = world
        self.task: CameraTask | None = None
        self.handle = None
        self.twist = np.zeros(6)
        self.velocity = np.zeros(3)  # world velocity of the camera's origin (m/s)
        self.suspended = False

    def assign(self, task: CameraTask, handle, t: float) -> None:
        if self.handle is not None and self.handle is not handle:
            self.handle.cancel()
        self.task, self.handle = task, handle
        task.begin(self.camera, self.world, t)

    def drop(self, handle) -> None:
        if self.handle is handle:
            self.task, self.handle = None, None
            self.twist = np.zeros(6)

    def step(self, t: float, dt: float) -> None:
        if self.task is None or (self.handle is not None and self.handle.suspended):
            self.twist = np.zeros(6)
            self.velocity = np.zeros(3)
            return
        pose = self.task.step(self.camera, self.world, t, dt)
        if not np.all(np.isfinite(pose)):  # never NaN: a degenerate step is a status
            self.task.fail("non-finite camera pose")
            pose = self.camera.pose
        # the origin's real motion over the step, whatever the task (servo twists,
        # placements and rails set the pose directly): a camera used as a target
        # moves at this velocity (tracking compensation, thesis eq 2.10-2.11)
        self.velocity = (pose[:3, 3] - self.camera.pose[:3, 3]) / dt
        self.camera.pose = pose
        self.twist = self.task.twist


# --------------------------------------------------------------------------- humanoid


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
        self.ground = -self.loco.ground + SOLE_BELOW_FOOT_FRAME  # soles on z = 0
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
        self.walk_goal = None  # callable t -> world point
        self.walk_stop = 0.25
        self.walk_follow = False
        self.walk_goal_vel = None  # callable t -> world velocity of a followed target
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
                self.lead = EyeLead(self.h.chain("10dof"))
                sec = [self.lead, RestPosture(alpha=1.0, rest="zero")]
                self.gaze = GazeServo(self.h, "10dof", start, gain=self.GAZE_GAIN,
                                      secondary=sec)
            else:
                # least effort (thesis eq 3.29-3.30): upright body in the null space
                self.gaze = GazeServo(self.h, "10dof", task, gain=2.5,
                                      secondary=[RestPosture(alpha=1.0, rest="zero")])
        elif not self.realistic_gaze:
            self.gaze.set_task(task)
        if self.realistic_gaze:
            self._shift(task, fn, now)
        self.gaze_target = target_fn
        self.gaze_handle = handle
        self.gaze_report = Report()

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

    def _shift(self, task, fn, t: float) -> None:
        """Start a gaze shift to ``task`` at time ``t`` (see :meth:`set_gaze`)."""
        oMe = self.h.eyes_pose(self.q)
        e = oMe[:3, 3]
        old = self.gaze.task.feature_at(t).points[0]
        new = np.asarray(fn(t), dtype=float)
        u0, u1 = old - e, new - e
        cos = float(u0 @ u1 / max(np.linalg.norm(u0) * np.linalg.norm(u1), 1e-12))
        amp = math.degrees(math.acos(float(np.clip(cos, -1.0, 1.0))))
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
        if walking:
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


# --------------------------------------------------------------------------- task factories


def painting_shot(world: World, name: str, distance: float, hold: float = 1.5) -> FeatureServo:
    """Shoot a painting from its front at ``distance`` metres: 4 corner points (thesis
    §2.2, 8x6 interaction matrix, rank 6); s* is the image of the corners seen from
    the desired pose (centre + distance x normal, looking at the centre, level).
    The shot is done ``hold`` seconds after convergence (a shot lasts on screen).
    Impossible at once when that viewpoint is blocked (a wall, another object)."""
    obj = world.objects[name]
    corners = obj.corners()
    centre = corners.mean(axis=0)
    normal = obj.pose[:3, 2]
    eye = centre + distance * normal
    wMcd, ok = look_at(eye, centre)
    feature = Points(corners)
    cdMw = inverse_pose(wMcd)
    task = FeatureServo(lambda w, t: (feature, cdMw, None), aim_fn=lambda t: centre,
                        gain=1.5, interaction="mean", precision=0.01, level_roll=False,
                        hold=hold, v_max=1.6, w_max=1.0)
    if not ok:
        task.fail("the painting faces straight up or down")
    elif not world.line_of_sight(eye, centre, ignore=(name,)):
        hit = world.ray_cast(centre + 1e-3 * normal, normal, distance, ignore=(name,))
        task.fail(f"the shot of {name} from {distance:g} m is blocked"
                  + (f" by {hit.name}" if hit else ""))
    return task


def pursuit(target_fn, velocity_fn, distance: float | None, scene=None,
            avoid_occlusion: bool = False, ignore=()) -> FeatureServo:
    """Pursuit: keep a moving target centred (point feature, thesis eq 2.6) with the
    target's motion compensated (§2.2.4.2), at ``distance`` metres (eq 2.14 as a
    secondary task) and, optionally, avoiding occlusions (eq 2.21-2.23)."""
    sec = []
    if distance is not None:
        sec.append((DistanceTask(Trajectory(target_fn, velocity_fn), distance), 1.0))
    if avoid_occlusion and scene is not None:
        sec.append((ImageOcclusion(Trajectory(target_fn, velocity_fn), scene, alpha=5.0,
                                   beta=20.0, ignore=ignore), 2.0))

    def make(world, t):
        return Point(target_fn(t)), np.zeros(2), velocity_fn(t)

    return FeatureServo(make, aim_fn=target_fn, gain=1.5, secondary=sec, precision=0.02,
                        converge_done=False, timeout=None, v_max=1.5, w_max=1.2)


def travelling(target_fn, velocity_fn, duration: float, cam: Camera) -> FeatureServo:
    """Travelling: the camera rigidly linked to the target by 4 points (a 0.6 m
    square around the target, facing the camera): s* is their image from the current
    camera position, re-aimed at the target, so the camera translates with it."""
    state = {}

    def make(world, t):
        c = target_fn(t)
        if "offsets" not in state:
            wMcd, _ = look_at(cam.pose[:3, 3], c)
            r, u = wMcd[:3, 0], -wMcd[:3, 1]
            state["offsets"] = np.array([-r + u, r + u, r - u, -r - u]) * 0.3
            state["cdMw"] = inverse_pose(wMcd)
            state["s0"] = Points(c + state["offsets"]).value(state["cdMw"])
        return Points(c + state["offsets"]), state["s0"], velocity_fn(t)

    return FeatureServo(make, aim_fn=target_fn, gain=1.5, precision=0.02, duration=duration,
                        timeout=None, v_max=2.0, w_max=1.2, level_roll=True)


def over_shoulder_pose(axis_a, head_b, width: int, focal_px: float, side: float = 1.0,
                       shoulder: float = 0.45) -> np.ndarray | None:
    """The external reverse-angle pose of a dialogue (thesis §5.2.2.2, Fig 5.9;
    Arijon's one-third / two-thirds split): the camera stands behind actor A, beside
    A's shoulder, at the height of B's head with a level, horizontal optical axis, so
    that B's head (the speaker) and A's body axis (a vertical line through
    ``axis_a``) are on the two thirds verticals of the image and A's axis is vertical.

    Horizontal plane: the camera is ``c = a + s u + shoulder side`` (u from B to A,
    ``side = ±(up x u)``); seen from c, A and B subtend the angle
    ``theta(s) = atan(shoulder / s) - atan(shoulder / (s + D))`` (D = |AB|), which
    decreases from ``pi/2 - atan(shoulder/D)`` at s = 0 to 0; the thirds ask for
    ``alpha = 2 atan(width / (6 focal_px))``, so s is found by bisection, and the
    optical axis bisects the directions to A and B (each at alpha / 2 from it, at
    ``x = ±width / (6 f)`` in normalised image coordinates).  None when the actors are
    at the same place or the field of view is too wide for such a shot."""
    a = np.asarray(axis_a, dtype=float)[:2]
    hb = np.asarray(head_b, dtype=float)
    b = hb[:2]
    D = float(np.linalg.norm(a - b))
    if D < 0.2:
        return None
    u = (a - b) / D
    n = side * np.array([-u[1], u[0]])  # up x u, on the chosen side
    alpha = 2.0 * math.atan(width / (6.0 * focal_px))

    def theta(s):
        return math.atan2(shoulder, s) - math.atan2(shoulder, s + D)

    if alpha >= theta(0.0) - 1e-9:
        return None
    lo, hi = 0.0, 1.0
    while theta(hi) > alpha:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if theta(mid) > alpha else (lo, mid)
    c = a + 0.5 * (lo + hi) * u + shoulder * n
    ea, eb = (a - c) / np.linalg.norm(a - c), (b - c) / np.linalg.norm(b - c)
    d = ea + eb
    d = d / np.linalg.norm(d)
    eye = np.array([c[0], c[1], hb[2]])
    pose, _ = look_at(eye, eye + np.array([d[0], d[1], 0.0]))
    return pose


class OverShoulder(FeatureServo):
    """The dialogue shot of thesis Fig 5.9 (§5.2.2.2): placed at
    :func:`over_shoulder_pose` (the coarse look-at / look-from placement of the
    thesis, here exact), then a servo on a point at the speaker's head and a line
    along the other actor's body axis (the line forbids the roll); s* is their image
    from that pose (the thirds).  Done at convergence; it keeps servoing (the actors
    may move) whether the camera is live or not.  ``axis_fn(t)`` is a point of the
    other actor's body axis, ``head_fn(t)`` the speaker's head."""

    kind = "over_shoulder"

    def __init__(self, axis_fn, head_fn, side: float = 1.0, axis_vel=None, head_vel=None):
        super().__init__(self._make, gain=2.0, precision=0.01, converge_done=True,
                         timeout=None, v_max=1.5, w_max=1.2, level_roll=True,
                         dsdt_fn=self._dsdt if axis_vel is not None else None)
        self.axis_fn, self.head_fn, self.side = axis_fn, head_fn, side
        self.axis_vel, self.head_vel = axis_vel, head_vel
        self.placement: np.ndarray | None = None
        self.s_star: np.ndarray | None = None

    def features(self, t: float) -> Stack:
        return Stack([Point(self.head_fn(t)), Line(self.axis_fn(t), UP)])

    def _dsdt(self, cMw, t):
        """Tracking (thesis eq 2.10-2.11, alpha = 1): each feature moves with its own
        actor -- the head point with the speaker, the axis line with the other."""
        ph = object_twist_in_camera(cMw, self.head_vel(t))
        pa = object_twist_in_camera(cMw, self.axis_vel(t))
        return np.concatenate([Point(self.head_fn(t)).dsdt_object(cMw, ph),
                               Line(self.axis_fn(t), UP).dsdt_object(cMw, pa)])

    def _make(self, world, t):
        if self.s_star is None:
            self.s_star = self.features(t).value(inverse_pose(self.placement))
        return self.features(t), self.s_star, None

    def begin(self, cam, world, t):
        super().begin(cam, world, t)
        self.placement = over_shoulder_pose(self.axis_fn(t), self.head_fn(t), cam.width,
                                            cam.focal_px, self.side)
        self.s_star = None
        if self.placement is None:
            self.placement = cam.pose.copy()
            self.fail("no over-the-shoulder shot: the actors are at the same place or the "
                      "field of view is too wide")
        self._placed = False

    def step(self, cam, world, t, dt):
        if not self._placed and self.report.status != IMPOSSIBLE:
            self._placed = True
            cam.pose = self.placement.copy()  # the placement, then the servo from there
        return super().step(cam, world, t, dt)


class LightTask:
    """A light moved by a behaviour to light a target for a camera (thesis §2.6.2,
    eq 2.29, Fig 2.22b): the light is a *virtual camera* whose primary task focuses on
    the target -- a sphere feature around the target's box (Annex B) held centred at
    the distance it had at the start, 3 constraints -- while
    :class:`~servo.secondary.lighting.LightLighting` runs in the null space (the 3
    rotations about the target): the light circles the target so that the image of
    the target seen by ``camera_fn()`` (the live camera) gets brighter
    (``criterion="luminance"``, eq 2.24) or more contrasted (``"contrast"``, eq
    2.25-2.28).

    Each step renders the target alone (the other objects hidden: without shadows
    they do not change its shading) from the camera, ``size`` pixels, with the light
    at its current pose: one render per tick with ``gradient="image"`` (the default,
    the camera-frame image gradient carried to the light frame by eq 2.29), 12 with
    ``"finite"``.  ``value`` is the criterion's value seen by the camera (mean
    intensity in [0, 1], or mean squared gradient).  Never done (the light keeps
    lighting while the camera or the target move); impossible when the target leaves
    the light's view (behind it).  The light's pose is world ``wMl`` (z = the
    direction it shines along, :mod:`director.world`); it moves by
    ``wMl <- wMl exp_se3(T, dt)`` like a camera."""

    kind = "light"

    def __init__(self, world: World, light: str, target: str, camera_fn, criterion: str,
                 size: tuple[int, int] = (64, 36), gradient: str = "image",
                 weight: float | None = None, gain: float = 1.0, v_max: float = 1.0,
                 w_max: float = 1.0):
        from servo.features import Sphere
        from servo.secondary.lighting import LightLighting, View

        self.world, self.light, self.target = world, light, target
        self.camera_fn = camera_fn
        self.criterion = criterion
        self.size = size
        self.report = Report()
        self.twist = np.zeros(6)
        self.value = 0.0
        self._View = View
        box = world.objects[target].aabb()
        self.centre = box.center.copy()
        self.radius = float(np.linalg.norm(box.hi - box.lo) / 2)
        li = world.lights[light]
        d = float(np.linalg.norm(self.centre - li.pose[:3, 3]))
        if d <= self.radius * 1.05:
            raise AgentError(f"light {light} is inside {target}'s bounding sphere: "
                             "it cannot be a virtual camera looking at it")
        s_star = Sphere([0.0, 0.0, d], self.radius).value(np.eye(4))
        task = VisualTask(Sphere(self.centre, self.radius), s_star, gain=gain,
                          precision=1e-3, margin=None, image=(2.0, 2.0))
        w = weight if weight is not None else (40.0 if criterion == "luminance" else 0.5)
        self.lighting = LightLighting(self.render, self._cMw, criterion, gradient=gradient,
                                      weight=w)
        self.servo = Servo(task, [(self.lighting, 1.0)], alpha=1.0, v_max=v_max, w_max=w_max)

    def _camera(self) -> Camera:
        cam = self.world.camera(self.camera_fn())
        w, h = self.size
        # same vertical field of view, reduced size (square pixels, same aspect if given)
        return Camera("__light_view__", cam.pose.copy(), fov=cam.fov, width=w, height=h)

    def _cMw(self, t):
        return inverse_pose(self.world.camera(self.camera_fn()).pose)

    def render(self, cMw: np.ndarray, lMw: np.ndarray):
        """The renderer of :mod:`servo.secondary.lighting`: intensity and depth of the
        target alone seen from ``cMw`` with the light at ``lMw``."""
        world = self.world
        li = world.lights[self.light]
        cam = self._camera()
        cam.pose = inverse_pose(cMw)
        saved_pose = li.pose
        hidden = [o for o in world.objects.values() if o.visible and o.name != self.target]
        for o in hidden:
            o.visible = False
        li.pose = inverse_pose(lMw)
        try:
            rgb, depth = world.renderer.render(cam, cam.width, cam.height)
        finally:
            li.pose = saved_pose
            for o in hidden:
                o.visible = True
        f = cam.focal_px
        return self._View(rgb.astype(float).mean(axis=2) / 255.0, np.asarray(depth),
                          f, f, cam.width / 2, cam.height / 2)

    def measure(self) -> float:
        """The criterion seen by the camera now (mean intensity of the target, or its
        mean squared image gradient)."""
        from servo.secondary.lighting import criterion_cost

        li = self.world.lights[self.light]
        return -criterion_cost(self.render(self._cMw(0.0), inverse_pose(li.pose)),
                               self.criterion)

    def step(self, t: float, dt: float) -> None:
        if self.report.status == IMPOSSIBLE:
            self.twist = np.zeros(6)
            return
        li = self.world.lights[self.light]
        lMw = inverse_pose(li.pose)
        res = self.servo.compute(lMw, t, cMw=lMw)
        self.report.error = res.error_norm
        if res.status is TaskStatus.IMPOSSIBLE or not np.all(np.isfinite(res.twist)):
            self.report.status = IMPOSSIBLE
            self.report.reason = res.reason or "non-finite light twist"
            self.twist = np.zeros(6)
            return
        self.twist = res.twist
        li.pose = li.pose @ exp_se3(res.twist, dt)


def is_painting(world: World, name: str) -> bool:
    """A painting: a textured quad declared ``type: painting`` (a plane -- the floor --
    or a text panel is a quad too, but not a painting)."""
    o = world.objects.get(name)
    if o is None or not isinstance(o.shape, Quad) or o.kind in ("plane", "text", "actor"):
        return False
    return o.kind == "painting" or o.shape.image is not None
