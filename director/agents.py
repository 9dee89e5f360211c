"""The camera agent: a camera and its active shot (one at a time).

A camera that is not live keeps servoing, so a cut shows a settled shot (seed
§5.2.2.2).  Shots are in :mod:`director.shots`, the humanoid agent in
:mod:`director.humanoid_agent`, lights moved by behaviours in :mod:`director.lights`.
"""

from __future__ import annotations

import numpy as np

from director.shots.base import CameraTask
from director.world import Camera, World

#: the task kinds whose motion the live camera eases (director.camera_motion)
EASED = ("servo", "shot", "two_shot")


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
        #: set by the engine each tick: is this camera the live one?
        self.live = False
        #: world-frame (v, omega) of the last step (eased motion, director.camera_motion)
        self.world_twist = np.zeros(6)
        #: the film keys (story ``film:``): acceleration bounds and actor clearance
        self.accel, self.angular_accel, self.clearance = 2.0, 180.0, 0.5
        #: the engine's one-slot holder of this tick's actor capsules, shared by its
        #: cameras (the actors do not move while the cameras step; emptied every tick);
        #: None: computed at every step
        self.capsules: list | None = None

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
            self.world_twist = np.zeros(6)
            return
        pose = self.task.step(self.camera, self.world, t, dt)
        if not np.all(np.isfinite(pose)):  # never NaN: a degenerate step is a status
            self.task.fail("non-finite camera pose")
            pose = self.camera.pose
        pose = self._film_motion(pose, dt)
        # the origin's real motion over the step, whatever the task (servo twists,
        # placements and rails set the pose directly): a camera used as a target
        # moves at this velocity (tracking compensation, thesis eq 2.10-2.11)
        self.velocity = (pose[:3, 3] - self.camera.pose[:3, 3]) / dt
        self.camera.pose = pose
        self.twist = self.task.twist

    def _film_motion(self, want: np.ndarray, dt: float) -> np.ndarray:
        """Camera work an operator accepts (director.camera_motion): actors' capsules
        kept ``clearance`` m away; the live camera's velocity and angular velocity
        changing by at most ``accel`` and ``angular_accel`` (eased: no step at a task
        start or switch -- the old twist blends into the new one); an unseen camera
        may jump (a placement before a cut), and then starts from rest."""
        from director import camera_motion as M

        holder = self.capsules
        caps = holder[0] if holder is not None else None
        if caps is None:
            actors = getattr(self.world, "actors", {}) or {}
            caps = [c for a in actors.values() for c in M.actor_capsules(a.feet, a.head())]
            if holder is not None:
                holder[0] = caps
        # the desired pose keeps a margin (the easing lags it), the reached one the
        # clearance itself (a last resort push, rarely active)
        old = self.camera.pose
        # servoed shots are eased; rails (their own ease in / out), placements, pans and
        # the over-the-shoulder placement keep the path their task gives
        if self.live and getattr(self.task, "kind", "") in EASED:
            want = M.keep_clear(want, caps, self.clearance + 0.03)
            pose, self.world_twist = M.eased_pose(old, want, self.world_twist, dt,
                                                  self.accel, self.angular_accel)
            return M.keep_clear(pose, caps, self.clearance + 0.03)
        want = M.keep_clear(want, caps, self.clearance)
        w = M.twist_between(old, want, dt)
        jump = np.linalg.norm(w[:3]) > 3.0 or np.linalg.norm(w[3:]) > 4.0
        self.world_twist = np.zeros(6) if jump else w
        return want
