"""Camera shots, one module per shot (as pink keeps one task per file); the shared
machinery (task base, report, statuses) is in :mod:`director.shots.base` (the re-levelling:
:func:`servo.se3_float.level_pose`)."""

from director.shots.base import (
    DONE,
    IMPOSSIBLE,
    RUNNING,
    CameraTask,
    FeatureServo,
    Report,
    rotate_toward,
)
from director.shots.over_shoulder import NEAR_HALF_WIDTH, OverShoulder, over_shoulder_pose
from director.shots.painting import is_painting, painting_shot
from director.shots.pan import Pan
from director.shots.placement import Placement
from director.shots.pursuit import pursuit
from director.shots.rails import Rails
from director.shots.travelling import travelling

__all__ = ["DONE", "IMPOSSIBLE", "NEAR_HALF_WIDTH", "RUNNING", "CameraTask", "FeatureServo",
           "OverShoulder",
           "Pan", "Placement", "Rails", "Report", "is_painting", "over_shoulder_pose",
           "painting_shot", "pursuit", "rotate_toward", "travelling"]
