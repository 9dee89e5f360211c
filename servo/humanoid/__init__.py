"""servo.humanoid: a humanoid's gaze chain under Pinocchio (thesis ch 3).

``model`` (URDF + eyes + chains), ``gaze`` (H = L·J image-space servo on a chain),
``limits`` (the two joint-limit methods of §3.3).  Pure kinematics: no engine, no
behaviours.
"""

from servo.humanoid.model import Chain, Humanoid, HumanoidError, load_humanoid, robots_dir

__all__ = ["Chain", "Humanoid", "HumanoidError", "load_humanoid", "robots_dir"]
