"""Shot sizes and framing geometry: the film grammar's maths (thesis §5.2.1, Arijon).

A **shot size** is defined, as in thesis §5.2.1 (seed ch 5: "filmer un gros plan revient
à choisir comme primitives deux points correspondant au cou et au sommet de la tête, et
à les positionner respectivement en bas et en haut de l'image désirée"), by **two
anthropometric points** of the subject mapped to **two horizontal frame lines**.  The
lines are fractions of the frame height measured from the top edge (0 = top, 1 =
bottom).  The points are the silhouette extremes of body parts of the actor's visual
model (``human.urdf``'s meshes, decimated as the renderer draws them), so what the
servo aligns is what the film shows:

==================  =====================  =====================  =================
size                top point -> line      bottom point -> line   shows
==================  =====================  =====================  =================
``extreme_close``   eyes -> 0.40           chin -> 0.80           eyes to chin
``close``           skull -> 0.10          chin -> 0.68           head, top of chest
``medium_close``    skull -> 0.10          chin -> 0.45           head to mid-chest
``medium``          skull -> 0.10          chin -> 0.35           head to waist
``medium_long``     skull -> 0.08          chin -> 0.26           head to mid-thigh
``full``            skull -> 0.08          soles -> 0.92          whole body
``long``            skull -> 0.38          soles -> 0.70          body in its space
==================  =====================  =====================  =================

``skull`` is the top of the head part (``middle_head_0``), ``chin`` its bottom,
``eyes`` the centre of the eyeballs (the gaze frame's origin) and ``soles`` the bottom
of the two feet (``*_foot_0``).  From ``close`` to ``medium_long`` the head's height
sets the scale (the head is the part a viewer reads the framing from; its two ends are
always visible, so the lines can be checked on a render); ``full`` and ``long`` span
the whole body.  "Silhouette extreme" = the vertex of the part whose image is highest
(top points) or lowest (bottom points) in the camera's image, so a high or low camera
aligns the edge it really sees.

**Angles** (``eye``, ``high``, ``low``): the elevation of the camera seen from the
subject's head, held by a vertical secondary motion while the two-point task holds
the framing (thesis Fig 5.6): +0 deg, +25 deg (looking down at the subject), -20 deg
(looking up).

**Size classes of any shot** (:func:`classify`): the height in metres that the frame
spans at the subject's depth, compared with each size's nominal span (log scale,
nearest wins) -- so the film report gives a size class to every shot, servoed with
:func:`shot` or not.

Conventions: world z up, cameras x right, y down, z forward (:mod:`director.world`);
normalised image coordinates x = X/Z, y = Y/Z; the frame spans y in
``[-tan(fov/2), tan(fov/2)]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the order of sizes, tightest first (a "class" step is one index)
SIZE_ORDER = ("extreme_close", "close", "medium_close", "medium", "medium_long", "full",
              "long")
ANGLES = {"eye": 0.0, "high": 25.0, "low": -20.0}  # camera elevation seen from the head
SIDES = ("left", "right", "auto")


@dataclass(frozen=True)
class Size:
    """A shot size: ``top`` point on line ``top_line``, ``bottom`` on ``bottom_line``
    (fractions of the frame height from the top edge)."""

    name: str
    top: str
    top_line: float
    bottom: str
    bottom_line: float


SIZES: dict[str, Size] = {s.name: s for s in (
    Size("extreme_close", "skull", 0.03, "neck", 0.97),
    Size("close", "skull", 0.10, "neck", 0.62),
    Size("medium_close", "skull", 0.10, "neck", 0.45),
    Size("medium", "skull", 0.10, "neck", 0.32),
    Size("medium_long", "skull", 0.08, "neck", 0.235),
    Size("full", "skull", 0.08, "soles", 0.92),
    Size("long", "skull", 0.38, "soles", 0.70),
)}

#: anthropometric point -> (body parts, which extreme); "eyes" is the gaze frame origin
POINTS = {"skull": (("middle_head_0",), "top"), "neck": (("middle_thorax_0",), "notch"),
          "soles": (("left_foot_0", "right_foot_0"), "bottom"), "eyes": ((), "centre")}

#: heights above the soles (m) of the points on human.urdf standing at rest (measured
#: by :func:`rest_heights`); used to size shots before any servoing and by classify()
REST = {"skull": 1.787, "neck": 1.600, "eyes": 1.654, "soles": 0.0}


def frame_span(size: Size) -> float:
    """Height (m) the frame spans at the subject for ``size`` (standing subject)."""
    d = REST[size.bottom] - REST[size.top]
    return abs(d) / (size.bottom_line - size.top_line)


SPANS = {n: frame_span(s) for n, s in SIZES.items()}


def size_of(name) -> Size:
    """The size called ``name`` (ValueError with the list otherwise)."""
    if not isinstance(name, str) or name not in SIZES:
        raise ValueError(f"unknown shot size {name!r}; sizes: {', '.join(SIZE_ORDER)}")
    return SIZES[name]


def classify(span_m: float) -> str:
    """The size class of a frame spanning ``span_m`` metres at its subject (nearest
    nominal span on a log scale)."""
    if not math.isfinite(span_m) or span_m <= 0:
        return "unknown"
    return min(SIZE_ORDER, key=lambda n: abs(math.log(span_m / SPANS[n])))


def line_y(line: float, tan_half: float) -> float:
    """Normalised image y of a frame line (fraction of the height from the top)."""
    return (2.0 * line - 1.0) * tan_half


# --------------------------------------------------------------------------- anthropometry


class Anthropometry:
    """Silhouette points of a humanoid's visual model (see the module docstring).

    Built once per humanoid model; :meth:`points` poses the parts at configuration
    ``q`` (Pinocchio geometry placements) and maps them to the world with the agent's
    ``to_world`` (:data:`director.agents.H2W_R` and the ground offset)."""

    def __init__(self, humanoid):
        from servo.humanoid.body import BodyPlacements

        self.h = humanoid
        self.body = BodyPlacements(humanoid)  # its own kinematics data
        self.index = {p.name: i for i, p in enumerate(self.body.parts)}
        self.verts: dict[str, np.ndarray] = {}
        self.normals: dict[str, np.ndarray] = {}
        for _pt, (parts, _w) in POINTS.items():
            for p in parts:
                if p not in self.verts:
                    self.verts[p], self.normals[p] = _part_vertices(
                        self.body.parts[self.index[p]])
        # the neck: the collar's front point (the suprasternal notch), a vertex of the
        # thorax fixed in the body -- the front-most of its top 3 cm at rest
        self.body.update(self.h.q_neutral)
        M = self.body.part_poses()[self.index["middle_thorax_0"]]
        vh = self.verts["middle_thorax_0"] @ M[:3, :3].T + M[:3, 3]  # X fwd, Y up
        top = vh[:, 1] >= vh[:, 1].max() - 0.03
        self.notch = int(np.flatnonzero(top)[np.argmax(vh[top, 0])])

    def part_world(self, agent, q=None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World vertices and normals (n, 3) of every part used by a point, at
        configuration q (:class:`servo.humanoid.body.BodyPlacements`)."""
        q = agent.q if q is None else q
        self.body.update(q)
        poses = self.body.part_poses()
        out = {}
        R_h2w, off = _h2w(agent)
        for p, v in self.verts.items():
            M = poses[self.index[p]]
            R = R_h2w @ M[:3, :3]
            out[p] = (v @ R.T + (R_h2w @ M[:3, 3] + off), self.normals[p] @ R.T)
        return out

    def points(self, agent, cMw: np.ndarray | None = None, q=None) -> dict[str, np.ndarray]:
        """World positions of the anthropometric points.  With a camera (``cMw``) the
        top / bottom points are the silhouette extremes seen by that camera among the
        vertices facing it (a vertex on the far side of a part is hidden by the part
        itself, or by the head for the collar's back); without, the extremes along the
        world's up axis."""
        parts = self.part_world(agent, q)
        out = {}
        for name, (pnames, which) in POINTS.items():
            if which == "centre":
                out[name] = agent.head()
                continue
            if which == "notch":
                notch = parts[pnames[0]][0][self.notch].copy()
                out[name] = notch
                continue
            v = np.concatenate([parts[p][0] for p in pnames])
            if cMw is not None:
                nrm = np.concatenate([parts[p][1] for p in pnames])
                c = -cMw[:3, :3].T @ cMw[:3, 3]
                keep = np.einsum("ij,ij->i", nrm, v - c) < 0.0
                if keep.any():
                    v = v[keep]
            if cMw is None:
                key = v[:, 2]
                i = int(np.argmax(key)) if which == "top" else int(np.argmin(key))
            else:
                pc = v @ cMw[:3, :3].T + cMw[:3, 3]
                z = np.where(pc[:, 2] > 1e-6, pc[:, 2], np.inf)
                y = pc[:, 1] / z
                y = np.where(np.isfinite(z), y, np.nan)
                if np.all(np.isnan(y)):
                    key = v[:, 2]
                    i = int(np.argmax(key)) if which == "top" else int(np.argmin(key))
                else:
                    i = int(np.nanargmin(y)) if which == "top" else int(np.nanargmax(y))
            out[name] = v[i].copy()
        return out


def _image_x(v: np.ndarray, cMw: np.ndarray) -> np.ndarray:
    pc = v @ cMw[:3, :3].T + cMw[:3, 3]
    return pc[:, 0] / np.maximum(pc[:, 2], 1e-6)


def _h2w(agent):
    from director.humanoid_agent import H2W_R

    return H2W_R, np.array([0.0, 0.0, agent.ground])


_VERTS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _part_vertices(part) -> tuple[np.ndarray, np.ndarray]:
    """The vertices and vertex normals of a body part's mesh, decimated as the renderer draws it
    (:data:`director.engine.ACTOR_FACES`), in the part's frame.  Kept on disk between runs
    (:mod:`director.disk_cache`: a story's first tick then imports no trimesh)."""
    from director import disk_cache
    from director.actor_body import ACTOR_FACES

    key = (part.mesh_path, tuple(np.round(part.mesh_scale, 6)))
    if key not in _VERTS:

        def build():
            import trimesh

            m = trimesh.load(part.mesh_path, force="mesh")
            m.apply_scale(np.asarray(part.mesh_scale, dtype=float))
            if len(m.faces) > ACTOR_FACES:
                m = m.simplify_quadric_decimation(face_count=ACTOR_FACES)
            return {"vertices": np.asarray(m.vertices, dtype=float).copy(),
                    "normals": np.asarray(m.vertex_normals, dtype=float).copy()}

        disk_key = (disk_cache.file_stamp(part.mesh_path), key[1], ACTOR_FACES,
                    disk_cache.versions("trimesh", "fast_simplification", "numpy"))
        a = disk_cache.arrays("part-vertices", disk_key, build)
        _VERTS[key] = (a["vertices"], a["normals"])
    return _VERTS[key]


_ANTHRO: dict[int, Anthropometry] = {}


def anthropometry(humanoid) -> Anthropometry:
    """The (cached) :class:`Anthropometry` of a humanoid model."""
    a = _ANTHRO.get(id(humanoid))
    if a is None or a.h is not humanoid:
        a = _ANTHRO[id(humanoid)] = Anthropometry(humanoid)
    return a


# --------------------------------------------------------------------------- placement


def shot_placement(top_w: np.ndarray, bottom_w: np.ndarray, facing: np.ndarray,
                   size: Size, fov_deg: float, elevation_deg: float,
                   azimuth_deg: float, x_line: float = 0.0) -> np.ndarray:
    """A look-from pose that frames the two points of ``size`` (thesis Annex A
    placement, solved so that the servo starts settled): the camera looks at the
    subject from ``azimuth_deg`` (counter-clockwise from the subject's ``facing``
    direction, horizontal) and ``elevation_deg`` (seen from the top point), level, at
    the distance where the two points span the two lines (pinhole: span / distance =
    (bottom_line - top_line) * 2 tan(fov/2), points taken as at one depth), the point
    between them on the image row between the lines, ``x_line`` (normalised image x)
    the subject's horizontal place.  Returns wMc."""

    th = math.tan(math.radians(fov_deg) / 2)
    top_w, bottom_w = np.asarray(top_w, float), np.asarray(bottom_w, float)
    span = abs(float(top_w[2] - bottom_w[2]))
    frac = (size.bottom_line - size.top_line) * 2 * th
    el = math.radians(elevation_deg)
    dist = span * math.cos(el) / max(frac, 1e-6) if span > 1e-6 else 1.0
    f = np.asarray(facing, float).copy()
    f[2] = 0.0
    f = f / max(np.linalg.norm(f), 1e-9)
    az = math.radians(azimuth_deg)
    c, s = math.cos(az), math.sin(az)
    u = np.array([c * f[0] - s * f[1], s * f[0] + c * f[1], 0.0])  # subject -> camera
    # the image row (normalised y) where the middle of the points should be
    mid_line = line_y(0.5 * (size.top_line + size.bottom_line), th)
    mid = 0.5 * (top_w + bottom_w)
    eye = mid + dist * (math.cos(el) * u + math.sin(el) * np.array([0, 0, 1.0]))
    return framing_pose(eye, mid, mid_line, x_line)


def framing_pose(eye, mid, mid_y: float, x: float = 0.0) -> np.ndarray:
    """The level pose at ``eye`` that sees the point ``mid`` at normalised image
    coordinates (``x``, ``mid_y``): look at it (Annex A), then tilt by atan(mid_y) (a
    point to show below the centre makes the camera look up) and pan by atan(x)."""
    from director.world import look_at

    pose, _ = look_at(np.asarray(eye, float), np.asarray(mid, float))
    pitch = math.atan(mid_y)
    yaw = math.atan(x)
    Rx = np.array([[1, 0, 0], [0, math.cos(pitch), -math.sin(pitch)],
                   [0, math.sin(pitch), math.cos(pitch)]])
    Ry = np.array([[math.cos(yaw), 0, -math.sin(yaw)], [0, 1, 0],
                   [math.sin(yaw), 0, math.cos(yaw)]])
    out = pose.copy()
    out[:3, :3] = pose[:3, :3] @ Ry @ Rx
    return out


def line_side(a_xy, b_xy, c_xy) -> float:
    """Side of point c with respect to the oriented line a -> b (the line of interest
    / action, 180-degree rule): +1 left, -1 right, 0 on it (within 1e-9)."""
    a, b, c = (np.asarray(v, float)[:2] for v in (a_xy, b_xy, c_xy))
    cr = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return 0.0 if abs(cr) < 1e-9 else math.copysign(1.0, cr)


def rest_heights(humanoid=None) -> dict[str, float]:
    """Measure :data:`REST`: the points' heights above the soles, standing at rest."""
    from servo.humanoid.model import load_humanoid

    h = humanoid or load_humanoid()
    an = anthropometry(h)

    class _A:  # a resting agent at the origin, soles on z = 0
        q = h.q_neutral.copy()
        ground = 0.0

        def head(self):
            from director.humanoid_agent import H2W_R

            return H2W_R @ h.eyes_pose(self.q)[:3, 3]

    pts = an.points(_A())
    z0 = pts["soles"][2]
    return {k: round(float(v[2] - z0), 3) for k, v in pts.items()}


__all__ = ["SIZES", "SIZE_ORDER", "ANGLES", "SIDES", "Size", "size_of", "classify",
           "frame_span", "line_y", "Anthropometry", "anthropometry", "shot_placement",
           "line_side", "rest_heights", "REST", "SPANS"]
