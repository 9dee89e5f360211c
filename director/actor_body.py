"""Actor bodies: an actor's visual meshes, eyeballs and eyelids as world objects.

Posed from a configuration q through :class:`servo.humanoid.body.BodyPlacements`
(the director never calls Pinocchio itself), then mapped to the world by ``H2W``
(:mod:`director.humanoid_agent`).  Only the render pass poses them: ``director run
--no-render`` never builds them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from director.world import (
    ACTOR_FACES,
    H2W_R,
    Box,
    MeshShape,
    SceneObject,
    Sphere,
    World,
    homogeneous,
)
from servo.humanoid.body import BodyPlacements
from servo.humanoid.eyelids import Eyelids
from servo.se3 import inv

_MESHES: dict[tuple[str, tuple], Any] = {}  # trimesh.Trimesh (untyped)

SKIN = (0.86, 0.68, 0.55, 1.0)
SHIRT = (0.25, 0.4, 0.7, 1.0)
TROUSERS = (0.2, 0.2, 0.25, 1.0)
SHOES = (0.08, 0.08, 0.08, 1.0)


def _part_color(name: str, shirt, trousers=TROUSERS) -> tuple:
    n = name.lower()
    if "head" in n or "hand" in n or "neck" in n:
        return SKIN
    if "foot" in n:
        return SHOES
    if "leg" in n or "pelvis" in n:
        return tuple(trousers)
    return tuple(shirt)


def _hair_mesh(style: str, head=None, sc: float = 1.0):
    """A hair piece in the eye-socket frame (x right, y down, z forward, origin at
    the cyclopean eye): ``short`` a shell over the skull, ``long`` the shell and a fall
    of hair down to the shoulders at the back; ``bald`` none (the story's ``look``).

    ``head``: the head's mesh in the socket frame.  The shell is the head's own faces
    above the brow (``y < -0.045`` m) and behind the ears (``z < -0.07``, above the nape
    ``y < 0.03``; lengths at scale 1, times ``sc``), pushed out 6 % from the skull's
    centre, so it covers the head from behind and above (an ellipsoid guessed apart
    from the mesh stayed inside it: the actors looked bald from behind).  Without
    ``head``: that ellipsoid."""
    import trimesh

    if style == "bald":
        return None
    if head is not None:
        V = np.asarray(head.vertices, float)
        F = np.asarray(head.faces)
        lo, hi = V.min(0), V.max(0)
        c = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + 0.0), 0.5 * (lo[2] + hi[2])])
        C = V[F].mean(1)
        keep = (C[:, 1] < -0.045 * sc) | ((C[:, 2] < -0.07 * sc) & (C[:, 1] < 0.03 * sc))
        cap = trimesh.Trimesh(c + 1.06 * (V - c), F[keep], process=True)
    else:
        cap = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        cap.apply_scale((0.085, 0.075, 0.1))
        cap.apply_translation((0.0, -0.045, -0.055))
        cap.apply_scale(sc)
        # keep the part above the brow and behind the face
        keep = [i for i, f in enumerate(cap.faces)
                if cap.vertices[f][:, 1].mean() < -0.06 * sc
                or cap.vertices[f][:, 2].mean() < -0.075 * sc]
        cap = cap.submesh([keep], append=True)
    parts = [cap]
    if style == "long":
        # a rounded fall (half an ellipsoid behind the neck, down to the shoulders): a
        # box read as a flat block filling the frame in the over-the-shoulder shots
        fall = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        back = float(head.vertices[:, 2].min()) if head is not None else -0.16 * sc
        fall.apply_scale((0.09 * sc, 0.16 * sc, 0.05 * sc))
        fall.apply_translation((0.0, 0.06 * sc, back + 0.035 * sc))
        parts.append(fall)
    return trimesh.util.concatenate(parts)


class ActorBody:
    """An actor's visual meshes as world objects, posed from a configuration q
    (Pinocchio geometry placements, then ``H2W``), with two dark eyeballs and their
    **eyelids**: per eye an upper and a lower lid, thin skin-coloured plates tangent
    to the eyeball (:data:`LID_GAP` m off its surface) whose margins are at the
    elevations of :meth:`servo.humanoid.eyelids.Eyelids.pose_for` for the opening
    (0 shut .. 1 open): open, the upper lid rests above the pupil (35 deg) and the
    lower one below (-30 deg); shut, both margins meet at -8 deg and the plates
    cover the whole eyeball seen from the front.

    Eyeballs and lids sit in the *eye sockets*: the eyes frame of
    :mod:`servo.humanoid.model` with the eye joints at 0 (fixed in the head, camera
    convention x right, y down, z forward), so the lids stay on the eyes whatever
    the gaze; the eyeball turns with the eye joints inside them."""

    EYE_RADIUS = 0.013  # m
    # m, eye centre in the socket frame (x: +-): on the kinematic eyes frame's origin
    # (servo.humanoid.model.HUMAN_EYE_OFFSET, measured on the head mesh), so the eyeball
    # sits in the face, its front 11 mm out of the mesh (at z 0.035 it floated 20 mm in
    # front of the face and showed beside the head from behind)
    EYE_OFFSET: tuple[float, ...] = (0.032, 0.0, 0.0)
    LID_GAP = 0.0015  # m, between the eyeball and its lids
    LID_SIZE = {"upper": (0.034, 0.032, 0.002), "lower": (0.034, 0.022, 0.002)}
    EYE_COLOR = (0.05, 0.05, 0.07, 1.0)

    def __init__(self, world: World, name: str, humanoid, ground: float, shirt=SHIRT,
                 look: dict | None = None):
        import trimesh  # mesh loading: only when a body is built (render passes)

        look = dict(look or {})  # the story's `look`: shirt, trousers, hair, hair_style
        shirt = tuple(look.get("shirt", shirt))
        trousers = tuple(look.get("trousers", TROUSERS))
        self.h = humanoid
        self.ground = ground
        # a scaled body (an actor's story `height`): the eyes, lids and hair follow
        sc = float(getattr(humanoid, "scale", 1.0))
        if sc != 1.0:
            self.EYE_RADIUS = type(self).EYE_RADIUS * sc
            self.EYE_OFFSET = tuple(v * sc for v in type(self).EYE_OFFSET)
            self.LID_GAP = type(self).LID_GAP * sc
            self.LID_SIZE = {k: (vs[0] * sc, vs[1] * sc, vs[2] * sc)
                             for k, vs in type(self).LID_SIZE.items()}
        self.placements = BodyPlacements(humanoid)
        self.parts: list[SceneObject] = []
        self.H2W = homogeneous(H2W_R, (0.0, 0.0, ground))
        for g in self.placements.parts:
            key = (g.mesh_path, tuple(np.round(g.mesh_scale, 6)))
            if key not in _MESHES:
                m: Any = trimesh.load(g.mesh_path, force="mesh")  # a Trimesh
                m.apply_scale(np.asarray(g.mesh_scale, dtype=float))
                if len(m.faces) > ACTOR_FACES:
                    m = m.simplify_quadric_decimation(face_count=ACTOR_FACES)
                _MESHES[key] = m
            obj = SceneObject(f"{name}/{g.name}", MeshShape(_MESHES[key]),
                              color=_part_color(g.name, shirt, trousers), kind="actor",
                              info={"actor": name})
            self.parts.append(world.add(obj))
        info = {"actor": name}
        self.hair = None
        # the head's mesh in the socket frame (both fixed to the head link: any q)
        self.placements.update(humanoid.q_neutral)
        S_inv = inv(self.placements.socket_pose())
        head = None
        for g, M in zip(self.placements.parts, self.placements.part_poses()):
            if g.name.startswith("middle_head") and head is None:
                head = _MESHES[(g.mesh_path, tuple(np.round(g.mesh_scale, 6)))].copy()
                head.apply_transform(S_inv @ M)
        hm = _hair_mesh(str(look.get("hair_style", "short")), head, sc)
        if hm is not None:
            self.hair = world.add(SceneObject(
                f"{name}/hair", MeshShape(hm), color=tuple(look.get("hair", (0.12, 0.08, 0.05, 1))),
                kind="actor", info=info))
        self.eyes = [world.add(SceneObject(f"{name}/eye_{s}", Sphere(self.EYE_RADIUS),
                                           color=self.EYE_COLOR, kind="actor", info=info))
                     for s in ("l", "r")]
        self.lids = [[world.add(SceneObject(f"{name}/lid_{w}_{s}", Box(self.LID_SIZE[w]),
                                            color=SKIN, kind="actor", info=info))
                      for w in ("upper", "lower")] for s in ("l", "r")]

    def lid_pose(self, socket_eye: np.ndarray, elevation: float, which: str) -> np.ndarray:
        """World pose of a lid plate whose margin is at ``elevation`` (rad, + up) on the
        eyeball centred at ``socket_eye`` (an eye-centred socket pose, y down, z
        forward): the plate is tangent to the sphere of radius EYE_RADIUS + LID_GAP at
        the margin and extends up (upper lid) or down (lower lid) from it."""
        cls = self  # the sizes of this body (scaled with it)
        r = cls.EYE_RADIUS + cls.LID_GAP + cls.LID_SIZE[which][2] / 2
        c, s = math.cos(elevation), math.sin(elevation)
        m = np.array([0.0, -s, c])  # margin direction (y down)
        up = np.array([0.0, -c, -s])  # tangent toward higher elevations
        d = up if which == "upper" else -up
        half = cls.LID_SIZE[which][1] / 2
        R = np.column_stack([[1.0, 0.0, 0.0], np.cross(m, [1.0, 0.0, 0.0]), m])
        M = np.eye(4)
        M[:3, :3] = R
        M[:3, 3] = r * m + half * d
        return socket_eye @ M

    def pose(self, q: np.ndarray, opening: float = 1.0) -> None:
        bp = self.placements
        bp.update(q)
        for obj, M in zip(self.parts, bp.part_poses()):
            obj.pose = self.H2W @ M
        e = self.H2W @ bp.eyes_pose()
        socket = self.H2W @ bp.socket_pose()
        # the lids follow the eye's pitch (servo.humanoid.eyelids.Eyelids.pose_for)
        pitch = float(q[self.h.q_index("eye_pitch")])
        lp = Eyelids.pose_for(float(np.clip(opening, 0.0, 1.0)), pitch)
        if self.hair is not None:
            self.hair.pose = socket.copy()
        for eye, lids, side in zip(self.eyes, self.lids, (-1.0, 1.0)):
            m = socket.copy()
            m[:3, 3] = socket[:3, :3] @ (np.array(self.EYE_OFFSET) * (side, 1, 1)) \
                + socket[:3, 3]
            eye.pose = m.copy()
            eye.pose[:3, :3] = e[:3, :3]  # the eyeball turns with the eye joints
            lids[0].pose = self.lid_pose(m, lp.upper, "upper")
            lids[1].pose = self.lid_pose(m, lp.lower, "lower")
