"""The world: what a story's scene holds, and the geometry queries everyone shares.

A :class:`World` holds scene objects (primitives, paintings, text panels, meshes),
lights and cameras, moves objects along Kochanek--Bartels paths with exact
velocities, and answers the geometry questions of the servoing and perception
layers: axis-aligned boxes, closest points, ray casts (which object does a ray
hit first) and the visibility of an object from a camera -- geometrically, by
rays (the item buffer rendered with object ids is :mod:`director.render`'s, which
depends on the world, never the reverse).  It implements ``servo.scene.SceneQuery``.

Conventions (owned here, checked numerically in ``tests/test_director_world.py``):

- Poses, point transforms and the look-at are :mod:`servo.se3`'s (``inverse_pose`` is
  ``se3.inv``; ``se3.look_at_pose``); ray/box slab tests are ``servo.scene.slab``.
- World frame: right-handed, **z up**, metres, the ground is the plane z = 0.
- Every pose is a 4x4 homogeneous matrix ``wMo``: the frame of the thing
  expressed in the world frame (columns = its axes, last column = its origin).
- Cameras follow servo's frame: x right, y down, z forward (optical axis);
  ``fov`` is the **vertical** field of view in degrees; pixels are square;
  pixel (u, v) is counted from the top-left corner of the image, pixel i
  covering [i, i + 1), so a point at camera coordinates (X, Y, Z) projects to
  u = W/2 + f X/Z, v = H/2 + f Y/Z with f = (H/2) / tan(fov/2).
- Lights use the camera convention too: their z axis is the direction the light
  shines along (spot and directional lights).
- Flat objects (paintings, text panels, planes) lie in their local xy plane:
  x to the right of the picture, y **up** the picture, +z the normal of the face
  a viewer sees.  ``facing`` orients that normal; the picture's up axis is then
  kept as close to world +z as possible (world +y facing straight up or down):
  ``se3.look_at_pose``'s level frame along the normal, turned by π about it
  (:func:`facing_rotation`).
- Rotations given as ``[roll, pitch, yaw]`` are degrees, R = Rz(yaw) Ry(pitch) Rx(roll).
- Twists of moving objects are (v, omega) in the world frame, m/s and rad/s.
- Object ids (item buffer) are 1, 2, ... in the order objects were added; 0 is
  the background.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from director.errors import DirectorError, did_you_mean
from servo.camera import CameraParameters
from servo.scene import AABB, ClosestPoint, Hit, slab
from servo.se3 import cross3, inverse_transform_points, look_at_pose, transform_points
from servo.se3 import inv as inverse_pose
from servo.spline import TCBSpline

WORLD_UP = np.array([0.0, 0.0, 1.0])
#: the humanoid model's frame (X forward, Y up, Z right) -> the world's (x, y, z up):
#: (x, y, z)_humanoid -> (x, -z, y) before the ground offset (director.humanoid_agent)
H2W_R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: faces per body part of an actor's mesh, decimated at load (render speed)
ACTOR_FACES = 350
_EPS = 1e-12


class WorldError(DirectorError, ValueError):
    """A user-facing mistake in building a world (bad size, unknown name...)."""


# --------------------------------------------------------------------------- frames


def rotation_rpy(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees."""
    r, p, y = np.radians([roll_deg, pitch_deg, yaw_deg])
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def homogeneous(rotation: np.ndarray | None = None, position: Sequence[float] = (0, 0, 0)):
    """4x4 pose from a 3x3 rotation and a position."""
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = rotation
    m[:3, 3] = np.asarray(position, dtype=float)
    return m


#: a camera's axes -> a flat object's, both looking along the same z: x and y turned by π
#: about z (a picture's y is up, a camera's y down)
_CAMERA_TO_FLAT = np.array([-1.0, -1.0, 1.0])
_WORLD_Y = (0.0, 1.0, 0.0)


def facing_rotation(normal: Sequence[float]) -> np.ndarray:
    """Rotation of a flat object whose face normal (local +z) points along ``normal``,
    its up axis (local +y) as close to world +z as possible.

    The one level frame of :func:`servo.se3.look_at_pose` (thesis Annex A: side
    ``x_c = z × up`` normalised, ``y_c = z × x_c``, no roll) looking along the normal,
    turned by π about it — ``x = −x_c``, ``y = −y_c = up`` made ⊥ z: a picture's y is
    up where a camera's is down.  Facing straight up or down (``look_at_pose``'s
    degenerate view), the picture's up is world +y: the camera's previous side passed
    is ``z × (+y)``.  A zero normal is a :class:`WorldError`.
    """
    z = np.asarray(normal, dtype=float)
    n = float(np.linalg.norm(z))
    if n < 1e-12:
        raise WorldError("facing direction is zero")
    z = z / n
    wMc, _ = look_at_pose((0.0, 0.0, 0.0), z, previous_right=cross3(z, _WORLD_Y))
    return wMc[:3, :3] * _CAMERA_TO_FLAT


# --------------------------------------------------------------------------- shapes


@dataclass(frozen=True)
class LocalHit:
    t: float
    normal: np.ndarray  # local frame, unit


class Shape:
    """A solid or a surface in its local frame; the world places it with a pose."""

    kind = "shape"

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def ray_local(self, o: np.ndarray, d: np.ndarray) -> LocalHit | None:
        """First hit of the ray o + t d (d unit): t = 0 when o is inside a solid."""
        raise NotImplementedError

    def closest_local(self, p: np.ndarray) -> np.ndarray:
        """Closest point of the shape (of the solid: a point inside is its own)."""
        raise NotImplementedError

    def trimesh(self):
        raise NotImplementedError


def _quad_hit(o, d, hw, hh) -> LocalHit | None:
    if abs(d[2]) < _EPS:
        return None
    t = -o[2] / d[2]
    if t <= 1e-9:
        return None
    x, y = o[0] + t * d[0], o[1] + t * d[1]
    if abs(x) > hw or abs(y) > hh:
        return None
    return LocalHit(float(t), np.array([0.0, 0.0, 1.0 if d[2] < 0 else -1.0]))


@dataclass(frozen=True)
class Box(Shape):
    size: tuple[float, float, float]
    kind = "box"

    def local_bounds(self):
        h = np.asarray(self.size, dtype=float) / 2
        return -h, h

    def ray_local(self, o, d):
        h = np.asarray(self.size, dtype=float) / 2
        if np.all(np.abs(o) <= h):
            return LocalHit(0.0, -d)
        hx, hy, hz = h.tolist()
        hit = slab(o.tolist(), d.tolist(), (-hx, -hy, -hz), (hx, hy, hz))
        if hit is None:
            return None
        t_in, n_in, t_out, n_out = hit
        for t, n in ((t_in, n_in), (t_out, n_out)):
            if t > 1e-9 and n is not None:
                normal = np.zeros(3)
                normal[n[0]] = n[1]
                return LocalHit(float(t), normal)
        return None

    def closest_local(self, p):
        lo, hi = self.local_bounds()
        return np.clip(p, lo, hi)

    def trimesh(self):
        import trimesh

        return trimesh.creation.box(extents=self.size)


@dataclass(frozen=True)
class Sphere(Shape):
    radius: float
    kind = "sphere"

    def local_bounds(self):
        r = np.full(3, float(self.radius))
        return -r, r

    def ray_local(self, o, d):
        b = float(o @ d)
        c = float(o @ o) - self.radius**2
        if c <= 0:
            return LocalHit(0.0, -d)
        disc = b * b - c
        if disc < 0:
            return None
        s = math.sqrt(disc)
        for t in (-b - s, -b + s):
            if t > 1e-9:
                p = o + t * d
                return LocalHit(float(t), p / np.linalg.norm(p))
        return None

    def closest_local(self, p):
        n = np.linalg.norm(p)
        return p.copy() if n <= self.radius else p * (self.radius / n)

    def trimesh(self):
        import trimesh

        # an eyeball (r ~ 1.2 cm) is ~12 px wide in a 640x360 close-up: 320 faces are
        # smooth there; 1 280 for anything larger (each face costs llvmpipe set-up)
        return trimesh.creation.icosphere(subdivisions=2 if self.radius < 0.05 else 3,
                                          radius=self.radius)


@dataclass(frozen=True)
class Cylinder(Shape):
    """Axis along local z, centred on the origin."""

    radius: float
    height: float
    kind = "cylinder"

    def local_bounds(self):
        h = np.array([self.radius, self.radius, self.height / 2])
        return -h, h

    def ray_local(self, o, d):
        r, hh = self.radius, self.height / 2
        if o[0] ** 2 + o[1] ** 2 <= r * r and abs(o[2]) <= hh:
            return LocalHit(0.0, -d)
        cands: list[LocalHit] = []
        a = d[0] ** 2 + d[1] ** 2
        if a > _EPS:
            b = o[0] * d[0] + o[1] * d[1]
            c = o[0] ** 2 + o[1] ** 2 - r * r
            disc = b * b - a * c
            if disc >= 0:
                s = math.sqrt(disc)
                for t in ((-b - s) / a, (-b + s) / a):
                    z = o[2] + t * d[2]
                    if t > 1e-9 and abs(z) <= hh:
                        p = o + t * d
                        cands.append(LocalHit(float(t), np.array([p[0] / r, p[1] / r, 0.0])))
        if abs(d[2]) > _EPS:
            for zc, nz in ((hh, 1.0), (-hh, -1.0)):
                t = (zc - o[2]) / d[2]
                if t > 1e-9:
                    x, y = o[0] + t * d[0], o[1] + t * d[1]
                    if x * x + y * y <= r * r:
                        cands.append(LocalHit(float(t), np.array([0.0, 0.0, nz])))
        return min(cands, key=lambda h: h.t) if cands else None

    def closest_local(self, p):
        q = p.copy()
        rho = math.hypot(p[0], p[1])
        if rho > self.radius:
            q[:2] *= self.radius / rho
        q[2] = np.clip(p[2], -self.height / 2, self.height / 2)
        return q

    def trimesh(self):
        import trimesh

        return trimesh.creation.cylinder(radius=self.radius, height=self.height, sections=32)


@dataclass(frozen=True)
class Quad(Shape):
    """A flat rectangle in the local xy plane, seen from both sides (planes,
    paintings, text panels).  ``image`` (H x W x 3 uint8) textures it, its top row
    at local +y."""

    width: float
    height: float
    image: np.ndarray | None = field(default=None, compare=False, repr=False)
    kind = "quad"

    def local_bounds(self):
        h = np.array([self.width / 2, self.height / 2, 0.0])
        return -h, h

    def ray_local(self, o, d):
        return _quad_hit(o, d, self.width / 2, self.height / 2)

    def closest_local(self, p):
        return np.array(
            [
                np.clip(p[0], -self.width / 2, self.width / 2),
                np.clip(p[1], -self.height / 2, self.height / 2),
                0.0,
            ]
        )

    def corners_local(self) -> np.ndarray:
        """Top-left, top-right, bottom-right, bottom-left (as a viewer sees the face)."""
        w, h = self.width / 2, self.height / 2
        return np.array([[-w, h, 0], [w, h, 0], [w, -h, 0], [-w, -h, 0]], dtype=float)

    def trimesh(self):
        import trimesh

        v = self.corners_local()
        return trimesh.Trimesh(vertices=v, faces=[[3, 2, 1], [3, 1, 0]], process=False)


class MeshShape(Shape):
    """A triangle mesh (loaded with trimesh, decimated to a face budget)."""

    kind = "mesh"

    def __init__(self, mesh):
        self.mesh = mesh
        self._tri = np.asarray(mesh.triangles, dtype=float)  # (F, 3, 3)
        self._normals = np.asarray(mesh.face_normals, dtype=float)
        self._lo = np.asarray(mesh.bounds[0], dtype=float)
        self._hi = np.asarray(mesh.bounds[1], dtype=float)
        self._lo_f, self._hi_f = tuple(self._lo.tolist()), tuple(self._hi.tolist())

    def local_bounds(self):
        return self._lo.copy(), self._hi.copy()

    def ray_local(self, o, d):
        # slab test on the bounds first (from t = 0: a ray from inside meets them), then
        # Moller-Trumbore on every triangle
        if slab(o.tolist(), d.tolist(), self._lo_f, self._hi_f, 0.0) is None:
            return None
        v0, v1, v2 = self._tri[:, 0], self._tri[:, 1], self._tri[:, 2]
        e1, e2 = v1 - v0, v2 - v0
        pv = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, pv)
        ok = np.abs(det) > _EPS
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = o - v0
        u = np.einsum("ij,ij->i", tv, pv) * inv
        qv = np.cross(tv, e1)
        v = (qv @ d) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
        if not hit.any():
            return None
        idx = np.flatnonzero(hit)
        k = idx[np.argmin(t[idx])]
        n = self._normals[k]
        return LocalHit(float(t[k]), n if n @ d < 0 else -n)

    def closest_local(self, p):
        import trimesh

        pts = np.broadcast_to(p, (len(self._tri), 3))
        cand = trimesh.triangles.closest_point(self._tri, pts)
        k = int(np.argmin(np.einsum("ij,ij->i", cand - p, cand - p)))
        return np.asarray(cand[k], dtype=float)

    def trimesh(self):
        return self.mesh


def load_mesh(path: str | Path, face_budget: int = 5000, scale: float = 1.0):
    """Load a glTF/OBJ/STL file as one trimesh, scaled, decimated to ``face_budget``
    faces (quadric decimation through fast-simplification)."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh raises many types for bad files
        raise WorldError(f"{path}: cannot load mesh ({exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise WorldError(f"{path}: no triangles in this file")
    if scale != 1.0:
        mesh.apply_scale(scale)
    if face_budget and len(mesh.faces) > face_budget:
        mesh = mesh.simplify_quadric_decimation(face_count=int(face_budget))
    return mesh


def text_image(
    text: str,
    font_px: int = 64,
    color: Sequence[float] = (1, 1, 1),
    background: Sequence[float] = (0, 0, 0),
    margin_px: int = 24,
) -> np.ndarray:
    """Render (multi-line, centred) text to an RGB uint8 image with Pillow."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default(size=font_px)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), text, font=font, align="center")
    w, h = int(x1 - x0) + 2 * margin_px, int(y1 - y0) + 2 * margin_px
    w = (w + 3) // 4 * 4  # RGB rows of 4k bytes: OpenGL's default unpack alignment
    bg = tuple(int(round(255 * c)) for c in background[:3])
    fg = tuple(int(round(255 * c)) for c in color[:3])
    img = Image.new("RGB", (max(w, 1), max(h, 1)), bg)
    ImageDraw.Draw(img).multiline_text(
        (margin_px - x0, margin_px - y0), text, font=font, fill=fg, align="center"
    )
    return np.asarray(img, dtype=np.uint8)


def load_image(path: str | Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except (OSError, UnidentifiedImageError) as exc:
        raise WorldError(f"{path}: not a readable image ({exc})") from None


# --------------------------------------------------------------------------- motion


class KochanekPath:
    """Timed Kochanek--Bartels motion (thesis Annex C) with exact velocities.

    The keys ``points`` are reached at ``times`` (s): a :class:`servo.spline.TCBSpline`
    with per-segment durations N_i = times[i+1] - times[i] (Kochanek's speed
    correction on, so with c = 0 the velocity is continuous across keys), whose
    global parameter s = (t - times[0]) / T is linear in time -- hence
    v(t) = dC/ds / T exactly.  Before the first key and after the last one the
    point rests at the end key (zero velocity).  ``loop`` closes the path: the
    last key is followed by the first after the mean key spacing, and the
    motion repeats with period T.
    """

    def __init__(
        self,
        points: Sequence[Sequence[float]],
        times: Sequence[float],
        tension: float = 0.0,
        continuity: float = 0.0,
        bias: float = 0.0,
        loop: bool = False,
    ):
        p = np.asarray(points, dtype=float)
        tt = np.asarray(times, dtype=float)
        if p.ndim != 2 or len(p) < 2 or len(tt) != len(p) or np.any(np.diff(tt) <= 0):
            raise WorldError("a path needs >= 2 points and strictly increasing times")
        self.loop = bool(loop)
        durations = np.diff(tt)
        if self.loop:
            durations = np.append(durations, durations.mean())
        try:
            self.spline = TCBSpline(p, tension, continuity, bias, durations=list(durations),
                                    closed=self.loop)
        except ValueError as exc:
            raise WorldError(f"bad path: {exc}") from None
        self.points = p
        self.start = float(tt[0])
        self.period = float(durations.sum())

    def _s(self, t: float) -> float | None:
        """Spline parameter at time t, or None when resting before/after the path."""
        u = (t - self.start) / self.period
        if self.loop:
            return u % 1.0
        if u <= 0.0 or u >= 1.0:
            return None
        return u

    def position(self, t: float) -> np.ndarray:
        s = self._s(t)
        if s is None:
            return (self.points[0] if t <= self.start else self.points[-1]).copy()
        return np.asarray(self.spline.evaluate(s), dtype=float)

    def velocity(self, t: float) -> np.ndarray:
        """Exact time derivative of :meth:`position` (m/s)."""
        s = self._s(t)
        if s is None:
            return np.zeros(self.points.shape[1])
        return np.asarray(self.spline.derivative(s), dtype=float) / self.period


class MotionSequence:
    """Successive paths of one object (a path declared on the object, then the
    story's timeline moves): at time t the latest path started (first key time
    <= t) places the object; before any, it rests at ``rest``."""

    def __init__(self, paths: Sequence[Any], rest: np.ndarray | Sequence[float]):
        # paths: a KochanekPath or anything with its start, position(t), velocity(t)
        # (director.motion's Hold, Travel)
        self.paths = sorted(paths, key=lambda p: p.start)
        self.rest = np.asarray(rest, dtype=float)

    def _active(self, t: float) -> KochanekPath | None:
        active = None
        for p in self.paths:
            if p.start <= t:
                active = p
        return active

    def position(self, t: float) -> np.ndarray:
        p = self._active(t)
        return self.rest.copy() if p is None else p.position(t)

    def velocity(self, t: float) -> np.ndarray:
        p = self._active(t)
        return np.zeros(3) if p is None else p.velocity(t)


# --------------------------------------------------------------------------- things


@dataclass
class SceneObject:
    """A named thing of the scene: a shape placed by a pose, with a look.

    ``info`` carries the informed-object data (thesis 2.3, "how to look at me").
    ``path`` (a :class:`KochanekPath` or :class:`MotionSequence`: anything with
    ``position(t)`` and ``velocity(t)``) moves it; its rotation stays.
    ``emissive`` objects show their colour or texture whatever the lighting
    (credits and ellipsis panels must read in any scene).
    """

    name: str
    shape: Shape
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple[float, ...] = (0.8, 0.8, 0.8, 1.0)  # RGB or RGBA given; RGBA after init
    kind: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    path: KochanekPath | MotionSequence | None = None
    visible: bool = True
    emissive: bool = False  # shows its colour / texture unlit (text panels)
    id: int = 0

    def __post_init__(self):
        self.pose = np.array(self.pose, dtype=float)
        if not self.kind:
            self.kind = self.shape.kind
        if len(self.color) == 3:
            self.color = (*self.color, 1.0)
        # (pose bits, shape, box, box grown by 1e-9) of the last aabb(): an object that
        # did not move keeps its box (ray casts and clearances ask for it many times a tick)
        self._aabb_c: tuple | None = None

    @property
    def position(self) -> np.ndarray:
        return self.pose[:3, 3].copy()

    def aabb(self) -> AABB:
        """World axis-aligned box (read-only arrays: it is kept while the object does
        not move, recomputed when its pose's bits or its shape change)."""
        return self._boxes()[0]

    def _boxes(self) -> tuple[AABB, AABB]:
        """(aabb, aabb grown by 1e-9: the ray casts' test box)."""
        key = self.pose.tobytes()
        c = self._aabb_c
        if c is not None and c[0] == key and c[1] is self.shape:
            return c[2], c[3]
        lo, hi = self.shape.local_bounds()
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        w = transform_points(self.pose, corners)
        box = AABB(w.min(axis=0), w.max(axis=0), self.name)
        grown = box.expanded(1e-9)
        for b in (box, grown):
            b.lo.flags.writeable = False
            b.hi.flags.writeable = False
        self._aabb_c = (key, self.shape, box, grown)
        return box, grown

    def corners(self) -> np.ndarray:
        """World corners of a flat object: top-left, top-right, bottom-right,
        bottom-left (the 4 points a painting shot servoes, thesis 2.2)."""
        if not isinstance(self.shape, Quad):
            raise WorldError(f"{self.name} is a {self.kind}, it has no picture corners")
        return transform_points(self.pose, self.shape.corners_local())


@dataclass
class Light:
    """Directional, point or spot light; z axis = the direction it shines along.
    ``bound_to`` a camera name: its pose follows that camera times ``offset``.
    ``room`` (lo, hi) corners of a world box: the light lights only the surfaces
    inside it (walls stop light; :mod:`director.render`); None: everything."""

    name: str
    kind: str  # directional | point | spot
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 3.0
    inner_cone_deg: float = 0.0
    outer_cone_deg: float = 45.0
    bound_to: str | None = None
    offset: np.ndarray = field(default_factory=lambda: np.eye(4))
    room: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def __post_init__(self):
        if self.kind not in ("directional", "point", "spot"):
            raise WorldError(f"light {self.name}: unknown kind {self.kind!r}")
        self.pose = np.array(self.pose, dtype=float)
        if self.room is not None:
            lo, hi = (tuple(float(x) for x in c) for c in self.room)
            if len(lo) != 3 or len(hi) != 3 or not all(a < b for a, b in zip(lo, hi)):
                raise WorldError(f"light {self.name}: room must be (lo, hi) corners with "
                                 "lo < hi in x, y and z")
            self.room = (lo, hi)  # type: ignore[assignment]


@dataclass
class Camera:
    """A free 6-DoF pinhole camera: pose ``wMc`` (x right, y down, z forward),
    vertical field of view ``fov`` (degrees), image ``width`` x ``height`` pixels.
    Its intrinsics are :attr:`params`, a :class:`servo.camera.CameraParameters`
    (ViSP's px = py, u0 = width/2, v0 = height/2): the focal length, the projection and
    the pixel rays below come from it."""

    name: str
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    fov: float = 60.0
    width: int = 640
    height: int = 360
    #: ((fov, width, height), CameraParameters) of the last :attr:`params`
    _params: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        self.pose = np.array(self.pose, dtype=float)
        if not 0 < self.fov < 180:
            raise WorldError(f"camera {self.name}: fov must be in (0, 180) degrees")
        try:
            self.params  # noqa: B018  (the image size checked now)
        except ValueError as e:
            raise WorldError(f"camera {self.name}: {e}") from None

    @property
    def params(self) -> CameraParameters:
        """The intrinsics (:meth:`servo.camera.CameraParameters.from_vfov`), rebuilt when
        ``fov``, ``width`` or ``height`` changed."""
        key = (self.fov, self.width, self.height)
        p = self._params
        if p is None or p[0] != key:
            p = self._params = (key, CameraParameters.from_vfov(self.width, self.height,
                                                                self.fov))
        return p[1]

    @property
    def focal_px(self) -> float:
        """``(height/2) / tan(fov/2)``: :attr:`params`' px (= py)."""
        return self.params.py

    def intrinsics(self) -> np.ndarray:
        return self.params.K()

    def to_camera(self, pts_world: np.ndarray) -> np.ndarray:
        return transform_points(inverse_pose(self.pose), np.atleast_2d(pts_world))

    def project(self, pts_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (n, 2) and depths Z (n,) of world points.  Points
        with Z <= 0 (behind the camera) get pixel coordinates of NaN-free inf."""
        return self.params.project(self.to_camera(pts_world))

    def in_view(self, pts_world: np.ndarray) -> np.ndarray:
        uv, z = self.project(pts_world)
        return (z > 1e-9) & (uv[:, 0] >= 0) & (uv[:, 0] <= self.width) & (
            uv[:, 1] >= 0) & (uv[:, 1] <= self.height)

    def pixel_ray(self, u: float, v: float) -> tuple[np.ndarray, np.ndarray]:
        """World origin and unit direction of the ray through pixel coordinates (u, v)."""
        d = self.pose[:3, :3] @ self.params.back_project(u, v, 1.0)
        return self.pose[:3, 3].copy(), d / np.linalg.norm(d)


@dataclass(frozen=True)
class RayHit(Hit):
    """servo's :class:`~servo.scene.Hit` plus the surface normal (world frame,
    facing the ray's origin; -direction when the ray starts inside a solid)."""

    normal: np.ndarray | None = None


@dataclass(frozen=True)
class Visibility:
    """How much of an object a camera sees.  ``fraction`` = visible / in-view
    surface samples (0 when none is in view); ``status`` is one of
    ``visible`` (all in-view samples unoccluded), ``partly_occluded``,
    ``occluded`` (in view but hidden), ``out_of_view``."""

    fraction: float
    in_view: int
    visible: int
    samples: int
    status: str
    occluders: tuple[str, ...] = ()


# --------------------------------------------------------------------------- world


class World:
    """The scene: objects, lights and cameras at the current time ``t``."""

    def __init__(self, background=(0.1, 0.1, 0.12), ambient=(0.3, 0.3, 0.3)):
        self.objects: dict[str, SceneObject] = {}
        self.lights: dict[str, Light] = {}
        self.cameras: dict[str, Camera] = {}
        self.background = tuple(background)
        self.ambient = tuple(ambient)
        self.time = 0.0
        self.attached: dict[str, Any] = {}
        self._samples: dict[str, np.ndarray] = {}

    # -- building --------------------------------------------------------------
    def _check_new(self, name: str) -> None:
        if not name or name in self.objects or name in self.lights or name in self.cameras:
            raise WorldError(f"name {name!r} is empty or already used in this world")

    def add(self, obj: SceneObject) -> SceneObject:
        self._check_new(obj.name)
        obj.id = len(self.objects) + 1
        self.objects[obj.name] = obj
        if obj.path is not None:
            obj.pose[:3, 3] = obj.path.position(self.time)
        return obj

    def add_light(self, light: Light) -> Light:
        self._check_new(light.name)
        if light.bound_to is not None and light.bound_to not in self.cameras:
            raise WorldError(f"light {light.name}: no camera named {light.bound_to!r}")
        self.lights[light.name] = light
        self._bind_lights()
        return light

    def add_camera(self, cam: Camera) -> Camera:
        self._check_new(cam.name)
        self.cameras[cam.name] = cam
        return cam

    def camera(self, camera: str | Camera) -> Camera:
        """The camera named ``camera`` (a :class:`Camera` passes through)."""
        if isinstance(camera, Camera):
            return camera
        if camera not in self.cameras:
            raise WorldError(f"no camera named {camera!r}{did_you_mean(camera, self.cameras)}")
        return self.cameras[camera]

    def object_by_id(self, oid: int) -> SceneObject | None:
        for o in self.objects.values():
            if o.id == oid:
                return o
        return None

    # -- time ------------------------------------------------------------------
    def set_time(self, t: float) -> None:
        """Move every object with a path to its place at time ``t``; bound lights
        follow their cameras."""
        self.time = float(t)
        for o in self.objects.values():
            if o.path is not None:
                o.pose[:3, 3] = o.path.position(self.time)
        self._bind_lights()

    def _bind_lights(self) -> None:
        for li in self.lights.values():
            if li.bound_to is not None:
                li.pose = self.cameras[li.bound_to].pose @ li.offset

    def pose(self, name: str) -> np.ndarray:
        for table in (self.objects, self.cameras, self.lights):
            if name in table:
                return table[name].pose.copy()
        raise WorldError(f"no object, camera or light named {name!r}")

    def twist(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Exact (v, omega) of an object at the current time (world frame); objects
        moved along paths translate, so omega = 0."""
        if name not in self.objects:
            raise WorldError(f"no object named {name!r}")
        o = self.objects[name]
        v = o.path.velocity(self.time) if o.path is not None else np.zeros(3)
        return np.asarray(v, dtype=float), np.zeros(3)

    # -- queries (servo.scene.SceneQuery) --------------------------------------
    def _candidates(self, ignore: Iterable[str]) -> list[SceneObject]:
        ex = set(ignore)
        return [o for o in self.objects.values() if o.visible and o.name not in ex]

    def boxes(self, ignore: Iterable[str] = ()) -> list[AABB]:
        """World axis-aligned bounding boxes of every visible object."""
        return [o.aabb() for o in self._candidates(ignore)]

    def closest_points(self, p: Sequence[float], max_dist: float = math.inf,
                       ignore: Iterable[str] = ()) -> list[ClosestPoint]:
        """One closest point per object within ``max_dist`` of p (thesis eq 2.17's
        O_i); solids are solid: a point inside one is its own closest point."""
        p = np.asarray(p, dtype=float)
        out = []
        for o in self._candidates(ignore):
            box = o.aabb()
            if np.linalg.norm(p - np.clip(p, box.lo, box.hi)) > max_dist:
                continue  # the box is a lower bound of the distance
            q_local = o.shape.closest_local(transform_points(inverse_pose(o.pose), p[None])[0])
            q = transform_points(o.pose, q_local[None])[0]
            d = float(np.linalg.norm(q - p))
            if d <= max_dist:
                out.append(ClosestPoint(q, d, o.name))
        return out

    def closest_point(self, p: Sequence[float], ignore: Iterable[str] = ()) -> ClosestPoint | None:
        """The nearest point of any object (None for an empty world)."""
        pts = self.closest_points(p, ignore=ignore)
        return min(pts, key=lambda c: c.distance) if pts else None

    def ray_cast(
        self,
        origin: np.ndarray | Sequence[float],
        direction: np.ndarray | Sequence[float],
        max_dist: float = math.inf,
        ignore: Iterable[str] = (),
    ) -> RayHit | None:
        """First object hit by the ray origin + s * direction/|direction|, s <= max_dist.
        A ray starting inside a solid (box, sphere, cylinder) hits it at distance 0,
        as in ``servo.scene.StaticScene``."""
        o_w = np.asarray(origin, dtype=float)
        d_w = np.asarray(direction, dtype=float)
        n = float(np.linalg.norm(d_w))
        if n < 1e-15:
            raise ValueError("ray direction must be non-zero")
        d_w = d_w / n
        best: RayHit | None = None
        for obj in self._candidates(ignore):
            if obj._boxes()[1].ray(o_w, d_w) is None:
                continue
            r = obj.pose[:3, :3]
            o_l = inverse_transform_points(obj.pose, o_w)
            hit = obj.shape.ray_local(o_l, r.T @ d_w)  # (a direction: rotated only)
            if hit is None or hit.t > max_dist:
                continue
            if best is None or hit.t < best.distance:
                best = RayHit(hit.t, o_w + hit.t * d_w, obj.name, r @ hit.normal)
        return best

    def line_of_sight(self, a: np.ndarray | Sequence[float], b: np.ndarray | Sequence[float],
                      ignore: Iterable[str] = ()) -> bool:
        """True when no object (but those in ``ignore``) cuts the segment [a, b]."""
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        length = float(np.linalg.norm(b - a))
        return length < 1e-12 or self.ray_cast(a, b - a, length, ignore) is None

    def surface_samples(self, name: str, count: int = 64) -> np.ndarray:
        """World points spread on the object's surface (deterministic: seeded per
        object name), used by geometric visibility."""
        o = self.objects[name]
        key = f"{name}:{count}"
        if key not in self._samples:
            import trimesh

            seed = int.from_bytes(name.encode()[:8].ljust(8, b"\0"), "little") % (2**32)
            pts, _ = trimesh.sample.sample_surface(o.shape.trimesh(), count, seed=seed)
            self._samples[key] = np.asarray(pts, dtype=float)
        return transform_points(o.pose, self._samples[key])

    def visibility(self, camera: str | Camera, name: str, samples: int = 64) -> Visibility:
        """Geometric visibility of ``name`` from a camera, by rays.

        Surface samples inside the image whose line of sight reaches them before
        any other part of ``name`` (its own front faces hide its back) count as
        *in view*; an in-view sample is *visible* when no other object cuts the
        segment from the optical centre to it."""
        cam = self.camera(camera)
        if name not in self.objects:
            raise WorldError(f"no object named {name!r}")
        obj = self.objects[name]
        pts = self.surface_samples(name, samples)
        c = cam.pose[:3, 3]
        r = obj.pose[:3, :3]
        c_local = inverse_transform_points(obj.pose, c)
        n_in, vis, occl = 0, 0, set()
        for p in pts[cam.in_view(pts)]:
            d = p - c
            dist = float(np.linalg.norm(d))
            tol = 1e-6 * (1.0 + dist)
            own = obj.shape.ray_local(c_local, r.T @ (d / dist))
            if own is not None and own.t < dist - 1e3 * tol:
                continue  # hidden by the object itself (a back face)
            n_in += 1
            hit = self.ray_cast(c, d, max_dist=dist - tol, ignore=(name,))
            if hit is None:
                vis += 1
            else:
                occl.add(hit.name)
        if n_in == 0:
            status = "out_of_view"
        elif vis == n_in:
            status = "visible"
        elif vis == 0:
            status = "occluded"
        else:
            status = "partly_occluded"
        return Visibility(vis / n_in if n_in else 0.0, n_in, vis, len(pts), status,
                          tuple(sorted(occl)))

    # -- attachments ----------------------------------------------------------
    def attach(self, key: str, resource: Any) -> Any:
        """Keep a resource tied to this world (the renderer of
        :func:`director.render.renderer_of`); :meth:`close` closes it."""
        self.attached[key] = resource
        return resource

    def close(self) -> None:
        """Close every attached resource (anything with a ``close()``)."""
        for r in self.attached.values():
            close = getattr(r, "close", None)
            if close is not None:
                close()
        self.attached.clear()
