"""Placement: the look-at / look-from shot (thesis Annex A)."""

from __future__ import annotations

import numpy as np

from director.shots.base import CameraTask
from director.world import look_at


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
