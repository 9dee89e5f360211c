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
``extreme_close``   skull -> 0.03          neck -> 0.97           the head fills it
``close``           skull -> 0.10          neck -> 0.62           head, top of chest
``medium_close``    skull -> 0.10          neck -> 0.45           head to mid-chest
``medium``          skull -> 0.10          neck -> 0.32           head to waist
``medium_long``     skull -> 0.08          neck -> 0.235          head to mid-thigh
``full``            skull -> 0.08          soles -> 0.92          whole body
``long``            skull -> 0.38          soles -> 0.70          body in its space
==================  =====================  =====================  =================

(the values of :data:`SIZES`).  ``skull`` is the top of the head part
(``middle_head_0``), ``neck`` the collar's front -- the suprasternal notch of the
thorax part (``middle_thorax_0``) -- and ``soles`` the bottom of the two feet
(``*_foot_0``); ``eyes`` (the centre of the eyeballs, the gaze frame's origin) is a
point of :data:`POINTS` no size uses.  From ``extreme_close`` to ``medium_long`` the
skull-to-neck height sets the scale (the head is the part a viewer reads the framing
from; both ends are always visible, so the lines can be checked on a render);
``full`` and ``long`` span the whole body.  "Silhouette extreme" = the vertex of the
part whose image is highest (top points) or lowest (bottom points) in the camera's
image, so a high or low camera aligns the edge it really sees.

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

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from director.world import ACTOR_FACES, H2W_R
from servo.se3 import look_at_pose as look_at

if TYPE_CHECKING:
    from servo.humanoid.body import VisualPart
    from servo.humanoid.model import Humanoid


class Posed(Protocol):
    """What the anthropometry reads of an actor: its configuration ``q``, the height
    of its ground (m) and its eyes' world position (:class:`director.humanoid_agent.
    HumanoidAgent` is one)."""

    q: np.ndarray
    ground: float

    def head(self) -> np.ndarray: ...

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


#: the eyeballs' centres stand this far (m, at scale 1) in front of the eyes frame's
#: origin, along the eye socket's forward axis (director.actor_body.ActorBody.EYE_OFFSET
#: z; checked equal by tests/test_film_dialogue.py): the face a viewer reads.  0: the
#: rendered eyeballs are centred on the kinematic eyes (they stood 35 mm in front of the
#: face mesh, floating beside the head in over-the-shoulder shots)
FACE_FORWARD = 0.0


def face_point(agent: Any) -> np.ndarray:
    """World position of the face: the middle of the two eyeballs (the eyes frame with
    the eye joints at 0 -- the socket, fixed in the head -- moved :data:`FACE_FORWARD`
    forward, scaled with the actor).  Kept for the configuration's bits (every shot on a
    third asks for it each tick)."""
    key = (agent.q.tobytes(), float(agent.ground))
    hit = getattr(agent, "_face_cache", None)
    if hit is not None and hit[0] == key:
        return hit[1].copy()
    from servo.humanoid.model import EYE_JOINTS, HumanoidError

    h = agent.h
    q = np.array(agent.q, dtype=float)
    for j in EYE_JOINTS:
        try:
            q[h.q_index(j)] = 0.0
        except HumanoidError:  # a model without eye joints: the eyes frame is the socket
            pass
    M = h.eyes_pose(q)
    fwd = H2W_R @ M[:3, 2]
    p = agent.to_world(M[:3, 3]) + FACE_FORWARD * float(getattr(h, "scale", 1.0)) * fwd
    agent._face_cache = (key, p)
    return p.copy()


def frame_span(size: Size) -> float:
    """Height (m) the frame spans at the subject for ``size`` (standing subject)."""
    d = REST[size.bottom] - REST[size.top]
    return abs(d) / (size.bottom_line - size.top_line)


SPANS = {n: frame_span(s) for n, s in SIZES.items()}


def size_of(name: object) -> Size:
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
    ``to_world`` (:data:`director.world.H2W_R` and the ground offset)."""

    def __init__(self, humanoid: Humanoid) -> None:
        from servo.humanoid.body import (
            PartPlacements,
            PartPose,
            VisualPart,
            placement_of,
        )

        self.h = humanoid
        # its own kinematics data; the parts a point uses: mesh, scale, parent joint and
        # placement (from the disk cache of :func:`_part_table`: building the URDF's
        # visual model is ~0.6 s of a story's start-up)
        self._pose = PartPose(humanoid)
        table = _part_table(humanoid, sorted({p for ps, _w in POINTS.values() for p in ps}))
        self.verts: dict[str, np.ndarray] = {}
        self.normals: dict[str, np.ndarray] = {}
        self._placement: dict[str, tuple] = {}
        for _pt, (parts, _w) in POINTS.items():
            for p in parts:
                if p not in self.verts:
                    mesh, scale, joint, placement = table[p]
                    self.verts[p], self.normals[p] = _part_vertices(
                        VisualPart(p, mesh, scale))
                    self._placement[p] = (joint, placement_of(placement))
        # the neck: the collar's front point (the suprasternal notch), a vertex of the
        # thorax fixed in the body -- the front-most of its top 3 cm at rest
        M = self._pose.homogeneous(self.h.q_neutral, *self._placement["middle_thorax_0"])
        vh = self.verts["middle_thorax_0"] @ M[:3, :3].T + M[:3, 3]  # X fwd, Y up
        top = vh[:, 1] >= vh[:, 1].max() - 0.03
        self.notch = int(np.flatnonzero(top)[np.argmax(vh[top, 0])])
        # every part's vertices then every part's normals, in one (2n, 3) array: one
        # product places them all (:meth:`_placed`); a point's parts are consecutive
        # rows (the soles: both feet), so a point's vertices are a slice
        # (the collar's part is not: its one point, the notch, is placed alone)
        self._notch_part = POINTS["neck"][0][0]
        self._order = [p for p in self.verts if p != self._notch_part]
        self._notch_local = self.verts[self._notch_part][self.notch].copy()
        counts = [len(self.verts[p]) for p in self._order]
        starts = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        n = int(starts[-1])
        self._n = n
        self._rows = {p: (int(starts[i]), int(starts[i + 1])) for i, p in enumerate(self._order)}
        self._vn = np.concatenate([self.verts[p] for p in self._order]
                                  + [self.normals[p] for p in self._order])
        part = np.concatenate([np.full(c, i) for i, c in enumerate(counts)] * 2)
        k = len(self._order)
        # the row's own part's 3 columns of the (2n, 3k) product
        self._take = (np.arange(2 * n)[:, None] * (3 * k) + 3 * part[:, None]
                      + np.arange(3)[None, :]).reshape(-1)
        self._part_of = part[:n]
        for name, (parts, which) in POINTS.items():  # (the search's spans need it)
            if parts and which != "notch":
                r = [self._rows[p] for p in parts]
                if any(a[1] != b[0] for a, b in zip(r, r[1:])):
                    raise AssertionError(f"the parts of {name} are not consecutive")
        # the search in the parts' own frames (:meth:`_search`): each part's vertices
        # (v, 1) then its normals (n, -n.v), homogeneous, a (k, 2m, 4) stack (m the
        # largest part's count; a smaller part padded with copies of its first vertex,
        # which come after it: never the first of equals), multiplied by each part's
        # camera-frame pose and world height row at once
        counts = [len(self.verts[p]) for p in self._order]
        m = max(counts)
        X = np.empty((k, 2 * m, 4))
        pad_to_v = np.empty(k * m, dtype=np.intp)
        for j, p in enumerate(self._order):
            r0, r1 = self._rows[p]
            rows = np.concatenate([np.arange(r0, r1), np.full(m - (r1 - r0), r0)])
            v, nrm = self._vn[:n][rows], self._vn[n:][rows]
            X[j, :m, :3], X[j, :m, 3] = v, 1.0
            X[j, m:, :3], X[j, m:, 3] = nrm, -np.einsum("ij,ij->i", nrm, v)
            pad_to_v[j * m:(j + 1) * m] = rows
        X.flags.writeable = False
        self._vh, self._m = X, m
        #: the stack transposed, (k, 4, 2m): the search's right-hand side (:meth:`_search`)
        self._vhT = np.ascontiguousarray(X.transpose(0, 2, 1))
        self._vhT.flags.writeable = False
        # (_world_vertex's floats: each part's local vertices, the stack's rows' vertex)
        self._v0_list = [tuple(v) for v in self._vn[:n].tolist()]
        self._pad_to_v_list = pad_to_v.tolist()
        #: each top / bottom point's parts in the stack: (first, last + 1, top?)
        self._spans: dict[str, tuple[int, int, bool]] = {}
        for name, (parts, which) in POINTS.items():
            if parts and which != "notch":
                js = [self._order.index(p) for p in parts]
                self._spans[name] = (js[0], js[-1] + 1, which == "top")
        # each point's ratio where none is found: +inf for a top point, -inf for a bottom
        self._fars = np.full((k, m), math.nan)
        for a, b, top in self._spans.values():
            self._fars[a:b] = math.inf if top else -math.inf
        self._fars.flags.writeable = False
        #: the (joint, placement) of every part placed by :meth:`_frames`, in order
        self._frame_parts = [self._placement[p] for p in self._order + [self._notch_part]]
        self._part_poses = PartPlacements(humanoid, self._frame_parts)
        self._parts_cache: dict[tuple, dict] = {}
        self._h2w4 = np.eye(4)  # the humanoid frame to the world's (the ground's height set)
        self._h2w4[:3, :3] = H2W_R

    def _frames(self, agent: Posed, q: np.ndarray | None = None) -> dict:
        """This configuration's entry (kept for the last few configurations, keyed on
        the configuration's and the ground's bits: every camera's shot on a subject asks
        for the same tick's): the world rotations ``R`` (k, 3, 3) and positions ``t``
        (k, 3) of the parts a point uses (``oMi[parent] * placement``, Pinocchio's own
        ``updateGeometryPlacements`` product), the collar's (the neck's notch placed
        from it on demand, :meth:`_notch`); results derived from them are kept in the
        entry (the points' search never places a vertex in the world: :meth:`_search`;
        the parts' world vertices are placed on demand, :meth:`_placed`)."""
        q = agent.q if q is None else q
        key = ((q if type(q) is np.ndarray and q.dtype == np.float64
                else np.asarray(q, dtype=float)).tobytes(), float(agent.ground))
        hit = self._parts_cache.get(key)
        if hit is not None:
            return hit
        M = self._part_poses.homogeneous(q)  # oMi[joint] * placement of each part
        # (k + 1, 4, 4) the parts' world poses: the humanoid frame's axes to the world's
        # (H2W_R: a signed permutation, exact) and the ground's height -- R_h2w R and
        # R_h2w t + ground, bit for bit
        H = self._h2w4
        H[2, 3] = float(agent.ground)
        W = H @ M
        # (the neck's notch is placed when a point asks for it: :meth:`_notch`)
        out = {"W": W[:-1], "R": W[:-1, :3, :3], "t": W[:-1, :3, 3],
               "collar": (W[-1, :3, :3], W[-1, :3, 3])}
        if len(self._parts_cache) >= 8:
            self._parts_cache.pop(next(iter(self._parts_cache)))
        self._parts_cache[key] = out
        return out

    def _notch(self, entry: dict) -> np.ndarray:
        """The world position of the neck's notch in a configuration's entry of
        :meth:`_frames` (read-only; placed once, on the first point that asks)."""
        notch = entry.get("notch")
        if notch is None:
            R, t = entry["collar"]
            notch = entry["notch"] = R @ self._notch_local + t
            notch.flags.writeable = False
        return notch

    def _placed(self, agent: Posed, q: np.ndarray | None = None) -> tuple:
        """This configuration's world vertices ``V`` (n, 3), normals ``N`` (n, 3),
        ``n.v`` per vertex of every part a point uses, and the entry of
        :meth:`_frames` -- read-only arrays, all in one matrix product."""
        entry = self._frames(agent, q)
        return self._all(entry) + (entry,)

    def _all(self, entry: dict) -> tuple:
        """(V, N, n.v) of every part a point uses in a configuration's entry of
        :meth:`_frames` (placed once, in one product, and kept in the entry)."""
        got = entry.get("all")
        if got is None:
            R, t = entry["R"], entry["t"]
            n = self._n
            # row i, columns 3k..3k+2 of vn @ [R_0^T | R_1^T | ...]: R_k v_i for i in part k
            W = (self._vn @ R.transpose(2, 0, 1).reshape(3, -1)).reshape(-1)[self._take]
            W = W.reshape(2 * n, 3)
            V, N = W[:n], W[n:]
            V += t[self._part_of]
            nv = np.einsum("ij,ij->i", N, V)
            for arr in (V, N, nv):
                arr.flags.writeable = False
            got = entry["all"] = (V, N, nv)
        return got

    def part_world(self, agent: Posed, q: np.ndarray | None = None
                   ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World vertices and normals (n, 3) of every part used by a point, at
        configuration q (:class:`servo.humanoid.body.BodyPlacements`), read-only
        (:meth:`_placed`)."""
        V, N, _nv, _d = self._placed(agent, q)
        out = {p: (V[a:b], N[a:b]) for p, (a, b) in self._rows.items()}
        # the collar's part, placed whole on demand (the points use its notch alone)
        M = self._pose.homogeneous(agent.q if q is None else q, *self._placement[self._notch_part])
        R_h2w, off = _h2w(agent)
        R = R_h2w @ M[:3, :3]
        out[self._notch_part] = (self.verts[self._notch_part] @ R.T + (R_h2w @ M[:3, 3] + off),
                                 self.normals[self._notch_part] @ R.T)
        return {p: out[p] for p in self.verts}

    def points(self, agent: Posed, cMw: np.ndarray | None = None,
               q: np.ndarray | None = None,
               names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """World positions of the anthropometric points (``names``: only those; default
        all of :data:`POINTS`).  With a camera (``cMw``) the top / bottom points are the
        silhouette extremes seen by that camera among the vertices facing it (a vertex
        on the far side of a part is hidden by the part itself, or by the head for the
        collar's back: ``n.v < n.c``, c the camera's centre); without, the extremes
        along the world's up axis.  Every top / bottom point is searched at once, in
        the parts' own frames (:meth:`_search`); a point's position does not depend on
        which other points are asked with it."""
        names = tuple(POINTS if names is None else names)
        got = self.points_f(agent, None if cMw is None else cMw.tolist(), names, q)
        return {name: np.array(p) for name, p in zip(names, got)}

    def points_f(self, agent: Posed, cMw_rows: list | tuple | None,
                 names: Iterable[str], q: np.ndarray | None = None
                 ) -> list[tuple[float, ...]]:
        """The points ``names`` of :meth:`points` as float triples, in the order asked
        (the same values): ``cMw_rows`` the camera's pose rows as floats (its first three
        rows are read; None: the extremes along up).  The hot path of the shots, without
        an array made or read per top / bottom point."""
        entry = self._frames(agent, q)
        found = None
        out = []
        for name in names:
            which = POINTS[name][1]
            if which == "centre":
                out.append(tuple(np.asarray(agent.head(), dtype=float).tolist()))
            elif which == "notch":
                out.append(tuple(self._notch(entry).tolist()))
            else:
                if found is None:
                    found = (self._search(entry, cMw_rows) if cMw_rows is not None
                             else self._up_extremes(entry))
                out.append(self._world_vertex(entry, found[name]))
        return out

    def _world_vertex(self, entry: dict, i: int) -> tuple[float, float, float]:
        """The world position of the stack's vertex ``i`` (:attr:`_vh`'s row i % m of
        part i // m): its part's ``R v + t``, in floats (the parts' poses as lists, kept
        in the configuration's entry)."""
        (a0, a1, a2, a3), (b0, b1, b2, b3), (g0, g1, g2, g3), _ = \
            self._pose_rows(entry)[i // self._m]
        v0, v1, v2 = self._v0_list[self._pad_to_v_list[i]]
        return (a0 * v0 + a1 * v1 + a2 * v2 + a3, b0 * v0 + b1 * v1 + b2 * v2 + b3,
                g0 * v0 + g1 * v1 + g2 * v2 + g3)

    @staticmethod
    def _pose_rows(entry: dict) -> list:
        """The parts' world poses of a configuration's entry as nested lists of floats
        (made once, kept in the entry)."""
        rows = entry.get("W_list")
        if rows is None:
            rows = entry["W_list"] = entry["W"].tolist()
        return rows

    def _up_extremes(self, entry: dict) -> dict[str, int]:
        """The stack's vertex of every top / bottom point highest / lowest in the world
        (the first of equals), kept in the configuration's entry: the world heights
        ``W[2] . (v, 1)`` of each part's vertices, one batched product."""
        got = entry.get("up")
        if got is None:
            m = self._m
            z = (self._vh[:, :m] @ entry["W"][:, 2, :, None])[:, :, 0]
            got = entry["up"] = {
                name: a * m + int(z[a:b].argmax() if top else z[a:b].argmin())
                for name, (a, b, top) in self._spans.items()}
        return got

    def _search(self, entry: dict, cMw: list | tuple) -> dict[str, int]:
        """The stack's vertex of every top / bottom point seen by the camera of pose rows
        ``cMw`` (floats, its first three rows read; :meth:`points`), searched in the
        parts' own frames: one batched product of each part's facing row and its pose's
        rows 1, 2 in the camera frame, ``cMw W`` (a vertex's camera y, z), with the
        transposed stack (:attr:`_vhT`): a vertex faces the camera when ``n . v < n .
        c_k``, ``c_k = R^T (c - t)`` the camera's centre c in the part's frame (``n_w .
        v_w < n_w . c`` with ``n_w = R n, v_w = R v + t``) -- no vertex placed in the
        world but the extremes found.  The extreme of ``y / z`` (the minimum for a top
        point, the maximum for a bottom one; the first of equals) among the vertices
        facing the camera in front of it; none there (the product again with the world
        height row): the extreme along up of those facing, or of every vertex in front,
        or of every vertex."""
        # each part's three rows, in floats (a dozen small numpy calls cost more): its
        # facing row (-c_k, -1), -c_k = R^T (t - c), and rows 1, 2 of its pose in the
        # camera frame, cMw W (a vertex's camera y, z)
        rows = self._pose_rows(entry)
        (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2) = cMw[:3]
        c0, c1, c2 = (-(r00 * t0 + r10 * t1 + r20 * t2), -(r01 * t0 + r11 * t1 + r21 * t2),
                      -(r02 * t0 + r12 * t1 + r22 * t2))
        flat: list[float] = []
        for (a0, a1, a2, a3), (b0, b1, b2, b3), (g0, g1, g2, g3), _ in rows:
            d0, d1, d2 = a3 - c0, b3 - c1, g3 - c2
            flat += (a0 * d0 + b0 * d1 + g0 * d2, a1 * d0 + b1 * d1 + g1 * d2,
                     a2 * d0 + b2 * d1 + g2 * d2, -1.0,
                     r10 * a0 + r11 * b0 + r12 * g0, r10 * a1 + r11 * b1 + r12 * g1,
                     r10 * a2 + r11 * b2 + r12 * g2, r10 * a3 + r11 * b3 + r12 * g3 + t1,
                     r20 * a0 + r21 * b0 + r22 * g0, r20 * a1 + r21 * b1 + r22 * g1,
                     r20 * a2 + r21 * b2 + r22 * g2, r20 * a3 + r21 * b3 + r22 * g3 + t2)
        vT = self._vhT
        k = len(rows)
        m = self._m
        P = np.array(flat).reshape(k, 3, 4) @ vT  # (k, 3, 2m)
        y, z = P[:, 1, :m], P[:, 2, :m]
        keep = P[:, 0, m:] < 0.0  # n . v - n . c_k < 0: facing the camera
        front = z > 1e-6
        fars = self._fars
        r = fars.copy()
        np.divide(y, z, out=r, where=keep & front)
        out = {}
        fr = r.reshape(-1)
        for name, (a, b, top) in self._spans.items():
            rs = r[a:b]
            i = int(rs.argmin()) if top else int(rs.argmax())
            if fr[a * m + i] == (math.inf if top else -math.inf):  # none found there
                kg, fg = keep[a:b].ravel(), front[a:b].ravel()
                # the vertices' world heights: the parts' height rows with the stack
                hz = np.array([row[2] for row in rows[a:b]])[:, None, :]
                zw = (hz @ vT[a:b, :, :m])[:, 0].ravel()
                if kg.any():  # none in front: the extreme along up of those facing
                    sel = np.flatnonzero(kg)
                    i = int(sel[np.argmax(zw[sel]) if top else np.argmin(zw[sel])])
                elif fg.any():  # no vertex faces the camera: every vertex in front of it
                    rr = np.divide(y[a:b].ravel(), z[a:b].ravel(),
                                   out=np.full(fg.shape, float(fars[a, 0])), where=fg)
                    i = int(rr.argmin()) if top else int(rr.argmax())
                else:  # nothing in front: the extreme along up
                    i = int(np.argmax(zw)) if top else int(np.argmin(zw))
            out[name] = a * m + i
        return out


def _image_x(v: np.ndarray, cMw: np.ndarray) -> np.ndarray:
    pc = v @ cMw[:3, :3].T + cMw[:3, 3]
    return pc[:, 0] / np.maximum(pc[:, 2], 1e-6)


def _h2w(agent: Posed) -> tuple[np.ndarray, np.ndarray]:

    return H2W_R, np.array([0.0, 0.0, agent.ground])


def _part_table(humanoid: Humanoid, names: Sequence[str]
                ) -> dict[str, tuple[str, tuple, int, np.ndarray]]:
    """name -> (mesh path, mesh scale, parent joint id, placement 4x4) of the visual
    parts ``names`` of a humanoid: read from the URDF's visual model, kept on disk
    between runs (``~/.cache/director``, the file named after the URDF's bytes, the
    model's joint names, its scale and Pinocchio's version, written atomically), the placements
    read back bit for bit."""
    import json
    import os

    from servo.humanoid.body import PINOCCHIO_VERSION, visual_part_table

    folder = _cache_folder()
    path = None
    if folder is not None:
        try:
            seed = Path(humanoid.urdf_path).read_bytes()
        except OSError:
            seed = None
        if seed is not None:
            import hashlib

            seed += repr((humanoid.joint_names, PINOCCHIO_VERSION, tuple(names),
                          "parts-1", float(getattr(humanoid, "scale", 1.0)))).encode()
            path = folder / f"parts-{hashlib.sha256(seed).hexdigest()[:20]}.json"
            try:
                raw = json.loads(path.read_text(encoding="utf-8"))
                table = {n: (str(m), tuple(float(v) for v in sc), int(j),
                             np.array(pl, dtype=np.float64).reshape(4, 4))
                         for n, (m, sc, j, pl) in raw.items()}
                # the mesh paths are absolute: a table written from another install
                # (another clone's .venv, since removed) is rebuilt, never trusted
                if all(Path(m).is_file() for m, _sc, _j, _pl in table.values()):
                    return table
            except (OSError, ValueError, TypeError, KeyError):
                pass
    out = visual_part_table(humanoid, names)
    if path is not None:
        # repr of a float reads back the same float: json keeps the bits
        text = json.dumps({n: [m, list(sc), j, pl.reshape(-1).tolist()]
                           for n, (m, sc, j, pl) in out.items()})
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.partial")
        try:
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, path)
        except OSError:
            tmp.unlink(missing_ok=True)
    return out


def _cache_folder() -> Path | None:
    """The per-user cache folder of the director (``$XDG_CACHE_HOME/director`` or
    ``~/.cache/director``), None when it cannot be made or written."""
    import os

    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(base) / "director"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not os.access(folder, os.W_OK):
            return None
    except OSError:
        return None
    return folder


_VERTS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _part_vertices(part: VisualPart) -> tuple[np.ndarray, np.ndarray]:
    """The vertices and vertex normals of a body part's mesh, decimated as the renderer draws it
    (:data:`director.world.ACTOR_FACES`), in the part's frame.  Kept in memory, and on
    disk between runs (:func:`_verts_cache_file`: trimesh's import and the decimation
    are most of a story's start-up), the arrays read back bit for bit."""
    key = (part.mesh_path, tuple(np.round(part.mesh_scale, 6)))
    if key not in _VERTS:
        path = _verts_cache_file(part.mesh_path, key[1])
        if path is not None:
            try:
                with np.load(path, allow_pickle=False) as z:
                    _VERTS[key] = (z["vertices"].copy(), z["normals"].copy())
                return _VERTS[key]
            except (OSError, KeyError, ValueError):
                pass
        import trimesh


        m: Any = trimesh.load(part.mesh_path, force="mesh")  # a Trimesh (force="mesh")
        m.apply_scale(np.asarray(part.mesh_scale, dtype=float))
        if len(m.faces) > ACTOR_FACES:
            m = m.simplify_quadric_decimation(face_count=ACTOR_FACES)
        _VERTS[key] = (np.asarray(m.vertices, dtype=np.float64).copy(),
                       np.asarray(m.vertex_normals, dtype=np.float64).copy())
        if path is not None:
            _write_verts(path, *_VERTS[key])
    return _VERTS[key]


def _verts_cache_file(mesh_path: str, scale: tuple) -> Path | None:
    """The disk cache of a part's decimated vertices: a per-user cache folder
    (``$XDG_CACHE_HOME/director`` or ``~/.cache/director``), the file named after the
    mesh's bytes, its scale, the face budget and the versions of trimesh and
    fast-simplification (a changed mesh or library never reads stale vertices).  None
    (no cache) when the mesh cannot be read or no such folder can be made."""
    import hashlib

    try:
        seed = Path(mesh_path).read_bytes()
    except OSError:
        return None
    seed += repr((scale, ACTOR_FACES, _mesh_library_versions(), "verts-1")).encode()
    folder = _cache_folder()
    if folder is None:
        return None
    return folder / f"verts-{hashlib.sha256(seed).hexdigest()[:20]}.npz"


@functools.cache
def _mesh_library_versions() -> list[str]:
    """The installed versions of trimesh and fast-simplification ("-": absent), read once
    a process (``importlib.metadata`` parses a package's metadata file at each call,
    which every part's cache file name paid twice); a list, as the file names' seed
    always had it (the same names: the files written before are read)."""
    from importlib import metadata

    versions = []
    for dist in ("trimesh", "fast-simplification"):
        try:
            versions.append(metadata.version(dist))
        except metadata.PackageNotFoundError:
            versions.append("-")
    return versions


def _write_verts(path: Path, vertices: np.ndarray, normals: np.ndarray) -> None:
    """Write the cache file atomically (a concurrent run reads a whole file or none)."""
    import os

    tmp = path.with_name(f"{path.stem}.{os.getpid()}.partial.npz")
    try:
        np.savez(tmp, vertices=vertices, normals=normals)
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)


_ANTHRO: dict[int, Anthropometry] = {}


def anthropometry(humanoid: Humanoid) -> Anthropometry:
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


def framing_pose(eye: Sequence[float] | np.ndarray, mid: Sequence[float] | np.ndarray,
                 mid_y: float, x: float = 0.0) -> np.ndarray:
    """The level pose at ``eye`` that sees the point ``mid`` at normalised image
    coordinates (``x``, ``mid_y``): look at it (Annex A), then tilt by atan(mid_y) (a
    point to show below the centre makes the camera look up) and pan by atan(x)."""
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


def line_side(a_xy: Sequence[float] | np.ndarray, b_xy: Sequence[float] | np.ndarray,
              c_xy: Sequence[float] | np.ndarray) -> float:
    """Side of point c with respect to the oriented line a -> b (the line of interest
    / action, 180-degree rule): +1 left, -1 right, 0 on it (within 1e-9)."""
    a, b, c = (np.asarray(v, float)[:2] for v in (a_xy, b_xy, c_xy))
    cr = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return 0.0 if abs(cr) < 1e-9 else math.copysign(1.0, cr)


def rest_heights(humanoid: Humanoid | None = None) -> dict[str, float]:
    """Measure :data:`REST`: the points' heights above the soles, standing at rest."""
    from servo.humanoid.model import load_humanoid

    h = humanoid or load_humanoid()
    an = anthropometry(h)

    class _A:  # a resting agent at the origin, soles on z = 0
        q = h.q_neutral.copy()
        ground = 0.0

        def head(self) -> np.ndarray:

            return H2W_R @ h.eyes_pose(self.q)[:3, 3]

    pts = an.points(_A())
    z0 = pts["soles"][2]
    return {k: round(float(v[2] - z0), 3) for k, v in pts.items()}


__all__ = ["SIZES", "SIZE_ORDER", "ANGLES", "SIDES", "Size", "size_of", "classify",
           "frame_span", "line_y", "Anthropometry", "anthropometry", "shot_placement",
           "line_side", "rest_heights", "REST", "SPANS"]


def cached_parts() -> int:
    """How many body-part meshes' decimated vertices are kept in memory."""
    return len(_VERTS)


def clear_vertex_cache() -> None:
    """Forget the decimated vertices kept in memory (the disk cache stays)."""
    _VERTS.clear()
