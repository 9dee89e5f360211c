"""Travelling: the camera rigidly linked to a moving target by 4 points."""

from __future__ import annotations

import numpy as np

from director.shots.base import FeatureServo
from director.world import Camera, inverse_pose, look_at
from servo.features import Points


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
