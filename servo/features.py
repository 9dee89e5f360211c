"""Visual features: exact values and interaction matrices from 3D geometry (thesis §2.2, Annex B).

One class per feature, as ViSP's ``vpFeature*``: each is built from a 3D primitive
given in an object (world) frame and evaluated for a camera pose ``cMo`` (the
object frame in the camera frame, 4×4).  It gives

* ``value(cMo)`` — the feature vector ``s`` (k,), in normalised image coordinates;
* ``interaction(cMo)`` — the interaction matrix ``L`` (k, 6) with ``ṡ = L T_c``,
  ``T_c = (v, ω)`` the camera twist expressed in the camera frame (the
  convention of :mod:`servo.se3`: the camera moves by ``exp_se3(T_c, dt)``, so
  ``value(exp_se3(−T_c, dt) @ cMo) ≈ value(cMo) + L T_c dt``, checked in the tests);
* ``dsdt_object(cMo, v_obj)`` — ``(∂s/∂t)`` due to the known motion of the target
  (thesis §2.2.4.2): ``−L v_obj`` with ``v_obj`` the object's twist expressed in
  the camera frame at the camera's origin (see :func:`object_twist_in_camera`);
* ``in_front(cMo)``, ``depth(cMo)``, ``degeneracy(cMo)`` (a reason string when
  the feature is undefined at this pose, else ``None``) and ``image_points(cMo)``
  (the image points used to test the field of view).

Camera frame x right, y down, z forward; image point ``x = X/Z, y = Y/Z``.
Values never contain NaN: at a degenerate pose (depth ≤ 0, line through the
optical centre, coincident segment ends…) they stay finite and ``degeneracy``
says why, so that the task reports IMPOSSIBLE.

Conventions (ViSP's):

* line ``(ρ, θ)`` with ``x cos θ + y sin θ − ρ = 0``, θ = atan2 ∈ (−π, π], ρ signed;
* sphere and circle project to ellipses ``s = (xc, yc, n20, n11, n02)`` with
  ``n_ij = μ_ij / area`` (centred second-order moments over the area, so a disc of
  radius r has n20 = n02 = r²/4);
* segment ``s = (xc, yc, l, α)``: midpoint of the two image points, image length,
  orientation ``α = atan2(y1 − y2, x1 − x2)``;
* cylinder ``s = (ρ1, θ1, ρ2, θ2)``: its two limbs, each a line as above.

``rank_hint()`` is the rank L has at a generic pose (2 per point …, capped at 6), used
by the servo's rank-loss status; ``image_lines(cMo)`` the (ρ, θ) lines that must cross
the image (a line's status "outside the image").  The "X onto Y" tasks built on these
features live in :mod:`servo.tasks`.
"""

from __future__ import annotations

import math

import numpy as np

from .se3 import cross3, inverse_transform_points, skew, transform_points

__all__ = [
    "Feature",
    "Point",
    "Points",
    "Line",
    "Sphere",
    "Circle",
    "Segment",
    "Cylinder",
    "Stack",
    "object_twist_in_camera",
    "point_interaction",
    "registered_features",
    "wrap_angle",
]

_sqrt = math.sqrt
MIN_DEPTH = 1e-6  # m: below this a point is "on or behind the image plane"
_TINY = 1e-12


def wrap_angle(a):
    """Wrap angles to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


def _safe_depth(Z):
    """Depth with |Z| ≥ MIN_DEPTH (sign kept, 0 → +): divisions stay finite."""
    Z = np.asarray(Z, dtype=float)
    return np.where(Z >= 0.0, np.maximum(Z, MIN_DEPTH), np.minimum(Z, -MIN_DEPTH))


def _as_pose(cMo) -> np.ndarray:
    M = np.asarray(cMo, dtype=float)
    if M.shape != (4, 4):
        raise ValueError(f"cMo must be a 4x4 homogeneous matrix, got shape {M.shape}")
    return M


def _vec3(x, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be 3 finite numbers, got {x!r}")
    return a


def object_twist_in_camera(cMw, velocity, angular=(0.0, 0.0, 0.0), point=(0.0, 0.0, 0.0)):
    """Twist of a moving target, expressed in the camera frame at the camera's origin.

    ``velocity`` (m/s) is the world-frame velocity of the target's material point
    ``point`` (world coordinates), ``angular`` (rad/s) its world-frame angular
    velocity.  The result ``(v, ω)`` is what :meth:`Feature.dsdt_object` expects:
    a point P of the target (camera coordinates) moves as ``Ṗ = v + ω × P``.
    """
    cMw = _as_pose(cMw)
    R = cMw[:3, :3]
    w_c = R @ np.asarray(angular, dtype=float)
    p_c = R @ np.asarray(point, dtype=float) + cMw[:3, 3]
    v_c = R @ np.asarray(velocity, dtype=float) - cross3(w_c, p_c)
    return np.concatenate([v_c, w_c])


_REGISTRY: dict[str, type] = {}


def registered_features() -> dict[str, type]:
    """Every concrete :class:`Feature` type defined so far (``module.Class`` → class).

    A subclass registers itself when it is defined (``class F(Feature, abstract=True)``
    opts out, for bases such as ``servo.tasks.OntoTask``); the tests check each one's
    :meth:`Feature.examples` against central finite differences of its value, so a new
    feature cannot skip the check of its interaction matrix."""
    return dict(_REGISTRY)


class Feature:
    """A visual feature: ``value`` s (k,) and interaction matrix L (k, 6), ṡ = L T_c."""

    size: int = 0
    #: indices of the components that are angles (their errors are wrapped to (−π, π])
    angular: tuple[int, ...] = ()

    def __init_subclass__(cls, abstract: bool = False, **kwargs):
        super().__init_subclass__(**kwargs)
        if not abstract:
            _REGISTRY[f"{cls.__module__}.{cls.__qualname__}"] = cls

    @classmethod
    def examples(cls) -> dict[str, Feature]:
        """Named instances, non-degenerate for cameras ≈ 2 m in front of the object
        origin (the poses of the tests' finite-difference check of the interaction
        matrix).  Every registered feature type must define it."""
        raise NotImplementedError(
            f"{cls.__module__}.{cls.__qualname__} defines no examples(): a feature must give "
            "instances for the finite-difference check of its interaction matrix"
        )

    def value(self, cMo) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def interaction(self, cMo) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def value_and_interaction(self, cMo) -> tuple[np.ndarray, np.ndarray]:
        return self.value(cMo), self.interaction(cMo)

    def evaluate(self, cMo):
        """Everything a control step needs, at once: ``(s, L, degeneracy, image_points)``.

        Subclasses override it to share the work (the servo calls it once per step)."""
        s, L = self.value_and_interaction(cMo)
        return s, L, self.degeneracy(cMo), self.image_points(cMo)

    def error(self, s, s_star) -> np.ndarray:
        """e = s − s*, angular components wrapped to (−π, π]."""
        e = np.asarray(s, dtype=float) - s_star
        if self.angular:
            idx = list(self.angular)
            e[idx] = wrap_angle(e[idx])
        return e

    def dsdt_object(self, cMo, v_obj) -> np.ndarray:
        """(∂s/∂t) due to the target's own twist ``v_obj`` (camera frame, at the camera
        origin): relative motion is camera twist minus object twist, so ṡ = L (T_c − v_obj)
        and the object part is ``−L v_obj`` (thesis §2.2.4.2)."""
        v = np.asarray(v_obj, dtype=float).reshape(6)
        return -self.interaction(cMo) @ v

    def in_front(self, cMo) -> bool:
        return True

    def depth(self, cMo) -> float | None:
        return None

    def degeneracy(self, cMo) -> str | None:
        """Why the feature is undefined at this pose (None when it is fine)."""
        return None

    def image_points(self, cMo) -> np.ndarray:
        """Image points (m, 2) that must stay in the field of view (may be empty)."""
        return np.zeros((0, 2))

    def image_lines(self, cMo) -> np.ndarray:
        """Image lines (m, 2) as (ρ, θ) that must cross the field of view (may be empty)."""
        return _NO_LINES

    def rank_hint(self) -> int:
        """Rank the interaction matrix has at a generic pose, from the feature's kind
        alone (2 per point, 2 per line, 3 for a sphere, …, capped at 6).  The servo
        expects it when s* is given as a vector (no L* to measure it on), so a task
        whose matrix is rank-deficient from the first step is still caught."""
        return min(self.size, 6)


_NO_LINES = np.zeros((0, 2))


# --------------------------------------------------------------------------- points
def point_interaction(x, y, Z) -> np.ndarray:
    """Interaction matrix of image points, thesis eq 2.6 (ViSP ``vpFeaturePoint``).

    ``L = [[−1/Z, 0, x/Z, xy, −(1+x²), y], [0, −1/Z, y/Z, 1+y², −xy, −x]]`` per point,
    stacked (2n, 6) in the order x1, y1, x2, y2, …
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    iz = 1.0 / _safe_depth(np.atleast_1d(Z))
    n = x.shape[0]
    L = np.zeros((n, 2, 6))
    L[:, 0, 0] = -iz
    L[:, 0, 2] = x * iz
    L[:, 0, 3] = x * y
    L[:, 0, 4] = -(1.0 + x * x)
    L[:, 0, 5] = y
    L[:, 1, 1] = -iz
    L[:, 1, 2] = y * iz
    L[:, 1, 3] = 1.0 + y * y
    L[:, 1, 4] = -L[:, 0, 3]
    L[:, 1, 5] = -x
    return L.reshape(2 * n, 6)


def _point_monomials_to_rows() -> np.ndarray:
    """Constant (12, 12) matrix C with [L_x | L_y] = q C for the 12 monomials
    q = (x, y, 1) ⊗ (x, y, 1, 1/Z) of one point: eq 2.6 as a single matrix product."""
    C = np.zeros((12, 12))
    X, Y, O, IZ = 0, 1, 2, 3

    def m(i, j):
        return 4 * i + j

    # row x: [−1/Z, 0, x/Z, xy, −(1 + x²), y]
    C[m(O, IZ), 0] = -1
    C[m(X, IZ), 2] = 1
    C[m(X, Y), 3] = 1
    C[m(O, O), 4] = -1
    C[m(X, X), 4] = -1
    C[m(Y, O), 5] = 1
    # row y: [0, −1/Z, y/Z, 1 + y², −xy, −x]
    C[m(O, IZ), 7] = -1
    C[m(Y, IZ), 8] = 1
    C[m(O, O), 9] = 1
    C[m(Y, Y), 9] = 1
    C[m(X, Y), 10] = -1
    C[m(X, O), 11] = -1
    return C


_POINT_ROWS = _point_monomials_to_rows()


class Points(Feature):
    """n image points ``(x1, y1, …, xn, yn)`` of 3D points (n, 3) in the object frame.

    Vectorised form of a stack of :class:`Point` (eq 2.6, see :func:`point_interaction`);
    a rectangle is 4 points (8×6, rank 6).  The interaction matrix is computed in
    closed form as one product of the points' monomials with a constant matrix.
    """

    @classmethod
    def examples(cls):
        return {"points": cls([[-0.1, -0.1, 0], [0.1, -0.1, 0.05], [0.1, 0.1, 0], [-0.1, 0.1, 0]])}

    def __init__(self, xyz):
        pts = np.asarray(xyz, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] == 0:
            raise ValueError(f"Points needs an (n, 3) array of 3D points, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("Points: coordinates must be finite")
        self.points = pts
        self._homogeneous_T = np.hstack([pts, np.ones((pts.shape[0], 1))]).T.copy()
        self._xyz = [tuple(p) for p in pts.tolist()]
        self.size = 2 * pts.shape[0]

    @classmethod
    def from_pixels(cls, uv, depth, camera, cMo=None) -> Points:
        """Points seen at pixels ``uv`` (n, 2) with depths ``depth`` (m; one value or n)
        by a camera of intrinsics ``camera`` (:class:`servo.camera.CameraParameters`)
        at pose ``cMo`` (default: the object frame is the camera frame).

        Back-projection of the pinhole model: ``(x, y) = camera.normalized(uv)``,
        ``P_c = Z (x, y, 1)``, ``P_o = cMo⁻¹ P_c`` — what ViSP's
        ``vpFeatureBuilder::create(s, cam, u, v)`` + a depth give a ``vpFeaturePoint``.
        """
        xy = camera.normalized(np.asarray(uv, dtype=float).reshape(-1, 2))
        Z = np.broadcast_to(np.asarray(depth, dtype=float), (xy.shape[0],))
        if not np.all(np.isfinite(Z)) or np.any(Z <= MIN_DEPTH):
            raise ValueError(f"Points.from_pixels: depths must be finite and > 0, got {depth!r}")
        Pc = np.column_stack([xy * Z[:, None], Z])
        if cMo is not None:
            M = _as_pose(cMo)
            Pc = inverse_transform_points(M, Pc)  # Rᵀ (P_c − t)
        return Points(Pc)

    def camera_points(self, cMo) -> np.ndarray:
        return transform_points(_as_pose(cMo), self.points)

    def value(self, cMo) -> np.ndarray:
        P = self.camera_points(cMo)
        Z = _safe_depth(P[:, 2])
        return (P[:, :2] / Z[:, None]).reshape(-1)

    def interaction(self, cMo) -> np.ndarray:
        return self.evaluate(cMo)[1]

    def value_and_interaction(self, cMo):
        return self.evaluate(cMo)[:2]

    def evaluate(self, cMo):
        Ph = (_as_pose(cMo) @ self._homogeneous_T).T  # (n, 4): X, Y, Z, 1
        Z = Ph[:, 2:3]
        reason = None
        if min(Z.ravel().tolist()) <= MIN_DEPTH:
            reason = "target behind the image plane (point depth <= 0)"
            Ph = Ph.copy()
            Ph[:, 2:3] = Z = _safe_depth(Z)
        w = Ph / Z  # (x, y, 1, 1/Z)
        xy = w[:, :2]
        mono = (w[:, :3, None] * w[:, None, :]).reshape(-1, 12)
        L = (mono @ _POINT_ROWS).reshape(-1, 6)
        return xy.reshape(-1), L, reason, xy

    def normal_equations(self, rows, s_star, bounds=(math.inf, math.inf)):
        """Projection, error and the normal equations of eq 2.6 fused in scalar code.

        ``rows`` is cMo as nested lists (``cMo.tolist()``), ``s_star`` the desired
        values (a list), ``bounds`` the image half-extent (x_max, y_max) to test.
        Returns ``(g, b, e2, inside)`` (the image points themselves: :meth:`project_rows`):
        the 21 upper entries ``g`` of ``G = LᵀL`` (row-major, i ≤ j), ``b = Lᵀe``,
        ``e2 = ‖e‖²`` and whether every point is within ``bounds`` — summed per point
        in closed form, without building L: with ``r = x² + y²`` and ι = 1/Z,
        G = Σ [[ι², 0, −xι², −xyι, ι(1 + x²), −yι], [·, ι², −yι², −ι(1 + y²), xyι, xι],
        [·, ·, rι², yι(1 + r), −xι(1 + r), 0], [·, ·, ·, x²y² + (1 + y²)², −xy(2 + r), −x],
        [·, ·, ·, ·, (1 + x²)² + x²y², −y], [·, ·, ·, ·, ·, r]].  None when a point is
        on or behind the image plane (depth ≤ MIN_DEPTH: :meth:`evaluate` says why).
        ``(LᵀL)⁻¹Lᵀe`` then costs one 6×6 Cholesky solve
        (:func:`servo.linalg.cholesky_solve6`).
        """
        (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2) = rows[0], rows[1], rows[2]
        xm, ym = bounds
        nxm, nym = -xm, -ym
        A = B = C = D = E = F = Gy = H = I = J = K = 0.0
        M33 = M34 = M35 = M44 = M45 = M55 = 0.0
        b0 = b1 = b2 = b3 = b4 = b5 = e2 = 0.0
        inside = True
        it = iter(s_star)
        for (X, Y, Zo), xd, yd in zip(self._xyz, it, it, strict=True):
            Z = r20 * X + r21 * Y + r22 * Zo + t2
            if Z <= MIN_DEPTH:
                return None
            iz = 1.0 / Z
            x = (r00 * X + r01 * Y + r02 * Zo + t0) * iz
            y = (r10 * X + r11 * Y + r12 * Zo + t1) * iz
            if x > xm or x < nxm or y > ym or y < nym:
                inside = False
            ex = x - xd
            ey = y - yd
            e2 += ex * ex + ey * ey
            xx = x * x
            yy = y * y
            xy = x * y
            r = xx + yy
            iz2 = iz * iz
            xiz = x * iz
            yiz = y * iz
            ox = 1.0 + xx
            oy = 1.0 + yy
            opr = 1.0 + r
            q = xy * xy
            A += iz2
            B += xiz * iz
            C += yiz * iz
            D += r * iz2
            E += xy * iz
            F += ox * iz
            Gy += yiz
            H += oy * iz
            I += xiz
            J += yiz * opr
            K += xiz * opr
            M33 += q + oy * oy
            M34 -= xy * (2.0 + r)
            M35 -= x
            M44 += ox * ox + q
            M45 -= y
            M55 += r
            b0 -= iz * ex
            b1 -= iz * ey
            b2 += xiz * ex + yiz * ey
            b3 += xy * ex + oy * ey
            b4 -= ox * ex + xy * ey
            b5 += y * ex - x * ey
        g = (
            A, 0.0, -B, -E, F, -Gy,
            A, -C, -H, E, I,
            D, J, -K, 0.0,
            M33, M34, M35,
            M44, M45,
            M55,
        )  # fmt: skip
        return g, (b0, b1, b2, b3, b4, b5), e2, inside

    def least_squares(self, rows, s_star, bounds=(math.inf, math.inf)):
        """``x = (LᵀL)⁻¹ Lᵀ e`` for the image points at the pose ``rows`` (cMo as nested
        lists), fused in scalar code: the projection, e = s − s*, the sums of
        :meth:`normal_equations` (eq 2.6's ``G = LᵀL``, ``b = Lᵀe``, same formulas, same
        floats) and the Cholesky solve of :func:`servo.linalg.cholesky_solve6` written
        for this G, whose structure it uses: ``g01 = g25 = 0`` and ``g00 = g11``, so the
        first two pivots are equal and a dozen products vanish (the same result bit for
        bit, checked by the tests; the camera law's per-step cost, thesis §2.2.3).

        Returns ``(x0, …, x5, min r_ii, max r_ii, e2, inside)`` — the pivots for the rank
        test of :func:`servo.linalg.pinv_small`, ``e2 = ‖e‖²``, whether every point is
        within ``bounds`` — or None when a point is on or behind the image plane or G is
        not numerically positive definite."""
        (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2) = rows[0], rows[1], rows[2]
        xm, ym = bounds
        nxm, nym = -xm, -ym
        A = B = C = D = E = F = Gy = H = I = J = K = 0.0
        M33 = M34 = M35 = M44 = M45 = M55 = 0.0
        b0 = b1 = b2 = b3 = b4 = b5 = e2 = 0.0
        inside = True
        it = iter(s_star)
        for (X, Y, Zo), xd, yd in zip(self._xyz, it, it, strict=True):
            Z = r20 * X + r21 * Y + r22 * Zo + t2
            if Z <= MIN_DEPTH:
                return None
            iz = 1.0 / Z
            x = (r00 * X + r01 * Y + r02 * Zo + t0) * iz
            y = (r10 * X + r11 * Y + r12 * Zo + t1) * iz
            if inside and (x > xm or x < nxm or y > ym or y < nym):
                inside = False
            ex = x - xd
            ey = y - yd
            e2 += ex * ex + ey * ey
            xx = x * x
            yy = y * y
            xy = x * y
            r = xx + yy
            iz2 = iz * iz
            xiz = x * iz
            yiz = y * iz
            ox = 1.0 + xx
            oy = 1.0 + yy
            opr = 1.0 + r
            q = xy * xy
            A += iz2
            B += xiz * iz
            C += yiz * iz
            D += r * iz2
            E += xy * iz
            F += ox * iz
            Gy += yiz
            H += oy * iz
            I += xiz
            J += yiz * opr
            K += xiz * opr
            M33 += q + oy * oy
            M34 -= xy * (2.0 + r)
            M35 -= x
            M44 += ox * ox + q
            M45 -= y
            M55 += r
            b0 -= iz * ex
            b1 -= iz * ey
            b2 += xiz * ex + yiz * ey
            b3 += xy * ex + oy * ey
            b4 -= ox * ex + xy * ey
            b5 += y * ex - x * ey
        # Cholesky G = R Rᵀ (cholesky_solve6) of G = [[A, 0, −B, −E, F, −Gy], [·, A, −C, −H,
        # E, I], [·, ·, D, J, −K, 0], [·, ·, ·, M33, M34, M35], [·, ·, ·, ·, M44, M45],
        # [·, ·, ·, ·, ·, M55]]: l10 = 0, so l11 = l00 and the l10 terms drop.  The factors
        # that cholesky_solve6 gets negative are kept as their opposites m_ij = −l_ij
        # (``l20 = −B·i0`` → ``m20 = B·i0``) and each use flips its operator:
        # (−a)·b = −(a·b), (−a)·(−b) = a·b and c − (−p) = c + p hold exactly in IEEE 754
        # (signed zeros included), so the floats are cholesky_solve6's bit for bit with
        # two negations instead of nine; l41 and −l30 are the same product E·i0, taken once.
        if not A > 0.0:
            return None
        l00 = _sqrt(A)
        i0 = 1.0 / l00
        m20 = B * i0
        m30 = l41 = E * i0
        l40 = F * i0
        m50 = Gy * i0
        m21 = C * i0
        m31 = H * i0
        l51 = I * i0
        d = D - m20 * m20 - m21 * m21
        if not d > 0.0:
            return None
        l22 = _sqrt(d)
        i2 = 1.0 / l22
        l32 = (J - m30 * m20 - m31 * m21) * i2
        l42 = (-K + l40 * m20 + l41 * m21) * i2
        l52 = (-(m50 * m20) + l51 * m21) * i2
        d = M33 - m30 * m30 - m31 * m31 - l32 * l32
        if not d > 0.0:
            return None
        l33 = _sqrt(d)
        i3 = 1.0 / l33
        l43 = (M34 + l40 * m30 + l41 * m31 - l42 * l32) * i3
        l53 = (M35 - m50 * m30 + l51 * m31 - l52 * l32) * i3
        d = M44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
        if not d > 0.0:
            return None
        l44 = _sqrt(d)
        i4 = 1.0 / l44
        l54 = (M45 + m50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) * i4
        d = M55 - m50 * m50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54
        if not d > 0.0:
            return None
        l55 = _sqrt(d)
        i5 = 1.0 / l55
        z0 = b0 * i0
        z1 = b1 * i0
        z2 = (b2 + m20 * z0 + m21 * z1) * i2
        z3 = (b3 + m30 * z0 + m31 * z1 - l32 * z2) * i3
        z4 = (b4 - l40 * z0 - l41 * z1 - l42 * z2 - l43 * z3) * i4
        z5 = (b5 + m50 * z0 - l51 * z1 - l52 * z2 - l53 * z3 - l54 * z4) * i5
        x5 = z5 * i5
        x4 = (z4 - l54 * x5) * i4
        x3 = (z3 - l43 * x4 - l53 * x5) * i3
        x2 = (z2 - l32 * x3 - l42 * x4 - l52 * x5) * i2
        x1 = (z1 + m21 * x2 + m31 * x3 - l41 * x4 - l51 * x5) * i0
        x0 = (z0 + m20 * x2 + m30 * x3 - l40 * x4 + m50 * x5) * i0
        # min and max of the pivots (the first one met on ties, as min()/max())
        lo = hi = l00
        if l22 < lo:
            lo = l22
        elif l22 > hi:
            hi = l22
        if l33 < lo:
            lo = l33
        elif l33 > hi:
            hi = l33
        if l44 < lo:
            lo = l44
        elif l44 > hi:
            hi = l44
        if l55 < lo:
            lo = l55
        elif l55 > hi:
            hi = l55
        return x0, x1, x2, x3, x4, x5, lo, hi, e2, inside

    def normal_equations_mean(self, rows, s_star, L_star_rows, bounds=(math.inf, math.inf),
                              values: list | None = None, point_rows: bool = False):
        """:meth:`normal_equations` for the mean interaction matrix ``W = ½(L + L*)``
        (ViSP's ``vpServo::MEAN``): ``L_star_rows`` is L* as nested lists (2 rows per
        point).  The rows of L are eq 2.6 at the current pose, W's rows ``½(l + l*)`` as
        the general path forms them; ``G = WᵀW`` (21 upper entries, row-major),
        ``b = Wᵀe``, ``e2 = ‖e‖²`` and ``inside`` summed row by row (W has no closed-form
        Gram matrix: L* is any matrix).  None when a point is on or behind the image
        plane.

        ``values``: a list the image points ``(x1, y1, …)`` are appended to (the floats of
        :meth:`project_rows`).  ``point_rows``: L* is finite and has the zeros of eq
        2.6's point rows (``l*_x[1] = l*_y[0] = 0``, :func:`point_rows_of`); W's x row
        then has ``u1 = ½·0`` and its y row ``u0 = ½·0``, and the sums leave out their
        products -- each a signed zero (the other factor is finite wherever the sums are
        read: a non-finite x or y makes ``e2`` non-finite and the law falls back), added
        to a sum that starts at +0.0 and so is never −0.0: the same floats, a quarter of
        the products fewer."""
        (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2) = rows[0], rows[1], rows[2]
        xm, ym = bounds
        nxm, nym = -xm, -ym
        g00 = g01 = g02 = g03 = g04 = g05 = g11 = g12 = g13 = g14 = g15 = 0.0
        g22 = g23 = g24 = g25 = g33 = g34 = g35 = g44 = g45 = g55 = 0.0
        b0 = b1 = b2 = b3 = b4 = b5 = e2 = 0.0
        inside = True
        it = iter(s_star)
        ls = iter(L_star_rows)
        for (X, Y, Zo), xd, yd, (a0, a1, a2, a3, a4, a5), (c0, c1, c2, c3, c4, c5) in zip(
            self._xyz, it, it, ls, ls, strict=True
        ):
            Z = r20 * X + r21 * Y + r22 * Zo + t2
            if Z <= MIN_DEPTH:
                return None
            iz = 1.0 / Z
            x = (r00 * X + r01 * Y + r02 * Zo + t0) * iz
            y = (r10 * X + r11 * Y + r12 * Zo + t1) * iz
            if inside and (x > xm or x < nxm or y > ym or y < nym):
                inside = False
            ex = x - xd
            ey = y - yd
            e2 += ex * ex + ey * ey
            xy = x * y
            # the two rows of W = ½(L + L*), L's rows by eq 2.6, one after the other
            # (written out: no tuple of the row built and unpacked per row)
            if values is not None:
                values += (x, y)
            if point_rows:
                # L*'s point rows: u1 of the x row and u0 of the y row are zeros, so their
                # products (zeros, added to sums that are never -0.0) are left out
                u0, u2 = 0.5 * (a0 - iz), 0.5 * (a2 + x * iz)
                u3, u4, u5 = 0.5 * (a3 + xy), 0.5 * (a4 - (1.0 + x * x)), 0.5 * (a5 + y)
                g00 += u0 * u0
                g02 += u0 * u2
                g03 += u0 * u3
                g04 += u0 * u4
                g05 += u0 * u5
                g22 += u2 * u2
                g23 += u2 * u3
                g24 += u2 * u4
                g25 += u2 * u5
                g33 += u3 * u3
                g34 += u3 * u4
                g35 += u3 * u5
                g44 += u4 * u4
                g45 += u4 * u5
                g55 += u5 * u5
                b0 += u0 * ex
                b2 += u2 * ex
                b3 += u3 * ex
                b4 += u4 * ex
                b5 += u5 * ex
                u1, u2 = 0.5 * (c1 - iz), 0.5 * (c2 + y * iz)
                u3, u4, u5 = 0.5 * (c3 + (1.0 + y * y)), 0.5 * (c4 - xy), 0.5 * (c5 - x)
                g11 += u1 * u1
                g12 += u1 * u2
                g13 += u1 * u3
                g14 += u1 * u4
                g15 += u1 * u5
                g22 += u2 * u2
                g23 += u2 * u3
                g24 += u2 * u4
                g25 += u2 * u5
                g33 += u3 * u3
                g34 += u3 * u4
                g35 += u3 * u5
                g44 += u4 * u4
                g45 += u4 * u5
                g55 += u5 * u5
                b1 += u1 * ey
                b2 += u2 * ey
                b3 += u3 * ey
                b4 += u4 * ey
                b5 += u5 * ey
                continue
            u0, u1, u2 = 0.5 * (a0 - iz), 0.5 * a1, 0.5 * (a2 + x * iz)
            u3, u4, u5 = 0.5 * (a3 + xy), 0.5 * (a4 - (1.0 + x * x)), 0.5 * (a5 + y)
            g00 += u0 * u0
            g01 += u0 * u1
            g02 += u0 * u2
            g03 += u0 * u3
            g04 += u0 * u4
            g05 += u0 * u5
            g11 += u1 * u1
            g12 += u1 * u2
            g13 += u1 * u3
            g14 += u1 * u4
            g15 += u1 * u5
            g22 += u2 * u2
            g23 += u2 * u3
            g24 += u2 * u4
            g25 += u2 * u5
            g33 += u3 * u3
            g34 += u3 * u4
            g35 += u3 * u5
            g44 += u4 * u4
            g45 += u4 * u5
            g55 += u5 * u5
            b0 += u0 * ex
            b1 += u1 * ex
            b2 += u2 * ex
            b3 += u3 * ex
            b4 += u4 * ex
            b5 += u5 * ex
            u0, u1, u2 = 0.5 * c0, 0.5 * (c1 - iz), 0.5 * (c2 + y * iz)
            u3, u4, u5 = 0.5 * (c3 + (1.0 + y * y)), 0.5 * (c4 - xy), 0.5 * (c5 - x)
            g00 += u0 * u0
            g01 += u0 * u1
            g02 += u0 * u2
            g03 += u0 * u3
            g04 += u0 * u4
            g05 += u0 * u5
            g11 += u1 * u1
            g12 += u1 * u2
            g13 += u1 * u3
            g14 += u1 * u4
            g15 += u1 * u5
            g22 += u2 * u2
            g23 += u2 * u3
            g24 += u2 * u4
            g25 += u2 * u5
            g33 += u3 * u3
            g34 += u3 * u4
            g35 += u3 * u5
            g44 += u4 * u4
            g45 += u4 * u5
            g55 += u5 * u5
            b0 += u0 * ey
            b1 += u1 * ey
            b2 += u2 * ey
            b3 += u3 * ey
            b4 += u4 * ey
            b5 += u5 * ey
        g = (
            g00, g01, g02, g03, g04, g05, g11, g12, g13, g14, g15,
            g22, g23, g24, g25, g33, g34, g35, g44, g45, g55,
        )  # fmt: skip
        return g, (b0, b1, b2, b3, b4, b5), e2, inside

    @staticmethod
    def point_rows_of(L_star_rows) -> bool:
        """Is L* (nested lists, 2 rows per point) finite with eq 2.6's zeros of a
        point's rows (``l*_x[1] == 0``, ``l*_y[0] == 0``)?  (:meth:`normal_equations_mean`'s
        ``point_rows``.)"""
        return all(math.isfinite(v) for row in L_star_rows for v in row) and all(
            L_star_rows[k][1] == 0.0 and L_star_rows[k + 1][0] == 0.0
            for k in range(0, len(L_star_rows) - 1, 2)) and len(L_star_rows) % 2 == 0

    def project_rows(self, rows) -> list[float]:
        """The image points ``(x1, y1, …)`` at the pose ``rows`` (cMo as nested lists),
        computed as :meth:`normal_equations` computes them (same floats)."""
        (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2) = rows[0], rows[1], rows[2]
        s: list[float] = []
        for X, Y, Zo in self._xyz:
            iz = 1.0 / (r20 * X + r21 * Y + r22 * Zo + t2)
            x = (r00 * X + r01 * Y + r02 * Zo + t0) * iz
            s += (x, (r10 * X + r11 * Y + r12 * Zo + t1) * iz)
        return s

    def error_norm(self, cMo, s_star: np.ndarray) -> float:
        """``‖e‖`` of ``e = self.value(cMo) − s*`` as ``float(np.sqrt(e @ e))`` computes
        it: the points' rotation numpy's product (as :meth:`value`'s), then in floats
        the translation, :func:`_safe_depth`'s rule (``max(Z, MIN_DEPTH)`` for Z ≥ 0,
        ``min(Z, −MIN_DEPTH)`` below, NaN kept), the divisions, the differences and
        the sum of squares in order (numpy's dot of 8 or fewer terms: checked equal) --
        the same bits without the ~12 numpy calls (a camera aiming before its servo
        reports its error every step)."""
        M = _as_pose(cMo)
        t0, t1, t2 = M[:3, 3].tolist()
        acc = 0.0
        it = iter(s_star.tolist())
        for (X, Y, Z), xd, yd in zip((self.points @ M[:3, :3].T).tolist(), it, it,
                                     strict=True):
            X, Y, Z = X + t0, Y + t1, Z + t2
            if Z >= 0.0:
                Z = Z if Z > MIN_DEPTH else MIN_DEPTH
            elif Z >= -MIN_DEPTH:
                Z = -MIN_DEPTH
            ex = X / Z - xd
            ey = Y / Z - yd
            acc += ex * ex
            acc += ey * ey
        return math.sqrt(acc)

    def in_front(self, cMo) -> bool:
        return bool(np.all(self.camera_points(cMo)[:, 2] > MIN_DEPTH))

    def depth(self, cMo) -> float:
        return float(np.mean(self.camera_points(cMo)[:, 2]))

    def degeneracy(self, cMo) -> str | None:
        return self.evaluate(cMo)[2]

    def image_points(self, cMo) -> np.ndarray:
        return self.value(cMo).reshape(-1, 2)

    def rank_hint(self) -> int:
        """2 per point, capped at 6 (coincident 3D points included: asking them to appear
        apart is then a rank loss that blocks the task)."""
        return min(2 * self.points.shape[0], 6)


class Point(Points):
    """One image point (x, y) = (X/Z, Y/Z) of a 3D point, interaction thesis eq 2.6."""

    @classmethod
    def examples(cls):
        return {"point": cls([0.1, 0.2, 0.3])}

    def __init__(self, xyz):
        super().__init__(_vec3(xyz, "Point")[None, :])


# --------------------------------------------------------------------------- line
class Line(Feature):
    """Image line (ρ, θ) of the 3D line through ``point`` along ``direction`` (Annex B).

    The line and the optical centre span the plane of normal ``n = P × u`` (camera
    frame); the image line is ``n1 x + n2 y + n3 = 0``, hence ``θ = atan2(n2, n1)``
    and ``ρ = −n3 / ‖(n1, n2)‖`` (ViSP: ``x cos θ + y sin θ − ρ = 0``).  Under the
    camera twist, ``Ṗ = −v − ω × P`` and ``u̇ = −ω × u`` give ``ṅ = [u]× v + [n]× ω``;
    L is the chain rule of (ρ, θ)(n) with that (equivalent to Espiau et al. 1992's
    λρ, λθ form).
    """

    size = 2
    angular = (1,)

    @classmethod
    def examples(cls):
        return {"line": cls([0.1, -0.2, 0.1], [1.0, 0.3, 0.2])}

    def __init__(self, point, direction):
        self.point = _vec3(point, "Line point")
        d = _vec3(direction, "Line direction")
        nd = np.linalg.norm(d)
        if nd < _TINY:
            raise ValueError("Line direction must be non-zero")
        self.direction = d / nd

    def _plane(self, cMo):
        M = _as_pose(cMo)
        P = M[:3, :3] @ self.point + M[:3, 3]
        u = M[:3, :3] @ self.direction
        return P, u, cross3(P, u)

    def value(self, cMo) -> np.ndarray:
        _, _, n = self._plane(cMo)
        r = max(np.hypot(n[0], n[1]), _TINY)
        return np.array([-n[2] / r, np.arctan2(n[1], n[0])])

    def interaction(self, cMo) -> np.ndarray:
        _, u, n = self._plane(cMo)
        return self._interaction_of(u, n)

    def evaluate(self, cMo):
        """Value, interaction and degeneracy from one plane (the camera servo asks for
        all three every step): the same floats as :meth:`value`, :meth:`interaction`
        and :meth:`degeneracy` each computing it."""
        P, u, n = self._plane(cMo)
        r = max(np.hypot(n[0], n[1]), _TINY)
        s = np.array([-n[2] / r, np.arctan2(n[1], n[0])])
        return s, self._interaction_of(u, n), self._degeneracy_of(P, u, n), \
            self.image_points(cMo)

    @staticmethod
    def _interaction_of(u, n) -> np.ndarray:
        r2 = n[0] * n[0] + n[1] * n[1]
        if r2 < _TINY**2:
            return np.zeros((2, 6))
        r = np.sqrt(r2)
        J = np.array(
            [
                [n[2] * n[0] / (r2 * r), n[2] * n[1] / (r2 * r), -1.0 / r],
                [-n[1] / r2, n[0] / r2, 0.0],
            ]
        )
        return np.hstack([J @ skew(u), J @ skew(n)])

    def depth(self, cMo) -> float:
        """Distance (m) from the optical centre to the 3D line."""
        return float(np.linalg.norm(self._plane(cMo)[2]))

    def in_front(self, cMo) -> bool:
        P, u, _ = self._plane(cMo)
        return bool(P[2] > MIN_DEPTH or abs(u[2]) > 1e-9)

    def degeneracy(self, cMo) -> str | None:
        return self._degeneracy_of(*self._plane(cMo))

    @staticmethod
    def _degeneracy_of(P, u, n) -> str | None:
        if not bool(P[2] > MIN_DEPTH or abs(u[2]) > 1e-9):  # (in_front)
            return "line behind the image plane"
        if np.linalg.norm(n) < 1e-9:
            return "line through the optical centre (projects to a point)"
        if np.hypot(n[0], n[1]) < 1e-9 * max(1.0, abs(n[2])):
            return "line parallel to the image plane at the optical centre (at infinity)"
        return None

    def image_lines(self, cMo) -> np.ndarray:
        return self.value(cMo)[None, :]

    def rank_hint(self) -> int:
        return 2


# --------------------------------------------------------------------------- ellipses
def _ellipse_from_conic(M: np.ndarray):
    """Ellipse (xc, yc, n20, n11, n02) of the image conic ``pᵀ M p = 0``, p = (x, y, 1).

    Centre ``c = −M2⁻¹ m``; with ``γ = cᵀ M2 c − m33`` the ellipse is
    ``(x − c)ᵀ (M2/γ) (x − c) = 1`` and its normalised moments are
    ``N = [[n20, n11], [n11, n02]] = (M2/γ)⁻¹ / 4 = γ M2⁻¹ / 4``.
    Returns (s, M2inv, c, γ, ok).
    """
    M2 = M[:2, :2]
    det = M2[0, 0] * M2[1, 1] - M2[0, 1] * M2[1, 0]
    scale = max(abs(M2[0, 0]), abs(M2[1, 1]), _TINY) ** 2
    if abs(det) < 1e-14 * scale:
        return np.zeros(5), np.zeros((2, 2)), np.zeros(2), 0.0, False
    M2inv = np.array([[M2[1, 1], -M2[0, 1]], [-M2[1, 0], M2[0, 0]]]) / det
    c = -M2inv @ M[:2, 2]
    gamma = -M[:2, 2] @ c - M[2, 2]
    N = gamma * M2inv / 4.0
    tol = 1e-12 * (1.0 + c @ c)  # a zero-radius circle gives N = 0 up to rounding
    ok = det > 0 and N[0, 0] >= -tol and N[1, 1] >= -tol
    s = np.array([c[0], c[1], N[0, 0], N[0, 1], N[1, 1]])
    return s, M2inv, c, gamma, ok


def _ellipse_jacobian(M, dM, M2inv, c, gamma):
    """Rows of L for the ellipse from ``dM`` (6, 3, 3), the conic's derivative per twist
    component: ``dc = −M2⁻¹(dM2 c + dm)``, ``dγ = −dmᵀ c − mᵀ dc − dm33``,
    ``dN = (dγ M2⁻¹ − γ M2⁻¹ dM2 M2⁻¹) / 4``."""
    dM2 = dM[:, :2, :2]
    dm = dM[:, :2, 2]
    dc = -(dM2 @ c + dm) @ M2inv.T  # (6, 2)
    dgamma = -dm @ c - dc @ M[:2, 2] - dM[:, 2, 2]
    dN = (dgamma[:, None, None] * M2inv - gamma * (M2inv @ dM2 @ M2inv)) / 4.0
    L = np.empty((5, 6))
    L[0] = dc[:, 0]
    L[1] = dc[:, 1]
    L[2] = dN[:, 0, 0]
    L[3] = dN[:, 0, 1]
    L[4] = dN[:, 1, 1]
    return L


class Sphere(Feature):
    """Ellipse (xc, yc, n20, n11, n02) of a sphere's image (Annex B, ViSP ``vpSphere``).

    With the centre (X, Y, Z) in the camera frame, radius R and d = Z² − R², the
    limb projects to ``xc = XZ/d, yc = YZ/d`` and ``N = R²/(4d) (I + c cᵀ/d)``,
    c = (X, Y): ``n20 = R²(d + X²)/(4d²)``, ``n11 = R²XY/(4d²)``, ``n02 = R²(d + Y²)/(4d²)``.
    L = (∂s/∂C) [−I, [C]×] since ``Ċ = −v − ω × C``.  Rank 3 (centre and size).
    """

    size = 5

    @classmethod
    def examples(cls):
        return {"sphere": cls([0.1, 0.1, 0.2], 0.3)}

    def __init__(self, center, radius):
        self.center = _vec3(center, "Sphere center")
        r = float(radius)
        if not np.isfinite(r) or r < 0:
            raise ValueError(f"Sphere radius must be a finite number >= 0, got {radius!r}")
        self.radius = r

    def camera_center(self, cMo) -> np.ndarray:
        M = _as_pose(cMo)
        return M[:3, :3] @ self.center + M[:3, 3]

    def _d(self, C):
        d = C[2] * C[2] - self.radius**2
        return max(d, MIN_DEPTH**2)

    def value(self, cMo) -> np.ndarray:
        X, Y, Z = self.camera_center(cMo)
        d = self._d((X, Y, Z))
        R2 = self.radius**2
        k = R2 / (4.0 * d * d)
        return np.array([X * Z / d, Y * Z / d, k * (d + X * X), k * X * Y, k * (d + Y * Y)])

    def interaction(self, cMo) -> np.ndarray:
        C = self.camera_center(cMo)
        X, Y, Z = C
        d = self._d(C)
        R2 = self.radius**2
        d2, d3 = d * d, d * d * d
        J = np.array(
            [
                [Z / d, 0.0, -X * (Z * Z + R2) / d2],
                [0.0, Z / d, -Y * (Z * Z + R2) / d2],
                [R2 * X / (2 * d2), 0.0, -R2 * Z / (2 * d2) - R2 * X * X * Z / d3],
                [R2 * Y / (4 * d2), R2 * X / (4 * d2), -R2 * X * Y * Z / d3],
                [0.0, R2 * Y / (2 * d2), -R2 * Z / (2 * d2) - R2 * Y * Y * Z / d3],
            ]
        )
        return np.hstack([-J, J @ skew(C)])

    def depth(self, cMo) -> float:
        return float(self.camera_center(cMo)[2])

    def in_front(self, cMo) -> bool:
        return bool(self.camera_center(cMo)[2] - self.radius > MIN_DEPTH)

    def degeneracy(self, cMo) -> str | None:
        C = self.camera_center(cMo)
        if C[2] <= MIN_DEPTH:
            return "sphere behind the image plane"
        if C[2] - self.radius <= MIN_DEPTH:
            return "sphere crosses the image plane (camera inside or touching it)"
        return None

    def image_points(self, cMo) -> np.ndarray:
        return self.value(cMo)[None, :2]

    def rank_hint(self) -> int:
        """Centre and size: 3 (a zero-radius sphere is a point: 2)."""
        return 3 if self.radius > 0 else 2


class Circle(Feature):
    """Ellipse (xc, yc, n20, n11, n02) of a 3D circle (centre, unit normal, radius), Annex B.

    A ray p = (x, y, 1) meets the circle's plane ``n·P = δ`` (δ = n·C) at
    ``P = δ p / (n·p)``; it lies on the circle iff ``‖δ p − (n·p) C‖² = R² (n·p)²``,
    i.e. the image conic ``M = δ² I − δ (n Cᵀ + C nᵀ) + (‖C‖² − R²) n nᵀ``.  Under the
    camera twist ``Ċ = −v − ω × C``, ``ṅ = −ω × n``, ``δ̇ = −n·v``; L follows from the
    conic's derivative (see ``_ellipse_from_conic``).
    """

    size = 5

    @classmethod
    def examples(cls):
        return {"circle": cls([0.1, 0.0, 0.2], [0.2, 0.3, 1.0], 0.25)}

    def __init__(self, center, normal, radius):
        self.center = _vec3(center, "Circle center")
        nrm = _vec3(normal, "Circle normal")
        if np.linalg.norm(nrm) < _TINY:
            raise ValueError("Circle normal must be non-zero")
        self.normal = nrm / np.linalg.norm(nrm)
        r = float(radius)
        if not np.isfinite(r) or r < 0:
            raise ValueError(f"Circle radius must be a finite number >= 0, got {radius!r}")
        self.radius = r

    def _geometry(self, cMo):
        M = _as_pose(cMo)
        C = M[:3, :3] @ self.center + M[:3, 3]
        n = M[:3, :3] @ self.normal
        return C, n

    def _conic(self, C, n):
        delta = n @ C
        k = C @ C - self.radius**2
        return delta, k, delta * delta * np.eye(3) - delta * (
            np.outer(n, C) + np.outer(C, n)
        ) + k * np.outer(n, n)

    def value(self, cMo) -> np.ndarray:
        C, n = self._geometry(cMo)
        _, _, M = self._conic(C, n)
        s, _, _, _, ok = _ellipse_from_conic(M)
        if not ok:
            Z = _safe_depth(C[2])
            return np.array([C[0] / Z, C[1] / Z, 0.0, 0.0, 0.0])
        return s

    def interaction(self, cMo) -> np.ndarray:
        C, n = self._geometry(cMo)
        delta, k, M = self._conic(C, n)
        _, M2inv, c, gamma, ok = _ellipse_from_conic(M)
        if not ok:
            return np.zeros((5, 6))
        I3 = np.eye(3)
        dC = np.hstack([-I3, skew(C)]).T  # (6, 3): Ċ per twist component
        dn = np.hstack([np.zeros((3, 3)), skew(n)]).T  # ṅ = n × ω
        ddelta = np.concatenate([-n, np.zeros(3)])
        dk = 2.0 * dC @ C
        nC = np.outer(n, C) + np.outer(C, n)
        sym = lambda a, b: a[:, :, None] * b[:, None, :] + b[:, :, None] * a[:, None, :]  # noqa: E731
        dM = (
            (2 * delta * ddelta)[:, None, None] * I3
            - ddelta[:, None, None] * nC
            - delta * (sym(dn, np.broadcast_to(C, (6, 3))) + sym(np.broadcast_to(n, (6, 3)), dC))
            + dk[:, None, None] * np.outer(n, n)
            + k * sym(dn, np.broadcast_to(n, (6, 3)))
        )
        return _ellipse_jacobian(M, dM, M2inv, c, gamma)

    def depth(self, cMo) -> float:
        return float(self._geometry(cMo)[0][2])

    def in_front(self, cMo) -> bool:
        C, n = self._geometry(cMo)
        zmin = C[2] - self.radius * np.sqrt(max(0.0, 1.0 - n[2] * n[2]))
        return bool(zmin > MIN_DEPTH)

    def degeneracy(self, cMo) -> str | None:
        C, n = self._geometry(cMo)
        if not self.in_front(cMo):
            return "circle behind or across the image plane"
        if abs(n @ C) < 1e-9:
            return "circle seen edge-on (its plane contains the optical centre)"
        if not _ellipse_from_conic(self._conic(C, n)[2])[4]:
            return "circle does not project to an ellipse"
        return None

    def image_points(self, cMo) -> np.ndarray:
        return self.value(cMo)[None, :2]

    def rank_hint(self) -> int:
        return 5 if self.radius > 0 else 2


# --------------------------------------------------------------------------- segment
class Segment(Feature):
    """Segment (xc, yc, l, α) of two 3D points (ViSP ``vpFeatureSegment``, not normalised).

    From the image points (x1, y1), (x2, y2): ``xc = (x1 + x2)/2``, ``yc = (y1 + y2)/2``,
    ``l = ‖p2 − p1‖``, ``α = atan2(y1 − y2, x1 − x2)`` (ViSP's orientation); L by the
    chain rule through the two points' matrices (eq 2.6; α's row is the same for the
    two orientations, which differ by the constant π).  Coincident image points leave
    α undefined: its row is zero and ``degeneracy`` reports it.
    """

    size = 4
    angular = (3,)

    @classmethod
    def examples(cls):
        return {"segment": cls([0.1, 0.1, 0.0], [-0.2, 0.3, 0.1])}

    def __init__(self, p1, p2):
        self.points = Points(np.vstack([_vec3(p1, "Segment p1"), _vec3(p2, "Segment p2")]))

    def value(self, cMo) -> np.ndarray:
        x1, y1, x2, y2 = self.points.value(cMo)
        dx, dy = x2 - x1, y2 - y1
        return np.array([(x1 + x2) / 2, (y1 + y2) / 2, np.hypot(dx, dy), np.arctan2(-dy, -dx)])

    def interaction(self, cMo) -> np.ndarray:
        p, Lp = self.points.value_and_interaction(cMo)
        x1, y1, x2, y2 = p
        dx, dy = x2 - x1, y2 - y1
        l2 = dx * dx + dy * dy
        L = np.zeros((4, 6))
        L[0] = (Lp[0] + Lp[2]) / 2
        L[1] = (Lp[1] + Lp[3]) / 2
        if l2 > 1e-24:
            Ldx, Ldy = Lp[2] - Lp[0], Lp[3] - Lp[1]
            L[2] = (dx * Ldx + dy * Ldy) / np.sqrt(l2)
            L[3] = (dx * Ldy - dy * Ldx) / l2
        return L

    def depth(self, cMo) -> float:
        return self.points.depth(cMo)

    def in_front(self, cMo) -> bool:
        return self.points.in_front(cMo)

    def degeneracy(self, cMo) -> str | None:
        r = self.points.degeneracy(cMo)
        if r:
            return r
        if self.value(cMo)[2] < 1e-12:
            return "segment ends coincide in the image (orientation undefined)"
        return None

    def image_points(self, cMo) -> np.ndarray:
        return self.points.image_points(cMo)


# --------------------------------------------------------------------------- cylinder
class Cylinder(Feature):
    """The two limbs (ρ1, θ1, ρ2, θ2) of a cylinder's image (Annex B, ViSP ``vpCylinder``).

    Axis through ``point`` along ``direction``, radius R.  In the camera frame let
    ``P0`` be the axis point closest to the optical centre (d = ‖P0‖ > R), ``e1 = P0/d``,
    ``e2 = u × e1``.  The two planes through the optical centre tangent to the cylinder
    have unit normals ``n± = (R/d) e1 ± √(1 − R²/d²) e2`` (n ⊥ u, distance R to the
    axis) and touch it along the generators ``G± = P0 − R n±`` (direction u).  Each
    limb is the image line of its generator, (ρ, θ) as :class:`Line`.  L: each limb's
    rows are those of the line through the *fixed* generator — exact to first order,
    since the tangent plane through the optical centre is stationary with respect to
    the sliding of the contact generator (envelope), checked by finite differences.
    """

    size = 4
    angular = (1, 3)

    @classmethod
    def examples(cls):
        return {
            "cylinder": cls([0.1, 0.0, 0.1], [0.1, 1.0, 0.05], 0.12),
            "cylinder_tilted": cls([-0.1, 0.1, 0.3], [1.0, 0.2, 0.3], 0.2),
        }

    def __init__(self, point, direction, radius):
        self.point = _vec3(point, "Cylinder point")
        d = _vec3(direction, "Cylinder direction")
        nd = np.linalg.norm(d)
        if nd < _TINY:
            raise ValueError("Cylinder direction must be non-zero")
        self.direction = d / nd
        r = float(radius)
        if not np.isfinite(r) or r <= 0:
            raise ValueError(f"Cylinder radius must be a finite number > 0, got {radius!r}")
        self.radius = r

    def axis(self) -> Line:
        """The axis as a :class:`Line` feature (its image is the limbs' bisector plane)."""
        return Line(self.point, self.direction)

    def _limbs(self, cMo):
        """The two limbs as Line features in the camera frame, and whether they exist."""
        M = _as_pose(cMo)
        u = M[:3, :3] @ self.direction
        P = M[:3, :3] @ self.point + M[:3, 3]
        P0 = P - (P @ u) * u
        d = float(np.linalg.norm(P0))
        if d <= self.radius * (1.0 + 1e-9):
            return None
        e1 = P0 / d
        e2 = np.cross(u, e1)
        c = self.radius / d
        s = np.sqrt(max(0.0, 1.0 - c * c))
        return [Line(P0 - self.radius * (c * e1 + k * s * e2), u) for k in (1.0, -1.0)]

    def value(self, cMo) -> np.ndarray:
        limbs = self._limbs(cMo)
        if limbs is None:
            return np.zeros(4)
        eye = np.eye(4)
        return np.concatenate([ln.value(eye) for ln in limbs])

    def interaction(self, cMo) -> np.ndarray:
        limbs = self._limbs(cMo)
        if limbs is None:
            return np.zeros((4, 6))
        eye = np.eye(4)
        return np.vstack([ln.interaction(eye) for ln in limbs])

    def depth(self, cMo) -> float:
        return self.axis().depth(cMo)

    def in_front(self, cMo) -> bool:
        return self.axis().in_front(cMo)

    def degeneracy(self, cMo) -> str | None:
        limbs = self._limbs(cMo)
        if limbs is None:
            return "camera inside the cylinder (no limbs)"
        eye = np.eye(4)
        for ln in limbs:
            r = ln.degeneracy(eye)
            if r:
                return "cylinder limb: " + r
        return None

    def image_lines(self, cMo) -> np.ndarray:
        return self.value(cMo).reshape(2, 2)

    def rank_hint(self) -> int:
        return 4


# --------------------------------------------------------------------------- stack
class Stack(Feature):
    """Features stacked: s = (s_1, …, s_m), L = [L_1; …; L_m] (thesis §2.2)."""

    @classmethod
    def examples(cls):
        return {
            "stack": cls(
                [
                    Points([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]]),
                    Line([0, 0, 0], [0, 1, 0]),
                    Sphere([0, 0, 0.5], 0.1),
                    Segment([0, 0, 0], [0.2, 0, 0]),
                    Cylinder([0.3, 0.0, 0.0], [0.0, 1.0, 0.0], 0.05),
                ]
            )
        }

    def __init__(self, features):
        feats = list(features)
        if not feats or not all(isinstance(f, Feature) for f in feats):
            raise ValueError("Stack needs a non-empty list of Feature objects")
        self.features = feats
        self.size = sum(f.size for f in feats)
        ang, off = [], 0
        for f in feats:
            ang.extend(off + i for i in f.angular)
            off += f.size
        self.angular = tuple(ang)

    def value(self, cMo) -> np.ndarray:
        return np.concatenate([f.value(cMo) for f in self.features])

    def interaction(self, cMo) -> np.ndarray:
        return np.vstack([f.interaction(cMo) for f in self.features])

    def value_and_interaction(self, cMo):
        parts = [f.value_and_interaction(cMo) for f in self.features]
        return np.concatenate([p[0] for p in parts]), np.vstack([p[1] for p in parts])

    def evaluate(self, cMo):
        parts = [f.evaluate(cMo) for f in self.features]
        reason = next((p[2] for p in parts if p[2]), None)
        return (
            np.concatenate([p[0] for p in parts]),
            np.vstack([p[1] for p in parts]),
            reason,
            np.vstack([p[3] for p in parts]),
        )

    def in_front(self, cMo) -> bool:
        return all(f.in_front(cMo) for f in self.features)

    def depth(self, cMo) -> float | None:
        ds = [d for d in (f.depth(cMo) for f in self.features) if d is not None]
        return float(np.mean(ds)) if ds else None

    def degeneracy(self, cMo) -> str | None:
        for f in self.features:
            r = f.degeneracy(cMo)
            if r:
                return r
        return None

    def image_points(self, cMo) -> np.ndarray:
        return np.vstack([f.image_points(cMo) for f in self.features])

    def image_lines(self, cMo) -> np.ndarray:
        parts = [f.image_lines(cMo) for f in self.features]
        parts = [p for p in parts if p.size]
        return np.vstack(parts) if parts else _NO_LINES

    def rank_hint(self) -> int:
        """Sum of the stacked features' hints, capped at 6."""
        return min(sum(f.rank_hint() for f in self.features), 6)
