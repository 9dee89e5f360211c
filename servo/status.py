"""What a servo step reports to the behaviour layer: status, reason, twist (issue 3 §2).

* RUNNING — the task is being performed;
* CONVERGED — ``‖e1‖ < precision``;
* IMPOSSIBLE — with a ``reason``: a feature is undefined (target behind the image
  plane, line through the optical centre, coincident segment ends…; the twist is
  then zero), image points are outside the image beyond the margin (image lines:
  missing it by more than the margin), the interaction matrix lost rank and the
  error lies in the lost directions, or (opt-in stall rule) "no progress": ‖e‖ did
  not decrease by 1 % for ``stall_time`` seconds.

Every array in a :class:`ServoResult` is finite.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

__all__ = ["TaskStatus", "ServoResult"]


class TaskStatus(enum.Enum):
    """State of a visual task (the reason is in :class:`ServoResult`)."""

    RUNNING = "running"
    CONVERGED = "converged"
    IMPOSSIBLE = "impossible"


@dataclass
class ServoResult:
    """One control step: the twist to apply and why."""

    twist: np.ndarray  # (6,) camera twist (v, ω), camera frame, m/s and rad/s
    error: np.ndarray  # e1 = s − s* (angles wrapped)
    value: np.ndarray  # s
    status: TaskStatus
    reason: str = ""
    gain: float = 0.0  # λ used this step
    rank: int = 0  # numerical rank of W
    secondary: dict = field(default_factory=dict)  # task name -> its contribution to the twist

    @property
    def error_norm(self) -> float:
        return float(np.sqrt(self.error @ self.error))
