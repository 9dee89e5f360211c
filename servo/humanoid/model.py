"""A humanoid's gaze chain under Pinocchio (thesis §3.2, Fig 3.2, Annex D).

This module owns the humanoid conventions; they are written here once and checked
numerically in ``tests/test_humanoid_model.py``.

World and body axes
    ``human.urdf`` (example-robot-data's ``human_description``) has X forward, Y up,
    Z right; the pelvis is the URDF root (fixed), the head link is ``middle_head`` on
    ``middle_cervical_Y``.  Other URDFs follow REP 103 (X forward, Y left, Z up); pass
    ``up_axis`` / ``forward_axis`` for anything else.

Root joints (added here, the URDF root is fixed)
    Every loaded model is prefixed with four joints, in this order:
    ``root_x``, ``root_y``, ``root_z`` (prismatic along the *world* X, Y, Z axes, metres,
    limits ±100 m, velocity ≤ 2 m/s) then ``root_yaw`` (revolute about the up axis,
    unbounded in practice: ±4π, ≤ 3 rad/s).  We chose three prismatic joints plus a yaw
    rather than a free-flyer so that every joint has ``nq == nv == 1``: configuration
    and velocity indices coincide, the root translation is plain numbers the
    locomotion layer can integrate, and the 13-DoF chain is "10-DoF + root x, y, z"
    exactly as in the thesis (12 DoF there: 9 + 3).

Eyes (added here with ``pin.Model.addJoint`` / ``addFrame`` + ``pin.appendModel``)
    Two revolute joints at the cyclopean eye centre (``eye_offset`` in the head link's
    frame): ``eye_yaw`` about the head's up axis (positive = look left), then
    ``eye_pitch`` about the head's right axis (= +x of the optical frame; positive =
    look up).  Limits ``eye_limits_deg``
    (default ±28° yaw, ±28° pitch, the thesis's limit experiment, §3.3), velocity
    ≤ 10 rad/s (≈ 570°/s, a saccade's peak speed).  The ``eyes`` optical frame sits on
    ``eye_pitch``: z forward, x right, y down — the camera convention of ``servo``.

Trunk and neck joints of human.urdf (the gaze chain's; checked by Pinocchio forward
kinematics in ``tests/test_humanoid_model.py``)
    Each spine level (``middle_lumbar``, ``middle_thoracic``, ``middle_cervical``) has
    revolute joints named by their axis in the body frame (X forward, Y up, Z right):
    ``*_Z`` is **flexion, positive forward** (a positive angle pitches the head *down*
    and carries the eyes forward; negative is extension, the head back); ``*_X`` is
    **lateral bending, positive toward the right** (the head rolls to the right, the
    eyes move right); ``*_Y`` is **axial rotation, positive to the left** (the face
    turns left, like ``eye_yaw``).  The URDF's own ranges are a robot's (the lumbar
    flexes 180 deg forward); :data:`HUMAN_GAZE_RANGES_DEG` are a person's, in this
    convention, for a gaze task.

Jacobians
    ``eyes_jacobian(q)`` is the 6×nv Jacobian of the ``eyes`` frame in its LOCAL frame,
    rows ordered (v, ω): the twist of the eyes seen as a camera, exactly the twist the
    interaction matrices of ``servo.features`` expect (thesis eq 3.4: ṡ = L·J·q̇).

Chains (thesis §3.2; Fig 3.2)
    ``"5dof"`` neck 3 + eyes 2; ``"10dof"`` lumbar 2, thoracic 3, neck 3, eyes 2;
    ``"13dof"`` root x, y, z + the 10 (human.urdf).  Other URDFs get the same three
    names built from the head's supporting joints: neck = those named neck/head/cervical
    (else the last three), "10dof" = all of them, so the sizes follow the robot
    (talos: 2 + 2 and 4 + 2 joints; romeo: 4 + 2 and 5 + 2); pass ``chains=`` to choose.
    A :class:`Chain` is a *view* into the full body: it holds indices, never a copy
    of q, so every call is re-synchronised from the full configuration it is given
    (other motions such as walking move shared joints).

Chains as reduced models (issue 4: "chains as reduced models")
    :meth:`Chain.reduced_model` builds the Pinocchio reduced model of a chain
    (``pin.buildReducedModel``: every other joint locked at the given full configuration)
    — a model of its own whose ``eyes`` Jacobian is (6, n).  The servo's hot loop does not
    use it: it takes the full model's eyes Jacobian and *selects the chain's columns*
    (:meth:`Chain.jacobian`, :meth:`Chain.pose_and_jacobian`).  The two are the same
    matrix — the columns of the joints a chain keeps do not depend on whether the others
    are locked or merely not moved — and ``tests/test_humanoid_model.py`` checks them
    equal at several configurations.  Column selection is preferred because the reduced
    model bakes the locked joints in: when walking or a gesture moves them it would have
    to be rebuilt every tick (≈ 100–150 µs per build on human.urdf, more than a whole
    servo step, ≈ 30 µs), while the column selection re-synchronises for free.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.metadata
import json
import math
import operator
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from servo.errors import ServoError

__all__ = [
    "ROOT_JOINTS",
    "EYE_JOINTS",
    "EYES_FRAME",
    "HUMAN_CHAINS",
    "HUMAN_GAZE_RANGES_DEG",
    "Chain",
    "ReducedChain",
    "Humanoid",
    "HumanoidError",
    "robots_dir",
    "load_humanoid",
]

ROOT_JOINTS = ("root_x", "root_y", "root_z", "root_yaw")
EYE_JOINTS = ("eye_yaw", "eye_pitch")
EYES_FRAME = "eyes"
ROOT_TRANSLATION_LIMIT_M = 100.0
ROOT_SPEED_LIMIT = 2.0  # m/s
ROOT_YAW_SPEED_LIMIT = 3.0  # rad/s
EYE_SPEED_LIMIT = 10.0  # rad/s

# Joint tables of example-robot-data's human.urdf (thesis Fig 3.2 mapped onto it).
HUMAN_CHAINS: dict[str, tuple[str, ...]] = {
    "5dof": ("middle_cervical_Z", "middle_cervical_X", "middle_cervical_Y") + EYE_JOINTS,
    "10dof": (
        "middle_lumbar_Z",
        "middle_lumbar_X",
        "middle_thoracic_Z",
        "middle_thoracic_X",
        "middle_thoracic_Y",
        "middle_cervical_Z",
        "middle_cervical_X",
        "middle_cervical_Y",
    )
    + EYE_JOINTS,
}
HUMAN_CHAINS["13dof"] = ROOT_JOINTS[:3] + HUMAN_CHAINS["10dof"]

#: A person's trunk and neck ranges for a gaze task (deg, ``(lower, upper)`` in the sign
#: convention of the module docstring: ``*_Z`` flexion positive forward, ``*_X`` lateral
#: bending positive right, ``*_Y`` rotation positive left).  The neck: flexion 45,
#: extension 60, lateral bending 30, rotation 75 (the cervical spine's active ranges of
#: motion, e.g. flexion 45-50 / extension 60-75 / rotation 70-80 in the clinical
#: goniometry literature); the trunk: a gaze task bends it little -- flexion 8 + 7 =
#: 15 forward, extension 10, lateral 5 + 5, twist 30 (the thoracic spine's rotation) --
#: so that looking down at a shelf or a phone is the eyes' and the neck's work, the
#: trunk leaning a few degrees at most (the rest posture of the gaze, ``BodyRest`` in
#: ``director.humanoid_agent``, pulls it upright in the task's null space).
HUMAN_GAZE_RANGES_DEG: dict[str, tuple[float, float]] = {
    "middle_lumbar_Z": (-5.0, 8.0),
    "middle_lumbar_X": (-5.0, 5.0),
    "middle_thoracic_Z": (-5.0, 7.0),
    "middle_thoracic_X": (-5.0, 5.0),
    "middle_thoracic_Y": (-30.0, 30.0),
    "middle_cervical_Z": (-60.0, 45.0),
    "middle_cervical_X": (-30.0, 30.0),
    "middle_cervical_Y": (-75.0, 75.0),
}
HUMAN_EYE_OFFSET = (0.075, 0.125, 0.0)  # in middle_head, measured on head_mesh.STL

_LOCAL = pin.ReferenceFrame.LOCAL
_F64 = np.dtype(np.float64)
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class HumanoidError(ServoError):
    """A user mistake in loading or addressing a humanoid (bad path, name, shape)."""


def robots_dir() -> Path:
    """example-robot-data's ``robots`` directory, resolved from the installed distribution.

    example-robot-data 6.0 installs its URDFs under
    ``site-packages/cmeel.prefix/share/example-robot-data/robots`` and has no Python
    loader; we ask ``importlib.metadata`` where the distribution's files are.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:  # pragma: no cover - env issue
        raise HumanoidError(
            "example-robot-data is not installed (pip install example-robot-data)"
        ) from exc
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():
        for f in dist.files or ():
            parts = Path(str(f)).parts
            if "robots" in parts and "example-robot-data" in parts:
                i = parts.index("robots")
                path = Path(str(dist.locate_file(Path(*parts[: i + 1]))))
                break
    if not path.is_dir():  # pragma: no cover - broken install
        raise HumanoidError(f"example-robot-data robots directory not found (looked at {path})")
    return path


def _share_dir() -> Path:
    """The directory holding ``example-robot-data/`` (root of the URDFs' ``package://``)."""
    return robots_dir().parents[1]


@dataclass(frozen=True)
class Chain:
    """A kinematic chain of the body: which joints serve the gaze (thesis §3.2).

    A view into the full configuration (indices only): :meth:`jacobian` and :meth:`get`
    read the full body's ``q`` each call, so the chain is re-synchronised every tick.
    """

    name: str
    humanoid: Humanoid = field(repr=False, compare=False)
    joint_names: tuple[str, ...]
    q_index: np.ndarray
    v_index: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity_limit: np.ndarray
    # derived in __post_init__ (not arguments): the servo's per-tick scalar views
    _inv_velocity_limit: np.ndarray = field(init=False, repr=False, compare=False)
    _lists: tuple[list[float], list[float], list[float]] = field(init=False, repr=False,
                                                                 compare=False)
    _q_list: list[int] = field(init=False, repr=False, compare=False)
    _q_pick: Callable[..., Any] = field(init=False, repr=False, compare=False)
    _v_pick: Callable[..., Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for a in (self.q_index, self.v_index, self.lower, self.upper, self.velocity_limit):
            if a.flags.writeable:
                a.setflags(write=False)
        inv = 1.0 / np.maximum(self.velocity_limit, 1e-12)
        inv.setflags(write=False)
        object.__setattr__(self, "_inv_velocity_limit", inv)
        # the same as Python floats, for the servo's per-tick scalar tests
        object.__setattr__(self, "_lists", (self.lower.tolist(), self.upper.tolist(), inv.tolist()))
        object.__setattr__(self, "_q_list", self.q_index.tolist())
        # the chain's joint values picked out of the full q as a list, in one C call
        ql = self.q_index.tolist()
        pick = operator.itemgetter(*ql) if len(ql) > 1 else (lambda q, _i=ql: [q[i] for i in _i])
        object.__setattr__(self, "_q_pick", pick)
        vl = self.v_index.tolist()
        pick = operator.itemgetter(*vl) if len(vl) > 1 else (lambda v, _i=vl: [v[i] for i in _i])
        object.__setattr__(self, "_v_pick", pick)

    @property
    def n(self) -> int:
        return len(self.joint_names)

    def with_limits(self, lower=None, upper=None) -> Chain:
        """The same chain with other position limits (e.g. the thesis's ±28° / ±45°),
        clipped to the model's own; the model is unchanged."""
        lo = self.lower if lower is None else np.maximum(np.asarray(lower, dtype=float), self.lower)
        hi = self.upper if upper is None else np.minimum(np.asarray(upper, dtype=float), self.upper)
        if lo.shape != (self.n,) or hi.shape != (self.n,) or np.any(lo >= hi):
            raise HumanoidError(
                f"limits for chain {self.name!r} need {self.n} values, lower < upper"
            )
        return dataclasses.replace(self, lower=lo.copy(), upper=hi.copy())

    def get(self, q_full: np.ndarray) -> np.ndarray:
        """The chain's joint values read from the full configuration."""
        return np.asarray(q_full, dtype=float)[self.q_index]

    def set(self, q_full: np.ndarray, q_chain: np.ndarray) -> np.ndarray:
        """A copy of ``q_full`` with the chain's joints replaced by ``q_chain``."""
        out = np.array(q_full, dtype=float, copy=True)
        out[self.q_index] = q_chain
        return out

    def jacobian(self, q_full: np.ndarray) -> np.ndarray:
        """(6, n) Jacobian of the eyes frame (LOCAL, (v, ω)) w.r.t. the chain's joints."""
        return self.humanoid.eyes_jacobian(q_full)[:, self.v_index]

    def pose_and_jacobian(self, q_full: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(oMeyes, J)`` in one kinematic pass (the servo's inner loop)."""
        return self.humanoid.eyes_pose_and_jacobian(q_full, self.v_index)

    def reduced_model(self, q_full: np.ndarray) -> ReducedChain:
        """The chain as a Pinocchio reduced model: every joint not in the chain locked at
        ``q_full`` (``pin.buildReducedModel``).  Equivalent to the column selection the
        servo uses (see the module docstring, "Chains as reduced models"); rebuild it
        when the locked joints move."""
        h = self.humanoid
        q_full = h._check_q(q_full)
        keep = set(self.joint_names)
        lock = [h.joint_id(n) for n in h.joint_names if n not in keep]
        model = pin.buildReducedModel(h.model, lock, q_full)
        names = tuple(model.names[1:])
        order = np.array([names.index(n) for n in self.joint_names], dtype=int)
        return ReducedChain(self, model, model.createData(), q_full.copy(), order)


@dataclass(frozen=True)
class ReducedChain:
    """A :class:`Chain` as a reduced Pinocchio model (:meth:`Chain.reduced_model`).

    ``model`` has exactly the chain's joints, in the full model's joint order; ``order``
    maps the chain's joint order onto it (``q_red[order] = q_chain``); ``q_locked`` is the
    full configuration the other joints are locked at.
    """

    chain: Chain
    model: pin.Model = field(repr=False)
    data: pin.Data = field(repr=False)
    q_locked: np.ndarray = field(repr=False)
    order: np.ndarray

    def q(self, q_chain: np.ndarray) -> np.ndarray:
        """The reduced model's configuration from the chain's joint values."""
        out = np.empty(self.model.nq)
        out[self.order] = np.asarray(q_chain, dtype=float)
        return out

    def eyes_pose_and_jacobian(self, q_chain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(oMeyes, J)`` of the reduced model, J (6, n) LOCAL in the chain's joint order."""
        fid = self.model.getFrameId(EYES_FRAME)
        q = self.q(q_chain)
        pin.framesForwardKinematics(self.model, self.data, q)
        J = pin.computeFrameJacobian(self.model, self.data, q, fid, _LOCAL)
        return np.array(self.data.oMf[fid].homogeneous), np.array(J)[:, self.order]


class Humanoid:
    """A Pinocchio humanoid with root joints, two eye joints and an ``eyes`` frame.

    Build it with :func:`load_humanoid`.  ``model`` / ``data`` are Pinocchio's;
    ``data`` is reused by every query (not thread-safe: one Humanoid per thread).
    """

    def __init__(
        self,
        model: pin.Model,
        urdf_path: Path,
        head_link: str,
        chain_table: dict[str, tuple[str, ...]],
        up: np.ndarray,
        forward: np.ndarray,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.urdf_path = urdf_path
        self.head_link = head_link
        self.up = up
        self.forward = forward
        self.right = np.cross(forward, up)
        self.q_neutral = pin.neutral(model)
        self.eyes_frame_id = model.getFrameId(EYES_FRAME)
        self.head_frame_id = model.getFrameId(head_link)
        self._eyes_frame = model.frames[self.eyes_frame_id]
        self._eyes_joint = self._eyes_frame.parentJoint
        self._J = np.zeros((6, model.nv))
        self._nq = int(model.nq)
        self._iMf0: tuple | None = None  # (data, data.iMf[0]): see _eyes_rows_and_jacobian
        self._rows_memo: tuple | None = None  # (q bytes, data, rows, J): the last of them
        self._chain_table = dict(chain_table)
        self._chains: dict[str, Chain] = {}
        self._visual_model = None
        self._visual_frames = None
        #: uniform body scale (``load_humanoid(scale=...)``; 1 = the URDF's own size)
        self.scale = 1.0

    def __getstate__(self) -> dict:
        # a copy or an unpickled Humanoid has its own data: the cached reference into this
        # one's (_eyes_rows_and_jacobian) must not follow it (it would stop updating)
        state = dict(self.__dict__)
        state["_iMf0"] = None
        state["_rows_memo"] = None
        return state

    # -- names -----------------------------------------------------------------------
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint of the model in configuration order (universe excluded)."""
        return tuple(self.model.names[1:])

    def joint_id(self, name: str) -> int:
        if not self.model.existJointName(name):
            raise HumanoidError(
                f"no joint named {name!r} in {self.urdf_path.name}; known: "
                f"{', '.join(self.joint_names)}"
            )
        return int(self.model.getJointId(name))

    def q_index(self, name: str) -> int:
        """Index of a 1-DoF joint in the configuration vector."""
        j = self.model.joints[self.joint_id(name)]
        if j.nq != 1:  # pragma: no cover - all our joints are 1-DoF
            raise HumanoidError(f"joint {name!r} has {j.nq} configuration entries")
        return int(j.idx_q)

    def v_index(self, name: str) -> int:
        return int(self.model.joints[self.joint_id(name)].idx_v)

    @property
    def joint_parents(self) -> tuple[int, ...]:
        """The parent joint id of every joint id (Pinocchio's ``model.parents``): the
        universe (id 0, its own parent) first, then the joints in configuration order
        (:attr:`joint_names` is ids 1..)."""
        return tuple(int(p) for p in self.model.parents)

    def q_limits(self, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` position limits of the 1-DoF joints ``names``, in that
        order (copies of the model's ``lowerPositionLimit`` / ``upperPositionLimit``)."""
        idx = [self.q_index(n) for n in names]
        return (self.model.lowerPositionLimit[idx].copy(),
                self.model.upperPositionLimit[idx].copy())

    def support_q_indices(self, frame: str) -> np.ndarray:
        """Sorted configuration indices of the joints carrying ``frame`` (its parent
        joint and every joint above it, universe excluded: Pinocchio's
        ``model.supports``): the entries of q that move the frame."""
        m = self.model
        if not m.existFrame(frame):
            raise HumanoidError(f"no frame named {frame!r}")
        support = m.supports[m.frames[m.getFrameId(frame)].parentJoint]
        return np.array(sorted(
            m.joints[j].idx_q + k for j in support if j > 0 for k in range(m.joints[j].nq)))

    def eyes_centre_ignores_eye_joints(self) -> bool:
        """Whether the eyes' centre does not move with the eye joints: the eyes frame on
        the eye pitch joint's origin, that one on the eye yaw joint's (translations
        +0.0, and no -0.0 in the yaw joint's: a rotation times +0 is ±0, plus it the
        same bits), both revolute -- then the eyes' centre is the head pose's origin at
        q with the eyes at 0, bit for bit (``director.humanoid_agent``'s ``head()``)."""
        m = self.model
        frame = m.frames[self.eyes_frame_id]
        pitch = frame.parentJoint
        yaw = m.parents[pitch]
        zero = [frame.placement.translation, m.jointPlacements[pitch].translation]
        return bool(
            m.names[pitch] == "eye_pitch" and m.names[yaw] == "eye_yaw"
            and not any(np.any(t) or np.any(np.signbit(t)) for t in zero)
            and not np.any(np.signbit(m.jointPlacements[yaw].translation))
            and all(m.joints[j].shortname().startswith("JointModelRevolute")
                    for j in (pitch, yaw)))

    # -- kinematics --------------------------------------------------------------------
    def _check_q(self, q: np.ndarray) -> np.ndarray:
        # (every eyes pose checks its q: the dtype compared by identity first, the shape
        # against the nq kept as an int; a finite sum of squares implies every value
        # finite -- np.dot is a cheaper call than a sum's reduction -- and an overflow
        # of it is told apart by the full test)
        if type(q) is not np.ndarray or (q.dtype is not _F64 and q.dtype != _F64):
            q = np.asarray(q, dtype=float)
        if q.shape != (self._nq,):
            raise HumanoidError(f"q must have shape ({self.model.nq},), got {q.shape}")
        if not math.isfinite(q.dot(q)) and not np.isfinite(q).all():
            raise HumanoidError("q contains NaN or infinity")
        return q

    def eyes_pose(self, q: np.ndarray) -> np.ndarray:
        """oMeyes: 4×4 pose of the eyes frame in the world (world ← eyes).  One pass
        over the eyes' supporting joints only (Pinocchio's LOCAL frame Jacobian leaves
        oMeyes in ``data.iMf[0]``, see :meth:`eyes_pose_and_jacobian`), not the whole
        body's forward kinematics: a third of the time."""
        q = self._check_q(q)
        data = self.data
        pin.computeFrameJacobian(self.model, data, q, self.eyes_frame_id, _LOCAL)
        ref = self._iMf0  # data.iMf[0] kept (see _eyes_rows_and_jacobian)
        if ref is None or ref[0] is not data:
            ref = self._iMf0 = (data, data.iMf[0])
        return ref[1].homogeneous  # a fresh array (a copy)

    def frame_pose(self, q: np.ndarray, frame: str) -> np.ndarray:
        """4×4 world pose of any frame (link, joint or the ``eyes``) at configuration q."""
        q = self._check_q(q)
        if not self.model.existFrame(frame):
            raise HumanoidError(f"no frame named {frame!r}")
        fid = self.model.getFrameId(frame)
        pin.forwardKinematics(self.model, self.data, q)
        return np.array(pin.updateFramePlacement(self.model, self.data, fid).homogeneous)

    def eyes_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, nv) Jacobian of the eyes frame in its LOCAL frame, rows (v, ω).

        The camera twist of the eyes is ``T = J(q) q̇`` (thesis eq 3.4, H = L·J).
        """
        return self.eyes_pose_and_jacobian(q)[1]

    def eyes_pose_and_jacobian(
        self, q: np.ndarray, columns: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(oMeyes 4×4, J 6×nv LOCAL)`` from one pass over the eyes' supporting joints.

        ``columns`` (velocity indices) selects the Jacobian's columns (a chain's joints).
        """
        q = self._check_q(q)
        # LOCAL: Pinocchio walks the supporting joints backward, composing the eyes'
        # placement in each of them; the last one, iMf[0], is oMeyes (checked against
        # forward kinematics in tests/test_humanoid_model.py).
        J = pin.computeFrameJacobian(self.model, self.data, q, self.eyes_frame_id, _LOCAL)
        J = J[:, columns] if columns is not None else np.array(J)
        return self.data.iMf[0].homogeneous, J  # .homogeneous is a fresh array (a copy)

    def _eyes_rows_and_jacobian(self, q: np.ndarray,
                                key: bytes | None = None) -> tuple[list, np.ndarray]:
        """:meth:`eyes_pose_and_jacobian` for a ``q`` the caller has checked (float64,
        shape (nq,), finite): ``(oMeyes as nested lists, J 6×nv LOCAL)`` — the gaze
        servo's fused tick reads the pose as Python floats.

        The last answer is kept for its q's bits (the humanoid agent's head pose at the
        start of a tick and its head servo's step ask at the same q): the same list and
        the same read-only J are returned again, neither to be changed; ``self.data``
        is then not updated.  ``key``: ``q.tobytes()`` when the caller has it."""
        data = self.data
        if key is None:
            key = q.tobytes()
        memo = self._rows_memo
        if memo is not None and memo[0] == key and memo[1] is data:
            return memo[2], memo[3]
        J = pin.computeFrameJacobian(self.model, data, q, self.eyes_frame_id, _LOCAL)
        # data.iMf[0] is a reference into data (updated in place by every call): kept,
        # since each indexing through the bindings costs more than the pose itself
        ref = self._iMf0
        if ref is None or ref[0] is not data:
            ref = self._iMf0 = (data, data.iMf[0])
        rows = ref[1].homogeneous.tolist()
        J.setflags(write=False)
        self._rows_memo = (key, data, rows, J)
        return rows, J

    # -- chains ------------------------------------------------------------------------
    @property
    def chain_names(self) -> tuple[str, ...]:
        return tuple(self._chain_table)

    def chain(self, name: str | Sequence[str]) -> Chain:
        """A named chain (``"5dof"``, ``"10dof"``, ``"13dof"``) or an explicit joint list."""
        if isinstance(name, str):
            if name not in self._chain_table:
                raise HumanoidError(
                    f"unknown chain {name!r}; choose one of {', '.join(self._chain_table)} "
                    "or pass a list of joint names"
                )
            if name not in self._chains:
                self._chains[name] = self._make_chain(name, self._chain_table[name])
            return self._chains[name]
        names = tuple(name)
        return self._make_chain("custom", names)

    def _make_chain(self, label: str, names: tuple[str, ...]) -> Chain:
        if not names:
            raise HumanoidError("a chain needs at least one joint")
        if len(set(names)) != len(names):
            raise HumanoidError(f"chain {label!r} lists a joint twice: {names}")
        qi = np.array([self.q_index(n) for n in names], dtype=int)
        vi = np.array([self.v_index(n) for n in names], dtype=int)
        return Chain(
            name=label,
            humanoid=self,
            joint_names=names,
            q_index=qi,
            v_index=vi,
            lower=self.model.lowerPositionLimit[qi].copy(),
            upper=self.model.upperPositionLimit[qi].copy(),
            velocity_limit=self.model.velocityLimit[vi].copy(),
        )

    # -- geometry (for renderers) ----------------------------------------------------------
    @property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the URDF bound to this model (loaded on first use; shared,
        read-only, by every humanoid loaded from the same URDF with the same joints and
        scale: a story's actors pay for it once per size).  A scaled humanoid's meshes
        and their placements are scaled with its joints."""
        if self._visual_model is None:
            key = (str(self.urdf_path), tuple(self.model.names), self.scale)
            gm = _VISUAL_MODELS.get(key)
            if gm is None:
                gm = _VISUAL_MODELS[key] = pin.buildGeomFromUrdf(
                    self.model,
                    str(self.urdf_path),
                    pin.GeometryType.VISUAL,
                    package_dirs=[str(_share_dir())],
                )
                if self.scale != 1.0:
                    for g in gm.geometryObjects:
                        g.meshScale = np.asarray(g.meshScale) * self.scale
                        g.placement = pin.SE3(g.placement.rotation,
                                              g.placement.translation * self.scale)
            self._visual_model = gm
        return self._visual_model

    @property
    def visual_frames(self) -> pin.GeometryModel:
        """The visual geometry's *placements* without its meshes: the same geometry
        objects as :attr:`visual_model` (names, parent joints and frames, placements,
        mesh paths and scales) holding a 1 mm sphere instead of the mesh — what
        :class:`servo.humanoid.body.BodyPlacements` needs to pose the parts.  Parsing the
        URDF's meshes (:attr:`visual_model`, ≈ 0.4 s of CPU) happens once per machine:
        the placements are kept in ``$XDG_CACHE_HOME/director/visual-frames`` (the
        per-user cache folder the director also keeps its decimated meshes in; JSON,
        keyed by the URDF file, the model's joints and frames and Pinocchio's version;
        a malformed file is rebuilt).  Loaded on first use."""
        if self._visual_frames is None:
            self._visual_frames = _frames_model(self._visual_frame_rows())
        return self._visual_frames

    def _visual_frame_rows(self) -> list[dict]:
        model = self.model
        key = json.dumps([
            str(self.urdf_path), self.urdf_path.stat().st_size,
            self.urdf_path.stat().st_mtime_ns, pin.__version__, int(model.nq), self.scale,
            list(model.names), [f.name for f in model.frames],
        ])
        digest = hashlib.sha256(key.encode()).hexdigest()[:32]
        path = _cache_dir() / "visual-frames" / f"{digest}.json"
        try:
            rows = json.loads(path.read_text())
            if isinstance(rows, list) and all(_frame_row_ok(r, model) for r in rows):
                return rows
        except (OSError, ValueError):
            pass  # absent or unreadable: rebuild
        rows = [
            {
                "name": g.name,
                "joint": int(g.parentJoint),
                "frame": int(g.parentFrame),
                "placement": np.asarray(g.placement.homogeneous).tolist(),
                "mesh": g.meshPath,
                "scale": np.asarray(g.meshScale, dtype=float).tolist(),
            }
            for g in self.visual_model.geometryObjects
        ]
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps(rows))
            os.replace(tmp, path)
        except OSError:
            pass  # a read-only home: rebuilt next time
        return rows

    # -- read-only views (for checks and tests) ---------------------------------------
    def eyes_rows_and_jacobian(self, q: np.ndarray) -> tuple[list, np.ndarray]:
        """The gaze servo's fused read of the eyes (:meth:`_eyes_rows_and_jacobian`):
        ``(oMeyes as nested lists, J 6 x nv LOCAL)`` for a checked float64 ``q``."""
        return self._eyes_rows_and_jacobian(q)

    @property
    def visual_model_built(self) -> bool:
        """Whether the visual geometry (the meshes: a start-up cost) has been built."""
        return self._visual_model is not None


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "director"


def _frame_row_ok(r, model: pin.Model) -> bool:
    """A cached row is well formed and names joints and frames the model has."""
    try:
        M = np.asarray(r["placement"], dtype=float)
        return (
            isinstance(r["name"], str) and isinstance(r["mesh"], str)
            and 0 <= int(r["joint"]) < model.njoints and 0 <= int(r["frame"]) < model.nframes
            and M.shape == (4, 4) and bool(np.isfinite(M).all())
            and np.asarray(r["scale"], dtype=float).shape == (3,)
        )
    except (KeyError, TypeError, ValueError):
        return False


def _frames_model(rows: list[dict]) -> pin.GeometryModel:
    import coal  # Pinocchio's collision library (installed with it)

    gm = pin.GeometryModel()
    dot = coal.Sphere(1e-3)
    for r in rows:
        M = np.asarray(r["placement"], dtype=float)
        g = pin.GeometryObject(
            r["name"], int(r["joint"]), int(r["frame"]), pin.SE3(M[:3, :3], M[:3, 3]), dot,
            r["mesh"], np.asarray(r["scale"], dtype=float),
        )
        gm.addGeometryObject(g)
    return gm


#: the visual geometry models built so far, by (URDF path, joint names, scale)
_VISUAL_MODELS: dict[tuple, pin.GeometryModel] = {}


def _scale_model(model: pin.Model, s: float) -> None:
    """Uniform scaling of a URDF model in place (see ``load_humanoid``'s ``scale``)."""
    for j in range(1, model.njoints):
        M = model.jointPlacements[j]
        model.jointPlacements[j] = pin.SE3(M.rotation, M.translation * s)
        Y = model.inertias[j]
        model.inertias[j] = pin.Inertia(Y.mass * s**3, Y.lever * s, Y.inertia * s**5)
    for f in model.frames:
        f.placement = pin.SE3(f.placement.rotation, f.placement.translation * s)


def _axis(spec: str | Sequence[float]) -> np.ndarray:
    if isinstance(spec, str):
        key = spec.lower().lstrip("+-")
        if key not in _AXES:
            raise HumanoidError(f"axis must be one of x, y, z, -x, -y, -z; got {spec!r}")
        v = np.array(_AXES[key])
        return -v if spec.startswith("-") else v
    v = np.asarray(spec, dtype=float)
    if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) < 1e-9:
        raise HumanoidError(f"axis must be a non-zero 3-vector, got {spec!r}")
    return v / np.linalg.norm(v)


def _default_chains(model: pin.Model, head_joint: int) -> dict[str, tuple[str, ...]]:
    """Chains for any URDF: the head's supporting revolute joints, the last ones named
    neck/head/cervical (else the last three) being the neck."""
    support = [
        model.names[j]
        for j in model.supports[head_joint][1:]
        if model.names[j] not in ROOT_JOINTS and model.joints[j].nv == 1
    ]
    neck = [n for n in support if any(k in n.lower() for k in ("neck", "head", "cervical"))]
    if not neck:
        neck = support[-3:]
    return {
        "5dof": tuple(neck) + EYE_JOINTS,
        "10dof": tuple(support) + EYE_JOINTS,
        "13dof": ROOT_JOINTS[:3] + tuple(support) + EYE_JOINTS,
    }


def load_humanoid(
    urdf_path: str | Path | None = None,
    head_link: str = "middle_head",
    eye_limits_deg: tuple[float, float] = (28.0, 28.0),
    *,
    eye_offset: Sequence[float] | None = None,
    up_axis: str | Sequence[float] | None = None,
    forward_axis: str | Sequence[float] = "x",
    chains: dict[str, Sequence[str]] | None = None,
    scale: float = 1.0,
) -> Humanoid:
    """Load a URDF humanoid and give it root joints, eyes and gaze chains.

    ``urdf_path`` defaults to example-robot-data's ``human_description/robots/human.urdf``
    (a relative path is resolved against :func:`robots_dir`).  ``head_link`` names the
    link carrying the eyes; ``eye_offset`` is the cyclopean eye centre in that link's
    frame (default: measured for human.urdf, the link origin otherwise).  ``up_axis``
    defaults to ``"y"`` for human.urdf and ``"z"`` (REP 103) for others.  ``chains``
    overrides the joint lists of the named chains.

    ``scale`` (in [0.5, 1.5]) sizes the whole body uniformly (a taller or smaller
    person of the same proportions): every joint and frame placement of the URDF,
    the eye offset, the link inertias (mass × s³, lever × s, rotational inertia × s⁵)
    and, in :attr:`Humanoid.visual_model`, the meshes and their placements.  So the
    kinematics follow: eye height, arm and leg lengths (reach, step length), the
    anthropometric points of the shot sizes.  ``Humanoid.scale`` keeps it.
    """
    scale = float(scale)
    if not (math.isfinite(scale) and 0.5 <= scale <= 1.5):
        raise HumanoidError(f"scale must be a number in [0.5, 1.5], got {scale!r}")
    path = (
        robots_dir() / "human_description/robots/human.urdf"
        if urdf_path is None
        else Path(urdf_path)
    )
    if not path.is_absolute() and not path.exists():
        path = robots_dir() / path
    if not path.is_file():
        raise HumanoidError(f"URDF not found: {path}")
    is_human = path.name == "human.urdf" and "human_description" in path.parts
    yaw_lim, pitch_lim = (float(a) for a in eye_limits_deg)
    if not (0.0 < yaw_lim <= 90.0 and 0.0 < pitch_lim <= 90.0):
        raise HumanoidError(f"eye limits must be in (0, 90] degrees, got {eye_limits_deg}")
    up = _axis(up_axis if up_axis is not None else ("y" if is_human else "z"))
    forward = _axis(forward_axis)
    if abs(float(up @ forward)) > 1e-6:
        raise HumanoidError("up and forward axes must be orthogonal")
    right = np.cross(forward, up)

    try:
        body = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise HumanoidError(f"cannot parse URDF {path}: {exc}") from exc
    if not body.existBodyName(head_link):
        links = [f.name for f in body.frames if f.type == pin.FrameType.BODY]
        raise HumanoidError(
            f"no link named {head_link!r} in {path.name}; links: {', '.join(links)}"
        )

    if scale != 1.0:
        _scale_model(body, scale)

    # 1. root: three world-axis prismatic joints and a yaw about the up axis.
    a = np.array
    root = pin.Model()
    parent = 0
    big = ROOT_TRANSLATION_LIMIT_M
    for name, jm in zip(
        ROOT_JOINTS[:3], (pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ())
    ):
        parent = root.addJoint(
            parent,
            jm,
            pin.SE3.Identity(),
            name,
            a([1e3]),
            a([ROOT_SPEED_LIMIT]),
            a([-big]),
            a([big]),
        )
        root.addJointFrame(parent)
    parent = root.addJoint(
        parent,
        pin.JointModelRevoluteUnaligned(*up),
        pin.SE3.Identity(),
        "root_yaw",
        a([1e3]),
        a([ROOT_YAW_SPEED_LIMIT]),
        a([-4 * np.pi]),
        a([4 * np.pi]),
    )
    root_frame = root.addJointFrame(parent)
    model = pin.appendModel(root, body, root_frame, pin.SE3.Identity())

    # 2. eyes: yaw about the head's up axis, pitch about its right axis, optical frame.
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    head_fid = model.getFrameId(head_link)
    wRh = data.oMf[head_fid].rotation  # head link orientation at neutral
    up_h, right_h, fwd_h = wRh.T @ up, wRh.T @ right, wRh.T @ forward
    offset = a(
        HUMAN_EYE_OFFSET if (eye_offset is None and is_human) else (eye_offset or (0, 0, 0)),
        dtype=float,
    )
    if offset.shape != (3,) or not np.isfinite(offset).all():
        raise HumanoidError(f"eye_offset must be a finite 3-vector, got {eye_offset!r}")
    offset = offset * scale
    eyes = pin.Model()
    y = np.deg2rad(yaw_lim)
    p = np.deg2rad(pitch_lim)
    j_yaw = eyes.addJoint(
        0,
        pin.JointModelRevoluteUnaligned(*up_h),
        pin.SE3(np.eye(3), offset),
        "eye_yaw",
        a([1.0]),
        a([EYE_SPEED_LIMIT]),
        a([-y]),
        a([y]),
    )
    eyes.addJointFrame(j_yaw)
    # pitch about +x of the optical frame (right): positive looks up
    j_pitch = eyes.addJoint(
        j_yaw,
        pin.JointModelRevoluteUnaligned(*right_h),
        pin.SE3.Identity(),
        "eye_pitch",
        a([1.0]),
        a([EYE_SPEED_LIMIT]),
        a([-p]),
        a([p]),
    )
    pitch_frame = eyes.addJointFrame(j_pitch)
    hRe = np.column_stack([right_h, -up_h, fwd_h])  # optical: x right, y down, z forward
    eyes.addFrame(
        pin.Frame(
            EYES_FRAME, j_pitch, pitch_frame, pin.SE3(hRe, np.zeros(3)), pin.FrameType.OP_FRAME
        )
    )
    model = pin.appendModel(model, eyes, head_fid, pin.SE3.Identity())

    head_joint = model.frames[model.getFrameId(head_link)].parentJoint
    table = (
        {k: tuple(v) for k, v in HUMAN_CHAINS.items()}
        if is_human
        else _default_chains(model, head_joint)
    )
    if chains:
        table.update({k: tuple(v) for k, v in chains.items()})
    humanoid = Humanoid(model, path, head_link, table, up, forward)
    humanoid.scale = scale
    for name in table:  # validate names now: a clear error at load time
        humanoid.chain(name)
    return humanoid
