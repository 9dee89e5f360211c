"""``blend_to``: an animated transition from the live camera to another one (issue 8).

A cut (``cut_to``) shows the new camera's framing at once; a **blend** carries the
film from the old camera's pose to the new camera's over ``duration`` s, so the
viewer sees one continuous camera move (Cinemachine's blends; the thesis's animated
transitions between framings, §5.2.2).  The new camera keeps running its own task
during the blend, on a pose of its own (:attr:`CameraAgent.task_pose`); what it
shows is the interpolation

    p(t) = (1 - s) p_old(t) + s p_new(t),   R(t) = R_old(t) exp(s log(R_old^T R_new)),
    s = 3u^2 - 2u^3 (smoothstep),  u = (t - t0) / duration,

re-levelled (Annex A).  Both ends move with their cameras, and ds/du = 0 at u = 0 and
u = 1: at the start the film moves as the old camera did, at the end as the new one
does -- velocity is continuous across the whole transition.  The peak acceleration
of the smoothstep term is 6 D / duration^2 (D the distance between the two poses):
a blend asked shorter than the camera's acceleration bound allows is stretched to
``sqrt(6 D / (0.9 accel))`` (the duration used is recorded in the task's ``reason``):
a tenth of the bound is left to the two cameras' own motions, which add to the
smoothstep's (the new camera goes on moving on its task, away or toward, during it).

The :class:`Blend` object is the primitive's task source (status ``running`` while
the blend is pending -- the cut waits for ``film.min_shot`` -- or under way, ``done``
at its end); the bridge records it as ``CAM:blend_to@t`` in the tick's task table,
which is how ``director report`` tells a blend from a cut.
"""

from __future__ import annotations

import math

import numpy as np

from director.shots.base import DONE, RUNNING, Report
from servo.se3 import exp_so3, log_so3
from servo.se3_float import level_pose

#: the share of the acceleration bound a blend's smoothstep may use (module docstring)
BLEND_SHARE = 0.9


def smoothstep(u: float) -> float:
    """3u^2 - 2u^3 on [0, 1] (zero slope at both ends)."""
    u = min(1.0, max(0.0, u))
    return u * u * (3.0 - 2.0 * u)


def blend_pose(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """The pose a fraction ``s`` of the way from ``a`` to ``b`` (module docstring):
    straight line for the position, geodesic (slerp) for the orientation, level."""
    out = np.eye(4)
    out[:3, 3] = (1.0 - s) * a[:3, 3] + s * b[:3, 3]
    out[:3, :3] = a[:3, :3] @ exp_so3(s * log_so3(a[:3, :3].T @ b[:3, :3]))
    return level_pose(out)


class Blend:
    """A requested blend into ``camera`` (module docstring)."""

    kind = "blend_to"

    def __init__(self, camera: str, duration: float):
        self.camera = camera
        self.duration = float(duration)
        self.report = Report()
        self.source: str | None = None  # the camera blended from, once under way
        self.t0: float | None = None
        self.length = self.duration  # the duration used (stretched by the accel bound)

    def start(self, source: str, t: float, distance: float, accel: float) -> None:
        self.source, self.t0 = source, t
        need = math.sqrt(6.0 * distance / (BLEND_SHARE * accel)) if accel > 0 else 0.0
        self.length = max(self.duration, need)
        self.report.status = RUNNING
        self.report.reason = f"from {source} in {self.length:.2f} s"

    def fraction(self, t: float) -> float:
        if self.t0 is None:
            return 0.0
        if self.length <= 0.0:
            return 1.0
        return smoothstep((t - self.t0) / self.length)

    def over(self, t: float) -> bool:
        return self.t0 is not None and t - self.t0 >= self.length - 1e-9

    def finish(self) -> None:
        self.report.status = DONE
        self.report.error = 0.0


class Cut:
    """A forced cut into ``camera`` (``cut_to(camera, force=true)``): ``running`` until
    the engine cuts, then ``done``; its reason says whether the cut came before
    ``film.min_shot`` (what the report counts as a forced cut)."""

    kind = "cut_to"

    def __init__(self, camera: str):
        self.camera = camera
        self.report = Report()
        self.t0: float | None = None

    def start(self, t: float, early: bool) -> None:
        self.t0 = t
        self.report.status = DONE
        self.report.reason = "forced before min_shot" if early else "forced"

    def finish(self) -> None:
        self.report.status = DONE


__all__ = ["Blend", "Cut", "blend_pose", "smoothstep"]
