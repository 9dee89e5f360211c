"""Placement: the look-at / look-from shot (thesis Annex A)."""

from __future__ import annotations

import numpy as np

from director.shots.base import CameraTask
from servo.se3 import look_at_pose


class Placement(CameraTask):
    """look-at / look-from placement (thesis Annex A): the camera jumps to ``eye``
    looking at ``target`` (a function of time), then keeps looking at it from there.
    ``live()`` tells whether the camera is the live one: an unseen camera is placed
    when the task begins, so a cut to it in the same tick (an interruption cutting at
    once) shows it placed, never its previous framing; the live one turns on its
    steps (eased by its agent)."""

    kind = "placement"

    def __init__(self, eye_fn, target_fn, live=None):
        super().__init__()
        self.eye_fn, self.target_fn = eye_fn, target_fn
        self.live = live or (lambda: True)
        self.eye = None

    def begin(self, cam, world, t):
        self.eye = np.asarray(self.eye_fn(t), dtype=float)
        if not self.live():
            pose, ok = look_at_pose(self.eye, self.target_fn(t),
                                    previous_right=cam.pose[:3, 0])
            if ok:
                cam.pose = pose

    def step(self, cam, world, t, dt):
        pose, ok = look_at_pose(self.eye, self.target_fn(t), previous_right=cam.pose[:3, 0])
        if not ok:
            self.fail("degenerate placement: the eye is on the target or straight above it")
        elif not self._done:
            self.finish()
        return pose
