"""The over-the-shoulder dialogue shot (thesis §5.2.2.2, Fig 5.9)."""

from __future__ import annotations

import math

import numpy as np

from director.shots.base import IMPOSSIBLE, UP, FeatureServo
from director.world import inverse_pose, look_at
from servo.features import Line, Point, Stack, object_twist_in_camera


def over_shoulder_pose(axis_a, head_b, width: int, focal_px: float, side: float = 1.0,
                       shoulder: float = 0.45) -> np.ndarray | None:
    """The external reverse-angle pose of a dialogue (thesis §5.2.2.2, Fig 5.9;
    Arijon's one-third / two-thirds split): the camera stands behind actor A, beside
    A's shoulder, at the height of B's head with a level, horizontal optical axis, so
    that B's head (the speaker) and A's body axis (a vertical line through
    ``axis_a``) are on the two thirds verticals of the image and A's axis is vertical.

    Horizontal plane: the camera is ``c = a + s u + shoulder side`` (u from B to A,
    ``side = ±(up x u)``); seen from c, A and B subtend the angle
    ``theta(s) = atan(shoulder / s) - atan(shoulder / (s + D))`` (D = |AB|), which
    decreases from ``pi/2 - atan(shoulder/D)`` at s = 0 to 0; the thirds ask for
    ``alpha = 2 atan(width / (6 focal_px))``, so s is found by bisection, and the
    optical axis bisects the directions to A and B (each at alpha / 2 from it, at
    ``x = ±width / (6 f)`` in normalised image coordinates).  None when the actors are
    at the same place or the field of view is too wide for such a shot."""
    a = np.asarray(axis_a, dtype=float)[:2]
    hb = np.asarray(head_b, dtype=float)
    b = hb[:2]
    D = float(np.linalg.norm(a - b))
    if D < 0.2:
        return None
    u = (a - b) / D
    n = side * np.array([-u[1], u[0]])  # up x u, on the chosen side
    alpha = 2.0 * math.atan(width / (6.0 * focal_px))

    def theta(s):
        return math.atan2(shoulder, s) - math.atan2(shoulder, s + D)

    if alpha >= theta(0.0) - 1e-9:
        return None
    lo, hi = 0.0, 1.0
    while theta(hi) > alpha:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if theta(mid) > alpha else (lo, mid)
    c = a + 0.5 * (lo + hi) * u + shoulder * n
    ea, eb = (a - c) / np.linalg.norm(a - c), (b - c) / np.linalg.norm(b - c)
    d = ea + eb
    d = d / np.linalg.norm(d)
    eye = np.array([c[0], c[1], hb[2]])
    pose, _ = look_at(eye, eye + np.array([d[0], d[1], 0.0]))
    return pose


class OverShoulder(FeatureServo):
    """The dialogue shot of thesis Fig 5.9 (§5.2.2.2): placed at
    :func:`over_shoulder_pose` (the coarse look-at / look-from placement of the
    thesis, here exact), then a servo on a point at the speaker's head and a line
    along the other actor's body axis (the line forbids the roll); s* is their image
    from that pose (the thirds).  Done at convergence; it keeps servoing (the actors
    may move) whether the camera is live or not.  ``axis_fn(t)`` is a point of the
    other actor's body axis, ``head_fn(t)`` the speaker's head."""

    kind = "over_shoulder"

    def __init__(self, axis_fn, head_fn, side: float = 1.0, axis_vel=None, head_vel=None):
        super().__init__(self._make, gain=2.0, precision=0.01, converge_done=True,
                         timeout=None, v_max=1.5, w_max=1.2, level_roll=True,
                         dsdt_fn=self._dsdt if axis_vel is not None else None)
        self.axis_fn, self.head_fn, self.side = axis_fn, head_fn, side
        self.axis_vel, self.head_vel = axis_vel, head_vel
        self.placement: np.ndarray | None = None
        self.s_star: np.ndarray | None = None

    def features(self, t: float) -> Stack:
        return Stack([Point(self.head_fn(t)), Line(self.axis_fn(t), UP)])

    def _dsdt(self, cMw, t):
        """Tracking (thesis eq 2.10-2.11, alpha = 1): each feature moves with its own
        actor -- the head point with the speaker, the axis line with the other."""
        ph = object_twist_in_camera(cMw, self.head_vel(t))
        pa = object_twist_in_camera(cMw, self.axis_vel(t))
        return np.concatenate([Point(self.head_fn(t)).dsdt_object(cMw, ph),
                               Line(self.axis_fn(t), UP).dsdt_object(cMw, pa)])

    def _make(self, world, t):
        if self.s_star is None:
            self.s_star = self.features(t).value(inverse_pose(self.placement))
        return self.features(t), self.s_star, None

    def begin(self, cam, world, t):
        super().begin(cam, world, t)
        self.placement = over_shoulder_pose(self.axis_fn(t), self.head_fn(t), cam.width,
                                            cam.focal_px, self.side)
        self.s_star = None
        if self.placement is None:
            self.placement = cam.pose.copy()
            self.fail("no over-the-shoulder shot: the actors are at the same place or the "
                      "field of view is too wide")
        self._placed = False

    def step(self, cam, world, t, dt):
        if not self._placed and self.report.status != IMPOSSIBLE:
            self._placed = True
            cam.pose = self.placement.copy()  # the placement, then the servo from there
        return super().step(cam, world, t, dt)
