"""Shot-quality perception: every camera, live or not (issue 8, §4) -- the live camera
every tick, the standby ones at a perception rate (:data:`PERIOD`).

For each camera whose task names a subject (an actor, two actors, or an object), from
geometry only (no render: a few points against a few boxes and spheres, tens of
microseconds a camera):

* ``visible`` -- the fraction of the subject's sample points the shot shows (those
  in the frame, and always the eyes or an object's centre: a close-up leaves the
  legs out by design) that are in the frame and not occluded.  An actor's points:
  eyes, chest, hips, knees, ankles (on the vertical through its pelvis); an
  object's: its box centre and four points of its middle cross (as the film
  report).  Occluders: the scene's solids (their boxes, the slab test of
  :func:`segment_hits_box`) and the other actors (as spheres along
  their capsules, :func:`actor_spheres`);
* ``size`` -- the subject's on-screen height, a fraction of the frame height;
* ``error`` -- the framing error of the camera's task (its image error, as recorded);
* ``predicted`` -- **predicted occlusion**, the risk ``1 - k / n`` (servo's
  :func:`servo.secondary.occlusion.risk_from_ticks`; 0: none) of the first tick k of
  the next n = :data:`PREDICT_S` / dt at which the subject's first point (an actor's
  eyes, an object's centre), visible now, is hidden: servo's occlusion prediction by
  ray casting the predicted line of sight
  (:func:`servo.secondary.occlusion.ticks_to_occlusion_few`, thesis §2.5.2.3), the
  camera, the subject and the other actors' spheres moved on at their current
  velocities (prediction (a): moving occluders; (b), (c): the subject's and the
  camera's motions against the solids' boxes).

Recorded as the signal ``CAM.quality`` = (visible, size, error, predicted) -- visible
-1 when the camera names no subject.  A shot that **becomes bad** -- visible below
:data:`BAD_VISIBLE` for :data:`BAD_HOLD_S` s -- raises the event
``bad_shot(camera, reason)`` once; so does, **ahead of the occlusion**, a predicted
occlusion of a subject visible now (reason ``occlusion predicted in S s``: up to
:data:`PREDICT_S` before it); it is re-armed when visible is back above
:data:`GOOD_VISIBLE` with no occlusion predicted (hysteresis).  A behaviour adapts on
it (``-> Other on bad_shot``), as it does on a task's ``impossible``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from director.camera_motion import BODY_HI, BODY_LO, BODY_R, HEAD_R
from servo.secondary import occlusion as OCC

BAD_VISIBLE = 0.5
GOOD_VISIBLE = 0.8
BAD_HOLD_S = 0.3
PREDICT_S = 0.5
#: ticks between two measures of a **standby** camera (not live, not blended into):
#: a perception rate, staggered (camera i on the ticks k = i mod PERIOD), as
#: Cinemachine's standby update "round robin"; the live camera (and a camera whose task
#: changed since its last measure) is measured every tick.  1 (the default): every camera
#: every tick, live or not, as issue 8 §4 asks; 4 saves ~0.1 ms a tick in the museum and
#: the dialogue (`tools/bench/engine_bench.py --sim-only`, 2026-12-18, load 1: museum
#: 18.8x real time at 1, 20.2x at 4)
PERIOD = 1
#: sample heights (m above the feet) of an actor's points below the eyes
BODY_HEIGHTS = (1.25, 0.9, 0.45, 0.08)


# the line-of-sight tests are servo's occlusion module's (shared with its predictor)
segment_hits_box = OCC.segment_crosses_box
segment_near_spheres = OCC.segment_near_spheres


def _box_points(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """An object's sample points: its box centre and four points of its middle cross."""
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return np.array([c] + [c + 0.8 * np.array(v) * h for v in
                           ((1, 1, 1), (-1, -1, 1), (1, -1, -1), (-1, 1, -1))])


def actor_spheres(feet: np.ndarray, head: np.ndarray) -> list[tuple[float, ...]]:
    """An actor as occluding spheres (cheaper than its capsules,
    :func:`director.camera_motion.actor_capsules`, and within 2 cm of them along the
    body): the head and four along the body axis, each ``(cx, cy, cz, radius)``."""
    return _spheres(np.asarray(feet, float).tolist(), np.asarray(head, float).tolist())


def _spheres(feet: list, head: list) -> list[tuple[float, ...]]:
    """:func:`actor_spheres` of the feet and head as float lists."""
    h0, h1, h2 = head
    f0, f1, f2 = feet
    return [(h0, h1, h2 + 0.02, HEAD_R)] + [(f0, f1, f2 + z, BODY_R) for z in _SPHERE_Z]


_ZERO3 = np.zeros(3)
_SPHERE_Z = np.linspace(BODY_LO, BODY_HI, 4).tolist()  # the body spheres' heights


class ShotQuality:
    """The per-tick shot quality of every camera (module docstring)."""

    def __init__(self, world, cameras: dict, actors: dict, bridge, post):
        self.world, self.cameras, self.actors, self.bridge = world, cameras, actors, bridge
        self.post = post  # post(event, args, at)
        self.dt = float(getattr(bridge, "dt", 0.0) or 0.0)  # s per tick (the prediction's)
        self.ahead: float | None = None  # s to the last measure's predicted occlusion
        self.bad_since: dict[str, float | None] = {c: None for c in cameras}
        self.told: dict[str, bool] = {c: False for c in cameras}
        self.last: dict[str, tuple[float, float, float, float]] = {}
        self._task_of: dict[str, object] = {}  # the task of each camera's last measure
        self._focal: tuple = (None, 0.0)  # ((fov, height), focal length in pixels)
        #: each camera's subjects, kept while its handle, task, the handle's arguments
        #: and the world's objects are the same (:meth:`subjects`)
        self._subjects: dict[str, tuple] = {}
        #: each camera's last view of its subjects (:meth:`_view`): the projection and
        #: the solids' occlusion of the points, kept while the camera's pose, the
        #: points and the solids have the same bits; and its last measure (but the
        #: error), kept while the camera's velocity and every actor's configuration
        #: and velocity have the same bits too
        self._views: dict[str, tuple] = {}
        self._box_version = 0  # +1 whenever a solid's box changes (:meth:`_refresh`)
        self._signal_keys: dict[str, str] = {}  # camera -> its signal's name
        self._rows_of: dict[tuple, list[int]] = {}  # subjects -> their first points' rows
        #: each actor's floats of the last refresh, kept while its configuration and
        #: ground have the same bits (its feet and eyes are functions of them):
        #: ((q bytes, ground), feet, head, spheres, sample points)
        self._actor_floats: dict[str, tuple] = {}
        #: the solids' boxes but those of a subject list (:meth:`_solid_floats`), kept
        #: while the boxes are the same (:attr:`_box_version`)
        self._solid_lists: dict[tuple, list] = {}
        self._solid_lists_version = -1
        self._actor_velocity: dict[str, tuple] = {}  # actor -> (velocity bytes, floats)
        #: the bits of every actor's configuration, ground and velocity this refresh
        self._actors_key: tuple = ()
        #: ((dt, PREDICT_S), the prediction's ticks: PREDICT_S / dt)
        self._horizon: tuple = (None, 1)
        # (made by _refresh, once a tick)
        self._pts: dict[str, np.ndarray] = {}  # a subject's points as an array
        self._plists: dict[str, tuple] = {}  # ... as float lists, and their key
        self._others: dict[tuple, Any] = {}  # ... the other actors' spheres
        # kept from refresh to refresh: an object's points with its box, their lists
        self._obj_pts: dict[str, tuple] = {}
        self._obj_plists: dict[str, tuple] = {}
        self._boxes: dict[str, tuple] = {}  # a solid's (pose bytes, lo, hi)
        self._solid_src: tuple | None = None  # the world's objects the solids are of
        self._solid_objs: list = []
        self._solid_names: list | None = None
        self._box_floats: dict[str, tuple] = {}

    def subjects(self, cam: str) -> list[str]:
        """The subjects of camera ``cam``'s task (actors, or an object): those its shot
        measures."""
        return list(self._subject_names(cam))

    def _subject_names(self, cam: str) -> tuple:
        """:meth:`subjects` as a tuple, kept while the camera's handle, task, the
        handle's arguments and the world's objects are the same."""
        ag = self.cameras[cam]
        handle, task = ag.handle, ag.task
        if handle is None or task is None:
            return ()
        args = self.bridge.args.get(id(handle), [])
        objs = self.world.objects
        got = self._subjects.get(cam)
        if (got is not None and got[0] is handle and got[1] is task and got[2] is args
                and got[3] is objs and got[4] == len(objs)):
            return got[5]
        names = [a for a in args if isinstance(a, str) and (
            a in self.actors or (a in objs and objs[a].kind != "actor"))]
        kind = getattr(task, "kind", "")
        if kind == "over_shoulder" and len(names) >= 2:
            names = names[1:2]  # the speaker (the other actor is the foreground)
        elif kind != "two_shot":  # (a two_shot's or group_shot's: every actor of it)
            names = names[:1]
        self._subjects[cam] = (handle, task, args, objs, len(objs), tuple(names))
        return tuple(names)

    def _points(self, name: str) -> np.ndarray:
        """The sample points of a subject (module docstring), once a refresh."""
        got = self._pts.get(name)
        if got is not None:
            return got
        if name in self.actors:
            got = np.array(self._actor_floats[name][4])
        else:
            box = self._boxes.get(name)
            if box is not None:  # kept with the box (until its object moves)
                kept = self._obj_pts.get(name)
                if kept is not None and kept[0] is box:
                    got = kept[1]
                else:
                    got = _box_points(box[1], box[2])
                    self._obj_pts[name] = (box, got)
            else:
                b = self.world.objects[name].aabb()
                got = _box_points(b.lo, b.hi)
        self._pts[name] = got
        return got

    def _point_list(self, name: str) -> tuple:
        """(the sample points of :meth:`_points` as float lists, a key of their bits),
        once a refresh (an object's kept with its points: their bytes; an actor's with
        its configuration: the key of :attr:`_actor_floats`, whose bits give the
        points' bits)."""
        act = self._actor_floats.get(name)
        if act is not None and name in self.actors:
            return act[4], act[0]
        kept = self._obj_plists.get(name)
        if kept is not None and kept[2] is not None and kept[2] is self._boxes.get(name):
            return kept[1]  # an object's, its box the same (so are its points: _points)
        got = self._plists.get(name)
        if got is None:
            arr = self._points(name)
            if kept is not None and kept[0] is arr:
                got = kept[1]
            else:
                got = (arr.tolist(), arr.tobytes())
                if name not in self.actors:
                    box = self._boxes.get(name)
                    self._obj_plists[name] = (arr, got, box if self._obj_pts.get(
                        name, (None,))[0] is box else None)
            self._plists[name] = got
        return got

    def _key_rows(self, names: tuple) -> list[int]:
        """The row of each subject's first point (its eyes, an object's centre) among
        the subjects' points (kept per subject list: an actor's and an object's counts
        do not change)."""
        got = self._rows_of.get(names)
        if got is not None:
            return got
        rows, k = [], 0
        for n in names:
            rows.append(k)
            k += 1 + (len(BODY_HEIGHTS) if n in self.actors else 4)
        self._rows_of[names] = rows
        return rows

    def _refresh(self) -> None:
        """Once a tick: the actors' points and capsules, the solids' boxes (a box is
        recomputed only when its object moved, the stacked boxes only when one did)."""
        vel, spheres, state = {}, {}, []
        kept = self._actor_floats
        kept_v = self._actor_velocity
        for n, a in self.actors.items():
            key = (a.q.tobytes(), a.ground)
            got = kept.get(n)
            if got is None or got[0] != key:
                f, h = a.feet.tolist(), a.head().tolist()
                f0, f1, f2 = f
                got = kept[n] = (key, f, h, _spheres(f, h),
                                 [h] + [[f0, f1, f2 + z] for z in BODY_HEIGHTS])
            v = np.asarray(a.velocity, float)
            vb = v.tobytes()
            gv = kept_v.get(n)
            if gv is None or gv[0] != vb:
                gv = kept_v[n] = (vb, tuple(v.tolist()))
            vel[n] = gv[1]
            spheres[n] = got[3]
            state.append((key, vb))
        self._velocity, self._spheres = vel, spheres
        self._actors_key = tuple(state)
        self._pts = {}
        self._plists = {}
        # a subject tuple: the other actors' spheres or None (:meth:`_other_spheres`)
        self._others = {}
        cache = self._boxes
        names, changed = [], False
        objs = self.world.objects
        src = (id(objs), len(objs), next(reversed(objs)) if objs else None)
        if self._solid_src != src:  # the objects that may occlude
            self._solid_src = src
            self._solid_objs = [o for o in objs.values()
                                if o.kind not in ("actor", "plane", "marker")]
        for o in self._solid_objs:
            if not o.visible:
                continue
            got = cache.get(o.name)
            key = o.pose.tobytes()
            if got is None or got[0] != key:
                b = o.aabb()
                got = (key, b.lo, b.hi)
                cache[o.name] = got
                changed = True
            names.append(o.name)
        if changed or names != self._solid_names:
            self._box_version += 1
            self._solid_names = names
            self._box_floats = {n: tuple(np.asarray(cache[n][1], float).tolist()
                                         + np.asarray(cache[n][2], float).tolist())
                                for n in names}

    def _solid_floats(self, ignore: tuple) -> list:
        """The solids' boxes (6 floats each) but those of ``ignore`` (kept while the
        boxes are the same)."""
        if self._solid_lists_version != self._box_version:
            self._solid_lists_version = self._box_version
            self._solid_lists = {}
        got = self._solid_lists.get(ignore)
        if got is None:
            got = self._solid_lists[ignore] = [b for n, b in self._box_floats.items()
                                               if n not in ignore]
        return got

    def _other_spheres(self, names: tuple) -> tuple | None:
        """The spheres of every actor that is not a subject: (cx, cy, cz, r) now, and
        (cx, cy, cz, r, vx, vy, vz) with the actor's velocity for the prediction (once a
        refresh per subject list); None without any."""
        if names in self._others:
            return self._others[names]
        others = [n for n in self.actors if n not in names]
        got = None
        if others:
            now, moving = [], []
            for n in others:
                u = self._velocity[n]
                sph = self._spheres[n]
                now += sph  # (cx, cy, cz, r) tuples
                moving += [s + u for s in sph]
            got = (now, moving)
        self._others[names] = got
        return got

    def refresh(self) -> None:
        """The actors' points and the solids' boxes as they are now (the director's
        coverage choice measures cameras outside :meth:`step`)."""
        self._refresh()

    def measure(self, cam: str, names: list[str] | None = None,
                pose: np.ndarray | None = None) -> tuple[float, float, float, float]:
        """(visible, size, error, predicted) of camera ``cam`` on its task's subjects --
        or on ``names``, seen from ``pose`` (default the camera's): what a camera would
        show of a subject it is not filming (the director's coverage choice).  A tuple
        of floats (the recorded signal's values: the engine puts them side by side with
        the tick's other channels, no array made for four numbers)."""
        ag = self.cameras[cam]
        err = float(ag.task.report.error) if ag.task is not None else 0.0
        own = names is None and pose is None  # the camera's own shot: its view is kept
        names = self._subject_names(cam) if names is None else names
        if not names:
            return (-1.0, 0.0, err, 0.0)
        c = ag.camera
        pose = c.pose if pose is None else pose
        if len(names) == 1:
            P, pkey = self._point_list(names[0])
        else:
            got = [self._point_list(n) for n in names]
            P = [p for g in got for p in g[0]]
            pkey = tuple(g[1] for g in got)
        ni = tuple(names)
        view = None
        if own:
            key = (pose.tobytes(), pkey, ni, self._box_version, c.width, c.height, c.fov)
            # the rest of what the measure reads: the camera's velocity, the tick, every
            # actor's configuration and velocity (the other actors' spheres, the
            # subject's velocity)
            mkey = (ag.velocity.tobytes(), self.dt, self._actors_key)
            kept = self._views.get(cam)
            if kept is not None and kept[0] == key:
                view = kept[1]
                got_m = kept[2]
                if got_m is not None and got_m[0] == mkey:
                    # the same bits in: the same measure (but the task's error, as
                    # it is now), and the same prediction's ticks ahead
                    visible, size, pred, ahead, predicted = got_m[1]
                    if predicted:
                        self.ahead = ahead
                    return (visible, size, err, pred)
        if view is None:
            view = self._view(c, pose, P, ni)
        eye, inside, open_, bbox, expected, size, first_open = view
        others = self._other_spheres(ni)
        if others is None:
            n_vis = len(open_)
        else:
            # the other actors' spheres that reach the bounding box of the segments
            # tested (grown by their radius)
            lo0, lo1, lo2, hi0, hi1, hi2 = bbox
            near = [q for q in others[0] if lo0 - q[3] <= q[0] <= hi0 + q[3]
                    and lo1 - q[3] <= q[1] <= hi1 + q[3]
                    and lo2 - q[3] <= q[2] <= hi2 + q[3]]
            if near:
                n_vis = sum(1 for p in open_ if not segment_near_spheres(eye, p, near))
            else:
                n_vis = len(open_)
        pred = (self._predicted(ag, names[0], P[0], eye, others, ni, first_open)
                if inside[0] else 0.0)
        visible = float(n_vis / max(1, expected))
        if own:
            self._views[cam] = (key, view, (mkey, (visible, size, pred, self.ahead,
                                                   inside[0])))
        return (visible, size, err, pred)

    def _view(self, c, pose: np.ndarray, P: list, ni: tuple) -> tuple:
        """What camera ``c`` at ``pose`` sees of the points ``P`` of the subjects ``ni``
        but for the other actors: (eye, which points are in the frame, those in the
        frame not hidden by a solid, the bounding box of the segments tested -- the eye
        and the points in the frame, 1e-9 m wider --, the number of points the shot
        shows, the on-screen size, whether the first point is in the frame and not
        hidden by a solid)."""
        # (plain float arithmetic on the few points: a numpy call costs a microsecond)
        (r00, r01, r02, e0), (r10, r11, r12, e1), (r20, r21, r22, e2), _ = pose.tolist()
        eye = [e0, e1, e2]
        W, H = c.width, c.height
        key = (c.fov, H)
        if self._focal[0] != key:
            self._focal = (key, (H / 2) / math.tan(math.radians(c.fov) / 2))
        f = self._focal[1]
        w2, h2 = W / 2, H / 2
        inside: list[bool] = []
        open_: list = []  # the points in the frame (then those no solid hides)
        n_in = 0
        vlo = vhi = 0.0  # the lowest and highest v in the frame (as min / max take them)
        # the bounding box of the segments tested (the eye and the points in the frame)
        lo0 = hi0 = e0
        lo1 = hi1 = e1
        lo2 = hi2 = e2
        for p in P:
            x, y, zz = p
            d0, d1, d2 = x - e0, y - e1, zz - e2
            z = d0 * r02 + d1 * r12 + d2 * r22  # the point in the camera frame: R^T d
            ok = False
            if z > 1e-6:
                u = w2 + f * (d0 * r00 + d1 * r10 + d2 * r20) / z
                v = h2 + f * (d0 * r01 + d1 * r11 + d2 * r21) / z
                ok = 0 <= u <= W and 0 <= v <= H
                if ok:
                    if n_in == 0:
                        vlo = vhi = v
                    elif v < vlo:
                        vlo = v
                    elif v > vhi:
                        vhi = v
                    n_in += 1
                    open_.append(p)
                    lo0, hi0 = (x if x < lo0 else lo0), (x if x > hi0 else hi0)
                    lo1, hi1 = (y if y < lo1 else lo1), (y if y > hi1 else hi1)
                    lo2, hi2 = (zz if zz < lo2 else lo2), (zz if zz > hi2 else hi2)
            inside.append(ok)
        # only the boxes that reach that bounding box (1e-9 m apart: the slab test could
        # not find a crossing of a box outside it)
        lo0, lo1, lo2 = lo0 - 1e-9, lo1 - 1e-9, lo2 - 1e-9
        hi0, hi1, hi2 = hi0 + 1e-9, hi1 + 1e-9, hi2 + 1e-9
        boxes = [b for b in self._solid_floats(ni) if b[3] >= lo0 and b[0] <= hi0
                 and b[4] >= lo1 and b[1] <= hi1 and b[5] >= lo2 and b[2] <= hi2]
        first_open = inside[0]  # (no box: every point in the frame is open)
        if boxes:  # the points in the frame that no solid hides
            kept = []
            first_open = False
            for j, p in enumerate(open_):
                d = (p[0] - e0, p[1] - e1, p[2] - e2)
                if any(segment_hits_box(eye, d, b) for b in boxes):
                    continue
                kept.append(p)
                if j == 0 and inside[0]:  # (P's first point is the first in the frame)
                    first_open = True
            open_ = kept
        # the points the shot shows: those in the frame, and always each actor's eyes
        # (and an object's centre): a close-up leaves the legs out of frame by design
        expected = n_in
        for r in self._key_rows(ni):
            if not inside[r]:
                expected += 1
        size = float((vhi - vlo) / H) if n_in > 1 else 0.0
        return (eye, inside, open_, (lo0, lo1, lo2, hi0, hi1, hi2), expected, size,
                first_open)

    def _predicted(self, ag, subject: str, key, eye, others, ignore: tuple,
                   open_now: bool) -> float:
        """The predicted occlusion risk of the subject's first point ``key`` (module
        docstring): 0 when it is hidden now (the visible fraction tells) or nothing is
        predicted to hide it within :data:`PREDICT_S`; the ticks ahead are kept in
        :attr:`ahead` for the event's reason.  ``open_now``: no solid hides it now
        (:meth:`_view`'s test of the same segment against every box that can cross it:
        a box apart from the segment's bounding box by more than 1e-9 m on an axis
        gives the slab test an empty or out-of-segment interval on that axis)."""
        self.ahead = None
        if not open_now:
            return 0.0  # hidden by a solid now
        if others is None:
            spheres = []
        else:
            if segment_near_spheres(eye, key, others[0]):
                return 0.0  # hidden now
            spheres = others[1]
        boxes = self._solid_floats(ignore)
        dt = self.dt if self.dt > 0 else 0.04
        if self._horizon[0] != (dt, PREDICT_S):
            self._horizon = ((dt, PREDICT_S), max(1, int(round(PREDICT_S / dt))))
        n = self._horizon[1]
        sv = self._velocity.get(subject, (0.0, 0.0, 0.0))
        k = OCC.ticks_to_occlusion_few(eye, ag.velocity.tolist(), key, sv, dt, n,
                                       spheres=spheres, boxes=boxes)
        self.ahead = None if k is None else k * dt
        return OCC.risk_from_ticks(k, n) if k is not None else 0.0

    def _due(self, k: int) -> list[str]:
        """The cameras measured on tick ``k``: the live one (and one being blended into)
        every tick, a camera whose task changed since its last measure (a new subject)
        or never measured, the other standby cameras every :data:`PERIOD` ticks,
        staggered (camera i on the ticks k = i mod PERIOD)."""
        due = []
        for i, (cam, ag) in enumerate(self.cameras.items()):
            task = ag.task
            if (ag.live or ag.blend is not None or (k - i) % PERIOD == 0
                    or cam not in self.last or self._task_of.get(cam) is not task):
                self._task_of[cam] = task
                due.append(cam)
        return due

    def step(self, t: float, dt: float) -> dict[str, tuple[float, float, float, float]]:
        """Measure the cameras due this tick (:meth:`_due`: the live one every tick, the
        standby ones at the perception rate :data:`PERIOD`); raise ``bad_shot`` (module
        docstring).  Returns the signals ``CAM.quality`` (the last measure of each
        camera, :meth:`measure`'s tuple)."""
        k = int(round(t / dt)) if dt > 0 else 0
        self.dt = dt
        due = self._due(k)
        if due:
            self._refresh()
        for cam in due:
            q = self.measure(cam)
            self.last[cam] = q
            vis, size, _err, pred = q
            if vis < 0.0:
                self.bad_since[cam], self.told[cam] = None, False
                continue
            if pred > 0.0 and vis >= BAD_VISIBLE and not self.told[cam]:
                # a predicted occlusion: the event ahead of it (module docstring)
                self.told[cam] = True
                self.post("bad_shot", [cam, f"occlusion predicted in {self.ahead:.2f} s"],
                          t + dt)
            if vis < BAD_VISIBLE:
                if self.bad_since[cam] is None:
                    self.bad_since[cam] = t
                if not self.told[cam] and t - self.bad_since[cam] >= BAD_HOLD_S - 1e-9:
                    self.told[cam] = True
                    why = ("subject out of frame" if size == 0.0
                           else f"subject {100 * vis:.0f} % visible")
                    self.post("bad_shot", [cam, why], t + dt)
            else:
                self.bad_since[cam] = None
                if vis >= GOOD_VISIBLE and pred == 0.0:
                    self.told[cam] = False
        keys = self._signal_keys
        if len(keys) != len(self.cameras):
            keys = self._signal_keys = {cam: f"{cam}.quality" for cam in self.cameras}
        last = self.last  # (tuples: nothing to copy)
        return {keys[cam]: last[cam] for cam in self.cameras}


__all__ = ["ShotQuality", "BAD_VISIBLE", "BAD_HOLD_S", "GOOD_VISIBLE"]
