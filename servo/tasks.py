"""The thesis's "X onto Y" tasks: see object X *on* object Y in the image (seed §2.2.3).

"Le système que nous utilisons permet de définir les tâches de type X vers Y, où X et
Y sont des éléments de {point, ligne, sphère, cylindre, cercle, etc.} ... une
contrainte de type « point vers ligne » stipule que l'on cherche à voir un point 2D
sur une ligne 2D."  Each task is a small class (ViSP ``vpFeature*`` / pink task
style) whose *value is the task error* ``e = f(s_X, s_Y)`` and whose interaction
matrix is the chain rule

    L_e = (∂f/∂s_X) L_X + (∂f/∂s_Y) L_Y

with ``L_X``, ``L_Y`` the features' own matrices (thesis eq 2.6, Annex B).  A task *is*
a :class:`~servo.features.Feature`, so it plugs into :class:`~servo.law.VisualTask`
with the desired value 0 (:meth:`OntoTask.visual_task`), and tasks can be stacked.

Frames: X is evaluated at the camera pose ``cMo`` the servo is given; Y at
``cMo @ pose_y`` where ``pose_y`` (4×4, ``oMy``: Y's frame in X's object frame,
default identity) may be changed every tick — Y may be a moving object.  Its known
motion is compensated like a moving target (thesis eq 2.10–2.11) by passing
``dsdt=task.dsdt_y(cMo, v_y)`` to :meth:`Servo.compute <servo.law.Servo.compute>`.
Y may also be fixed in the image (:class:`ImagePoint`, :class:`ImageLine`: L_Y = 0),
which gives the classical "point onto an image line".

Tasks: :class:`PointOnPoint`, :class:`PointOnLine`, :class:`LineOnLine`,
:class:`SphereOnPoint` (also a circle's ellipse), :class:`CylinderOnLines` (a
cylinder's two limbs onto two lines).
"""

from __future__ import annotations

import numpy as np

from .features import (
    Circle,
    Cylinder,
    Feature,
    Line,
    Point,
    Sphere,
    Stack,
    _as_pose,
    wrap_angle,
)
from .law import VisualTask
from .se3 import from_translation_thetau

__all__ = [
    "ImagePoint",
    "ImageLine",
    "OntoTask",
    "PointOnPoint",
    "PointOnLine",
    "LineOnLine",
    "SphereOnPoint",
    "CylinderOnLines",
]

_EYE4 = np.eye(4)
# Y's frame in X's, for the examples of tasks whose Y moved (the finite-difference check)
_MOVED = from_translation_thetau([0.05, -0.1, 0.2], [0.1, 0.2, -0.1])


def _finite(values, n: int, what: str) -> np.ndarray:
    a = np.asarray(values, dtype=float).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be {n} finite numbers, got {values!r}")
    return a


# --------------------------------------------------------------------------- image-fixed Y
class ImagePoint(Feature):
    """A point fixed in the image, (x, y) normalised coordinates: L = 0 (the camera's
    motion does not move it)."""

    size = 2

    @classmethod
    def examples(cls):
        return {"image_point": cls(0.05, -0.02)}

    def __init__(self, x: float, y: float):
        self.xy = _finite([x, y], 2, "ImagePoint (x, y)")

    def value(self, cMo) -> np.ndarray:
        return self.xy.copy()

    def interaction(self, cMo) -> np.ndarray:
        return np.zeros((2, 6))

    def rank_hint(self) -> int:
        return 0


class ImageLine(Feature):
    """A line fixed in the image, ``x cos θ + y sin θ − ρ = 0`` (ViSP convention): L = 0."""

    size = 2
    angular = (1,)

    @classmethod
    def examples(cls):
        return {"image_line": cls(0.1, 0.7)}

    def __init__(self, rho: float, theta: float):
        r, t = _finite([rho, theta], 2, "ImageLine (rho, theta)")
        self.line = np.array([r, float(wrap_angle(t))])

    def value(self, cMo) -> np.ndarray:
        return self.line.copy()

    def interaction(self, cMo) -> np.ndarray:
        return np.zeros((2, 6))

    def rank_hint(self) -> int:
        return 0


# --------------------------------------------------------------------------- base
class OntoTask(Feature, abstract=True):
    """``e = f(s_X, s_Y)``, ``L_e = A L_X + B L_Y`` with ``A = ∂f/∂s_X``, ``B = ∂f/∂s_Y``.

    Subclasses define :meth:`combine` (returning e, A, B) and :meth:`rank_hint`.
    """

    x: Feature
    y: Feature

    def __init__(self, x: Feature, y: Feature, pose_y=None):
        if not isinstance(x, Feature) or not isinstance(y, Feature):
            raise ValueError(f"{type(self).__name__} needs two Feature objects")
        self.x, self.y = x, y
        self.pose_y: np.ndarray | None = None
        if pose_y is not None:
            self.set_pose_y(pose_y)

    def set_pose_y(self, oMy) -> None:
        """Y's frame in X's object frame (4×4), e.g. a moving object's pose, every tick."""
        M = _as_pose(oMy)
        if not np.all(np.isfinite(M)):
            raise ValueError("pose_y must be a finite 4x4 matrix")
        self.pose_y = M

    def combine(self, sx: np.ndarray, sy: np.ndarray):  # pragma: no cover - abstract
        """(e, A, B): the error and its Jacobians with respect to s_X and s_Y."""
        raise NotImplementedError

    def _cMy(self, cMo):
        M = _as_pose(cMo)
        return M if self.pose_y is None else M @ self.pose_y

    def evaluate(self, cMo):
        sx, Lx, bx, px = self.x.evaluate(cMo)
        sy, Ly, by, py = self.y.evaluate(self._cMy(cMo))
        e, A, B = self.combine(sx, sy)
        return e, A @ Lx + B @ Ly, bx or by, np.vstack([px, py])

    def value(self, cMo) -> np.ndarray:
        sx = self.x.value(cMo)
        sy = self.y.value(self._cMy(cMo))
        return self.combine(sx, sy)[0]

    def interaction(self, cMo) -> np.ndarray:
        return self.evaluate(cMo)[1]

    def value_and_interaction(self, cMo):
        return self.evaluate(cMo)[:2]

    def dsdt_y(self, cMo, v_y) -> np.ndarray:
        """(∂e/∂t) due to Y's own twist ``v_y`` (camera frame at the camera origin, see
        :func:`servo.features.object_twist_in_camera`): ``B (−L_Y v_y)`` (thesis eq 2.10
        applied to Y).  Give it as ``dsdt`` to ``Servo.compute`` to track a moving Y."""
        sx = self.x.value(cMo)
        sy, Ly = self.y.value_and_interaction(self._cMy(cMo))
        B = self.combine(sx, sy)[2]
        return -(B @ (Ly @ np.asarray(v_y, dtype=float).reshape(6)))

    def degeneracy(self, cMo) -> str | None:
        return self.x.degeneracy(cMo) or self.y.degeneracy(self._cMy(cMo))

    def in_front(self, cMo) -> bool:
        return self.x.in_front(cMo) and self.y.in_front(self._cMy(cMo))

    def depth(self, cMo) -> float | None:
        return self.x.depth(cMo)

    def image_points(self, cMo) -> np.ndarray:
        return np.vstack([self.x.image_points(cMo), self.y.image_points(self._cMy(cMo))])

    def image_lines(self, cMo) -> np.ndarray:
        return np.vstack([self.x.image_lines(cMo), self.y.image_lines(self._cMy(cMo))])

    def visual_task(self, **kwargs):
        """A :class:`~servo.law.VisualTask` driving this error to 0 (current L)."""
        return VisualTask(self, np.zeros(self.size), **kwargs)


def _need(feature: Feature, size: int, what: str, kinds=None) -> Feature:
    if not isinstance(feature, Feature) or feature.size != size:
        raise ValueError(f"{what} must be a {size}-component Feature, got {feature!r}")
    if kinds is not None and not isinstance(feature, kinds):
        names = ", ".join(k.__name__ for k in kinds)
        raise ValueError(f"{what} must be one of {names}, got {type(feature).__name__}")
    return feature


# --------------------------------------------------------------------------- tasks
class PointOnPoint(OntoTask):
    """See point X on point Y: ``e = s_X − s_Y``, ``L = L_X − L_Y`` (seed §2.2.3, eq 2.6).

    X and Y are 2-component point features (:class:`~servo.features.Point`, or
    :class:`ImagePoint` for a fixed image place); Y may move (``pose_y``)."""

    size = 2
    _A = np.eye(2)
    _B = -np.eye(2)

    @classmethod
    def examples(cls):
        return {
            "point_on_point": cls(Point([0.1, 0.2, 0.0]), Point([-0.2, 0.1, 0.3])),
            "point_on_moved_point": cls(
                Point([0.1, 0.2, 0.0]), Point([-0.2, 0.1, 0.3]), pose_y=_MOVED
            ),
            "point_on_image_point": cls(Point([0.1, 0.2, 0.0]), ImagePoint(0.05, -0.02)),
        }

    def __init__(self, x: Feature, y: Feature, pose_y=None):
        super().__init__(_need(x, 2, "PointOnPoint X"), _need(y, 2, "PointOnPoint Y"), pose_y)

    def combine(self, sx, sy):
        return sx - sy, self._A, self._B

    def rank_hint(self) -> int:
        return min(2, self.x.rank_hint() + self.y.rank_hint())


class PointOnLine(OntoTask):
    """See point P on line (ρ, θ): one row, ``e = x cos θ + y sin θ − ρ`` (seed §2.2.3).

    Chain rule through the point's matrix (eq 2.6) and the line's (Annex B):
    ``L = [cos θ, sin θ] L_P + (y cos θ − x sin θ) L_θ − L_ρ``.  The line is a
    :class:`~servo.features.Line` (3D, may move with ``pose_y``) or an :class:`ImageLine`.
    """

    size = 1

    @classmethod
    def examples(cls):
        line = Line([0, 0, 0.2], [1.0, 0.4, 0.1])
        return {
            "point_on_line": cls(Point([0.1, 0.2, 0.0]), line),
            "point_on_moved_line": cls(Point([0.1, 0.2, 0.0]), line, pose_y=_MOVED),
            "point_on_image_line": cls(Point([0.1, 0.2, 0.0]), ImageLine(0.1, 0.7)),
        }

    def __init__(self, point: Feature, line: Feature, pose_y=None):
        super().__init__(
            _need(point, 2, "PointOnLine point"),
            _need(line, 2, "PointOnLine line", (Line, ImageLine)),
            pose_y,
        )

    def combine(self, sx, sy):
        x, y = sx
        rho, th = sy
        c, s = np.cos(th), np.sin(th)
        e = np.array([x * c + y * s - rho])
        return e, np.array([[c, s]]), np.array([[-1.0, y * c - x * s]])

    def rank_hint(self) -> int:
        return 1


def _line_on_line(sx, sy):
    """Line X onto line Y: ``e = (ρ_X − σρ_Y, wrap(θ_X − θ_Y − (1 − σ)π/2))`` with Y's
    representation (ρ, θ) ≡ (−ρ, θ + π) chosen nearest to X's (σ = ±1), so the same line
    written either way gives e = 0; ``A = I``, ``B = −diag(σ, 1)``."""
    dth = float(wrap_angle(sx[1] - sy[1]))
    sigma = 1.0
    if abs(dth) > np.pi / 2:
        sigma = -1.0
        dth = float(wrap_angle(dth - np.pi))
    e = np.array([sx[0] - sigma * sy[0], dth])
    return e, np.eye(2), -np.diag([sigma, 1.0])


class LineOnLine(OntoTask):
    """See line X on line Y: ``e = (ρ_X − ρ_Y, θ_X − θ_Y)``, ``L = L_X − L_Y`` (seed
    §2.2.3, Annex B), Y's (ρ, θ) taken in the orientation nearest X's (a line is both
    (ρ, θ) and (−ρ, θ + π)).  X is a :class:`~servo.features.Line`; Y a Line (may move)
    or an :class:`ImageLine`."""

    size = 2
    angular = (1,)

    @classmethod
    def examples(cls):
        x = Line([0.1, 0, 0], [0.2, 1.0, 0.1])
        return {
            "line_on_line": cls(x, Line([-0.1, 0, 0.2], [0.1, 1.0, -0.2])),
            "line_on_image_line": cls(x, ImageLine(0.0, 0.0)),
        }

    def __init__(self, x: Feature, y: Feature, pose_y=None):
        super().__init__(
            _need(x, 2, "LineOnLine X", (Line,)),
            _need(y, 2, "LineOnLine Y", (Line, ImageLine)),
            pose_y,
        )

    def combine(self, sx, sy):
        return _line_on_line(sx, sy)

    def rank_hint(self) -> int:
        return 2


class SphereOnPoint(OntoTask):
    """See a sphere (or a circle) centred on point Y, optionally at an image size.

    From the ellipse s = (xc, yc, n20, n11, n02) (Annex B): ``e = (xc − x_Y, yc − y_Y)``
    and, when ``size`` is given, ``e3 = r − size`` with the image radius
    ``r = √(2 (n20 + n02))`` (a disc of radius r has n20 = n02 = r²/4), whose row is
    ``(L_n20 + L_n02) / r``.  ``size`` is in normalised image units (``r ≈ R / Z``).
    """

    @classmethod
    def examples(cls):
        return {
            "sphere_on_point": cls(Sphere([0.1, 0.1, 0.0], 0.2), Point([0.0, -0.1, 0.1])),
            "sphere_on_image_point_sized": cls(
                Sphere([0.1, 0.1, 0.0], 0.2), ImagePoint(0.0, 0.0), size=0.1
            ),
            "circle_on_point_sized": cls(
                Circle([0.1, 0.0, 0.2], [0.2, 0.3, 1.0], 0.25), Point([0.0, -0.1, 0.1]), size=0.2
            ),
        }

    def __init__(self, sphere: Feature, point: Feature, size: float | None = None,
                 pose_y=None):
        super().__init__(
            _need(sphere, 5, "SphereOnPoint sphere", (Sphere, Circle)),
            _need(point, 2, "SphereOnPoint point"),
            pose_y,
        )
        if size is not None and not (np.isfinite(size) and size > 0):
            raise ValueError(f"SphereOnPoint size must be a finite number > 0, got {size!r}")
        self.target_size = None if size is None else float(size)
        self.size = 2 if size is None else 3

    def combine(self, sx, sy):
        e = np.empty(self.size)
        A = np.zeros((self.size, 5))
        e[:2] = sx[:2] - sy
        A[0, 0] = A[1, 1] = 1.0
        B = np.zeros((self.size, 2))
        B[0, 0] = B[1, 1] = -1.0
        if self.target_size is not None:
            r = float(np.sqrt(max(2.0 * (sx[2] + sx[4]), 1e-24)))
            e[2] = r - self.target_size
            A[2, 2] = A[2, 4] = 1.0 / r
        return e, A, B

    def rank_hint(self) -> int:
        return self.size


class CylinderOnLines(OntoTask):
    """See a cylinder's two limbs on two lines (seed §2.2.3, "cylindre"; Annex B).

    The limbs (ρ1, θ1, ρ2, θ2) of :class:`~servo.features.Cylinder` are two lines, so
    the task is two :class:`LineOnLine` stacked: 4 rows, ``L = L_limbs − L_Y`` (each
    pair in its nearest orientation, the limbs paired with the lines in the nearer of the
    two ways).  ``line1``, ``line2``: Line or ImageLine (e.g. the two verticals x = ±w
    for a pillar seen upright and centred at width 2w)."""

    size = 4
    angular = (1, 3)

    @classmethod
    def examples(cls):
        cyl = Cylinder([0.1, 0.0, 0.1], [0.1, 1.0, 0.05], 0.12)
        return {"cylinder_on_lines": cls(cyl, ImageLine(0.1, 0.0), ImageLine(-0.1, 0.0))}

    def __init__(self, cylinder: Feature, line1: Feature, line2: Feature, pose_y=None):
        if not isinstance(cylinder, Cylinder):
            raise ValueError(f"CylinderOnLines needs a Cylinder, got {cylinder!r}")
        ys = [_need(ln, 2, "CylinderOnLines line", (Line, ImageLine)) for ln in (line1, line2)]
        super().__init__(cylinder, Stack(ys), pose_y)

    def combine(self, sx, sy):
        best = None
        for order in ((0, 2), (2, 0)):  # which limb goes on which line: the nearer pairing
            e = np.empty(4)
            B = np.zeros((4, 4))
            for k, j in zip((0, 2), order, strict=True):
                ek, _, Bk = _line_on_line(sx[k:k + 2], sy[j:j + 2])
                e[k:k + 2] = ek
                B[k:k + 2, j:j + 2] = Bk
            if best is None or e @ e < best[0] @ best[0]:
                best = (e, B)
        return best[0], np.eye(4), best[1]

    def rank_hint(self) -> int:
        return 4
