"""A humanoid's visible body: where each visual mesh and the eye sockets are at q.

The director draws an actor from these placements (``director.actor_body``); it
never calls Pinocchio itself.  Frames are the humanoid's (``model.py``: human.urdf
X forward, Y up, Z right); poses are 4x4 homogeneous matrices ``oMx`` (the frame x
in the model's world frame).

The *eye socket* is the ``eyes`` frame with the eye joints at 0: fixed in the head
(camera convention x right, y down, z forward), so eyelids drawn in it stay on the
eyes whatever the gaze.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from servo.humanoid.model import Humanoid
from servo.se3 import inv


@dataclass(frozen=True)
class VisualPart:
    """One visual geometry of the URDF: its name, mesh file and mesh scale."""

    name: str
    mesh_path: str
    mesh_scale: tuple[float, ...]


class BodyPlacements:
    """Forward kinematics of a humanoid's visual model (own Pinocchio data: it never
    disturbs the humanoid's servo queries).  Call :meth:`update` with a
    configuration, then read :meth:`part_poses`, :meth:`eyes_pose`,
    :meth:`socket_pose`."""

    def __init__(self, humanoid: Humanoid) -> None:
        self.h = humanoid
        self.model = humanoid.model
        self.gm = humanoid.visual_frames  # placements only: no mesh is parsed
        self.gd = pin.GeometryData(self.gm)
        self.data = self.model.createData()
        self.parts = [VisualPart(g.name, g.meshPath,
                                 tuple(float(s) for s in np.asarray(g.meshScale)))
                      for g in self.gm.geometryObjects]
        self._yaw_j = self.model.getJointId("eye_yaw")
        self._yaw_parent = self.model.parents[self._yaw_j]
        q0 = humanoid.q_neutral.copy()
        for j in ("eye_yaw", "eye_pitch"):
            q0[humanoid.q_index(j)] = 0.0
        pin.forwardKinematics(self.model, self.data, q0)
        # socket joint⁻¹ · eyes: a rigid pose's inverse [Rᵀ, −Rᵀt] (servo.se3.inv)
        self._socket_offset = inv(self._socket_joint()) @ humanoid.eyes_pose(q0)

    def _socket_joint(self) -> np.ndarray:
        M = self.data.oMi[self._yaw_parent] * self.model.jointPlacements[self._yaw_j]
        return M.homogeneous

    def update(self, q: np.ndarray) -> None:
        """Joint, geometry and eyes-frame placements at ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.gm, self.gd)
        pin.updateFramePlacement(self.model, self.data, self.h.eyes_frame_id)

    def part_poses(self) -> list[np.ndarray]:
        """``oMg`` of every visual part (order of :attr:`parts`), after :meth:`update`."""
        return [M.homogeneous for M in self.gd.oMg]

    def eyes_pose(self) -> np.ndarray:
        """``oMe`` of the eyes frame (turns with the eye joints), after :meth:`update`."""
        return self.data.oMf[self.h.eyes_frame_id].homogeneous

    def socket_pose(self) -> np.ndarray:
        """The eye socket: the eyes frame with the eye joints at 0, after :meth:`update`."""
        return self._socket_joint() @ self._socket_offset


# -- the few Pinocchio calls the director's anthropometry needs (director.framing), so
# that `director/` never reaches into Pinocchio's objects (tests/test_architecture.py) --

#: Pinocchio's version, part of the director's disk-cache keys
PINOCCHIO_VERSION: str = pin.__version__


def visual_part_table(humanoid: Humanoid, names: Iterable[str]
                      ) -> dict[str, tuple[str, tuple[float, ...], int, np.ndarray]]:
    """name -> (mesh path, mesh scale, parent joint id, placement 4x4 in that joint) of
    the visual parts ``names`` of a humanoid, read from its URDF's visual model
    (:attr:`Humanoid.visual_model`: builds it on first use)."""
    wanted = set(names)
    return {g.name: (str(g.meshPath), tuple(float(v) for v in np.asarray(g.meshScale)),
                     int(g.parentJoint), np.array(g.placement.homogeneous))
            for g in humanoid.visual_model.geometryObjects if g.name in wanted}


def placement_of(homogeneous: np.ndarray) -> pin.SE3:
    """A Pinocchio placement from a 4x4 homogeneous matrix (``oMi[j] * placement_of(M)``)."""
    return pin.SE3(np.asarray(homogeneous, dtype=np.float64))


class PartPose:
    """The placement of one part fixed on a joint, at a configuration: ``oMi[joint] *
    placement`` (Pinocchio's ``forwardKinematics`` on its own data, then the SE3
    product taken from Python), as a 4x4 (the anthropometry of director.framing places
    the collar so, alone; its other parts: :class:`PartPlacements`)."""

    def __init__(self, humanoid: Humanoid) -> None:
        self.model = humanoid.model
        self.data = self.model.createData()

    def homogeneous(self, q: np.ndarray, joint: int, placement: pin.SE3) -> np.ndarray:
        """``(oMi[joint] * placement).homogeneous`` at ``q`` (a fresh 4x4 array)."""
        pin.forwardKinematics(self.model, self.data, q)
        return (self.data.oMi[joint] * placement).homogeneous


class PartPlacements:
    """World placements ``oMi[joint] * placement`` of a few parts at a configuration, in
    one pass of Pinocchio's C++ (frames added to a copy of the humanoid's model:
    ``forwardKinematics`` then ``updateFramePlacement`` of each): the products
    ``data.oMi[j] * placement`` taken one by one from Python give the same bits (2 100
    configurations of the humanoid compared), without a Python SE3 per part (the
    anthropometry of director.framing places its 5 parts so)."""

    def __init__(self, humanoid: Humanoid, parts: list[tuple[int, pin.SE3]]) -> None:
        self.model = pin.Model(humanoid.model)
        self.frames = [self.model.addFrame(pin.Frame(f"_part_{k}", int(j), 0, placement,
                                                     pin.FrameType.OP_FRAME))
                       for k, (j, placement) in enumerate(parts)]
        self.data = self.model.createData()

    def homogeneous(self, q: np.ndarray) -> np.ndarray:
        """(k, 4, 4): the parts' placements at ``q``, in the order given
        (``updateFramePlacement`` returns the frame's placement it wrote in ``data.oMf``:
        read there, not looked up again)."""
        model, data, upd = self.model, self.data, pin.updateFramePlacement
        pin.forwardKinematics(model, data, q)
        return np.array([upd(model, data, f).homogeneous for f in self.frames])
