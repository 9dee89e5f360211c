"""servo.humanoid: a humanoid's gaze chain under Pinocchio (thesis ch 3).

``model`` (URDF + eyes + chains), ``gaze`` (H = L·J image-space servo on a chain),
``limits`` (the two joint-limit methods of §3.3).  Pure kinematics: no engine, no
behaviours.
"""

from servo.humanoid.gaze import (
    GazeServo,
    GazeTask,
    look_at_point,
    look_at_rectangle,
    look_from_distance,
    look_with_axis,
)
from servo.humanoid.limits import GradientLimits, PerAxisLimits
from servo.humanoid.model import Chain, Humanoid, HumanoidError, load_humanoid, robots_dir

__all__ = [
    "Chain",
    "GazeServo",
    "GazeTask",
    "GradientLimits",
    "Humanoid",
    "HumanoidError",
    "PerAxisLimits",
    "load_humanoid",
    "look_at_point",
    "look_at_rectangle",
    "look_from_distance",
    "look_with_axis",
    "robots_dir",
]
