"""servo: image-based visual servoing of virtual cameras and of humanoid gaze
chains (Pinocchio).  Pure perception-action maths: knows nothing of behaviours
nor of the engine.

Conventions (owned here, checked numerically in the tests): camera frame x
right, y down, z forward; normalised image coordinates x = X/Z, y = Y/Z;
twists ordered (v, ω) and expressed in the camera frame; ``cMo`` is the 4×4
homogeneous pose of the object (world) frame in the camera frame.
"""
