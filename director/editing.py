"""The editing rules the director enforces at every cut (issue 8, thesis §5.2.2, Arijon).

:meth:`Editor.judge` is asked by the engine before it makes a camera live
(:meth:`director.engine.Engine._cut`), after the minimum shot length
(``film.min_shot``) is met; it answers ``cut``, ``blend``, ``wait`` or ``refuse``:

* **line of action (180 deg rule)** -- a cut between two shots of the same two actors
  whose cameras stand on the two sides of the line through them is *refused* (the
  live camera stays; the event ``cut_refused(camera, "line of action")`` tells the
  behaviours); a camera within :data:`NEUTRAL_DEG` of the line, seen from the pair's
  middle, is a *neutral* shot: a cut from or to it breaks no rule, so a behaviour
  crosses the line by passing through one;
* **30 deg rule** -- a cut to the same subject that changes the horizontal viewing
  direction by less than :data:`JUMP_DEG` and keeps the size class (a jump cut) is
  turned into a ``blend`` (:mod:`director.shots.blend`, :data:`JUMP_BLEND_S` s);
* **no cut in the first 0.5 s of a camera move** -- while the live camera has been
  moving for less than :data:`MOVE_START_S` (it was still before), the cut *waits*
  (at most :data:`MOVE_START_S`: a move that lasts lets the cut through);
* **cuts at settled framings** (issue 8 §3) -- a cut to a camera whose shot task is
  still running with a framing error (its image error, the shot quality's ``error``)
  above :data:`SETTLE_ERROR` *waits* until it settles, at most :data:`SETTLE_WAIT_S`
  from the first tick the cut was asked (a framing that does not settle in that time
  lets the cut through: the film does not hold a shot for ever); unless it is a **cut
  on action** -- an actor the new shot names moves faster than
  :data:`ACTION_SPEED` (the motion carries the cut).  A task given on the tick of the
  cut has not stepped, its error is not measured: it is not judged (a ``shot`` given to
  an unseen camera is placed on its framing at once).  Each delayed cut is recorded in
  :attr:`Editor.delayed` (time asked, camera, error) and the engine's ``refusals``.

The pair and subject of a camera's shot come from its task's recorded arguments (the
actors it names; a one-actor shot in a two-actor story is a shot of the pair, as the
film report counts it, :mod:`director.report`).  A forced cut
(``cut_to(camera, true)``, or a ``film.interrupt_cuts`` interruption) skips every rule.
The report measures the same rules with the same constants.
"""

from __future__ import annotations

import math

import numpy as np

from director.framing import classify, line_side

NEUTRAL_DEG = 15.0  # a camera this close to the line of interest is neutral
JUMP_DEG = 30.0  # the 30-degree rule
JUMP_BLEND_S = 1.0  # a would-be jump cut becomes a blend this long
MOVE_START_S = 0.5  # no cut in the first 0.5 s of a camera move
#: a framing error (normalised image units, the task's recorded error) above this is
#: not settled: 0.05 = ~2 % of the frame height at 50 deg, ~3x a shot's precision (0.015)
SETTLE_ERROR = 0.05
SETTLE_WAIT_S = 1.0  # a cut waits at most this long for the new framing to settle
ACTION_SPEED = 0.3  # m/s: a subject moving faster is a cut on action (no wait)


class Editor:
    """The rules above for one engine (its bridge, cameras and actors)."""

    def __init__(self, bridge, cameras: dict, actors: dict):
        self.bridge, self.cameras, self.actors = bridge, cameras, actors
        #: camera -> (first, last) time a cut to it waited for its framing to settle
        self._asked: dict[str, tuple[float, float]] = {}
        #: the cuts delayed for an unsettled framing: (time asked, camera, error)
        self.delayed: list[tuple[float, str, float]] = []

    def settling(self, new: str, t: float) -> str:
        """Why a cut to ``new`` waits for its framing (""; see the module docstring)."""
        h = self.cameras[new].handle
        err = float(getattr(h, "error", 0.0) or 0.0) if h is not None else 0.0
        # a task given this very tick has not stepped yet: its error is not measured (a
        # shot given to an unseen camera is placed on its framing at once: the cut goes)
        fresh = h is not None and t - float(getattr(h, "started", -math.inf)) < 1e-9
        if h is None or fresh or getattr(h, "status", "") != "running" or err <= SETTLE_ERROR:
            self._asked.pop(new, None)
            return ""
        _s, acts = self.names(new)
        if any(float(getattr(self.actors[a], "speed", 0.0)) > ACTION_SPEED for a in acts):
            self._asked.pop(new, None)  # a cut on action
            return ""
        first, last = self._asked.get(new, (t, t))
        if t - last > 0.1 + 1e-9:  # a new request (the last one was dropped)
            first = t
        if t - first >= SETTLE_WAIT_S - 1e-9:
            self._asked.pop(new, None)
            return ""
        if first == t:
            self.delayed.append((t, new, err))
        self._asked[new] = (first, t)
        return f"the framing of {new} has not settled (error {err:.3f})"

    # -- what a camera films ---------------------------------------------------------
    def names(self, cam: str) -> tuple[str, list[str]]:
        """(subject, actors) of the camera's current task: the subject as the report
        names it (``a+b`` for a two-shot, the speaker of an over-the-shoulder)."""
        ag = self.cameras.get(cam)
        if ag is None or ag.handle is None:
            return "", []
        args = self.bridge.args.get(id(ag.handle), [])
        acts = [a for a in args if isinstance(a, str) and a in self.actors]
        kind = getattr(ag.task, "kind", "")
        if kind == "over_shoulder" and len(acts) >= 2:
            return acts[1], acts[:2]
        if kind == "two_shot" and len(acts) >= 2:
            # a group shot (args: its outermost pair first, then the rest) is a two-shot
            # of that pair for the line of action, but its subject is the whole group:
            # a cut from three actors to four is a new subject, not a jump cut
            return "+".join(sorted(acts)), acts[:2]
        return (acts[0] if acts else ""), acts[:1]

    def pair(self, acts: list[str]) -> list[str]:
        if len(acts) == 2:
            return sorted(acts)
        if len(acts) == 1 and len(self.actors) == 2:
            return sorted(self.actors)
        return []

    def side(self, cam: str, pair: list[str]) -> float:
        """-1 / +1: the side of the pair's line the camera stands on; 0: neutral."""
        a, b = self.actors[pair[0]].feet, self.actors[pair[1]].feet
        return side_of_line(a, b, self.cameras[cam].camera.pose[:3, 3])

    def _subject_point(self, subject: str):
        pts = [self.actors[n].head() for n in subject.split("+") if n in self.actors]
        return np.mean(pts, axis=0) if pts else None

    def _size(self, cam: str, p) -> str:
        c = self.cameras[cam].camera
        z = float(c.pose[:3, 2] @ (p - c.pose[:3, 3]))
        if z <= 1e-6:
            return "unknown"
        return classify(2.0 * z * math.tan(math.radians(c.fov) / 2))

    # -- the rules ------------------------------------------------------------------
    def judge(self, old: str | None, new: str, t: float) -> tuple[str, str]:
        """``(verdict, reason)`` for a cut from ``old`` (the live camera) to ``new``."""
        if old is None or old not in self.cameras or new not in self.cameras:
            return "cut", ""
        live = self.cameras[old]
        if live.moving_since is not None and t - live.moving_since < MOVE_START_S - 1e-9:
            return "wait", "the live camera's move has just started"
        why = self.settling(new, t)
        if why:
            return "wait", why
        s0, a0 = self.names(old)
        s1, a1 = self.names(new)
        p0, p1 = self.pair(a0), self.pair(a1)
        if p0 and p0 == p1:
            side0, side1 = self.side(old, p0), self.side(new, p1)
            if side0 and side1 and side0 != side1:
                return "refuse", "line of action"
        if s0 and s0 == s1:
            p = self._subject_point(s0)
            if p is not None:
                d0 = (self.cameras[old].camera.pose[:3, 3] - p)[:2]
                d1 = (self.cameras[new].camera.pose[:3, 3] - p)[:2]
                n0, n1 = float(np.linalg.norm(d0)), float(np.linalg.norm(d1))
                if n0 > 1e-6 and n1 > 1e-6:
                    ang = math.degrees(math.acos(float(np.clip(d0 @ d1 / (n0 * n1), -1, 1))))
                    if ang < JUMP_DEG and self._size(old, p) == self._size(new, p):
                        return "blend", f"30 deg rule ({ang:.0f} deg, same size)"
        return "cut", ""


__all__ = ["ACTION_SPEED", "Editor", "JUMP_BLEND_S", "JUMP_DEG", "MOVE_START_S", "NEUTRAL_DEG",
           "SETTLE_ERROR", "SETTLE_WAIT_S"]


def side_of_line(a, b, c) -> float:
    """-1 / +1: the side of the line of action through the feet ``a`` and ``b`` that a
    camera at ``c`` stands on; 0: neutral -- within :data:`NEUTRAL_DEG` of the line (seen
    from the pair's middle) or a degenerate pair.  The director's rule and the film
    report both read the side here."""
    mid = 0.5 * (a + b)
    u, w = (b - a)[:2], (c - mid)[:2]
    nu, nw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
    if nu < 1e-6 or nw < 1e-6:
        return 0.0
    ang = math.degrees(math.asin(min(1.0, abs(u[0] * w[1] - u[1] * w[0]) / (nu * nw))))
    if ang < NEUTRAL_DEG:
        return 0.0
    return line_side(a, b, c)
