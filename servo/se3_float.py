"""The float twin of :mod:`servo.se3`: the same rigid-motion maths on Python floats.

Per-tick work on single 3-vectors and 3x3 rotations (the director's cameras: their
shots, eased motion and shot-quality perception, every tick for every camera) pays
~1 us of numpy machinery per call for a few nanoseconds of arithmetic (issue 12: the
cameras were most of a tick).  These functions do :mod:`servo.se3`'s maths on floats:
a vector is a 3-tuple, a rotation a tuple of three row 3-tuples, a pose ``(R, t)``
(``R``, ``t`` of ``aMb``; :func:`pose_parts` / :func:`to_pose` convert).

The conventions are :mod:`servo.se3`'s, written there once (poses ``aMb``, twists
``(v, omega)`` in the moving frame, cameras x right, y down, z forward, world up +z);
:func:`look_rot` is :func:`servo.se3.look_at_pose`'s rotation where its ``ok`` is True
(None where it is False: the caller falls back on ``look_at_pose`` and its one degenerate
rule), :func:`log_rot` :func:`servo.se3.log_so3` (the same branches and thresholds),
:func:`exp_twist` ``pose @ servo.se3.exp_se3(T, dt)``.
``tests/test_servo_se3_float.py`` checks every function against its numpy counterpart.
The results equal numpy's to rounding (a numpy 3x3 product uses BLAS with fused
multiply-adds, these do not): dot products and norms (``a0*b0 + a1*b1 + a2*b2`` in that
order), cross products, :func:`log_rot` and :func:`columns` are the same bits;
matrix-vector and matrix products may differ in the last bit.
"""

from __future__ import annotations

import math

import numpy as np

Vec = tuple[float, float, float]
Rot = tuple[Vec, Vec, Vec]


def pose_parts(pose: np.ndarray) -> tuple[Rot, Vec]:
    """(R rows, t) of a 4x4 pose as floats."""
    r0, r1, r2, _ = pose.tolist()
    return ((r0[0], r0[1], r0[2]), (r1[0], r1[1], r1[2]), (r2[0], r2[1], r2[2])), (
        r0[3], r1[3], r2[3])


def to_pose(R: Rot, t: Vec) -> np.ndarray:
    """The 4x4 numpy pose of (R rows, t) (its 16 floats read as a flat sequence: a third
    cheaper than a nested one)."""
    (a, b, c), (d, e, f), (g, h, i) = R
    return _fromiter((a, b, c, t[0], d, e, f, t[1], g, h, i, t[2], 0.0, 0.0, 0.0, 1.0),
                     float, 16).reshape(4, 4)


_fromiter = np.fromiter


def sub(a, b) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a, b) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, k: float) -> Vec:
    return (a[0] * k, a[1] * k, a[2] * k)


def dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def cross(a, b) -> Vec:
    """a x b (the same products and differences as ``np.cross``)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def mul(R: Rot, v) -> Vec:
    """R v."""
    return (dot(R[0], v), dot(R[1], v), dot(R[2], v))


def tmul(R: Rot, v) -> Vec:
    """R^T v (the world-to-camera rotation of a camera's R, applied to v)."""
    return (R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2])


def matmul(A: Rot, B: Rot) -> Rot:
    """A B."""
    (a, b, c), (d, e, f), (g, h, i) = A
    (p, q, r), (s, t, u), (v, w, x) = B
    return ((a * p + b * s + c * v, a * q + b * t + c * w, a * r + b * u + c * x),
            (d * p + e * s + f * v, d * q + e * t + f * w, d * r + e * u + f * x),
            (g * p + h * s + i * v, g * q + h * t + i * w, g * r + h * u + i * x))


def tmatmul(A: Rot, B: Rot) -> Rot:
    """A^T B."""
    (a, d, g), (b, e, h), (c, f, i) = A  # the rows of A^T: (a, b, c), (d, e, f), ...
    (p, q, r), (s, t, u), (v, w, x) = B
    return ((a * p + b * s + c * v, a * q + b * t + c * w, a * r + b * u + c * x),
            (d * p + e * s + f * v, d * q + e * t + f * w, d * r + e * u + f * x),
            (g * p + h * s + i * v, g * q + h * t + i * w, g * r + h * u + i * x))


def columns(*cols: Vec) -> Rot:
    """The rotation whose columns are ``cols`` (x, y, z axes)."""
    x, y, z = cols
    return ((x[0], y[0], z[0]), (x[1], y[1], z[1]), (x[2], y[2], z[2]))


def log_rot(R: Rot) -> Vec:
    """Rotation vector (axis * angle) of R: :func:`servo.se3.log_so3` in floats (the
    same branches and thresholds: second-order small angles under 1e-4 rad, the axis
    from the symmetric part near pi with its sign fixed by the skew part)."""
    c = (R[0][0] + R[1][1] + R[2][2] - 1.0) / 2.0
    c = -1.0 if c < -1.0 else 1.0 if c > 1.0 else c
    th = math.acos(c)
    v = (R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1])
    if th < 1e-4:
        k = 0.5 * (1.0 + th * th / 6.0)
        return (k * v[0], k * v[1], k * v[2])
    if math.pi - th > 1e-4:
        k = th / (2.0 * math.sin(th))
        return (k * v[0], k * v[1], k * v[2])
    # B = (R + I) / 2 = u u^T near pi
    diag = ((R[0][0] + 1.0) / 2.0, (R[1][1] + 1.0) / 2.0, (R[2][2] + 1.0) / 2.0)
    i = diag.index(max(diag))
    d = math.sqrt(max(diag[i], 1e-8))  # servo.se3._SMALL
    u = [(R[0][i] + (1.0 if i == 0 else 0.0)) / 2.0 / d,
         (R[1][i] + (1.0 if i == 1 else 0.0)) / 2.0 / d,
         (R[2][i] + (1.0 if i == 2 else 0.0)) / 2.0 / d]
    if u[0] * v[0] + u[1] * v[1] + u[2] * v[2] < 0:
        u = [-u[0], -u[1], -u[2]]
    n = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    return (th * u[0] / n, th * u[1] / n, th * u[2] / n)


def _exp_se3_rows(twist, dt: float) -> tuple[Rot, Vec]:
    """``exp_se3(twist, dt)`` (:func:`servo.se3.exp_se3`, ViSP's
    ``vpExponentialMap::direct``) as (rotation rows, translation) in floats."""
    vx, vy, vz, ux, uy, uz = twist
    vx, vy, vz, ux, uy, uz = vx * dt, vy * dt, vz * dt, ux * dt, uy * dt, uz * dt
    t2 = ux * ux + uy * uy + uz * uz
    theta = math.sqrt(t2)
    if theta < 1e-4:
        a, b, c = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    else:
        s, co = math.sin(theta), math.cos(theta)
        a, b, c = s / theta, (1.0 - co) / t2, (1.0 - s / theta) / t2
    r0 = 1.0 - b * t2
    bxy, bxz, byz = b * ux * uy, b * ux * uz, b * uy * uz
    v0 = 1.0 - c * t2
    uv = c * (ux * vx + uy * vy + uz * vz)
    E = ((r0 + b * ux * ux, bxy - a * uz, bxz + a * uy),
         (bxy + a * uz, r0 + b * uy * uy, byz - a * ux),
         (bxz - a * uy, byz + a * ux, r0 + b * uz * uz))
    et = (v0 * vx + b * (uy * vz - uz * vy) + uv * ux,
          v0 * vy + b * (uz * vx - ux * vz) + uv * uy,
          v0 * vz + b * (ux * vy - uy * vx) + uv * uz)
    return E, et


def exp_twist(pose_R: Rot, pose_t: Vec, twist, dt: float) -> tuple[Rot, Vec]:
    """``pose @ exp_se3(twist, dt)`` (:func:`servo.se3.exp_se3`, ViSP's
    ``vpExponentialMap::direct``) as (R, t)."""
    E, et = _exp_se3_rows(twist, dt)
    return matmul(pose_R, E), add(mul(pose_R, et), pose_t)


def exp_twist_level(pose_R: Rot, pose_t: Vec, twist, dt: float) -> tuple[Rot, Vec]:
    """:func:`exp_twist` re-levelled (:func:`level_rot`, thesis Annex A): the new optical
    axis -- the third column of ``pose_R E``, the same products -- levelled; the whole
    product only when that axis is vertical (the caller's ``level_rot(R) or R``)."""
    E, et = _exp_se3_rows(twist, dt)
    e02, e12, e22 = E[0][2], E[1][2], E[2][2]
    (p0, p1, p2), (q0, q1, q2), (w0, w1, w2) = pose_R
    R = _level_columns((p0 * e02 + p1 * e12 + p2 * e22, q0 * e02 + q1 * e12 + q2 * e22,
                        w0 * e02 + w1 * e12 + w2 * e22), 1e-6)
    if R is None:
        R = matmul(pose_R, E)
    return R, add(mul(pose_R, et), pose_t)


UP = (0.0, 0.0, 1.0)


def _level_columns(z: Vec, tol: float) -> Rot | None:
    """The level frame of a unit front z (thesis Annex A, :func:`servo.se3.look_at_pose`'s
    axes): columns ``(x, y, z)`` with x = z x up normalised, y = z x x; None when
    ``|z x up| < tol`` (z vertical)."""
    x = cross(z, UP)
    n = norm(x)
    if n < tol:
        return None
    x = (x[0] / n, x[1] / n, x[2] / n)
    return columns(x, cross(z, x), z)


def level_rot(R: Rot) -> Rot | None:
    """R re-levelled (no roll, thesis Annex A): its optical axis z kept, x = z x up
    normalised, y = z x x -- :func:`servo.se3.look_at_pose`'s axes for the front z;
    None when z is vertical (``|z x up| < 1e-6``: the caller keeps R)."""
    return _level_columns((R[0][2], R[1][2], R[2][2]), 1e-6)


def level_pose(pose: np.ndarray) -> np.ndarray:
    """A 4x4 camera pose re-levelled (thesis Annex A): its rotation :func:`level_rot`'s
    (optical axis z kept, x = z x up, y = z x x), its translation and last row kept;
    ``pose`` itself when z is vertical (``|z x up| < 1e-6``: the side axis stays)."""
    r0, r1, r2, last = pose.tolist()
    L = _level_columns((r0[2], r1[2], r2[2]), 1e-6)
    if L is None:
        return pose
    (a, b, c), (d, e, f), (g, h, i) = L
    return np.array(((a, b, c, r0[3]), (d, e, f, r1[3]), (g, h, i, r2[3]), last))


def look_rot(eye, target) -> Rot | None:
    """The rotation of :func:`servo.se3.look_at_pose` (front z to the target, side x =
    z x up, level); None in its degenerate cases (eye == target, a vertical view
    ``|z x up| < 1e-9``: the caller falls back on it)."""
    f = sub(target, eye)
    n = norm(f)
    if n < 1e-9:
        return None
    return _level_columns((f[0] / n, f[1] / n, f[2] / n), 1e-9)


def look_pose(eye, target) -> np.ndarray | None:
    """``to_pose(look_rot(eye, target), eye)`` in one function: the same operations in
    the same order (the difference, its norm, the unit front z, x = z x up normalised,
    y = z x x, the pose's rows), without the eight calls between them (a camera on rails
    looks at its target every tick); None where :func:`look_rot` is None."""
    e0, e1, e2 = eye[0], eye[1], eye[2]
    f0, f1, f2 = target[0] - e0, target[1] - e1, target[2] - e2
    n = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    if n < 1e-9:
        return None
    z0, z1, z2 = f0 / n, f1 / n, f2 / n
    # x = z x up, up = (0, 0, 1): cross's products and differences, up's zeros included
    x0, x1, x2 = z1 * 1.0 - z2 * 0.0, z2 * 0.0 - z0 * 1.0, z0 * 0.0 - z1 * 0.0
    m = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if m < 1e-9:
        return None
    x0, x1, x2 = x0 / m, x1 / m, x2 / m
    pose = np.array((x0, z1 * x2 - z2 * x1, z0, e0,
                     x1, z2 * x0 - z0 * x2, z1, e1,
                     x2, z0 * x1 - z1 * x0, z2, e2,
                     0.0, 0.0, 0.0, 1.0))
    pose.shape = (4, 4)  # (a flat array shaped: cheaper than one made of rows)
    return pose


__all__ = ["pose_parts", "to_pose", "sub", "add", "scale", "dot", "norm", "cross", "mul",
           "tmul", "matmul", "tmatmul", "columns", "log_rot", "exp_twist", "level_rot",
           "level_pose", "look_rot", "look_pose", "exp_twist_level"]
