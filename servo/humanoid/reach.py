"""Reaching: a hand-frame position task on an arm chain of the Pinocchio humanoid.

The task drives the position of a hand frame (``right_hand`` / ``left_hand`` of
human.urdf) to a point, with the arm's joints only (clavicle, shoulder ×3, elbow
×2, wrist ×2): the same first-order kinematic servo as the gaze (thesis §1.6,
eq 3.4–3.8 with the image point replaced by the hand's position):

    e = p_hand(q) − p*,          ṗ = J_p(q) q̇  (J_p: 3 rows of the frame Jacobian,
                                                 LOCAL_WORLD_ALIGNED, arm columns)
    q̇ = −λ J_p⁺ e + (I − J_p⁺J_p) e2

with ``J_p⁺`` the damped pseudo-inverse ``J_pᵀ (J_p J_pᵀ + μ² I)⁻¹`` (stays bounded
near the arm's singular stretched pose) and, in its null space, the joint-limit
gradient of the thesis (eq 3.10–3.12: ``GradientLimits``, thresholds eq 3.9) plus
a weak pull toward the rest pose (the elbow does not wander).  Joint speeds are
capped (``max_speed`` rad/s) and every step ends inside the joint limits (a hard
clip: an axis at its limit stays there), so the limits are always respected.

Statuses (as the gaze servo's, ``servo.law.TaskStatus``): CONVERGED when the hand is
within ``precision`` m of the target; IMPOSSIBLE when the target is out of the
arm's reach (farther from the shoulder than the stretched arm) or the error made
no progress (1 %) for ``stall_time`` s (blocked by the limits).  Never NaN: a
degenerate Jacobian gives a zero step.

Conventions: points in the humanoid's model frame (human.urdf: X forward, Y up, Z
right; the root joints place the body), metres, radians.  :func:`rest_blend`
brings an arm back to its hanging pose (put down, hands free).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from servo.humanoid.limits import GradientLimits
from servo.law import TaskStatus
from servo.linalg import null_projector, pinv_dls

ARM = ("clavicle_joint_X", "shoulder_Z", "shoulder_X", "shoulder_Y", "elbow_Z", "elbow_Y",
       "wrist_Z", "wrist_X")


@dataclass
class ReachInfo:
    error: float
    reason: str = ""


class ReachTask:
    """Hand-frame position servo on one arm (see the module docstring)."""

    def __init__(self, humanoid, side: str = "right", gain: float = 4.0,
                 precision: float = 0.02, max_speed: float = 2.5, damping: float = 0.04,
                 stall_time: float = 1.5, rest_weight: float = 0.3):
        import pinocchio as pin

        if side not in ("left", "right"):
            raise ValueError(f"side must be 'left' or 'right', got {side!r}")
        self.h = humanoid
        self.side = side
        m = humanoid.model
        self.model = m
        self.data = m.createData()
        self.frame = m.getFrameId(f"{side}_hand")
        self.joints = [f"{side}_{j}" for j in ARM]
        self.qi = np.array([m.joints[m.getJointId(j)].idx_q for j in self.joints])
        self.vi = np.array([m.joints[m.getJointId(j)].idx_v for j in self.joints])
        self.lo = m.lowerPositionLimit[self.qi].copy()
        self.hi = m.upperPositionLimit[self.qi].copy()
        self.limits = GradientLimits(beta=2.0, stop_rule=False)
        self.shoulder = m.getJointId(f"{side}_shoulder_Z")
        self.gain, self.precision = float(gain), float(precision)
        self.max_speed, self.damping = float(max_speed), float(damping)
        self.stall_time = float(stall_time)
        self.rest_weight = float(rest_weight)
        self.rest = humanoid.q_neutral[self.qi].copy()
        self.reach = self._arm_length()
        self._best = np.inf
        self._since = 0.0
        self._pin = pin

    def _arm_length(self) -> float:
        pin = self._pin if hasattr(self, "_pin") else __import__("pinocchio")
        q = self.h.q_neutral.copy()
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        s = self.data.oMi[self.shoulder].translation
        hand = self.data.oMf[self.frame].translation
        return float(np.linalg.norm(hand - s)) * 1.02

    def hand(self, q) -> np.ndarray:
        """The hand frame's position (model frame) at q."""
        pin = self._pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.frame)
        return self.data.oMf[self.frame].translation.copy()

    def shoulder_position(self, q) -> np.ndarray:
        self._pin.forwardKinematics(self.model, self.data, q)
        return self.data.oMi[self.shoulder].translation.copy()

    def reset(self) -> None:
        self._best, self._since = np.inf, 0.0

    def step(self, q, target, dt: float) -> tuple[np.ndarray, TaskStatus, ReachInfo]:
        """One servo step toward ``target`` (model frame): (new q, status, info)."""
        pin = self._pin
        q = np.asarray(q, dtype=float).copy()
        target = np.asarray(target, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        p = self.data.oMf[self.frame].translation.copy()
        e = p - target
        err = float(np.linalg.norm(e))
        if not np.all(np.isfinite(e)):
            return q, TaskStatus.IMPOSSIBLE, ReachInfo(float("inf"), "the target is not finite")
        s = self.data.oMi[self.shoulder].translation
        if float(np.linalg.norm(target - s)) > self.reach:
            return q, TaskStatus.IMPOSSIBLE, ReachInfo(err, "the target is out of the arm's reach")
        if err < self.precision:
            self.reset()
            return q, TaskStatus.CONVERGED, ReachInfo(err)
        J = pin.getFrameJacobian(self.model, self.data, self.frame,
                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, self.vi]
        Jp = pinv_dls(J, self.damping)  # Jᵀ (J Jᵀ + λ² I)⁻¹ (damped least squares)
        qa = q[self.qi]
        P = null_projector(Jp, J)  # eq 2.12
        # secondary terms: joint limits (eq 3.12) and a weak pull to the rest pose
        e2 = self.limits.gradient(qa, self.lo, self.hi) + self.rest_weight * (qa - self.rest)
        dq = -self.gain * (Jp @ e) - P @ e2
        if not np.all(np.isfinite(dq)):
            dq = np.zeros_like(dq)
        top = float(np.max(np.abs(dq))) if dq.size else 0.0
        if top > self.max_speed:
            dq *= self.max_speed / top
        q[self.qi] = np.clip(qa + dq * dt, self.lo, self.hi)
        # stall: no 1 % progress on the best error for stall_time s
        if err < 0.99 * self._best:
            self._best, self._since = err, 0.0
        else:
            self._since += dt
        if self._since >= self.stall_time:
            return q, TaskStatus.IMPOSSIBLE, ReachInfo(err, "the hand makes no progress "
                                                            "(joint limits)")
        return q, TaskStatus.RUNNING, ReachInfo(err)

    def rest_step(self, q, dt: float, rate: float = 2.0) -> tuple[np.ndarray, bool]:
        """Blend the arm toward its rest pose (first order, ``rate`` 1/s, capped speed);
        (new q, at rest)."""
        q = np.asarray(q, dtype=float).copy()
        qa = q[self.qi]
        d = self.rest - qa
        step = np.clip(rate * d * dt, -self.max_speed * dt, self.max_speed * dt)
        q[self.qi] = np.clip(qa + step, self.lo, self.hi)
        return q, bool(np.max(np.abs(d)) < 0.02)


def rest_blend(task: ReachTask, q, dt: float) -> tuple[np.ndarray, bool]:
    return task.rest_step(q, dt)
