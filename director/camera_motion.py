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


def twist_between(old: np.ndarray, new: np.ndarray, dt: float) -> np.ndarray:
    """World-frame (v, omega) that carries pose ``old`` to ``new`` in ``dt``."""
    v = (new[:3, 3] - old[:3, 3]) / dt
    R = old[:3, :3].T @ new[:3, :3]
    c = float(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    th = math.acos(c)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        w_c = 0.5 * axis
    elif th > math.pi - 1e-4:
        i = int(np.argmax(np.diag(R)))
        a = R[:, i] + np.eye(3)[i]
        w_c = th * a / np.linalg.norm(a)
    else:
        w_c = th / (2.0 * math.sin(th)) * axis
    return np.concatenate([v, old[:3, :3] @ w_c / dt])


def advance(pose: np.ndarray, world_twist: np.ndarray, dt: float) -> np.ndarray:
    """``pose`` moved by a world-frame twist for ``dt`` (translation of the origin,
    rotation about it)."""
    out = pose.copy()
    out[:3, 3] = pose[:3, 3] + world_twist[:3] * dt
    out[:3, :3] = _exp3(world_twist[3:] * dt) @ pose[:3, :3]
    return out


def _exp3(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: the rotation of vector w (axis * angle)."""
    th = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-9:
        return np.eye(3) + K
    return np.eye(3) + math.sin(th) / th * K + (1.0 - math.cos(th)) / th ** 2 * K @ K


def eased_pose(old: np.ndarray, want: np.ndarray, prev_world: np.ndarray, dt: float,
               accel: float = DEFAULT_ACCEL,
               angular_accel_deg: float = DEFAULT_ANGULAR_ACCEL):
    """The pose the camera reaches when it wants ``want``: the world twist that would
    take it there, rate-limited from ``prev_world`` (:func:`ease_twist`).  Returns
    (pose, world twist)."""
    w = twist_between(old, want, dt)
    R = np.eye(3)
    _c, world = ease_twist(R, prev_world, w, dt, accel, angular_accel_deg)
    return advance(old, world, dt), world


#: actor capsules (m): the body, a vertical segment BODY_LO..BODY_HI above the feet
#: of radius BODY_R; the head, a sphere of HEAD_R round the eyes (raised 2 cm)
BODY_LO, BODY_HI, BODY_R = 0.25, 1.30, 0.25
HEAD_R = 0.14
DEFAULT_CLEARANCE = 0.5  # m, story key film.clearance


def actor_capsules(feet, eyes):
    """An actor as capsules ``(a, b, radius)``: body and head."""
    feet = np.asarray(feet, float)
    head = np.asarray(eyes, float) + np.array([0.0, 0.0, 0.02])
    return [(feet + np.array([0.0, 0.0, BODY_LO]), feet + np.array([0.0, 0.0, BODY_HI]),
             BODY_R), (head, head, HEAD_R)]


def keep_clear(pose: np.ndarray, capsules, clearance: float) -> np.ndarray:
    """The pose moved out (radially from the nearest axis point) to ``clearance`` from
    every capsule's surface: a camera never comes closer to an actor.  (Plain float
    arithmetic on the 3-vectors, in the order numpy's 3-element dot, clip and norm
    take: the same bits, without ~1 us of array machinery per operation.)"""
    p0, p1, p2 = pose0 = pose[:3, 3].tolist()
    caps = []
    for a, b, r in capsules:
        a0, a1, a2 = np.asarray(a, dtype=float).tolist()
        b0, b1, b2 = np.asarray(b, dtype=float).tolist()
        caps.append((a0, a1, a2, b0 - a0, b1 - a1, b2 - a2, float(r)))
    for _ in range(3):
        moved = False
        for a0, a1, a2, e0, e1, e2, r in caps:
            n = e0 * e0 + e1 * e1 + e2 * e2
            if n < 1e-12:
                s = 0.0
            else:
                s = ((p0 - a0) * e0 + (p1 - a1) * e1 + (p2 - a2) * e2) / n
                s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
            q0, q1, q2 = a0 + s * e0, a1 + s * e1, a2 + s * e2
            d0, d1, d2 = p0 - q0, p1 - q1, p2 - q2
            dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            need = r + clearance
            if dist < need:
                if dist > 1e-9:
                    u0, u1, u2 = d0 / dist, d1 / dist, d2 / dist
                else:
                    u0, u1, u2 = 1.0, 0.0, 0.0
                p0, p1, p2 = q0 + u0 * need, q1 + u1 * need, q2 + u2 * need
                moved = True
        if not moved:
            break
    if [p0, p1, p2] == pose0:
        return pose
    out = pose.copy()
    out[:3, 3] = (p0, p1, p2)
    return out
