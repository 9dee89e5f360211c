"""Rigid motions: the SE(3) exponential and logarithm, θu rotations, look-at.

Conventions (owned here, checked numerically in ``tests/test_servo_features.py``):

* A pose ``aMb`` is the 4×4 homogeneous matrix of frame *b* expressed in frame
  *a*: a point with coordinates ``p_b`` in *b* has ``p_a = aMb @ [p_b, 1]``.
* A twist is the 6-vector ``(v, ω)``: linear velocity (m/s) then angular
  velocity (rad/s), both expressed in the moving frame (the camera frame for a
  camera twist, ViSP's ``vpRobot::CAMERA_FRAME``).
* ``exp_se3(T, dt)`` is the displacement ``c(t) M c(t+dt)`` produced by holding the
  twist ``T`` constant during ``dt`` (ViSP's ``vpExponentialMap::direct``).  A
  camera driven by ``T`` therefore updates ``wMc ← wMc · exp_se3(T, dt)``, i.e.
  ``cMo ← inv(exp_se3(T, dt)) · cMo = exp_se3(−T, dt) · cMo``.
* Camera frame: x right, y down, z forward (optical axis).  The look-at
  (:func:`look_at_pose`, its degenerate-case rule in its docstring; :func:`look_at` the
  same pose inverted) uses a world "up" axis, +z by default.
* :mod:`servo.se3_float` is this module's float twin (3-tuples, row-tuple rotations) for
  per-tick work on single vectors: the same conventions, checked against the functions
  here by ``tests/test_servo_se3_float.py``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "skew",
    "exp_so3",
    "exp_so3_apply",
    "inv_rows",
    "log_so3",
    "exp_se3",
    "exp_se3_first_order",
    "move_camera",
    "log_se3",
    "from_translation_thetau",
    "thetau",
    "inv",
    "adjoint",
    "look_at",
    "look_at_pose",
    "transform_points",
    "inverse_transform_points",
    "cross3",
    "UP",
]

_SMALL = 1e-8


def cross3(a, b) -> np.ndarray:
    """a x b of two float 3-vectors in plain float arithmetic: the same products and
    differences as ``np.cross`` (so the same bits), without its ~10 us of array
    machinery per call (the cameras take dozens a tick)."""
    a0, a1, a2 = a.tolist() if type(a) is np.ndarray else (float(v) for v in a)
    b0, b1, b2 = b.tolist() if type(b) is np.ndarray else (float(v) for v in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def skew(w: np.ndarray) -> np.ndarray:
    """The 3×3 matrix ``[w]×`` with ``[w]× u = w × u``."""
    x, y, z = np.asarray(w, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _rot_coeffs(theta: float) -> tuple[float, float, float]:
    """sin θ / θ, (1 − cos θ) / θ², (1 − sin θ/θ) / θ², with their Taylor series near 0."""
    if theta < 1e-4:
        t2 = theta * theta
        return 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    s, c = math.sin(theta), math.cos(theta)
    t2 = theta * theta
    return s / theta, (1.0 - c) / t2, (1.0 - s / theta) / t2


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: R = I + sinc θ [w]× + (1 − cos θ)/θ² [w]×², θ = ‖w‖ (rad)."""
    w = np.asarray(w, dtype=float).reshape(3)
    theta = float(np.sqrt(w @ w))
    a, b, _ = _rot_coeffs(theta)
    W = skew(w)
    return np.eye(3) + a * W + b * (W @ W)


def exp_so3_apply(w0: float, w1: float, w2: float, v: np.ndarray) -> list[float]:
    """``(exp_so3(np.array([w0, w1, w2])) @ v).tolist()``: the same operations --
    ``θ = √(w·w)`` (numpy's 3-term dot is the sum of the products in order), the
    coefficients, ``[w]×`` and its square as numpy's product, ``(I + a [w]×) + b [w]×²``
    entry by entry as numpy's elementwise sum, the product with ``v`` numpy's -- so the
    same bits (tests/test_servo_se3_float.py), in 4 numpy calls instead of 17 (a level
    camera's pan turns by it every step)."""
    theta = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    a, b, _ = _rot_coeffs(theta)
    W = np.array(((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0)))
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = (W @ W).tolist()
    R = np.array((((1.0 + a * 0.0) + b * p00, (0.0 + a * -w2) + b * p01,
                   (0.0 + a * w1) + b * p02),
                  ((0.0 + a * w2) + b * p10, (1.0 + a * 0.0) + b * p11,
                   (0.0 + a * -w0) + b * p12),
                  ((0.0 + a * -w1) + b * p20, (0.0 + a * w0) + b * p21,
                   (1.0 + a * 0.0) + b * p22)))
    return (R @ v).tolist()


def log_so3(R: np.ndarray) -> np.ndarray:
    """θu vector of a rotation matrix (inverse of :func:`exp_so3`, θ ∈ [0, π])."""
    R = np.asarray(R, dtype=float)
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    theta = float(np.arccos(c))
    axis_s = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-4:
        return 0.5 * axis_s * (1.0 + theta * theta / 6.0)
    if np.pi - theta > 1e-4:
        return theta / (2.0 * np.sin(theta)) * axis_s
    # θ ≈ π: axis from the symmetric part R = 2uuᵀ − I (sign fixed by axis_s).
    B = (R + np.eye(3)) / 2.0
    i = int(np.argmax(np.diag(B)))
    u = B[:, i] / np.sqrt(max(B[i, i], _SMALL))
    if u @ axis_s < 0:
        u = -u
    return theta * u / np.linalg.norm(u)


def thetau(R: np.ndarray) -> np.ndarray:
    """Alias of :func:`log_so3` under ViSP's name (``vpThetaUVector``)."""
    return log_so3(R)


def exp_se3(twist: np.ndarray, dt: float = 1.0) -> np.ndarray:
    """SE(3) exponential of the twist ``(v, ω)`` held during ``dt`` seconds.

    Returns ``M = [[R, V v dt], [0, 1]]`` with ``R = exp_so3(ω dt)`` and
    ``V = I + (1 − cos θ)/θ² [u]× + (θ − sin θ)/θ³ [u]×²`` (u = ω dt, θ = ‖u‖), exactly
    ViSP's ``vpExponentialMap::direct(v, dt)``.  It is the motion of the moving
    frame expressed in itself (see the module docstring).  Written in scalars
    (``[u]×² = u uᵀ − θ² I``) because it runs once per servo step.
    """
    tw = twist.tolist() if isinstance(twist, np.ndarray) else list(twist)
    if len(tw) != 6:
        raise ValueError(f"a twist has 6 components (v, ω), got {len(tw)}")
    d = float(dt)
    vx, vy, vz, ux, uy, uz = tw
    vx, vy, vz, ux, uy, uz = vx * d, vy * d, vz * d, ux * d, uy * d, uz * d
    t2 = ux * ux + uy * uy + uz * uz
    theta = math.sqrt(t2)
    # _rot_coeffs(θ), inlined (this runs once per servo step): the same floats
    if theta < 1e-4:
        q2 = theta * theta
        a, b, c = 1.0 - q2 / 6.0, 0.5 - q2 / 24.0, 1.0 / 6.0 - q2 / 120.0
    else:
        q2 = theta * theta
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / q2
        c = (1.0 - a) / q2
    # R = (1 − b θ²) I + a [u]× + b u uᵀ ;  V = (1 − c θ²) I + b [u]× + c u uᵀ
    r0 = 1.0 - b * t2
    bx, by = b * ux, b * uy
    bxy, bxz, byz = bx * uy, bx * uz, by * uz
    ax, ay, az = a * ux, a * uy, a * uz
    v0 = 1.0 - c * t2
    uv = c * (ux * vx + uy * vy + uz * vz)
    M = np.array(
        [
            r0 + bx * ux, bxy - az, bxz + ay,
            v0 * vx + b * (uy * vz - uz * vy) + uv * ux,
            bxy + az, r0 + by * uy, byz - ax,
            v0 * vy + b * (uz * vx - ux * vz) + uv * uy,
            bxz - ay, byz + ax, r0 + b * uz * uz,
            v0 * vz + b * (ux * vy - uy * vx) + uv * uz,
            0.0, 0.0, 0.0, 1.0,
        ]
    )  # fmt: skip
    M.shape = (4, 4)
    return M


def exp_se3_first_order(twist: np.ndarray, dt: float = 1.0) -> np.ndarray:
    """First-order displacement of the twist held during ``dt``: Corke's ``SE3.Delta``
    (``trnorm(delta2tr(T dt))``, RVC3 §3.1): ``[[I + [ω dt]×, v dt], [0, 1]]`` with the
    rotation re-orthonormalised (z column kept, ``n = o × a``, ``o = a × n``).  Agrees
    with :func:`exp_se3` to first order in ``T dt``; Corke's toolbox moves its camera by
    it (``pose ← pose · Delta(v)``)."""
    vx, vy, vz, wx, wy, wz = (float(c) * float(dt) for c in np.asarray(twist).reshape(6))
    o = (-wz, 1.0, wx)  # columns of I + [ω]×: n = (1, wz, −wy), o = (−wz, 1, wx), a = (wy, −wx, 1)
    a = (wy, -wx, 1.0)
    n = (o[1] * a[2] - o[2] * a[1], o[2] * a[0] - o[0] * a[2], o[0] * a[1] - o[1] * a[0])
    o = (a[1] * n[2] - a[2] * n[1], a[2] * n[0] - a[0] * n[2], a[0] * n[1] - a[1] * n[0])
    nn, no, na = (math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) for c in (n, o, a))
    M = np.eye(4)
    M[:3, 0] = [c / nn for c in n]
    M[:3, 1] = [c / no for c in o]
    M[:3, 2] = [c / na for c in a]
    M[:3, 3] = (vx, vy, vz)
    return M


def move_camera(cMo: np.ndarray, twist: np.ndarray, dt: float, update: str = "exponential"):
    """The pose ``cMo`` after the camera held ``twist`` (camera frame) during ``dt``:
    ``cMo ← D⁻¹ · cMo`` with ``D = exp_se3(T, dt)`` (``update="exponential"``, ViSP's
    ``vpSimulatorCamera``) or ``D = exp_se3_first_order(T, dt)`` (``"first_order"``,
    Corke's toolbox)."""
    if update == "exponential":
        return exp_se3(twist, -dt).dot(cMo)  # ndarray.dot: the same product as @, cheaper
    if update == "first_order":
        return inv(exp_se3_first_order(twist, dt)) @ cMo
    raise ValueError(f"update must be 'exponential' or 'first_order', got {update!r}")


def log_se3(M: np.ndarray) -> np.ndarray:
    """Twist ``(v, ω)`` with ``exp_se3((v, ω), 1) == M`` (inverse of :func:`exp_se3`)."""
    M = np.asarray(M, dtype=float)
    u = log_so3(M[:3, :3])
    theta = float(np.sqrt(u @ u))
    a, b, c = _rot_coeffs(theta)
    V = np.eye(3) + b * skew(u) + c * (skew(u) @ skew(u))
    v = np.linalg.solve(V, M[:3, 3])
    return np.concatenate([v, u])


def from_translation_thetau(t, tu) -> np.ndarray:
    """Homogeneous matrix from a translation (m) and a θu rotation vector (rad).

    Same as ViSP's ``vpHomogeneousMatrix(tx, ty, tz, tux, tuy, tuz)``.
    """
    M = np.eye(4)
    M[:3, :3] = exp_so3(np.asarray(tu, dtype=float))
    M[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return M


def inv(M: np.ndarray) -> np.ndarray:
    """Inverse of a homogeneous matrix: ``[[Rᵀ, −Rᵀ t], [0, 1]]``.  In floats (one
    ``tolist`` and one flat array, shaped: a third of the numpy form's time); ``−Rᵀ t`` as
    ``−(t R)``'s sums of products in order, the numpy form's bits (tested on random
    poses, tests/test_servo_se3_float.py)."""
    (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2), _ = \
        np.asarray(M, dtype=float).tolist()
    out = np.array((r00, r10, r20, -(t0 * r00 + t1 * r10 + t2 * r20),
                    r01, r11, r21, -(t0 * r01 + t1 * r11 + t2 * r21),
                    r02, r12, r22, -(t0 * r02 + t1 * r12 + t2 * r22),
                    0.0, 0.0, 0.0, 1.0))
    out.shape = (4, 4)  # (a flat tuple made into an array, then shaped: cheaper than rows)
    return out


def inv_rows(M: np.ndarray) -> list[list[float]]:
    """``inv(M).tolist()`` without the array: the same floats (:func:`inv`'s sums in
    order), as nested lists (a camera's servo step reads its pose's inverse as floats:
    :meth:`servo.law.Servo.compute` takes them)."""
    (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2), _ = \
        np.asarray(M, dtype=float).tolist()
    return [[r00, r10, r20, -(t0 * r00 + t1 * r10 + t2 * r20)],
            [r01, r11, r21, -(t0 * r01 + t1 * r11 + t2 * r21)],
            [r02, r12, r22, -(t0 * r02 + t1 * r12 + t2 * r22)],
            [0.0, 0.0, 0.0, 1.0]]


def adjoint(aMb: np.ndarray) -> np.ndarray:
    """6×6 twist transform ``aVb = [[R, [t]× R], [0, R]]``: a twist ``(v, ω)`` of a
    body expressed in frame *b* (reference point at b's origin) becomes ``aVb @ T_b``
    in frame *a* (reference point at a's origin)."""
    aMb = np.asarray(aMb, dtype=float)
    R, t = aMb[:3, :3], aMb[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[:3, 3:] = skew(t) @ R
    out[3:, 3:] = R
    return out


def transform_points(aMb: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Coordinates in frame *a* of points given in frame *b*, shape (n, 3) or (3,)."""
    pts = np.asarray(pts, dtype=float)
    return pts @ aMb[:3, :3].T + aMb[:3, 3]


def inverse_transform_points(aMb: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Coordinates in frame *b* of points given in frame *a*, shape (n, 3) or (3,):
    ``Rᵀ (p − t)`` (``aMb = (R, t)``), without forming ``inv(aMb)`` — the same as
    ``transform_points(inv(aMb), pts)`` to rounding (that form rounds ``−Rᵀt`` apart).
    On one point (3,) it is ``R.T @ (p - t)`` bit for bit (numpy's 3-vector product
    either way round)."""
    pts = np.asarray(pts, dtype=float)
    return (pts - aMb[:3, 3]) @ aMb[:3, :3]


UP = (0.0, 0.0, 1.0)  #: the world's up axis (+z) of :func:`look_at_pose`'s default


def look_at_pose(eye, target, previous_right=None, up=UP) -> tuple[np.ndarray, bool]:
    """Camera pose ``wMc`` at ``eye`` looking at ``target`` (thesis Annex A), and
    whether the view is well defined: ``(wMc, ok)``.  Never raises, never NaN.

    The camera axes, expressed in the world frame:

    * ``z`` (front) = normalised(target − eye), the optical axis;
    * ``x`` (right, the "side" vector) = normalised(front × up): kept parallel to the
      ground, i.e. orthogonal to ``up`` (no roll);
    * ``y`` (down) = front × side, so (x, y, z) is direct and y·up ≤ 0.

    **The degenerate cases** (Annex A's; ``ok`` is False, the pose stays a rotation):

    * ``eye == target`` (‖target − eye‖ < 1e-9): the front is world +x;
    * the front along ``up`` (looking straight up or down, ‖front × up‖ < 1e-9): the
      side is ``previous_right`` (the camera's x axis before: the view does not spin)
      made orthogonal to the front; without it (or if it is along the front too),
      world −y made orthogonal to the front -- the side of a camera facing world +x,
      so the two cases agree --, else front × world x.

    :func:`look_at` is the same pose as ``cMw`` (what the features read).
    """
    eye = np.asarray(eye, dtype=float).reshape(3)
    up = np.asarray(up, dtype=float).reshape(3)
    front = np.asarray(target, dtype=float).reshape(3) - eye
    norm = float(np.linalg.norm(front))
    ok = True
    if norm < 1e-9:
        front, ok = np.array([1.0, 0.0, 0.0]), False
    else:
        front = front / norm
    right = cross3(front, up)
    if np.linalg.norm(right) < 1e-9:
        ok = False
        right = (np.asarray(previous_right, dtype=float) if previous_right is not None
                 else np.array([0.0, -1.0, 0.0]))
        right = right - front * float(right @ front)
        if np.linalg.norm(right) < 1e-9:
            right = cross3(front, [1.0, 0.0, 0.0])
    right = right / np.linalg.norm(right)
    down = cross3(front, right)
    wMc = np.eye(4)
    wMc[:3, :3] = np.column_stack([right, down, front])
    wMc[:3, 3] = eye
    return wMc, ok


def look_at(eye, target, up=UP) -> np.ndarray:
    """Pose ``cMw`` of the world in a camera at ``eye`` looking at ``target``: the
    inverse of :func:`look_at_pose`'s ``wMc`` (the same axes, the same degenerate-case
    rule), for servo's callers, which read features in the camera frame.  Raises
    ``ValueError`` when ``eye == target`` (‖target − eye‖ < 1e-9): a camera placed
    explicitly on its target is a caller's mistake; :func:`look_at_pose` reports it as
    ``ok = False`` instead."""
    wMc, ok = look_at_pose(eye, target, up=up)
    eye = wMc[:3, 3]
    if not ok and float(np.linalg.norm(np.asarray(target, dtype=float).reshape(3) - eye)) < 1e-9:
        raise ValueError("look_at: eye and target coincide, the viewing direction is undefined")
    cMw = np.eye(4)
    cMw[:3, :3] = wMc[:3, :3].T
    cMw[:3, 3] = -cMw[:3, :3] @ eye
    return cMw
