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

from servo import se3_float as V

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


def twist_between(old: np.ndarray, new: np.ndarray, dt: float) -> np.ndarray:
    """World-frame (v, omega) that carries pose ``old`` to ``new`` in ``dt``."""
    return np.array(twist_between_f(old, new, dt))


def twist_between_f(old: np.ndarray, new: np.ndarray, dt: float) -> list:
    """:func:`twist_between` as a list of floats."""
    return _twist_between(*V.pose_parts(old), *V.pose_parts(new), dt)


def _twist_between(R0, t0, R1, t1, dt: float) -> list:
    """:func:`twist_between` in floats: poses as (R rows, t), the twist as a list."""
    v = [(t1[0] - t0[0]) / dt, (t1[1] - t0[1]) / dt, (t1[2] - t0[2]) / dt]
    R = V.tmatmul(R0, R1)  # old^T new, the rotation in the old frame
    c = (R[0][0] + R[1][1] + R[2][2] - 1.0) / 2.0
    c = -1.0 if c < -1.0 else 1.0 if c > 1.0 else c
    th = math.acos(c)
    axis = (R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1])
    if th < 1e-9:
        w_c = V.scale(axis, 0.5)
    elif th > math.pi - 1e-4:
        diag = (R[0][0], R[1][1], R[2][2])
        i = diag.index(max(diag))
        a = [R[0][i], R[1][i], R[2][i]]
        a[i] += 1.0
        w_c = V.scale(a, th / V.norm(a))
    else:
        w_c = V.scale(axis, th / (2.0 * math.sin(th)))
    w = V.mul(R0, w_c)
    return v + [w[0] / dt, w[1] / dt, w[2] / dt]


def advance(pose: np.ndarray, world_twist: np.ndarray, dt: float) -> np.ndarray:
    """``pose`` moved by a world-frame twist for ``dt`` (translation of the origin,
    rotation about it)."""
    R, t = _advance(*V.pose_parts(pose), np.asarray(world_twist, float).tolist(), dt)
    return V.to_pose(R, t)


def _advance(R, t, tw, dt: float):
    t_new = (t[0] + tw[0] * dt, t[1] + tw[1] * dt, t[2] + tw[2] * dt)
    return V.matmul(_exp3((tw[3] * dt, tw[4] * dt, tw[5] * dt)), R), t_new


def _exp3(w):
    """Rodrigues' formula: the rotation of vector w (axis * angle), as rows."""
    th = V.norm(w)
    x, y, z = w
    K = ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))
    if th < 1e-9:
        return ((1.0, -z, y), (z, 1.0, -x), (-y, x, 1.0))
    a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th ** 2
    K2 = V.matmul(K, K)
    return tuple(tuple((1.0 if i == j else 0.0) + a * K[i][j] + b * K2[i][j]
                       for j in range(3)) for i in range(3))


def _toward_f(cur, want, step: float):
    d = (want[0] - cur[0], want[1] - cur[1], want[2] - cur[2])
    n = V.norm(d)
    if n <= step or n < 1e-12:
        return list(want)
    k = step / n
    return [cur[0] + d[0] * k, cur[1] + d[1] * k, cur[2] + d[2] * k]


def _braking(w3: list, prev3: list, bound: float, dt: float) -> list:
    """``w3`` (the velocity that reaches the goal in one tick) capped at the speed from
    which ``bound`` still stops the camera on the goal: ``sqrt(2 bound d)``, d the
    distance left less half the last tick's travel (the discrete time-optimal ramp: no
    overshoot, no swing back)."""
    s = V.norm(w3)
    if s < 1e-12:
        return w3
    d = s * dt - 0.5 * V.norm(prev3) * dt
    cap = math.sqrt(2.0 * bound * d) if d > 0.0 else 0.0
    return w3 if s <= cap else list(V.scale(w3, cap / s))


def eased_pose(old: np.ndarray, want: np.ndarray, prev_world: np.ndarray, dt: float,
               accel: float = DEFAULT_ACCEL,
               angular_accel_deg: float = DEFAULT_ANGULAR_ACCEL, goal: bool = False):
    """The pose the camera reaches when it wants ``want``: the world twist that would
    take it there, rate-limited from ``prev_world`` (:func:`ease_twist`).  Returns
    (pose, world twist).  (In floats: :mod:`servo.se3_float`.)

    ``goal``: ``want`` is where the camera must come to rest (a look-at placement given
    to the live camera: a pan to a new subject), not the next step of a servo; the
    commanded speed is then capped so that the bounds also brake it onto the goal
    (:func:`_braking`) -- a plain rate limit toward ``error / dt`` overshoots and swings
    back and forth around the goal."""
    R0, t0 = V.pose_parts(old)
    w = _twist_between(R0, t0, *V.pose_parts(want), dt)
    prev = np.asarray(prev_world, float).tolist()
    if goal:
        w = (_braking(w[:3], prev[:3], accel, dt)
             + _braking(w[3:], prev[3:], math.radians(angular_accel_deg), dt))
    world = (_toward_f(prev[:3], w[:3], accel * dt)
             + _toward_f(prev[3:], w[3:], math.radians(angular_accel_deg) * dt))
    R, t = _advance(R0, t0, world, dt)
    return V.to_pose(R, t), np.array(world)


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


def actor_capsules_f(feet, eyes) -> list[tuple]:
    """:func:`float_capsules` of :func:`actor_capsules` straight from the actor's feet
    and eyes (the same floats, without the arrays)."""
    f0, f1, f2 = np.asarray(feet, dtype=float).tolist()
    h0, h1, h2 = np.asarray(eyes, dtype=float).tolist()
    h2 = h2 + 0.02
    lo, hi = f2 + BODY_LO, f2 + BODY_HI
    return [_capsule_f(f0, f1, lo, f0 - f0, f1 - f1, hi - lo, float(BODY_R)),
            _capsule_f(h0, h1, h2, h0 - h0, h1 - h1, h2 - h2, float(HEAD_R))]


def _capsule_f(a0: float, a1: float, a2: float, e0: float, e1: float, e2: float,
               r: float) -> tuple:
    """A capsule as :func:`keep_clear_f` takes it: its axis's start and vector, radius,
    its middle and its reach from the middle (half the axis's L1 length, an upper bound
    of its half length, + the radius)."""
    return (a0, a1, a2, e0, e1, e2, r, a0 + 0.5 * e0, a1 + 0.5 * e1, a2 + 0.5 * e2,
            0.5 * (abs(e0) + abs(e1) + abs(e2)) + r)


def clearance_of(pose: np.ndarray, caps) -> float:
    """The distance (m) from the pose's position to the nearest surface of capsules
    given by :func:`float_capsules` (negative inside one): what :func:`keep_clear_f`
    measures (the point's distance to the capsule's axis segment, less its radius)."""
    p0, p1, p2 = pose[:3, 3].tolist()
    best = math.inf
    for a0, a1, a2, e0, e1, e2, r, *_rest in caps:
        n = e0 * e0 + e1 * e1 + e2 * e2
        s = 0.0 if n < 1e-12 else ((p0 - a0) * e0 + (p1 - a1) * e1 + (p2 - a2) * e2) / n
        s = 0.0 if s < 0.0 else 1.0 if s > 1.0 else s
        d0, d1, d2 = p0 - a0 - s * e0, p1 - a1 - s * e1, p2 - a2 - s * e2
        best = min(best, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - r)
    return best


def keep_clear(pose: np.ndarray, capsules, clearance: float) -> np.ndarray:
    """The pose moved out (radially from the nearest axis point) to ``clearance`` from
    every capsule's surface: a camera never comes closer to an actor.  (Plain float
    arithmetic on the 3-vectors, in the order numpy's 3-element dot, clip and norm
    take: the same bits, without ~1 us of array machinery per operation.)"""
    return keep_clear_f(pose, float_capsules(capsules), clearance)


def float_capsules(capsules) -> list[tuple]:
    """Capsules ``(a, b, radius)`` as the floats :func:`keep_clear_f` takes: ``(a0, a1,
    a2, b0 - a0, b1 - a1, b2 - a2, radius)`` then the middle and reach of
    :func:`_capsule_f` (converted once a tick, for every camera)."""
    caps = []
    for a, b, r in capsules:
        a0, a1, a2 = np.asarray(a, dtype=float).tolist()
        b0, b1, b2 = np.asarray(b, dtype=float).tolist()
        caps.append(_capsule_f(a0, a1, a2, b0 - a0, b1 - a1, b2 - a2, float(r)))
    return caps


def keep_clear_f(pose: np.ndarray, caps, clearance: float) -> np.ndarray:
    """:func:`keep_clear` of capsules given by :func:`float_capsules`."""
    p0, p1, p2 = pose0 = pose[:3, 3].tolist()
    for _ in range(3):
        moved = False
        for a0, a1, a2, e0, e1, e2, r, c0, c1, c2, reach in caps:
            # a point farther from the capsule's middle than its reach (half length +
            # radius) + clearance + 1 um (far above the rounding) is not pushed: skipped,
            # as the test below would leave it
            m0, m1, m2 = p0 - c0, p1 - c1, p2 - c2
            far = reach + clearance + 1e-6
            if m0 * m0 + m1 * m1 + m2 * m2 > far * far:
                continue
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


__all__ = ["ease_twist", "eased_pose", "twist_between", "twist_between_f", "advance",
           "keep_clear", "keep_clear_f", "clearance_of", "float_capsules", "actor_capsules",
           "actor_capsules_f",
           "DEFAULT_ACCEL",
           "DEFAULT_ANGULAR_ACCEL"]
