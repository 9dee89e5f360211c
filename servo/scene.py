"""Scene geometry as seen by the servo layer: a small query interface (thesis §2.5).

Secondary tasks (obstacles, occlusion, lighting) need a little of the scene: the
axis-aligned bounding boxes of its objects (thesis §2.5.2.2, Fig 2.10), the closest
point of each obstacle to a point (eq 2.17–2.19), ray casts (line of sight, §2.5.2.3)
and, for lighting, a render callback. :class:`SceneQuery` is that interface; the
engine implements it, ``servo`` never imports the engine. :class:`StaticScene` is a
plain in-memory implementation (boxes and spheres) used by the experiments and tests;
its objects can be moved between ticks (:meth:`StaticScene.move`).

All coordinates are world coordinates in metres. Directions given to ray casts need
not be normalised; distances returned are in metres along the normalised direction.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np


def _vec3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got {x!r}")
    return a


#: a ray whose direction component is below this (in absolute value) runs parallel to
#: that axis's slab (:func:`slab`, :func:`segments_miss_boxes`)
PARALLEL = 1e-15

Face = tuple[int, float]
"""A box face: (axis, +1.0 for the ``hi`` plane / -1.0 for the ``lo`` plane)."""


def slab(o, d, lo, hi, t_near: float = -math.inf, t_far: float = math.inf):
    """The ray ``o + t d`` against the axis-aligned box ``[lo, hi]`` by slabs (Kay &
    Kajiya 1986; thesis §2.5.2.3): the interval of t inside the box, clipped to
    ``[t_near, t_far]``, and the faces it enters and leaves by.

    Returns ``(t_in, face_in, t_out, face_out)`` -- a face is ``(axis, ±1.0)``, the
    outward normal of the plane crossed, or None where ``t_near`` / ``t_far`` bound the
    interval -- or None when the interval is empty.  Per axis k, the ray is inside its
    slab for t between ``(lo_k − o_k)/d_k`` and ``(hi_k − o_k)/d_k``; with
    ``|d_k| < PARALLEL`` it is parallel to the slab: it never is when ``o_k`` lies outside
    ``[lo_k, hi_k]``.  ``o``, ``d``, ``lo``, ``hi`` are 3-sequences of floats (t is in
    units of ``|d|``).  The one slab test of the code base: :meth:`AABB.ray` (t from 0,
    within the ray's length), the director's box shapes (the face hit) and mesh bounds;
    :func:`segments_miss_boxes` is the same test on many segments and boxes at once.
    """
    face_near = face_far = None
    for k in range(3):
        dk = d[k]
        if -PARALLEL < dk < PARALLEL:
            if o[k] < lo[k] or o[k] > hi[k]:
                return None
            continue
        t1 = (lo[k] - o[k]) / dk
        t2 = (hi[k] - o[k]) / dk
        s1 = -1.0
        if t1 > t2:
            t1, t2, s1 = t2, t1, 1.0
        if t1 > t_near:
            t_near, face_near = t1, (k, s1)
        if t2 < t_far:
            t_far, face_far = t2, (k, -s1)
        if t_near > t_far:
            return None
    return t_near, face_near, t_far, face_far


_CORNER_BITS = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)


@dataclass(frozen=True)
class AABB:
    """Axis-aligned box [lo, hi] (thesis Fig 2.10(a))."""

    lo: np.ndarray
    hi: np.ndarray
    name: str = ""
    if TYPE_CHECKING:  # set by __post_init__ (for the type checker: not fields at run time)
        _lo: tuple[float, ...] = field(init=False, repr=False, compare=False)
        _hi: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo, hi = _vec3(self.lo, "AABB.lo"), _vec3(self.hi, "AABB.hi")
        if np.any(hi < lo):
            raise ValueError(f"AABB {self.name!r}: hi {hi} below lo {lo}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        # plain-float copies: the queries below run thousands of times per second
        object.__setattr__(self, "_lo", tuple(float(v) for v in lo))
        object.__setattr__(self, "_hi", tuple(float(v) for v in hi))

    @classmethod
    def from_points(cls, points, margin: float = 0.0, name: str = "") -> AABB:
        """Smallest box holding ``points`` (k, 3), grown by ``margin`` on every side."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if p.shape[0] == 0 or not np.all(np.isfinite(p)):
            raise ValueError("AABB.from_points needs at least one finite point")
        return cls(p.min(axis=0) - margin, p.max(axis=0) + margin, name)

    @classmethod
    def from_center(cls, center, half_size, name: str = "") -> AABB:
        c, h = _vec3(center, "center"), np.broadcast_to(np.asarray(half_size, float), (3,))
        return cls(c - h, c + h, name)

    @property
    def center(self) -> np.ndarray:
        """``0.5 (lo + hi)`` (a new array; from the plain floats: the same bits, one
        numpy call -- a target's centre is read every tick)."""
        (l0, l1, l2), (h0, h1, h2) = self._lo, self._hi
        return np.array((0.5 * (l0 + h0), 0.5 * (l1 + h1), 0.5 * (l2 + h2)))

    @property
    def half_size(self) -> np.ndarray:
        return 0.5 * (self.hi - self.lo)

    def corners(self) -> np.ndarray:
        """The 8 corners, (8, 3); corner i takes hi on axis k when bit (2 − k) of i is set."""
        return np.where(_CORNER_BITS, self.hi, self.lo)

    def expanded(self, margin) -> AABB:
        return AABB(self.lo - margin, self.hi + margin, self.name)

    def union(self, other: AABB) -> AABB:
        return AABB(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi), self.name)

    def translated(self, offset) -> AABB:
        o = _vec3(offset, "offset")
        return AABB(self.lo + o, self.hi + o, self.name)

    def contains(self, p, tol: float = 0.0) -> bool:
        p = np.asarray(p, dtype=float)
        return bool(np.all(p >= self.lo - tol) and np.all(p <= self.hi + tol))

    def intersects(self, other: AABB) -> bool:
        """True when the two boxes overlap (touching counts)."""
        a, b, c, d = self._lo, self._hi, other._lo, other._hi
        return (a[0] <= d[0] and c[0] <= b[0] and a[1] <= d[1] and c[1] <= b[1]
                and a[2] <= d[2] and c[2] <= b[2])

    def closest_point(self, p) -> np.ndarray:
        """Point of the (solid) box closest to p: p clamped to [lo, hi]."""
        return np.clip(np.asarray(p, dtype=float), self.lo, self.hi)

    def distance(self, p) -> float:
        return float(np.linalg.norm(np.asarray(p, dtype=float) - self.closest_point(p)))

    def ray(self, origin, direction, max_dist: float = np.inf) -> float | None:
        """Distance along the normalised ``direction`` to the box (:func:`slab`), or None.

        A ray starting inside the box hits it at distance 0.
        """
        o = [float(v) for v in np.asarray(origin, dtype=float).reshape(3)]
        d = [float(v) for v in np.asarray(direction, dtype=float).reshape(3)]
        n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) ** 0.5
        if n < 1e-15:
            return 0.0 if self.contains(o) else None
        d = [v / n for v in d]
        hit = slab(o, d, self._lo, self._hi, 0.0, float(max_dist))
        return None if hit is None else hit[0]

    def segment_intersects(self, a, b) -> bool:
        """True when the segment [a, b] meets the box."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        length = float(np.linalg.norm(b - a))
        if length < 1e-15:
            return self.contains(a)
        return self.ray(a, b - a, length) is not None


def segments_miss_boxes(origin, points, lo, hi, beyond: float = 0.0,
                        margin: float = 1e-9) -> np.ndarray:
    """``(m, n)`` booleans: does the segment from ``origin`` to ``beyond`` metres past
    ``points[i]`` miss box ``j`` (corners ``lo[j]``, ``hi[j]``)?  The slab test of
    :func:`slab` (Kay & Kajiya 1986; Williams et al. 2005) on every segment and box at
    once; a box the segment may touch within ``margin`` counts as met."""
    origin = np.asarray(origin, dtype=float)
    lo = np.asarray(lo, dtype=float)[None]  # (1, n, 3)
    hi = np.asarray(hi, dtype=float)[None]
    d = np.asarray(points, dtype=float) - origin  # (m, 3)
    length = np.linalg.norm(d, axis=1)
    u = (d / np.maximum(length, 1e-12)[:, None])[:, None]  # (m, 1, 3)
    par = np.abs(u) < PARALLEL
    step = np.where(par, 1.0, u)
    t1, t2 = (lo - origin) / step, (hi - origin) / step  # (m, n, 3)
    inside = (origin >= lo) & (origin <= hi)  # along an axis a ray is parallel to
    near = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    far = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return np.maximum(near.max(axis=2), 0.0) > \
        np.minimum(far.min(axis=2), (length + beyond)[:, None]) + margin


@dataclass(frozen=True)
class Ball:
    """A sphere obstacle (centre, radius, name)."""

    center: np.ndarray
    radius: float
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec3(self.center, "Ball.center"))
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ValueError(f"Ball {self.name!r}: radius must be positive, got {self.radius}")

    def aabb(self) -> AABB:
        return AABB(self.center - self.radius, self.center + self.radius, self.name)

    def closest_point(self, p) -> np.ndarray:
        """Point of the (solid) ball closest to p."""
        p = np.asarray(p, dtype=float)
        d = p - self.center
        n = float(np.linalg.norm(d))
        if n <= self.radius:
            return p.copy()
        return self.center + d * (self.radius / n)

    def distance(self, p) -> float:
        return max(0.0, float(np.linalg.norm(np.asarray(p, float) - self.center)) - self.radius)

    def ray(self, origin, direction, max_dist: float = np.inf) -> float | None:
        """Distance along the normalised direction to the ball, or None (0 if inside)."""
        o = np.asarray(origin, dtype=float)
        d = np.asarray(direction, dtype=float)
        n = float(np.linalg.norm(d))
        oc = o - self.center
        c = float(oc @ oc) - self.radius**2
        if c <= 0:
            return 0.0
        if n < 1e-15:
            return None
        d = d / n
        b = float(oc @ d)
        disc = b * b - c
        if disc < 0 or b > 0:
            return None
        t = -b - np.sqrt(disc)
        return float(t) if t <= max_dist else None


Shape = AABB | Ball


@dataclass(frozen=True)
class ClosestPoint:
    """Closest point of one scene object to a query point."""

    point: np.ndarray
    distance: float
    name: str


@dataclass(frozen=True)
class Hit:
    """First object met by a ray: distance along the ray (m), hit point, object name."""

    distance: float
    point: np.ndarray
    name: str


@runtime_checkable
class SceneQuery(Protocol):
    """What servo asks of a scene. Implemented by the engine and by :class:`StaticScene`."""

    def boxes(self) -> list[AABB]:
        """Axis-aligned bounding boxes of the scene objects (world frame)."""
        ...

    def closest_point(self, p) -> ClosestPoint | None:
        """The scene point closest to p (None for an empty scene)."""
        ...

    def closest_points(self, p, max_dist: float = np.inf) -> list[ClosestPoint]:
        """One closest point per object within ``max_dist`` of p (eq 2.17's O_i)."""
        ...

    def ray_cast(self, origin, direction, max_dist: float = np.inf,
                 ignore: Iterable[str] = ()) -> Hit | None:
        """First object hit along the ray within ``max_dist``, skipping names in ``ignore``."""
        ...


RenderCallback = Callable[..., object]
"""Optional ``render(cMw, ...)`` callback returning an image; see servo.secondary.lighting."""


class StaticScene:
    """In-memory scene of boxes and balls; implements :class:`SceneQuery`.

    Names must be unique. Objects may be moved between ticks with :meth:`move` (the
    experiments' moving occluders); servo reads the scene as it is when queried.
    """

    def __init__(self, shapes: Sequence[Shape] = ()) -> None:
        self.shapes = list(shapes)
        names = [s.name for s in self.shapes]
        dup = {n for n in names if names.count(n) > 1 and n}
        if dup:
            raise ValueError(f"duplicate object names in scene: {sorted(dup)}")

    def add(self, shape: Shape) -> None:
        if shape.name and any(s.name == shape.name for s in self.shapes):
            raise ValueError(f"object {shape.name!r} already in the scene")
        self.shapes.append(shape)

    def get(self, name: str) -> Shape:
        for s in self.shapes:
            if s.name == name:
                return s
        raise KeyError(f"no object named {name!r} in the scene")

    def move(self, name: str, center) -> None:
        """Move object ``name`` so that its centre is at ``center``."""
        c = _vec3(center, "center")
        for i, s in enumerate(self.shapes):
            if s.name == name:
                if isinstance(s, AABB):
                    self.shapes[i] = AABB(c - s.half_size, c + s.half_size, s.name)
                else:
                    self.shapes[i] = Ball(c, s.radius, s.name)
                return
        raise KeyError(f"no object named {name!r} in the scene")

    def boxes(self) -> list[AABB]:
        return [s if isinstance(s, AABB) else s.aabb() for s in self.shapes]

    def closest_points(self, p, max_dist: float = np.inf,
                       ignore: Iterable[str] = ()) -> list[ClosestPoint]:
        p = _vec3(p, "query point")
        skip = set(ignore)
        out = []
        for s in self.shapes:
            if s.name in skip:
                continue
            q = s.closest_point(p)
            d = float(np.linalg.norm(p - q))
            if d <= max_dist:
                out.append(ClosestPoint(q, d, s.name))
        return out

    def closest_point(self, p, ignore: Iterable[str] = ()) -> ClosestPoint | None:
        pts = self.closest_points(p, ignore=ignore)
        return min(pts, key=lambda c: c.distance) if pts else None

    def ray_cast(self, origin, direction, max_dist: float = np.inf,
                 ignore: Iterable[str] = ()) -> Hit | None:
        o = _vec3(origin, "ray origin")
        d = _vec3(direction, "ray direction")
        n = float(np.linalg.norm(d))
        if n < 1e-15:
            raise ValueError("ray direction must be non-zero")
        d = d / n
        skip = set(ignore)
        best: Hit | None = None
        for s in self.shapes:
            if s.name in skip:
                continue
            t = s.ray(o, d, max_dist)
            if t is not None and (best is None or t < best.distance):
                best = Hit(float(t), o + t * d, s.name)
        return best

    def inside(self, p, margin: float = 0.0) -> list[str]:
        """Names of the objects within ``margin`` of p (collisions)."""
        return [c.name for c in self.closest_points(p, max_dist=margin)]

    def line_of_sight(self, a, b, ignore: Iterable[str] = ()) -> bool:
        """True when no object (but those in ``ignore``) cuts the segment [a, b]."""
        a, b = _vec3(a, "a"), _vec3(b, "b")
        length = float(np.linalg.norm(b - a))
        if length < 1e-12:
            return True
        return self.ray_cast(a, b - a, length, ignore) is None
