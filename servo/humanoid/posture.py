"""How a humanoid holds itself while looking: head pitch, trunk and neck flexion.

The measures a viewer reads at a glance (issue 10: "he folds in two"), from a body
configuration ``q`` of a :class:`~servo.humanoid.model.Humanoid`, in degrees:

* **head pitch**: how far below the horizontal the head's forward axis points -- the
  ``eyes`` frame's optical axis with both eye joints at 0, against the body's up axis
  (``Humanoid.up``): positive looks down;
* **trunk flexion**: the sum of the trunk's flexion joints (human.urdf's
  ``middle_lumbar_Z`` + ``middle_thoracic_Z``), positive forward -- the sign convention
  written in :mod:`servo.humanoid.model`;
* **neck flexion**: ``middle_cervical_Z``, positive forward.
"""

from __future__ import annotations

import math

import numpy as np

from servo.humanoid.model import EYE_JOINTS, Humanoid

__all__ = ["TRUNK_FLEXION", "NECK_FLEXION", "head_pitch_deg", "posture_series"]

#: trunk and neck flexion joints of human.urdf (positive forward, servo.humanoid.model)
TRUNK_FLEXION = ("middle_lumbar_Z", "middle_thoracic_Z")
NECK_FLEXION = ("middle_cervical_Z",)


def head_pitch_deg(h: Humanoid, q) -> float:
    """Head pitch (deg, positive down) of configuration ``q``: the eyes at 0."""
    q = np.array(q, dtype=float)
    for n in EYE_JOINTS:
        q[h.q_index(n)] = 0.0
    z = h.eyes_pose(q)[:3, 2]
    return -math.degrees(math.asin(max(-1.0, min(1.0, float(z @ h.up)))))


def posture_series(h: Humanoid, Q, step: int = 1) -> dict[str, np.ndarray]:
    """Per configuration of ``Q`` (rows; every ``step``-th): ``head_pitch``,
    ``trunk_flexion`` and ``neck_flexion`` (deg)."""
    trunk = [h.q_index(n) for n in TRUNK_FLEXION]
    neck = [h.q_index(n) for n in NECK_FLEXION]
    pitch, tr, nk = [], [], []
    for k in range(0, len(Q), step):
        q = Q[k]
        tr.append(math.degrees(sum(float(q[i]) for i in trunk)))
        nk.append(math.degrees(sum(float(q[i]) for i in neck)))
        pitch.append(head_pitch_deg(h, q))
    return {"head_pitch": np.array(pitch), "trunk_flexion": np.array(tr),
            "neck_flexion": np.array(nk)}
