"""Occlusion prediction and avoidance (thesis §2.5.2, eq 2.20–2.23, Algorithm 1).

Geometry (§2.5.2.2, Fig 2.10): every object has an axis-aligned bounding box; the
*view volume* is the box holding the camera centre and the target. Predictions
(§2.5.2.3):

(a) a moving occluder: a ray from its centre along its velocity against the view
    volume (grown by the occluder's half-size, so the whole box is swept), re-tested
    every tick — :meth:`OcclusionPredictor.moving_occluder_time`;
(b) the target's motion: the box holding the camera, the target now and the target
    extrapolated n ticks ahead, intersected with the scene boxes;
(c) the camera's motion: the same with the camera's desired position extrapolated n
    ticks ahead (``camera_goal``: a fixed point or a moving desired position, e.g. the
    point a path-following task pulls toward; or ``camera_velocity``) —
    :meth:`OcclusionPredictor.camera_motion_ticks`.

The time before the occlusion is searched by dichotomy on n (Algorithm 1,
:func:`time_to_occlusion`) or by ray casting along the predicted line of sight
(:meth:`OcclusionPredictor.ticks_to_occlusion_raycast`); :meth:`OcclusionPredictor.risk`
takes either (``method="dichotomy" | "raycast"``) for (b) and (c). The predicted time
sets the gain of the avoidance motion (:func:`risk_from_ticks`).

Avoidance policies (§2.5.2.4), as secondary tasks:

* :class:`StayInLine` — eq 2.20: pull the camera toward P_s, the point at distance d
  behind the target along its velocity, h = ½ α ‖ᶜP_s‖², e2 = −α (x_s, y_s, z_s, 0, 0, 0)
  (the thesis writes e2 = α (x_s, y_s, z_s, 0, 0, 0) for a law T = +λ e2; with our
  T = −λ P e2 the sign is in e2).
* :class:`Corridor` — shorten the camera–target distance while the risk lasts, then
  return to the nominal distance (a distance task, eq 2.14, with a risk-driven z_d).
* :class:`ImageOcclusion` — eq 2.21–2.23: h = ½ α Σ_i exp(−β ‖p − p_i‖²), p the
  target's image point, p_i the image point of occluder i closest to p.

Fusion of distance + obstacle + occlusion (§2.5.3.4): :func:`corridor_fusion`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

import numpy as np

from servo.features import point_interaction
from servo.scene import AABB, SceneQuery, slab
from servo.secondary import Trajectory, WeightedSum, camera_position, to_camera
from servo.secondary.distance import DistanceTask
from servo.secondary.obstacles import ObstacleAvoidance

Gain = float | Callable[[np.ndarray, float], float]


def _gain(g: Gain, cMw, t) -> float:
    return float(g(cMw, t)) if callable(g) else float(g)


# ------------------------------------------------------------------ geometry
def view_volume(camera, target_points, margin: float = 0.0) -> AABB:
    """Box holding the camera centre and the target point(s) (thesis Fig 2.10(b))."""
    pts = np.vstack([np.asarray(camera, float).reshape(1, 3),
                     np.asarray(target_points, float).reshape(-1, 3)])
    return AABB.from_points(pts, margin, "view volume")


def time_to_occlusion(intersects: Callable[[int], bool], max_ticks: int = 64,
                      depth: int | None = None) -> int | None:
    """Ticks before an occlusion, by dichotomy on the prediction horizon (Algorithm 1).

    ``intersects(n)`` tells whether the view volume built for a prediction n ticks
    ahead meets a scene object; it is assumed monotone (once met, met for larger n).
    Returns None when even ``max_ticks`` (a power of two) gives no intersection — the
    thesis's "return 0" — else the smallest n ∈ [1, max_ticks] with an intersection,
    found with log2(max_ticks) tests (``depth`` caps them; the answer is then an upper
    bound). The thesis's version halves a step around ``resultat``; keeping an explicit
    bracket [lo, hi] gives the same number of tests and never loops on odd values.
    """
    if max_ticks < 1 or max_ticks & (max_ticks - 1):
        raise ValueError(f"max_ticks must be a power of two, got {max_ticks}")
    if not intersects(max_ticks):
        return None
    lo, hi = 0, max_ticks  # intersects(hi) is True; lo is "not known to intersect"
    steps = int(np.log2(max_ticks)) if depth is None else int(depth)
    for _ in range(steps):
        if hi - lo <= 1:
            break
        mid = (lo + hi) // 2
        if intersects(mid):
            hi = mid
        else:
            lo = mid
    return hi


def risk_from_ticks(ticks: int | None, horizon: int) -> float:
    """Occlusion risk in [0, 1] from the predicted ticks before it: 1 − n / horizon.

    None (no occlusion predicted) gives 0; an occlusion now (n = 0) gives 1.
    """
    if ticks is None:
        return 0.0
    return float(np.clip(1.0 - ticks / float(horizon), 0.0, 1.0))


class OcclusionPredictor:
    """The thesis's three predictions for one target in a scene (§2.5.2.3).

    ``scene``: a :class:`~servo.scene.SceneQuery`; its ``boxes()`` are the potential
    occluders (names in ``ignore`` — the target itself — are skipped).
    ``target``: the target's centre (:class:`Trajectory`); ``target_radius``: half-size of
    its box (m). ``dt``: tick length (s); ``horizon``: prediction horizon in ticks (a
    power of two). ``moving``: name → velocity callable ``v(t)`` (m/s) of the scene
    objects known to move (prediction (a)). ``camera_goal``: the camera's desired
    position (a point, a callable ``p(t)`` or a :class:`Trajectory`), used by
    prediction (c) when no other is given.
    """

    def __init__(self, scene: SceneQuery, target, target_radius: float = 0.0,
                 dt: float = 0.04, horizon: int = 64,
                 moving: Mapping[str, Callable[[float], np.ndarray]] | None = None,
                 ignore: Iterable[str] = (), camera_goal=None) -> None:
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        if horizon < 1 or horizon & (horizon - 1):
            raise ValueError(f"horizon must be a power of two, got {horizon}")
        self.scene = scene
        self.target = Trajectory.of(target)
        self.target_radius = float(target_radius)
        self.dt = float(dt)
        self.horizon = int(horizon)
        self.moving = dict(moving or {})
        self.ignore = set(ignore)
        self.camera_goal = None if camera_goal is None else Trajectory.of(camera_goal)

    def _boxes(self, static_only: bool = False) -> list[AABB]:
        return [b for b in self.scene.boxes() if b.name not in self.ignore
                and not (static_only and b.name in self.moving)]

    def volume(self, camera, t: float, n: int = 0, camera_goal=None) -> AABB:
        """View volume: camera, target now, target n ticks ahead [, camera's goal]."""
        p = self.target.position(t)
        pts = [p, p + n * self.dt * self.target.velocity(t)]
        if camera_goal is not None:
            pts.append(np.asarray(camera_goal, dtype=float))
        return view_volume(camera, pts, self.target_radius)

    def _volume_hits(self, vol: AABB, boxes: list[AABB]) -> bool:
        return any(vol.intersects(b) for b in boxes)

    def target_motion_ticks(self, cMw, t) -> int | None:
        """(b): ticks before the volume (camera, target, target + n·dt·v) meets a box."""
        cam = camera_position(cMw)
        boxes = self._boxes(static_only=True)
        return time_to_occlusion(lambda n: self._volume_hits(self.volume(cam, t, n), boxes),
                                 self.horizon)

    def _camera_path(self, cMw, t, camera_goal=None, camera_velocity=None):
        """Predicted camera position k ticks ahead, ``k -> (3,)`` (prediction (c)).

        With a desired position (``camera_goal``, else the predictor's): that position
        extrapolated, ``g(t) + k·dt·ġ(t)`` (a fixed goal stays put: the camera heads for
        it); with ``camera_velocity``: ``c + k·dt·v``; with neither: the camera stays."""
        cam = camera_position(cMw)
        goal = self.camera_goal if camera_goal is None else Trajectory.of(camera_goal)
        if goal is not None:
            g, vg = goal.position(t), goal.velocity(t)
            if not (np.all(np.isfinite(g)) and np.all(np.isfinite(vg))):
                raise ValueError("the camera's desired position must be finite")
            return lambda k: g + k * self.dt * vg
        if camera_velocity is not None:
            vc = np.asarray(camera_velocity, dtype=float).reshape(3)
            if not np.all(np.isfinite(vc)):
                raise ValueError(f"camera_velocity must be finite, got {camera_velocity!r}")
            return lambda k: cam + k * self.dt * vc
        return lambda k: cam

    def camera_motion_ticks(self, cMw, t, camera_goal=None, camera_velocity=None,
                            method: str = "dichotomy") -> int | None:
        """(c): ticks before an occlusion caused by the camera's own motion, or None.

        ``"dichotomy"`` (Algorithm 1): the smallest n for which the volume holding the
        camera now, its desired position n ticks ahead (:meth:`_camera_path`) and the
        target now meets a static box. ``"raycast"``: the first tick k whose line of
        sight, from the predicted camera to the target now, crosses a static box."""
        path = self._camera_path(cMw, t, camera_goal, camera_velocity)
        cam = camera_position(cMw)
        if method == "raycast":
            return self._raycast(lambda k: path(k), lambda k: self.target.position(t), t,
                                 include_moving=False)
        _check_method(method)
        boxes = self._boxes(static_only=True)
        p = self.target.position(t)

        def hits(n):
            vol = view_volume(cam, [p, path(n)], self.target_radius)
            return self._volume_hits(vol, boxes)

        return time_to_occlusion(hits, self.horizon)

    def camera_motion_occludes(self, cMw, t, camera_goal) -> bool:
        """(c): does the volume (camera, its desired position, target) meet a box?"""
        vol = self.volume(camera_position(cMw), t, 0, camera_goal)
        return self._volume_hits(vol, self._boxes(static_only=True))

    def moving_occluder_time(self, cMw, t, name: str) -> float | None:
        """(a): seconds before moving object ``name`` enters the view volume, or None.

        The volume is the one of prediction (b) over the whole horizon (camera, target
        now and extrapolated), so an occluder heading for where the line of sight is
        going is caught as well."""
        box = next((b for b in self.scene.boxes() if b.name == name), None)
        if box is None:
            raise KeyError(f"no object named {name!r} in the scene")
        v = np.asarray(self.moving[name](t), dtype=float)
        vol = self.volume(camera_position(cMw), t, self.horizon).expanded(box.half_size)
        if vol.contains(box.center):
            return 0.0
        speed = float(np.linalg.norm(v))
        if speed < 1e-12:
            return None
        d = vol.ray(box.center, v)
        return None if d is None else d / speed

    def ticks_to_occlusion_raycast(self, cMw, t, camera_velocity=None,
                                   step: int = 1, include_moving: bool = True,
                                   camera_goal=None) -> int | None:
        """Ticks before the predicted line of sight camera → target meets a box.

        Camera (``camera_velocity`` or ``camera_goal``, see :meth:`_camera_path`), target
        and moving objects are extrapolated linearly (k·dt·velocity); each
        k ∈ {0, step, 2·step, …, horizon} casts one segment against every box
        (``include_moving=False``: the static boxes only).
        """
        cam = camera_position(cMw)
        if camera_goal is not None or camera_velocity is not None:
            cam_at = self._camera_path(cMw, t, camera_goal, camera_velocity)
        else:
            def cam_at(k):
                return cam
        p, vt = self.target.position(t), self.target.velocity(t)
        return self._raycast(cam_at, lambda k: p + k * self.dt * vt, t, include_moving,
                             step)

    def _raycast(self, cam_at, target_at, t, include_moving: bool = True,
                 step: int = 1) -> int | None:
        """First k (every ``step``) whose segment cam_at(k) → target_at(k) meets a box."""
        boxes = self._boxes(static_only=not include_moving)
        vel = {name: np.asarray(f(t), dtype=float) for name, f in self.moving.items()}
        for k in range(0, self.horizon + 1, max(1, int(step))):
            a = cam_at(k)
            b = target_at(k)
            d = b - a
            n = float(np.linalg.norm(d))
            if n < 1e-9:
                continue
            # stop short of the target's own box
            b_vis = a + d * max(0.0, (n - self.target_radius) / n)
            for box in boxes:
                bb = box.translated(k * self.dt * vel[box.name]) if box.name in vel else box
                if bb.segment_intersects(a, b_vis):
                    return k
        return None

    def risk(self, cMw, t, include_moving: bool = True, include_static: bool = True,
             include_camera: bool = False, method: str = "dichotomy", camera_goal=None,
             camera_velocity=None) -> float:
        """Risk in [0, 1]: the most imminent of the predictions (1 = occluded now).

        ``include_static``: (b), the target's motion; ``include_camera``: (c), the
        camera's desired position (``camera_goal`` / ``camera_velocity``, else the
        predictor's ``camera_goal``); both timed by ``method`` — ``"dichotomy"``
        (Algorithm 1 on the view volume) or ``"raycast"`` (the predicted line of sight
        against the static boxes). ``include_moving``: (a), moving occluders' rays.
        """
        _check_method(method)
        r = 0.0
        if include_static:
            if method == "raycast":
                n = self.ticks_to_occlusion_raycast(cMw, t, include_moving=False)
            else:
                n = self.target_motion_ticks(cMw, t)
            r = max(r, risk_from_ticks(n, self.horizon))
        if include_camera:
            if camera_goal is None and camera_velocity is None and self.camera_goal is None:
                raise ValueError("include_camera needs the camera's desired position: "
                                 "camera_goal= (here or in the predictor) or camera_velocity=")
            n = self.camera_motion_ticks(cMw, t, camera_goal, camera_velocity, method)
            r = max(r, risk_from_ticks(n, self.horizon))
        if include_moving:
            for name in self.moving:
                s = self.moving_occluder_time(cMw, t, name)
                if s is not None:
                    r = max(r, risk_from_ticks(int(s / self.dt), self.horizon))
        return r


def _check_method(method: str) -> None:
    if method not in ("dichotomy", "raycast"):
        raise ValueError(f"method must be 'dichotomy' or 'raycast', got {method!r}")


# ------------------------------------------------------------------ policies
class StayInLine:
    """Stay in line with the target's motion (thesis eq 2.20, Fig 2.14).

    P_s = target − d · v̂ + offset: the point at distance d behind the target along its
    velocity (``offset`` e.g. a height above it). h = ½ α ‖ᶜP_s‖²; α may be a callable
    ``(cMw, t)`` (the risk-driven gain). A target at rest gives no pull (h = 0).
    """

    def __init__(self, target, distance: float, alpha: Gain = 1.0, offset=(0.0, 0.0, 0.0),
                 min_speed: float = 1e-3, name: str = "stay_in_line") -> None:
        if not distance > 0:
            raise ValueError(f"distance must be positive, got {distance}")
        self.target = Trajectory.of(target)
        self.distance = float(distance)
        self.alpha = alpha
        self.offset = np.asarray(offset, dtype=float)
        self.min_speed = float(min_speed)
        self.name = name

    def goal(self, t) -> np.ndarray | None:
        v = self.target.velocity(t)
        s = float(np.linalg.norm(v))
        if s < self.min_speed:
            return None
        return self.target.position(t) - self.distance * v / s + self.offset

    def cost(self, cMw, t) -> float:
        g = self.goal(t)
        if g is None:
            return 0.0
        c = to_camera(cMw, g)
        return 0.5 * _gain(self.alpha, cMw, t) * float(c @ c)

    def gradient(self, cMw, t) -> np.ndarray:
        g = self.goal(t)
        if g is None:
            return np.zeros(6)
        return np.concatenate([-_gain(self.alpha, cMw, t) * to_camera(cMw, g), np.zeros(3)])

    def time_derivative(self, cMw, t) -> np.ndarray:
        h = 1e-4
        return (self.gradient(cMw, t + h) - self.gradient(cMw, t - h)) / (2 * h)


def corridor_depth(nominal: float, minimum: float, risk: Callable[[np.ndarray, float], float]):
    """z_d(cMw, t) = nominal − (nominal − minimum) · risk(cMw, t): the corridor policy."""
    if not 0 < minimum <= nominal:
        raise ValueError("need 0 < minimum ≤ nominal distance")

    def z_d(cMw, t):
        return nominal - (nominal - minimum) * float(np.clip(risk(cMw, t), 0.0, 1.0))

    return z_d


class Corridor(DistanceTask):
    """Corridor policy (thesis §2.5.2.4, Fig 2.15): distance task (eq 2.14) whose desired
    distance drops from ``nominal`` toward ``minimum`` while ``risk(cMw, t)`` > 0."""

    def __init__(self, target, nominal: float, minimum: float,
                 risk: Callable[[np.ndarray, float], float], name: str = "corridor") -> None:
        super().__init__(target, corridor_depth(nominal, minimum, risk), name)


# ------------------------------------------------------------ image-based cost
def _hull(points: np.ndarray) -> np.ndarray:
    """Indices of the convex hull (counter-clockwise) of 2-D points, monotone chain."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    if len(order) < 3:
        return order

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[int] = []
    for i in order:
        while len(lower) >= 2 and cross(points[lower[-2]], points[lower[-1]], points[i]) <= 0:
            lower.pop()
        lower.append(int(i))
    upper: list[int] = []
    for i in order[::-1]:
        while len(upper) >= 2 and cross(points[upper[-2]], points[upper[-1]], points[i]) <= 0:
            upper.pop()
        upper.append(int(i))
    return np.array(lower[:-1] + upper[:-1])


_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def box_image_closest(cMw, box: AABB, p, z_near: float = 0.05):
    """Point of the box's image closest to the image point p = (X, Y).

    The box is clipped to z ≥ z_near in the camera frame, its clipped vertices are
    projected and their convex hull is the box's image. Returns (p_i, q_i, inside):
    p_i the closest point of the image's outline, q_i the 3-D camera-frame point of the
    box projecting on it (a vertex or a point of a silhouette edge), ``inside`` True
    when p lies inside the image of the box. None when the box is wholly behind the
    camera.
    """
    corners = to_camera(cMw, box.corners())
    verts = [c for c in corners if c[2] >= z_near]
    for a, b in _EDGES:
        za, zb = corners[a][2], corners[b][2]
        if (za - z_near) * (zb - z_near) < 0:
            s = (z_near - za) / (zb - za)
            verts.append(corners[a] + s * (corners[b] - corners[a]))
    if not verts:
        return None
    v3 = np.array(verts)
    v2 = v3[:, :2] / v3[:, 2:3]
    idx = _hull(v2)
    poly2, poly3 = v2[idx], v3[idx]
    p = np.asarray(p, dtype=float)
    m = len(idx)
    inside = False
    if m >= 3:
        edges = np.roll(poly2, -1, axis=0) - poly2
        rel = p - poly2
        crs = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
        inside = bool(np.all(crs >= 0))
    best = (np.inf, None, None)
    for k in range(m):
        a2, b2 = poly2[k], poly2[(k + 1) % m]
        e = b2 - a2
        ee = float(e @ e)
        s = 0.0 if ee < 1e-18 else float(np.clip((p - a2) @ e / ee, 0.0, 1.0))
        q2 = a2 + s * e
        d = float(np.sum((p - q2) ** 2))
        if d < best[0]:
            a3, b3 = poly3[k], poly3[(k + 1) % m]
            if s <= 0.0:
                q3 = a3
            elif s >= 1.0:
                q3 = b3
            else:
                # the 3-D point of segment a3 b3 whose projection is q2 (perspective)
                dd = b3 - a3
                den_x = dd[0] - q2[0] * dd[2]
                den_y = dd[1] - q2[1] * dd[2]
                if abs(den_x) >= abs(den_y):
                    mu = (q2[0] * a3[2] - a3[0]) / den_x
                else:
                    mu = (q2[1] * a3[2] - a3[1]) / den_y
                q3 = a3 + float(np.clip(mu, 0.0, 1.0)) * dd
            best = (d, q2, q3)
    return best[1], best[2], inside


def _L(xyz) -> np.ndarray:
    """2×6 interaction matrix of the image point of camera-frame xyz (thesis eq 2.6)."""
    return point_interaction(xyz[0] / xyz[2], xyz[1] / xyz[2], xyz[2])


class ImageOcclusion:
    """Image-based occlusion cost (thesis eq 2.21–2.23, after Marchand 98).

    h = ½ α Σ_i exp(−β ‖p − p_i‖²), p the target centre's normalised image point and
    p_i the point of occluder i's image closest to p (:func:`box_image_closest`).

    e2 = Σ_i ∂h_i/∂p · (L_p − L_{q_i}), with ∂h_i/∂p = −α β (p − p_i) exp(−β‖p − p_i‖²)
    (eq 2.23) and L the point interaction matrix (eq 2.6). Eq 2.23 keeps only the
    target's L ("a locally correct approximation"); we add the motion of the
    occluder's physical point q_i, which is exact while q_i stays the closest one
    (it minimises the image distance, so its sliding has no first-order effect).

    Only occluders nearer than the target (some part of the box at a smaller depth)
    count; with ``reach`` (m), only those meeting the view volume grown by ``reach``.

    Extension (not in the thesis, whose cost is flat once the target is hidden): when
    p lies inside the image of an occluder that really cuts the line of sight, the term
    becomes ½ α (2 − exp(−β ‖p − p_i‖²)) with p_i the nearest point of the occluder's
    outline — continuous with the outside term, maximal deep inside, so its gradient
    leads the target's image out through the nearest edge. Inside the image of a box
    that does not cut the line of sight (the target is in front of it) the term is 0.

    ``sweep``: name → velocity callable v(t) of moving occluders; their box is swept
    over the next ``sweep_time`` s (union of the box now and extrapolated), so the cost
    keeps the target's image away from where they are going (prediction (a) in the
    image). ``alpha`` may be a callable ``(cMw, t)`` (risk → gain).
    """

    def __init__(self, target, scene: SceneQuery, alpha: Gain = 1.0, beta: float = 50.0,
                 ignore: Iterable[str] = (), only: Iterable[str] | None = None,
                 reach: float | None = None,
                 sweep: Mapping[str, Callable[[float], np.ndarray]] | None = None,
                 sweep_time: float = 1.0, name: str = "image_occlusion") -> None:
        if not beta > 0:
            raise ValueError(f"beta must be positive, got {beta}")
        self.target = Trajectory.of(target)
        self.scene = scene
        self.alpha = alpha
        self.beta = float(beta)
        self.ignore = set(ignore)
        self.only = None if only is None else set(only)
        self.reach = None if reach is None else float(reach)
        self.sweep = dict(sweep or {})
        self.sweep_time = float(sweep_time)
        self.name = name

    def _terms(self, cMw, t):
        target = self.target.position(t)
        pt = to_camera(cMw, target)
        if pt[2] <= 1e-6:
            return pt, []
        p = pt[:2] / pt[2]
        near = None
        if self.reach is not None:
            near = view_volume(camera_position(cMw), target, self.reach)
        out = []
        for box in self.scene.boxes():
            if box.name in self.ignore or (self.only is not None and box.name not in self.only):
                continue
            if box.name in self.sweep:
                v = np.asarray(self.sweep[box.name](t), dtype=float)
                box = box.union(box.translated(self.sweep_time * v))
            if near is not None and not near.intersects(box):
                continue
            if np.min(to_camera(cMw, box.corners())[:, 2]) >= pt[2]:
                continue  # wholly behind the target: cannot hide it
            r = box_image_closest(cMw, box, p)
            if r is None or r[1] is None:
                continue
            inside = r[2]
            if inside and not box.segment_intersects(camera_position(cMw), target):
                continue  # the target is in front of this box
            out.append((p, r[0], r[1], inside))
        return pt, out

    def cost(self, cMw, t) -> float:
        a = _gain(self.alpha, cMw, t)
        _, terms = self._terms(cMw, t)
        h = 0.0
        for p, pi, _, inside in terms:
            e = np.exp(-self.beta * np.sum((p - pi) ** 2))
            h += 0.5 * a * (2.0 - e if inside else e)
        return float(h)

    def gradient(self, cMw, t) -> np.ndarray:
        a = _gain(self.alpha, cMw, t)
        pt, terms = self._terms(cMw, t)
        g = np.zeros(6)
        if not terms:
            return g
        Lp = _L(pt)
        for p, pi, qi, inside in terms:
            dh_dp = -a * self.beta * (p - pi) * np.exp(-self.beta * np.sum((p - pi) ** 2))
            g += (-dh_dp if inside else dh_dp) @ (Lp - _L(qi))
        return g

    def time_derivative(self, cMw, t) -> np.ndarray:
        """Target motion only (scene snapshot), by central difference in t."""
        h = 1e-4
        return (self.gradient(cMw, t + h) - self.gradient(cMw, t - h)) / (2 * h)


def corridor_fusion(target, scene: SceneQuery, nominal: float, minimum: float,
                    risk: Callable[[np.ndarray, float], float], beta_obstacle: float = 0.05,
                    influence: float = 1.0, alpha_occlusion: Gain = 1.0,
                    beta_occlusion: float = 50.0, weights=(1.0, 1.0, 1.0),
                    ignore: Iterable[str] = (), occlusion_ignore: Iterable[str] = (),
                    reach: float | None = None) -> WeightedSum:
    """Distance (corridor) + obstacle + occlusion fused in one task (thesis §2.5.3.4).

    ``ignore``: objects neither obstacle nor occluder (the target itself);
    ``occlusion_ignore``: objects that are obstacles but cannot hide the target (the
    floor it walks on)."""
    ignore = tuple(ignore)
    return WeightedSum(
        [Corridor(target, nominal, minimum, risk),
         ObstacleAvoidance(scene, beta_obstacle, influence, ignore=ignore),
         ImageOcclusion(target, scene, alpha_occlusion, beta_occlusion,
                        ignore=ignore + tuple(occlusion_ignore), reach=reach)],
        weights, name="corridor_fusion")


# ------------------------------------------------------- a few occluders, in floats
def segment_crosses_box(o, d, box) -> bool:
    """Does the segment o -> o + d cross the box ``(lo0, lo1, lo2, hi0, hi1, hi2)``
    anywhere strictly between its ends (1e-3 of its length from each)?  The one slab
    test, :func:`servo.scene.slab` (Kay & Kajiya 1986), on t in [1e-3, 1 - 1e-3]; with
    its early exit it is faster than the loop it replaced (1.07 vs 1.37 us a call on
    20 000 random segments, the same answers; load 2).  (The line-of-sight test of
    :meth:`OcclusionPredictor._raycast`, for a few boxes a tick.)"""
    return slab(o, d, box, box[3:], 1e-3, 1.0 - 1e-3) is not None


def segment_near_spheres(a, b, spheres) -> bool:
    """Does the segment a -> b pass within r of the centre of any of ``spheres``
    ``(cx, cy, cz, r, ...)``?  (The closest point of the segment to the centre,
    clamped to the segment.)"""
    D0, D1, D2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    dd = D0 * D0 + D1 * D1 + D2 * D2
    dd = dd if dd > 1e-12 else 1e-12
    for s in spheres:
        cx, cy, cz, r = s[0], s[1], s[2], s[3]
        W0, W1, W2 = cx - a[0], cy - a[1], cz - a[2]
        t = (D0 * W0 + D1 * W1 + D2 * W2) / dd
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        c0, c1, c2 = t * D0 - W0, t * D1 - W1, t * D2 - W2
        if c0 * c0 + c1 * c1 + c2 * c2 < r * r:
            return True
    return False


def _min4(a: float, b: float, c: float, d: float) -> float:
    """``min((a, b, c, d))`` of floats without the tuple: a later value replaces the
    kept one only when strictly smaller (builtin min's rule)."""
    if b < a:
        a = b
    if c < a:
        a = c
    return d if d < a else a


def _max4(a: float, b: float, c: float, d: float) -> float:
    """``max((a, b, c, d))`` of floats (builtin max's rule: strictly greater replaces)."""
    if b > a:
        a = b
    if c > a:
        a = c
    return d if d > a else a


def ticks_to_occlusion_few(camera, camera_velocity, target, target_velocity, dt: float,
                           horizon: int, spheres=(), boxes=(), step: int = 1
                           ) -> int | None:
    """Prediction by ray casting the predicted line of sight (thesis §2.5.2.3, as
    :meth:`OcclusionPredictor.ticks_to_occlusion_raycast`) for a few occluders, in
    float arithmetic: for k = step, 2 step, ..., horizon the camera ``camera + k dt
    camera_velocity``, the target ``target + k dt target_velocity`` and every moving
    sphere ``(cx, cy, cz, r, vx, vy, vz)`` at ``c + k dt v`` (prediction (a): moving
    occluders; (b) and (c): the target's and the camera's motions against the static
    ``boxes`` ``(lo0, lo1, lo2, hi0, hi1, hi2)``).  The first k whose segment camera ->
    target passes within a sphere (:func:`segment_near_spheres`) or crosses a box
    (:func:`segment_crosses_box`); None when none does.  Only the occluders that reach
    the box swept by the line of sight over the horizon are tested."""
    c0, c1, c2 = camera
    u0, u1, u2 = camera_velocity
    p0, p1, p2 = target
    w0, w1, w2 = target_velocity
    T = horizon * dt
    # the swept box of the line of sight (the four ends, now and at the horizon): the
    # min / max of each axis's four values as builtin min / max take them (the first
    # of equals kept)
    lo0, lo1, lo2 = _min4(c0, c0 + T * u0, p0, p0 + T * w0), _min4(
        c1, c1 + T * u1, p1, p1 + T * w1), _min4(c2, c2 + T * u2, p2, p2 + T * w2)
    hi0, hi1, hi2 = _max4(c0, c0 + T * u0, p0, p0 + T * w0), _max4(
        c1, c1 + T * u1, p1, p1 + T * w1), _max4(c2, c2 + T * u2, p2, p2 + T * w2)
    near = []
    for s in spheres:
        # each axis's span of the centre over the horizon, a = s + T v: min(s, a) and
        # max(s, a) as builtin min / max take them (a replaces s only when strictly
        # smaller / greater), axis after axis
        r = s[3]
        c = s[0]
        a = c + T * s[4]
        if not ((a if a < c else c) - r <= hi0 and (a if a > c else c) + r >= lo0):
            continue
        c = s[1]
        a = c + T * s[5]
        if not ((a if a < c else c) - r <= hi1 and (a if a > c else c) + r >= lo1):
            continue
        c = s[2]
        a = c + T * s[6]
        if (a if a < c else c) - r <= hi2 and (a if a > c else c) + r >= lo2:
            near.append(s)
    bx = [b for b in boxes if b[3] >= lo0 and b[0] <= hi0 and b[4] >= lo1
          and b[1] <= hi1 and b[5] >= lo2 and b[2] <= hi2]
    if not near and not bx:
        return None
    for k in range(max(1, int(step)), int(horizon) + 1, max(1, int(step))):
        s = k * dt
        a = (c0 + s * u0, c1 + s * u1, c2 + s * u2)
        b = (p0 + s * w0, p1 + s * w1, p2 + s * w2)
        if near and segment_near_spheres(a, b, [(q[0] + s * q[4], q[1] + s * q[5],
                                                 q[2] + s * q[6], q[3]) for q in near]):
            return k
        if bx:
            d = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
            if any(segment_crosses_box(a, d, box) for box in bx):
                return k
    return None
