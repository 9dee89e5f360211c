"""Object motions driven by behaviours (``move_object``): timed Kochanek--Bartels
travels appended to an object's :class:`director.world.MotionSequence`, so the
world's exact velocities (``World.twist``) hold for the cameras that track it."""

from __future__ import annotations

import numpy as np

from director import world as W
from director.shots.base import DONE, Report
from director.world import World
from hpts.host import RUNNING
from servo.spline import EaseInOut, SplineTravel, TCBSpline


class Hold:
    """An object at rest from ``start`` on (a stopped ``move_object``)."""

    def __init__(self, start: float, point):
        self.start = float(start)
        self.point = np.asarray(point, dtype=float).copy()

    def position(self, t):
        return self.point.copy()

    def velocity(self, t):
        return np.zeros(3)


class Travel:
    """A timed Kochanek--Bartels travel (thesis Annex C): ``servo.spline.SplineTravel``
    through ``keys`` from ``start`` for ``duration`` s, at constant speed along the
    curve with ease-in / ease-out (it starts and ends at rest, its velocity is
    continuous and is the exact time derivative of its position); before the start
    it rests at the first key, after the end at the last."""

    def __init__(self, keys, start: float, duration: float):
        self.keys = np.asarray(keys, dtype=float)
        self.start, self.end = float(start), float(start) + float(duration)
        self.travel = SplineTravel(TCBSpline(self.keys), duration, EaseInOut(),
                                   start_time=start)

    def position(self, t):
        if t >= self.end:
            return self.keys[-1].copy()
        return np.asarray(self.travel.position(t), dtype=float)

    def velocity(self, t):
        if t <= self.start or t >= self.end:
            return np.zeros(3)
        return np.asarray(self.travel.velocity(t), dtype=float)


class ObjectMotion:
    """A behaviour-driven motion of a scene object (``move_object``): a
    :class:`Travel` (Kochanek--Bartels, thesis Annex C) from the object's position
    at the call through the waypoints, appended to the object's
    :class:`director.world.MotionSequence` so that the world's exact velocities
    (``World.twist``, used by pursuit's tracking compensation, eq 2.10-2.11) hold.
    Done when the path's last key is reached; a newer move of the same object
    replaces it (this handle reads ``stopped``); ``stop h`` holds the object where it
    is."""

    def __init__(self, world: World, name: str, path):
        self.world, self.name, self.path = world, name, path
        self.end = path.end
        self.report = Report()
        o = world.objects[name]
        old = o.path
        if old is None:
            seq = W.MotionSequence([], o.pose[:3, 3].copy())
        elif isinstance(old, W.MotionSequence):
            seq = W.MotionSequence(list(old.paths), old.rest)
        else:
            seq = W.MotionSequence([old], o.pose[:3, 3].copy())
        seq.paths.append(path)  # starts last: active from now on
        o.path = seq

    def current(self) -> bool:
        o = self.world.objects[self.name]
        return isinstance(o.path, W.MotionSequence) and bool(o.path.paths) and \
            o.path.paths[-1] is self.path

    def update(self, t: float, dt: float) -> None:
        p = self.world.objects[self.name].pose[:3, 3]
        self.report.error = float(np.linalg.norm(self.path.keys[-1] - p))
        if t + dt >= self.end - 1e-9 and self.report.status == RUNNING:
            self.report.status = DONE
            self.report.error = 0.0

    def stop(self, t: float) -> None:
        if self.current():
            o = self.world.objects[self.name]
            o.path.paths.append(Hold(t, o.path.position(t)))
