"""Rails: a camera moved along a Kochanek--Bartels spline (thesis Annex C)."""

from __future__ import annotations

import math

import numpy as np

from director.shots.base import CameraTask
from servo.se3 import look_at_pose
from servo.spline import EaseInOut, SplineTravel, TCBSpline


class Rails(CameraTask):
    """A camera on rails: its position follows a Kochanek--Bartels spline through
    ``points`` in ``duration`` seconds (ease in / out), looking at ``target_fn`` (or
    along the rails); done at the end of the rails."""

    kind = "rails"

    def __init__(self, points, duration, target_fn=None, live=None):
        super().__init__()
        self.spline = TCBSpline(np.asarray(points, dtype=float))
        self.duration = duration
        self.target_fn = target_fn
        self.travel = None
        pts = np.asarray(points, dtype=float)
        #: the look direction while the travelling is at rest (eased in: velocity 0 at
        #: its start): along the rails' first chord
        self._rest_dir = pts[1] - pts[0]
        #: is the camera the live one? (the bridge's; default: yes -- never jump)
        self.live = live or (lambda: True)

    def begin(self, cam, world, t):
        self.travel = SplineTravel(self.spline, self.duration, EaseInOut(), start_time=t)
        if not self.live():
            # an unseen camera is placed at the rails' start at once (before the engine
            # records the tick): a cut to it in the same tick shows the travelling's
            # first frame, never the camera's previous framing (issue 8 §2)
            cam.pose = self._pose_at(cam, t)

    def _pose_at(self, cam, t):
        if self.target_fn is not None:
            p = self.travel.position_f(t)
            target = self.target_fn(t)
            pose = _look_at_f(p, np.asarray(target, dtype=float).tolist())
            if pose is not None:
                return pose
            p = np.array(p)  # a degenerate view: servo's look_at_pose decides
        else:
            p = self.travel.position(t)
            v = self.travel.velocity(t)
            if np.linalg.norm(v) <= 1e-9:
                v = self._rest_dir if np.linalg.norm(self._rest_dir) > 1e-9 else cam.pose[:3, 2]
            target = p + v
        pose, _ = look_at_pose(p, target, previous_right=cam.pose[:3, 0])
        return pose

    def step(self, cam, world, t, dt):
        pose = self._pose_at(cam, t + dt)
        if t + dt >= self.travel.end_time - 1e-9 and not self._done:
            self.finish()
        return pose


def _look_at_f(eye: list, target: list) -> np.ndarray | None:
    """:func:`servo.se3.look_at_pose` ``(eye, target)`` (up = world z) in plain float
    arithmetic on the 3-vectors -- the same operations in the same order: front =
    (target - eye) / |target - eye|, right = front x up / its norm, down = front x right,
    the norms as numpy's ``sqrt(x.x)`` of a 3-vector --, so the same bits; None when
    the view is degenerate (eye on the target, or looking along up), which the caller
    leaves to look_at_pose (it takes the side from the previous pose)."""
    e0, e1, e2 = eye
    f0, f1, f2 = target[0] - e0, target[1] - e1, target[2] - e2
    n = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    if n < 1e-9:
        return None
    f0, f1, f2 = f0 / n, f1 / n, f2 / n
    # front x (0, 0, 1), as cross3 computes it
    u0, u1, u2 = 0.0, 0.0, 1.0
    r0, r1, r2 = f1 * u2 - f2 * u1, f2 * u0 - f0 * u2, f0 * u1 - f1 * u0
    n = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if n < 1e-9:
        return None
    r0, r1, r2 = r0 / n, r1 / n, r2 / n
    d0, d1, d2 = f1 * r2 - f2 * r1, f2 * r0 - f0 * r2, f0 * r1 - f1 * r0
    return np.array(((r0, d0, f0, e0), (r1, d1, f1, e1), (r2, d2, f2, e2),
                     (0.0, 0.0, 0.0, 1.0)))
