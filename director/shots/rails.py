"""Rails: a camera moved along a Kochanek--Bartels spline (thesis Annex C)."""

from __future__ import annotations

import numpy as np

from director.shots.base import CameraTask
from servo import se3_float as V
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
            # servo.se3_float's look-at: look_at_pose's operations in floats (the same
            # bits), None in its degenerate cases
            pose = V.look_pose(p, np.asarray(target, dtype=float).tolist())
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
