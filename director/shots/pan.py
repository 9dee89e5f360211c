"""Pan: centre a list of points in turn (rotation only, level camera)."""

from __future__ import annotations

import math

from director.shots.base import CameraTask, rotate_toward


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
