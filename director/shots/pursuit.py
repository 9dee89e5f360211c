"""Pursuit: keep a moving target centred (thesis eq 2.6, §2.2.4.2, eq 2.14, 2.21-2.23)."""

from __future__ import annotations

import numpy as np

from director.shots.base import FeatureServo
from servo.features import Point
from servo.redundancy import SecondaryTask
from servo.secondary import Trajectory
from servo.secondary.distance import DistanceTask
from servo.secondary.occlusion import ImageOcclusion


def pursuit(target_fn, velocity_fn, distance: float | None, scene=None,
            avoid_occlusion: bool = False, ignore=()) -> FeatureServo:
    """Pursuit: keep a moving target centred (point feature, thesis eq 2.6) with the
    target's motion compensated (§2.2.4.2), at ``distance`` metres (eq 2.14 as a
    secondary task) and, optionally, avoiding occlusions (eq 2.21-2.23)."""
    sec: list[tuple[SecondaryTask, float]] = []
    if distance is not None:
        sec.append((DistanceTask(Trajectory(target_fn, velocity_fn), distance), 1.0))
    if avoid_occlusion and scene is not None:
        sec.append((ImageOcclusion(Trajectory(target_fn, velocity_fn), scene, alpha=5.0,
                                   beta=20.0, ignore=ignore), 2.0))

    def make(world, t):
        return Point(target_fn(t)), np.zeros(2), velocity_fn(t)

    return FeatureServo(make, aim_fn=target_fn, gain=1.5, secondary=sec, precision=0.02,
                        converge_done=False, timeout=None, v_max=1.5, w_max=1.2)
