"""Eased camera motion: acceleration-bounded twists (what a camera operator accepts).

A camera task computes the twist it wants, ``T = (v, omega)`` in the camera frame
(:mod:`director.agents`); the camera does not jump to it: the change of its **world**
linear velocity per tick is bounded by ``accel * dt`` and the change of its world
angular velocity by ``angular_accel * dt`` (story keys ``film.accel``, default
2 m/s^2, and ``film.angular_accel``, default 180 deg/s^2).  So velocity and angular
velocity are continuous at a task's start, at a switch of tasks (the old task's twist
is where the new one starts from: the twists blend over the time the bound needs, as
the thesis's transitions between tasks do, §3.4) and at a stop.

This is a rate limiter on the commanded twist, direction preserved (the velocity
moves straight toward the commanded one): the classic velocity-ramp of motion
control; with a servo's exponential decrease it gives a trapezoidal-then-exponential
speed profile.
"""

from __future__ import annotations

import math

import numpy as np

DEFAULT_ACCEL = 2.0  # m/s^2
DEFAULT_ANGULAR_ACCEL = 180.0  # deg/s^2


def _toward(cur: np.ndarray, want: np.ndarray, step: float) -> np.ndarray:
    d = want - cur
    n = float(np.linalg.norm(d))
    if n <= step or n < 1e-12:
        return want.copy()
    return cur + d * (step / n)


def ease_twist(R_wc: np.ndarray, prev_world: np.ndarray, want_cam: np.ndarray, dt: float,
               accel: float = DEFAULT_ACCEL,
               angular_accel_deg: float = DEFAULT_ANGULAR_ACCEL) -> tuple[np.ndarray,
                                                                          np.ndarray]:
    """The twist the camera really takes: ``want_cam`` (camera frame) rate-limited from
    ``prev_world`` (the world-frame (v, omega) of the last tick).  Returns
    (camera-frame twist, world-frame twist)."""
    want_w = np.concatenate([R_wc @ want_cam[:3], R_wc @ want_cam[3:]])
    v = _toward(prev_world[:3], want_w[:3], accel * dt)
    w = _toward(prev_world[3:], want_w[3:], math.radians(angular_accel_deg) * dt)
    out_w = np.concatenate([v, w])
    out_c = np.concatenate([R_wc.T @ v, R_wc.T @ w])
    return out_c, out_w


__all__ = ["ease_twist", "DEFAULT_ACCEL", "DEFAULT_ANGULAR_ACCEL"]
