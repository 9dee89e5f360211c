"""Rails: a camera moved along a Kochanek--Bartels spline (thesis Annex C)."""

from __future__ import annotations

import numpy as np

from director.shots.base import CameraTask
from director.world import look_at
from servo.spline import EaseInOut, SplineTravel, TCBSpline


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
