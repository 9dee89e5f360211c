"""The two-shot and the group shot (issue 8 §1): a :class:`~director.shots.shot.ShotTask`
whose subject is a pair of actors -- the line of interest through them, seen square to
it from the side every shot of the pair keeps -- or a group of 2 to 4 framed as its
outermost pair (thesis §5.2.1, Fig 5.9; the framing servo of eq 2.13)."""

from __future__ import annotations

import numpy as np

from director import framing as F
from director.shots.shot import ShotTask


class TwoShot(ShotTask):
    """The ``two_shot`` primitive's task (module docstring): ``actor`` and ``other``,
    seen from the ``side`` (+1 / -1) of the oriented line actor -> other."""

    kind = "two_shot"
    BOX = 0.38  # heads within |x| <= BOX * width of the centre

    def __init__(self, actor, other, size: str = "medium", side: float = 1.0, angle="eye",
                 live=None, **kw):
        super().__init__(actor, size, angle=angle, side="auto", thirds="centre", live=live,
                         **kw)
        self.other = other
        self.an2 = F.anthropometry(other.h)
        self.line_side = 1.0 if side >= 0 else -1.0

    def facing(self) -> np.ndarray:
        """Square to the line of interest, toward the chosen side."""
        d = self.other.feet - self.actor.feet
        n = np.array([-d[1], d[0], 0.0]) * self.line_side
        nn = np.linalg.norm(n)
        return n / nn if nn > 1e-6 else super().facing()

    def _choose_azimuth(self, cam) -> float:
        return 0.0

    def points(self, cMw):
        names = (self.size.top, self.size.bottom)
        pa = self.an.points(self.actor, cMw, names=names)
        pb = self.an2.points(self.other, cMw, names=names)
        top = pa[self.size.top] if pa[self.size.top][2] >= pb[self.size.top][2] else \
            pb[self.size.top]
        bot = pa[self.size.bottom] if pa[self.size.bottom][2] <= pb[self.size.bottom][2] \
            else pb[self.size.bottom]
        mid = 0.5 * (self.actor.head() + self.other.head())
        # the virtual subject on the vertical through the middle of the two heads
        top = np.array([mid[0], mid[1], top[2]])
        bot = np.array([mid[0], mid[1], bot[2]])
        return top, bot

    def anchor(self, top, bot):
        return 0.5 * (top + bot)  # already on the vertical through the heads' middle

    def _anchor_f(self, top, bot):
        return (0.5 * (top[0] + bot[0]), 0.5 * (top[1] + bot[1]), 0.5 * (top[2] + bot[2]))

    def _facing_xy(self) -> tuple[float, float]:
        f0, f1, _f2 = self.facing().tolist()
        return f0, f1

    def subject_velocity(self):
        return 0.5 * (np.asarray(self.actor.velocity) + np.asarray(self.other.velocity))

    def _fit_lines(self, cam) -> None:
        """Draw the lines closer (a wider frame) until both heads fit the frame box."""
        sep = float(np.linalg.norm((self.actor.head() - self.other.head())[:2]))
        self._fit_width(cam, sep + 0.3)

    def _fit_width(self, cam, width: float) -> None:
        """The size's lines, drawn closer (a wider frame) until ``width`` m across the
        subjects fits in 2 * :attr:`BOX` of the frame's width."""
        aspect = cam.width / cam.height
        top, bot = self.points(None)
        span = abs(top[2] - bot[2])
        t0, b0 = self.size.top_line, self.size.bottom_line
        # frame height needed so that the width fits in 2 * BOX of the frame's width
        need = width / (2 * self.BOX * aspect)
        have = span / (b0 - t0)
        if need > have:
            k = have / need
            mid = 0.5 * (t0 + b0)
            self.lines = (mid - 0.5 * (b0 - t0) * k, mid + 0.5 * (b0 - t0) * k)
        else:
            self.lines = (t0, b0)

    def begin(self, cam, world, t):
        self._fit_lines(cam)
        super().begin(cam, world, t)

    def step(self, cam, world, t, dt):
        self._fit_lines(cam)
        return super().step(cam, world, t, dt)


def outermost_pair(actors) -> tuple[int, int]:
    """The indices (i < j) of the two actors whose heads are farthest apart
    horizontally: the line of interest of a group (every other head's projection on
    their line falls between them -- a point beyond one end would be farther still
    from the other).  Ties: the first pair found."""
    heads = [np.asarray(a.head(), float)[:2] for a in actors]
    best, pair = -1.0, (0, 1)
    for i in range(len(heads)):
        for j in range(i + 1, len(heads)):
            d = float(np.linalg.norm(heads[i] - heads[j]))
            if d > best + 1e-12:
                best, pair = d, (i, j)
    return pair


class GroupShot(TwoShot):
    """The ``group_shot`` primitive's task: 2 to 4 actors in one frame, a
    :class:`TwoShot` whose pair ``actor``, ``other`` is the group's outermost pair
    (:func:`outermost_pair`, fixed when the primitive is called): the line of interest
    is theirs (seen square to it, from ``side``), the highest top point and the lowest
    bottom point of all the group's on the size's lines, the middle of the heads'
    extent (along the line and across it) on the centre column, and the frame widened
    until every head fits the frame box (|x| <= :attr:`BOX` of the width from the
    centre).  Its kind is ``two_shot``: the editing rules (the line of action of the
    outermost pair), the shot quality and the standby rate read it as one."""

    def __init__(self, actors, size: str = "medium", side: float = 1.0, angle="eye",
                 live=None, **kw):
        self.group = list(actors)
        i, j = outermost_pair(self.group)
        super().__init__(self.group[i], self.group[j], size, side=side, angle=angle,
                         live=live, **kw)
        self.ans = [F.anthropometry(a.h) for a in self.group]

    def _extent(self) -> tuple[np.ndarray, float, float]:
        """(the heads' centre -- mid-extent along the pair's line and across it --, the
        extent along the line, across it) in the horizontal plane (m)."""
        a = np.asarray(self.actor.head(), float)
        d = np.asarray(self.other.head(), float)[:2] - a[:2]
        n = float(np.linalg.norm(d))
        u = d / n if n > 1e-6 else np.array([1.0, 0.0])
        v = np.array([-u[1], u[0]])
        hs = [np.asarray(m.head(), float) for m in self.group]
        su = [float((h[:2] - a[:2]) @ u) for h in hs]
        sv = [float((h[:2] - a[:2]) @ v) for h in hs]
        cu, cv = 0.5 * (min(su) + max(su)), 0.5 * (min(sv) + max(sv))
        c = a[:2] + cu * u + cv * v
        z = float(np.mean([h[2] for h in hs]))
        return np.array([c[0], c[1], z]), max(su) - min(su), max(sv) - min(sv)

    def points(self, cMw):
        names = (self.size.top, self.size.bottom)
        tops, bots = [], []
        for m, an in zip(self.group, self.ans):
            p = an.points(m, cMw, names=names)
            tops.append(p[self.size.top])
            bots.append(p[self.size.bottom])
        top = max(tops, key=lambda q: q[2])
        bot = min(bots, key=lambda q: q[2])
        mid, _along, _across = self._extent()
        # the virtual subject on the vertical through the middle of the heads' extent
        return np.array([mid[0], mid[1], top[2]]), np.array([mid[0], mid[1], bot[2]])

    def subject_velocity(self):
        return np.mean([np.asarray(m.velocity, float) for m in self.group], axis=0)

    def _fit_lines(self, cam) -> None:
        """As :meth:`TwoShot._fit_lines`, for the heads' extent along the line; the
        depth across it (a head nearer the camera is seen wider) adds to the width."""
        _mid, along, across = self._extent()
        self._fit_width(cam, along + 0.5 * across + 0.3)


__all__ = ["GroupShot", "TwoShot", "outermost_pair"]
