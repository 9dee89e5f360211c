"""The shared machinery of camera shots: task base class, report, statuses.

Conventions, written once here (the world's are in :mod:`director.world`):

* camera twists T = (v, omega) are in the camera frame (x right, y down, z forward),
  m/s and rad/s; the camera moves by ``wMc <- wMc @ exp_se3(T, dt)``
  (:mod:`servo.se3`, :mod:`servo.features`);
* **level cameras** (thesis Annex A): after every step of a task that does not
  constrain the roll (point features: pursuit, pan, look-at), the camera is
  re-levelled: its side axis x is kept parallel to the ground, x = z x up
  (:func:`servo.se3_float.level_pose`).

Every task reports, after each step, a status (``running`` / ``done`` /
``impossible``), an error (the norm of its image error e1 = s - s*) and a reason;
the bridge (:mod:`director.bridge`) copies them into the behaviour's task handles.
A task that is done keeps servoing (a converged shot stays converged while its
target moves).  One module per shot in this package; a new shot subclasses
:class:`CameraTask` (or :class:`FeatureServo`) and its primitive is declared in
:mod:`director.primitives`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from director.world import Camera, World
from servo.features import Point, Points, object_twist_in_camera
from servo.law import Servo, TaskStatus, VisualTask
from servo.se3 import exp_se3, exp_so3_apply, inv, inv_rows, look_at_pose
from servo.se3_float import level_pose, look_pose

RUNNING, DONE, IMPOSSIBLE = "running", "done", "impossible"
#: a settled servo on a still target stands below these speeds (m/s, rad/s;
#: :class:`FeatureServo`)
HOLD_V, HOLD_W = 1e-3, 1e-3
UP = np.array([0.0, 0.0, 1.0])
_POINTS = (Points, Point)  # features with Points.error_norm


def rotate_toward(wMc: np.ndarray, target: np.ndarray, w_max: float, dt: float,
                  gain: float = 2.0) -> tuple[np.ndarray, float]:
    """Turn a level camera toward ``target`` (pan and tilt only, no translation):
    angular speed ``gain * angle`` capped at ``w_max``.  Returns (pose, remaining angle).

    The rotation is Rodrigues' (:func:`servo.se3.exp_so3`, applied to z by
    :func:`servo.se3.exp_so3_apply`) about ``z x d`` and the new
    pose :func:`servo.se3.look_at_pose`'s at the eye.  The 3-vector work is written in
    floats (:mod:`servo.se3_float`: the differences, dot products, norms -- sums of
    squares in order --, cross products and divisions numpy does, so numpy's bits
    without its ~30 calls); the rotation of z stays a numpy product (a 3x3 matrix-vector
    product is a BLAS call with fused multiply-adds: other bits than float code)."""
    (_a, x0, z0, e0), (_b, x1, z1, e1), (_c, x2, z2, e2), _ = wMc.tolist()
    t0, t1, t2 = (target.tolist() if type(target) is np.ndarray
                  else (float(v) for v in target))
    d0, d1, d2 = t0 - e0, t1 - e1, t2 - e2
    n = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if n < 1e-9:
        return wMc, 0.0
    d0, d1, d2 = d0 / n, d1 / n, d2 / n
    c = z0 * d0 + z1 * d1 + z2 * d2
    angle = math.acos(-1.0 if c < -1.0 else 1.0 if c > 1.0 else c)  # (np.clip's; NaN kept)
    if angle < 1e-9:
        return level_pose(wMc), 0.0
    step = min(angle, gain * angle * dt, w_max * dt)
    a0, a1, a2 = z1 * d2 - z2 * d1, z2 * d0 - z0 * d2, z0 * d1 - z1 * d0  # z x d
    na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if na < 1e-9:
        a0, a1, a2 = wMc[0, 1], wMc[1, 1], wMc[2, 1]
        na = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    a0, a1, a2 = a0 / na, a1 / na, a2 / na
    # exp_so3(step a) @ z (servo.se3.exp_so3_apply: the same bits, fewer numpy calls)
    z_new = exp_so3_apply(step * a0, step * a1, step * a2, wMc[:3, 2])
    eye = (e0, e1, e2)
    pose = look_pose(eye, (e0 + z_new[0], e1 + z_new[1], e2 + z_new[2]))
    if pose is None:  # a degenerate view: look_at_pose's own rule (the previous right axis)
        pose, _ = look_at_pose(wMc[:3, 3], wMc[:3, 3] + np.array(z_new),
                               previous_right=wMc[:3, 0])
    return pose, angle - step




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


def _pixels(cam: Camera, s: np.ndarray | Sequence[float]) -> list:
    """Normalised image coordinates (x, y, x, y, ...) -> pixel [[u, v], ...]."""
    return _pixels_f(cam, np.asarray(s, dtype=float).reshape(-1, 2).ravel().tolist())


def _pixels_f(cam: Camera, s: list) -> list:
    """:func:`_pixels` of a flat list of floats (the same floats, no array made)."""
    f = cam.focal_px
    cx, cy = cam.width / 2, cam.height / 2
    out = []  # (a loop, not a comprehension: no function made and called for it)
    for i in range(0, len(s) - 1, 2):
        out.append([cx + f * s[i], cy + f * s[i + 1]])
    return out


def _same_kinds(a, b) -> bool:
    """Two features of the same structure (a Stack: the same feature types in order)."""
    fa, fb = getattr(a, "features", None), getattr(b, "features", None)
    if fa is None or fb is None:
        return fa is None and fb is None
    return len(fa) == len(fb) and all(type(x) is type(y) and x.size == y.size
                                      for x, y in zip(fa, fb))


class FeatureServo(CameraTask):
    """A visual servo of the camera on features of the world (thesis eq 2.13).

    ``make(world, t)`` returns (feature, cdMw or s*, v_obj world velocity or None);
    the feature is given in the world frame, so ``cMo`` is ``cMw``.  Optional
    secondary tasks (distance, occlusion) act in the null space.  Before servoing, an
    *aim* phase pans the camera toward ``aim_fn(t)`` when it is outside the view cone.
    ``converge_done`` marks the task done at convergence; ``timeout`` (s) without
    convergence makes it impossible ("no convergence").

    **Settled on a still target** (the painting shots): once the task is done, a step
    whose twist is below :data:`HOLD_V` m/s and :data:`HOLD_W` rad/s, on a target
    without motion (the same feature and desired objects from ``make``, no target
    velocity, no tracking term, no secondary task), leaves the camera where it is (a
    dead band: the image error is then ~1e-4, a tenth of a pixel); while the camera's
    pose and the target stay the same objects and bits, the law's inputs are the same,
    so the steps that follow stand too without being computed.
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
        self._converged_at: float | None = None
        self.t0 = None
        self.aiming = aim_fn is not None
        self.servo: Servo | None = None
        self._held: tuple | None = None  # (feature, s* or cdMw, pose bytes): standing

    def begin(self, cam, world, t):
        self.t0 = t

    def _aim(self, cam, t, dt):
        target = self.aim_fn(t)
        half = math.radians(cam.fov) / 2 * 0.7
        # the angle of the target off the optical axis, in floats (numpy's bits: the
        # difference, dot product and norm in order, np.clip's bounds)
        (_a, _b, z0, e0), (_c, _d, z1, e1), (_e, _f, z2, e2), _ = cam.pose.tolist()
        t0, t1, t2 = np.asarray(target, dtype=float).tolist()
        d0, d1, d2 = t0 - e0, t1 - e1, t2 - e2
        c = (z0 * d0 + z1 * d1 + z2 * d2) / max(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2),
                                                1e-9)
        ang = math.acos(-1.0 if c < -1.0 else 1.0 if c > 1.0 else c)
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
        held = self._held
        if held is not None:
            if (held[0] is feature and held[1] is desired and v_obj is None
                    and held[2] == cam.pose.tobytes()):
                self.twist = np.zeros(6)  # settled, nothing changed: the camera stands
                return cam.pose
            self._held = None
        old = self.servo.task.features if self.servo is not None else None
        if old is not None and old is not feature and type(old) is type(feature) and (
                feature.size == old.size and _same_kinds(old, feature)):
            # the same kind of features, rebuilt at their new place this tick (the
            # over-the-shoulder's head point and axis line): the law has no state of its
            # own (no stall rule), so it keeps its task -- features and s* (and L*) set
            # as a new task would set them
            self.servo.task.features = feature
            self.servo.task.set_desired(desired)
        elif self.servo is None or old is not feature:
            ratio = cam.width / cam.height
            ty = math.tan(math.radians(cam.fov) / 2)
            task = VisualTask(feature, desired, interaction=self.interaction, gain=self.gain,
                              precision=self.precision, margin=self.margin,
                              image=(ty * ratio, ty))
            self.servo = Servo(task, self.secondary, alpha=1.0, v_max=self.v_max,
                               w_max=self.w_max)
        elif (desired.shape if type(desired) is np.ndarray else np.shape(desired)) != (4, 4):
            self.servo.task.set_desired(desired)
        if self.aiming:
            pose = self._aim(cam, t, dt)
            if pose is not None:  # panning toward the target: the error is only read
                self.twist = np.zeros(6)
                task = self.servo.task
                if type(feature) in _POINTS:  # ‖s - s*‖ in floats (the same bits)
                    self.report.error = feature.error_norm(inv(cam.pose), task.s_star)
                else:
                    e = task.error(feature.value(inv(cam.pose)))
                    self.report.error = float(np.sqrt(e @ e))
                return pose
        v = dsdt = None
        if v_obj is None and self.dsdt_fn is None:
            # no tracking term: the law reads the pose's inverse as floats (inv_rows:
            # inv's floats; no array made unless the law's general path needs one)
            res = self.servo.compute(inv_rows(cam.pose), t)
        else:
            cMw = inv(cam.pose)
            if v_obj is not None:
                v = object_twist_in_camera(cMw, v_obj)
            dsdt = self.dsdt_fn(cMw, t) if self.dsdt_fn is not None else None
            res = self.servo.compute(cMw, t, cMw=cMw, v_obj=v, dsdt=dsdt)
        self.report.error = res.error_norm
        # the fused step's s and twist as floats (the same floats as its arrays')
        value_list = getattr(res, "value_list", None)
        self.report.features = (_pixels_f(cam, value_list()) if value_list is not None
                                else _pixels(cam, res.value))
        twist = getattr(res, "twist_list", None)
        if twist is None:
            twist = res.twist.tolist()
        s_star = self.servo.task.s_star  # (a new array whenever s* is set)
        if getattr(self, "_desired_of", None) is not s_star:
            self._desired_px, self._desired_of = _pixels(cam, s_star), s_star
        self.report.desired = self._desired_px
        if res.status is TaskStatus.IMPOSSIBLE:
            self.fail(res.reason, res.error_norm)
            self.twist = np.zeros(6)
            return cam.pose
        if (self._done and res.status is TaskStatus.CONVERGED and v is None
                and dsdt is None and not self.secondary):
            v0, v1, v2, w0, w1, w2 = twist
            if (v0 * v0 + v1 * v1 + v2 * v2 <= HOLD_V * HOLD_V
                    and w0 * w0 + w1 * w1 + w2 * w2 <= HOLD_W * HOLD_W):
                # settled on a still target: stand (class docstring)
                self._held = (feature, desired, cam.pose.tobytes())
                self.twist = np.zeros(6)
                return cam.pose
        self.twist = res.twist
        # (ndarray.dot: the same product as @ -- one BLAS dgemm --, with less machinery)
        pose = cam.pose.dot(exp_se3(twist, dt))
        if self.level:
            pose = level_pose(pose)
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
