"""The camera agent: a camera and its active shot (one at a time).

A camera that is not live keeps servoing, so a cut shows a settled shot (seed
§5.2.2.2).  Shots are in :mod:`director.shots`, the humanoid agent in
:mod:`director.humanoid_agent`, lights moved by behaviours in :mod:`director.lights`.
"""

from __future__ import annotations

import numpy as np

from director.shots.base import CameraTask
from director.world import Camera, World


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
