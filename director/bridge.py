"""The hpts <-> servo bridge: host primitives for behaviour files, task handles, events.

:class:`Bridge` is the engine's :class:`hpts.host.Host`.  Behaviour files call its
primitives with the *names* of scene objects, cameras and actors (strings); a
primitive starts a servo task on an agent (:mod:`director.agents`) and returns a
:class:`hpts.host.TaskHandle` whose status (``running`` / ``done`` / ``impossible``)
is copied from the task's report after every agents' step (:meth:`Bridge.sync`), so
the next tick's guards read it (``-> Next when shot.done``).  ``stop h`` drops the
task (the agent holds still); ``suspend h`` pauses it.  An unknown name raises
:class:`BridgeError`, which the runtime reports at the call's location in the
behaviour file (``observe.hpts:14:18: primitive look_at_painting() failed: ...``).

The primitives themselves are declared and implemented in :mod:`director.primitives`
(one decorated function each: parameter kinds, documentation, handle fields); the
bridge registers every one of them and gives them its helpers: name resolution
(:meth:`Bridge.camera_agent`, :meth:`Bridge.actor_agent`, :meth:`Bridge.agent`,
:meth:`Bridge.target`, :meth:`Bridge.point`, :meth:`Bridge.number`) and task handles
(:meth:`Bridge.handle`, :meth:`Bridge.camera_task`, :meth:`Bridge.gaze`).

Events: story timeline events are posted at their time; zones (objects whose
``info`` has ``on_enter`` / ``on_exit`` event names) post those events, with the
arguments ``[actor, zone]``, when an actor's feet enter / leave the zone's box.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from itertools import chain
from typing import Any, cast

import numpy as np

from director.agents import CameraAgent
from director.errors import BridgeError, did_you_mean
from director.humanoid_agent import HumanoidAgent
from director.lights import LightTask
from director.motion import ObjectMotion
from director.primitives import PRIMITIVES, StubTimer
from director.recording import pack_record, whole_record
from director.shots import DONE, IMPOSSIBLE, CameraTask
from director.shots.blend import Blend, Cut
from director.world import World
from hpts.host import RUNNING, Host, TaskHandle


class Bridge(Host):
    """Host primitives of the engine (see the module docstring)."""

    def __init__(self, world: World, cameras: dict[str, CameraAgent],
                 actors: dict[str, HumanoidAgent]):
        super().__init__()
        self.world = world
        self.cameras = cameras
        self.actors = actors
        self.time, self.dt = 0.0, 0.0
        self.tasks: list[tuple[TaskHandle, object, str, str, str]] = []  # handle, report src
        self.shown: dict[str, str] = {}  # machine -> camera it shows
        self.drives: dict[str, str] = {}  # machine -> camera it last commanded
        #: camera -> its pending transition (a blend_to or a forced cut_to), taken by
        #: the engine when it makes the camera live (director.shots.blend)
        self.transitions: dict[str, object] = {}
        self.pending: list[tuple[str, list]] = []
        self.zones = [o for o in world.objects.values()
                      if isinstance(o.info, dict) and (o.info.get("on_enter") or
                                                        o.info.get("on_exit"))]
        self.inside: dict[tuple[str, str], bool] = {}
        self.count = 0
        self.args: dict[int, list] = {}
        self.lights: dict[str, LightTask] = {}  # light -> its running task
        #: the live camera's name (the engine sets it: the ``viewpoint`` holder's)
        self.live_camera = lambda: next(iter(self.cameras), None)
        #: is a machine still running? (the engine sets it; without one: yes)
        self.machine_alive: Callable[[str], bool] = lambda name: True
        #: the characters' perception (director.perception.eyes.Perception; the engine's)
        self.perception: Any = None
        #: task handle id -> the names of what its primitive was asked to act on
        #: (its place / actor / object parameters), recorded as the task's ``target``
        self.targets: dict[int, list[str]] = {}
        #: id(handle) -> what :meth:`task_table` keeps of it between ticks
        self._table: dict[int, _TaskEntry] = {}
        #: the last task table as the recording stores it: (skeleton, numbers)
        self.task_pack: tuple[dict, list] | None = None
        self._pack_keys: tuple = ()
        self._pack_order: list[str] = []
        for p in PRIMITIVES.values():
            self.register(p.name, self._recorded(p))

    def _recorded(self, p):
        """The primitive ``p`` bound to this bridge; a task it returns is recorded with
        the names its place / actor / object arguments gave (every task names its
        target, whatever the primitive)."""
        fn = functools.partial(p.fn, self)
        named = [(k, q) for k, q in enumerate(p.params)
                 if q.kind in ("place", "actor", "object")
                 or (q.kind == "list" and q.names == "target")]

        def call(ctx, *args, **kwargs):
            h = fn(ctx, *args, **kwargs)
            if isinstance(h, TaskHandle) and named:
                names: list[str] = []
                for k, q in named:
                    v = args[k] if k < len(args) else kwargs.get(q.name)
                    for x in (v if isinstance(v, list) else [v]):
                        if isinstance(x, str) and x not in names:
                            names.append(x)
                if names:
                    self.targets[id(h)] = names
            return h

        return call

    # -- names ------------------------------------------------------------------
    def camera_agent(self, name) -> CameraAgent:
        if not isinstance(name, str) or name not in self.cameras:
            raise BridgeError(f"unknown camera {name!r}{did_you_mean(name, self.cameras)}; "
                              f"cameras: {', '.join(self.cameras) or 'none'}")
        return self.cameras[name]

    def actor_agent(self, name) -> HumanoidAgent:
        if not isinstance(name, str) or name not in self.actors:
            raise BridgeError(f"unknown actor {name!r}{did_you_mean(name, self.actors)}; "
                              f"actors: {', '.join(self.actors) or 'none'}")
        return self.actors[name]

    def agent(self, name) -> CameraAgent | HumanoidAgent:
        if isinstance(name, str) and name in self.cameras:
            return self.cameras[name]
        if isinstance(name, str) and name in self.actors:
            return self.actors[name]
        pool = list(self.cameras) + list(self.actors)
        raise BridgeError(f"unknown camera or actor {name!r}{did_you_mean(name, pool)}")

    def _names(self):
        return (list(self.world.objects.keys()) + list(self.actors)
                + list(self.cameras))

    def target(self, ref, what: str = "target", head: bool = False):
        """(position_fn, velocity_fn) of a named object / actor / camera or a point."""
        if isinstance(ref, str):
            if ref in self.actors:
                a = self.actors[ref]
                pos = a.head if head else a.centre
                return (lambda t: pos()), (lambda t: a.velocity.copy())
            if ref in self.world.objects:
                o = self.world.objects[ref]
                w = self.world

                def vel(t, name=ref):
                    return w.twist(name)[0]

                # read at every call: a still object may be moved later (move_object)
                return (lambda t: o.aabb().center), vel  # (center: a new array)
            if ref in self.cameras:
                ag = self.cameras[ref]
                c = ag.camera
                # its agent's real velocity (the origin's motion over the last step)
                return (lambda t: c.pose[:3, 3].copy()), (lambda t: ag.velocity.copy())
            raise BridgeError(f"unknown {what} {ref!r}{did_you_mean(ref, self._names())}")
        p = self.point(ref, what)
        return (lambda t: p), (lambda t: np.zeros(3))

    @staticmethod
    def point(ref, what: str = "point") -> np.ndarray:
        if isinstance(ref, (list, tuple)) and len(ref) in (2, 3) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in ref):
            p = np.array([float(v) for v in ref] + ([0.0] if len(ref) == 2 else []))
            if np.all(np.isfinite(p)):
                return p
        raise BridgeError(f"{what} must be a name or a point [x, y, z], got {ref!r}")

    @staticmethod
    def number(v, what: str, positive: bool = True) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (
                positive and v <= 0):
            raise BridgeError(f"{what} must be a {'positive ' if positive else ''}number, "
                              f"got {v!r}")
        return float(v)

    # -- handles ----------------------------------------------------------------
    def handle(self, ctx, prim: str, agent, source, cls=TaskHandle, args=()) -> TaskHandle:
        self.count += 1

        def cancel(h):
            if isinstance(agent, CameraAgent):
                agent.drop(h)
            elif source == "gaze":
                agent.drop_gaze(h)
            else:
                agent.drop_walk(h)

        h = cls(prim, ctx.time)
        h.on_cancel = cancel
        self.tasks.append((h, source, prim, agent.name, ctx.machine))
        self.args[id(h)] = [a for a in args if isinstance(a, (str, int, float))]
        return h

    def camera_task(self, ctx, prim, cam: CameraAgent, task: CameraTask,
                     args=()) -> TaskHandle:
        h = self.handle(ctx, prim, cam, task, args=args)
        cam.assign(task, h, ctx.time)
        self.drives[ctx.machine] = cam.name
        return h

    def gaze(self, ctx, prim, actor, target_fn, precision, cls=TaskHandle,
             line_fn=None) -> TaskHandle:
        """Start a gaze task of ``actor`` on ``target_fn(t)`` (its gaze slot);
        ``line_fn``: a horizon line through the target (HumanoidAgent.set_gaze)."""
        a = self.actor_agent(actor)
        h = self.handle(ctx, prim, a, "gaze", cls)
        if line_fn is None:
            a.set_gaze(target_fn, precision, h)
        else:
            a.set_gaze(target_fn, precision, h, line_fn=line_fn)
        return h

    def sync(self) -> None:
        """Copy every running task's report into its handle (after the agents' step);
        forget the handles whose agent has moved on to another task.  Light tasks
        (``light_target``) step here, after the cameras and actors (they light what
        the live camera sees now)."""
        for h, _src, _p, _a, _m in self.tasks:
            if _kind(_src) == _LIGHT and h.status == RUNNING and not h.suspended:
                cast(LightTask, _src).step(self.time, self.dt)
        for h, src, _prim, agent, _m in self.tasks:
            if h.status != RUNNING:
                continue
            kind = _kind(src)
            if kind == _MOTION or kind == _TIMER:
                cast("ObjectMotion | StubTimer", src).update(self.world.time, self.dt)
            rep = self._report(src, agent)
            h.error = float(rep.error)
            if rep.status == DONE:
                h.finish(float(rep.error))
            elif rep.status == IMPOSSIBLE:
                h.fail(float(rep.error))
        self.tasks = [it for it in self.tasks if self._current(it)]
        live = {id(it[0]) for it in self.tasks}
        # (filtered only when some key is not live: the same dicts, in their order)
        if not self.args.keys() <= live:
            self.args = {k: v for k, v in self.args.items() if k in live}
        # keyed by id(handle) as args: a forgotten handle's id may be a new one's
        if not self.targets.keys() <= live:
            self.targets = {k: v for k, v in self.targets.items() if k in live}

    def _report(self, src, agent):
        if _kind(src) != _ACTOR:
            return src.report
        a = self.actors[agent]
        return a.gaze_report if src == "gaze" else a.walk_report

    def _current(self, item) -> bool:
        h, src, _p, agent, _m = item
        kind = _kind(src)
        if kind == _TIMER:
            return h.status == RUNNING
        if kind == _MOTION:
            return src.current()
        if kind == _LIGHT:
            return self.lights.get(src.light) is src
        if kind == _BLEND:  # until done, and the tick after (recorded)
            return h.status == RUNNING or (src.t0 is not None
                                           and self.time - src.t0 <= self.dt + 1e-9)
        if kind == _CAMERA:
            return self.cameras[agent].handle is h
        a = self.actors[agent]
        return (a.gaze_handle if src == "gaze" else a.walk_handle) is h

    def task_table(self) -> dict:
        """The current tasks for the recording: id -> status, error, reason, features
        (image points rounded to 3 decimals, pixels); and :attr:`task_pack`, the same
        table as the recording stores it (:func:`director.recording.pack_record`: the
        records without their numbers, in key order, and their numbers side by side).

        A task's record is the *same object* from tick to tick while nothing in it
        changes, and so is the packed table's skeleton while no task's names, status,
        reason or number of points change (the recording writer then does not write
        it again); so neither must be changed by their readers.  The names and
        arguments of a task are read once, its rounded points again only when its
        report's points change (numbers compared strictly: ``-0.0`` is not ``0.0``)."""
        out = {}
        cache = self._table
        seen = {}
        ents = {}
        for h, src, prim, agent, machine in self.tasks:
            hid = id(h)
            e = cache.get(hid)
            if e is None or e.h is not h:
                e = _TaskEntry(h, f"{agent}:{prim}@{h.started:.2f}",
                               {"primitive": prim, "agent": agent, "machine": machine,
                                "args": self.args.get(hid, [])}, self.targets.get(hid))
            seen[hid] = e
            if e.src is not src:
                e.src, e.kind = src, _kind(src)
            if e.kind != _ACTOR:  # (_report, its source's kind kept)
                rep = cast(Any, src).report
            else:
                a = self.actors[agent]
                rep = a.gaze_report if src == "gaze" else a.walk_report
            status, error = h.status, float(h.error)
            reason = rep.reason if rep is not None else ""
            feats = rep.features if rep is not None else None
            if feats:
                fr = e.points(feats, 0)
                dr = e.points(rep.desired, 1)
            else:
                fr = dr = None
            rec = e.rec
            if (rec is None or rec["status"] != status or not _same_float(rec["error"], error)
                    or rec.get("reason", "") != (reason or "")
                    or rec.get("features") is not fr or rec.get("desired") is not dr):
                rec = dict(e.static)
                rec["status"] = status
                rec["error"] = error
                target = e.target
                if target:
                    rec["target"] = target[0] if len(target) == 1 else target
                if reason:
                    rec["reason"] = reason
                if fr is not None:
                    rec["features"] = fr
                    rec["desired"] = dr
                e.rec = rec
                e.repack(status, reason, fr is not None)
            out[e.key] = rec
            ents[e.key] = e
        self._table = seen
        keys = tuple(out)
        changed = keys != self._pack_keys
        if changed:
            self._pack_keys, self._pack_order = keys, sorted(keys)
        nums: list = []
        for key in self._pack_order:
            e = ents[key]
            changed = changed or e.sk_new
            e.sk_new = False
            nums += e.nums
        if changed or self.task_pack is None:
            skeleton = {key: ents[key].sk for key in self._pack_order}
        else:
            skeleton = self.task_pack[0]
        self.task_pack = (skeleton, nums)
        return out

    # -- events -----------------------------------------------------------------
    def check_zones(self) -> None:
        """Queue ``on_enter`` / ``on_exit`` events of zones entered / left by actors."""
        for z in self.zones:
            box = z.aabb()
            for name, a in self.actors.items():
                p = a.feet
                inside = bool(box.lo[0] <= p[0] <= box.hi[0] and box.lo[1] <= p[1] <= box.hi[1])
                key = (z.name, name)
                was = self.inside.get(key, False)
                if inside != was:
                    ev = z.info.get("on_enter" if inside else "on_exit")
                    if ev:
                        self.pending.append((str(ev), [name, z.name]))
                self.inside[key] = inside

    def poll(self, time: float):
        out = list(self.pending)
        self.pending = []
        return out

    def begin_tick(self, time: float, dt: float) -> None:
        self.time, self.dt = time, dt


#: the kinds of a task's source (:meth:`Bridge._current`'s order of isinstance tests):
#: an actor's slot name ("gaze", "walk"), a timer, an object motion, a light, a blend
#: or a cut, a camera task
_ACTOR, _TIMER, _MOTION, _LIGHT, _BLEND, _CAMERA = range(6)
_KINDS: dict[type, int] = {}


def _kind(src) -> int:
    """The kind of a task's source, tested by isinstance once per type (every task is
    looked at several times a tick)."""
    tp = type(src)
    k = _KINDS.get(tp)
    if k is None:
        k = _KINDS[tp] = (
            _TIMER if isinstance(src, StubTimer) else _MOTION if isinstance(src, ObjectMotion)
            else _LIGHT if isinstance(src, LightTask) else _BLEND if isinstance(src, (Blend, Cut))
            else _CAMERA if isinstance(src, CameraTask) else _ACTOR)
    return k


def _same_float(a: float, b: float) -> bool:
    """``a`` and ``b`` the same number bit for bit (NaN aside): ``0.0`` is not ``-0.0``."""
    return a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))


_FLOATS = (float, np.float64)
_floor = math.floor


def _round3(x):
    """``round(x, 3)``, the same number bit for bit, without its decimal conversion when
    it is not needed: for a float whose ``t = x * 1000`` is below 1e9 in magnitude and
    not within 1e-4 of a half-integer, the nearest integer N to the exact x * 1000 is
    that of t (t is within half an ulp of it, < 6e-8 there), and ``N / 1000.0``, an
    IEEE division of exact numbers, is the float nearest to N / 1000 -- what ``round``
    gives (the decimal rounding of x's exact value to 3 places, read back); N = 0 keeps
    x's sign (``round(-0.0004, 3)`` is ``-0.0``).  Anything else (a half, a huge or
    non-finite number, a numpy float: numpy's own rounding) is ``round``'s.  Checked
    against ``round`` on 3.7 million floats (uniform in [-2000, 2000], log-uniform in
    1e-8..1e8, the thousandths, their halves and the floats beside the halves):
    tests/test_director_bridge.py tests a sample of them."""
    if type(x) is float:
        t = x * 1000.0
        if -1e9 < t < 1e9:
            f = _floor(t)
            d = t - f  # exact
            if d < 0.4999:
                return f / 1000.0 if f else math.copysign(0.0, x)
            if d > 0.5001:
                f += 1
                return f / 1000.0 if f else math.copysign(0.0, x)
    return round(x, 3)


class _TaskEntry:
    """What :meth:`Bridge.task_table` keeps of a task between ticks: its names, its
    last record, its points as last read and rounded (0: features, 1: desired), and its
    record as the recording stores it (skeleton, numbers)."""

    __slots__ = ("h", "key", "static", "target", "rec", "snap", "raw", "zero", "rounded",
                 "flat", "sk", "sig", "nums", "sk_new", "src", "kind")

    def __init__(self, h, key: str, static: dict, target) -> None:
        self.h, self.key, self.static, self.target = h, key, static, target
        self.rec: dict | None = None
        self.snap: list = [None, None]
        self.raw: list = [None, None]  # the last points as [u, v] lists, if they were
        self.zero: list = [False, False]  # whether the last points held a 0
        self.rounded: list = [None, None]
        self.flat: list = [None, None]  # the rounded u v side by side; None: not floats
        self.sk: Any = None  # the last record, packed (pack_record) or whole
        self.sig: tuple | None = None
        self.nums: list = []
        self.sk_new = False
        self.src: Any = None  # the task's source as last seen, and its kind (_kind)
        self.kind = -1

    def points(self, points, k: int) -> list:
        """``points`` ([(u, v), ...] pixels) rounded to 3 decimals as lists, the list
        of the last call when the points are the same numbers (compared strictly).
        A list of [u, v] lists (the shots' reports) is compared as it is with a copy of
        the last one (one C comparison; the tuples of any other points otherwise)."""
        raw = self.raw[k]
        if type(points) is list:
            if raw is not None:
                try:
                    same = points == raw
                except (ValueError, TypeError):  # e.g. numpy points: compared below
                    same = False
                if same and not self.zero[k]:  # the same numbers, none 0 (-0.0 is 0.0)
                    return self.rounded[k]
            got = self._float_points(points, k)
            if got is not None:
                return got
        snap = [tuple(p) for p in points]
        zero = 0.0 in chain.from_iterable(snap)
        if snap == self.snap[k] and not zero:  # the same bits unless 0
            return self.rounded[k]
        out = [[round(u, 3), round(v, 3)] for u, v in snap]
        self.snap[k], self.rounded[k], self.zero[k] = snap, out, zero
        self.raw[k] = ([list(p) for p in points]
                       if type(points) is list and all(type(p) is list for p in points)
                       else None)
        self.flat[k] = ([x for p in out for x in p]
                        if all(type(u) in _FLOATS and type(v) in _FLOATS for u, v in snap)
                        else None)
        return out

    def _float_points(self, points: list, k: int) -> list | None:
        """:meth:`points` of a list of [u, v] float lists (the shots' reports) in one
        pass, the same lists and flags as the general case; None for any other list."""
        snap: list = []
        out: list = []
        raw: list = []
        flat: list = []
        zero = False
        for p in points:
            if type(p) is not list or len(p) != 2:
                return None
            u, v = p
            if type(u) not in _FLOATS or type(v) not in _FLOATS:
                return None
            if u == 0.0 or v == 0.0:
                zero = True
            snap.append((u, v))
            raw.append([u, v])
            ru, rv = _round3(u), _round3(v)
            out.append([ru, rv])
            flat.append(ru)
            flat.append(rv)
        if snap == self.snap[k] and not zero:  # the same bits unless 0
            return self.rounded[k]
        self.snap[k], self.rounded[k], self.zero[k] = snap, out, zero
        self.raw[k], self.flat[k] = raw, flat
        return out

    def repack(self, status: str, reason: str, points: bool) -> None:
        """The new :attr:`rec` as the recording stores it (the same skeleton object
        while its status, reason and numbers of points are those of the last one)."""
        rec = self.rec
        sig: tuple | None = None
        if points and (self.flat[0] is None or self.flat[1] is None):
            sk = None  # points that are not floats: the record is stored whole
        elif points:
            sig = (status, reason, len(self.rounded[0]), len(self.rounded[1]))
            self.nums = [rec["error"], *self.flat[0], *self.flat[1]]
            sk = self.sk if sig == self.sig else None
        else:
            sig = (status, reason, -1, -1)
            self.nums = [rec["error"]]
            sk = self.sk if sig == self.sig else None
        if sk is None:
            mine: list = []
            sk = pack_record(rec, mine)
            if sk is None:
                sk, mine, sig = whole_record(rec), [], None
            self.nums, self.sig, self.sk, self.sk_new = mine, sig, sk, True


__all__ = ["Bridge", "BridgeError"]
