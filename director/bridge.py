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

Primitives (``agent`` is a camera or an actor; ``target`` an object, camera or actor
name, or a point ``[x, y, z]``):

========================================  ==================================================
camera
``look_at(camera, target[, eye])``        placement looking at target (Annex A), done at once
``look_from(agent, target, distance)``    camera: placed at distance (level, 1.6 m high);
                                          actor: walks to distance and looks at target
``over_shoulder(camera, a, b)``           behind a's shoulder: b's head and a's body axis
                                          on the thirds (Fig 5.9), done when settled
``look_at_painting(agent, p, d[, hold])`` camera: 4-corner servo (Fig 4.4), done ``hold`` s
                                          after convergence; actor: gaze on its centre
``frame(camera, target, distance)``       point servo + distance task, done at convergence
``pursuit(camera, target[, distance])``   keep a moving target centred (never done)
``pursuit_avoid(camera, target, d)``      pursuit with occlusion avoidance (eq 2.21-2.23)
``pan(camera, [targets], hold)``          centre each target in turn, done after the last
``travelling(camera, target, duration)``  rigid 4-point link to the target for duration
``rails(camera, [points], duration[, t])`` spline rails (Kochanek-Bartels) + look at t
``show(camera)``                          the calling machine shows this camera
actor
``look_at_point(actor, [x,y,z], prec)``   gaze on a point (eq 2.6 on the eyes)
``look_at_object(agent, target)``         gaze on an object / actor's head (camera: frame)
``look_at_horizon(actor)``                gaze 30 m ahead at eye height
``walk_to(actor, place)``                 walk to a point or an object, done on arrival
``follow(actor, target, distance)``       walk after a target, stop at distance (never done)
``eyelids(actor, level)``                 guide the lids (0..1 or a preset), done at once
``saliency_map(actor, fov)``              the objects the actor sees, most salient first
``look_at_fixation(actor, job, k)``       gaze on the k-th fixation of a saliency job
object
``move_object(obj, to, duration)``        a Kochanek path from where the object is now
                                          to a point or through a list of waypoints,
                                          exact velocities; done on arrival
light
``light_target(light, obj[, criterion])`` the light, a virtual camera focused on obj,
                                          lights it for the live camera (eq 2.29)
========================================  ==================================================

Events: story timeline events are posted at their time; zones (objects whose
``info`` has ``on_enter`` / ``on_exit`` event names) post those events, with the
arguments ``[actor, zone]``, when an actor's feet enter / leave the zone's box.
"""

from __future__ import annotations

import difflib
import math

import numpy as np

from director import shots as S
from director import world as W
from director.agents import CameraAgent
from director.errors import AgentError, BridgeError
from director.humanoid_agent import HumanoidAgent
from director.lights import LightTask
from director.shots import DONE, IMPOSSIBLE, CameraTask, Report
from director.world import World
from hpts.host import RUNNING, STOPPED, Host, TaskHandle
from servo.spline import EaseInOut, SplineTravel, TCBSpline


def _mean(word, choices) -> str:
    m = difflib.get_close_matches(str(word), list(choices), n=1)
    return f" (did you mean '{m[0]}'?)" if m else ""


class SaliencyJob(TaskHandle):
    """A saliency task handle that also carries its fixations (world points)."""

    __slots__ = ("points", "names")
    kind = "task handle"

    def __init__(self, name, started=0.0):
        super().__init__(name, started)
        self.points: list[np.ndarray] = []
        self.names: list[str] = []

    def hpts_field(self, name):
        if name == "fixations":
            return list(self.names)
        return super().hpts_field(name)


class _Hold:
    """An object at rest from ``start`` on (a stopped ``move_object``)."""

    def __init__(self, start: float, point):
        self.start = float(start)
        self.point = np.asarray(point, dtype=float).copy()

    def position(self, t):
        return self.point.copy()

    def velocity(self, t):
        return np.zeros(3)


class _Travel:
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
    :class:`_Travel` (Kochanek--Bartels, thesis Annex C) from the object's position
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
            o.path.paths.append(_Hold(t, o.path.position(t)))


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
        self.pending: list[tuple[str, list]] = []
        self.zones = [o for o in world.objects.values()
                      if isinstance(o.info, dict) and (o.info.get("on_enter") or
                                                        o.info.get("on_exit"))]
        self.inside: dict[tuple[str, str], bool] = {}
        self._count = 0
        self.args: dict[int, list] = {}
        self.lights: dict[str, LightTask] = {}  # light -> its running task
        #: the live camera's name (the engine sets it: the ``viewpoint`` holder's)
        self.live_camera = lambda: next(iter(self.cameras), None)
        for name in ("look_at", "look_from", "over_shoulder", "look_at_painting", "frame",
                     "pursuit", "pursuit_avoid", "pan", "travelling", "rails", "show",
                     "look_at_point", "look_at_object", "look_at_horizon", "walk_to",
                     "follow", "eyelids", "saliency_map", "look_at_fixation",
                     "move_object", "light_target"):
            self.register(name, getattr(self, "p_" + name))

    # -- names ------------------------------------------------------------------
    def _camera(self, name) -> CameraAgent:
        if not isinstance(name, str) or name not in self.cameras:
            raise BridgeError(f"unknown camera {name!r}{_mean(name, self.cameras)}; "
                              f"cameras: {', '.join(self.cameras) or 'none'}")
        return self.cameras[name]

    def _actor(self, name) -> HumanoidAgent:
        if not isinstance(name, str) or name not in self.actors:
            raise BridgeError(f"unknown actor {name!r}{_mean(name, self.actors)}; "
                              f"actors: {', '.join(self.actors) or 'none'}")
        return self.actors[name]

    def _agent(self, name):
        if isinstance(name, str) and name in self.cameras:
            return self.cameras[name]
        if isinstance(name, str) and name in self.actors:
            return self.actors[name]
        pool = list(self.cameras) + list(self.actors)
        raise BridgeError(f"unknown camera or actor {name!r}{_mean(name, pool)}")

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
                return (lambda t: o.aabb().center.copy()), vel
            if ref in self.cameras:
                ag = self.cameras[ref]
                c = ag.camera
                # its agent's real velocity (the origin's motion over the last step)
                return (lambda t: c.pose[:3, 3].copy()), (lambda t: ag.velocity.copy())
            raise BridgeError(f"unknown {what} {ref!r}{_mean(ref, self._names())}")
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
    def _handle(self, ctx, prim: str, agent, source, cls=TaskHandle, args=()) -> TaskHandle:
        self._count += 1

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

    def _camera_task(self, ctx, prim, cam: CameraAgent, task: CameraTask,
                     args=()) -> TaskHandle:
        h = self._handle(ctx, prim, cam, task, args=args)
        cam.assign(task, h, ctx.time)
        self.drives[ctx.machine] = cam.name
        return h

    def sync(self) -> None:
        """Copy every running task's report into its handle (after the agents' step);
        forget the handles whose agent has moved on to another task.  Light tasks
        (``light_target``) step here, after the cameras and actors (they light what
        the live camera sees now)."""
        for h, _src, _p, _a, _m in self.tasks:
            if isinstance(_src, LightTask) and h.status == RUNNING and not h.suspended:
                _src.step(self.time, self.dt)
        for h, src, _prim, agent, _m in self.tasks:
            if h.status != RUNNING:
                continue
            if isinstance(src, ObjectMotion):
                src.update(self.world.time, self.dt)
            rep = self._report(src, agent)
            h.error = float(rep.error)
            if rep.status == DONE:
                h.finish(float(rep.error))
            elif rep.status == IMPOSSIBLE:
                h.fail(float(rep.error))
        self.tasks = [it for it in self.tasks if self._current(it)]
        live = {id(it[0]) for it in self.tasks}
        self.args = {k: v for k, v in self.args.items() if k in live}

    def _report(self, src, agent):
        if isinstance(src, (CameraTask, ObjectMotion, LightTask)):
            return src.report
        a = self.actors[agent]
        return a.gaze_report if src == "gaze" else a.walk_report

    def _current(self, item) -> bool:
        h, src, _p, agent, _m = item
        if isinstance(src, ObjectMotion):
            return src.current()
        if isinstance(src, LightTask):
            return self.lights.get(src.light) is src
        if isinstance(src, CameraTask):
            return self.cameras[agent].handle is h
        a = self.actors[agent]
        return (a.gaze_handle if src == "gaze" else a.walk_handle) is h

    def task_table(self) -> dict:
        """The current tasks for the recording: id -> status, error, reason, features."""
        out = {}
        for h, src, prim, agent, machine in self.tasks:
            rep = self._report(src, agent)
            rec = {"primitive": prim, "agent": agent, "machine": machine,
                   "args": self.args.get(id(h), []), "status": h.status,
                   "error": float(h.error)}
            if rep is not None:
                if rep.reason:
                    rec["reason"] = rep.reason
                if rep.features:
                    rec["features"] = [[round(u, 3), round(v, 3)] for u, v in rep.features]
                    rec["desired"] = [[round(u, 3), round(v, 3)] for u, v in rep.desired]
            out[f"{agent}:{prim}@{h.started:.2f}"] = rec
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

    # -- camera primitives ---------------------------------------------------------
    def p_show(self, ctx, camera):
        self._camera(camera)
        self.shown[ctx.machine] = camera
        return None

    def p_look_at(self, ctx, camera, target, eye=None):
        cam = self._camera(camera)
        tf, _ = self.target(target)
        if eye is None:
            e = cam.camera.pose[:3, 3].copy()

            def ef(t):
                return e
        else:
            ef, _ = self.target(eye, "eye")
        return self._camera_task(ctx, "look_at", cam, S.Placement(ef, tf))

    def p_look_from(self, ctx, agent, target, distance=3.0, height=1.6):
        d = self.number(distance, "look_from distance")
        ag = self._agent(agent)
        tf, vf = self.target(target)
        if isinstance(ag, HumanoidAgent):
            h = self._handle(ctx, "look_from", ag, "walk")
            ag.set_walk(tf, d, False, h)
            g = self._handle(ctx, "look_from", ag, "gaze")
            ag.set_gaze(tf, 0.02, g)
            return h
        cam = ag.camera
        hgt = self.number(height, "look_from height", positive=False)

        def eye(t):
            c = tf(t)
            u = cam.pose[:3, 3] - c
            u[2] = 0.0
            n = np.linalg.norm(u)
            u = u / n if n > 1e-6 else -cam.pose[:3, 2] * np.array([1, 1, 0])
            if np.linalg.norm(u) < 1e-6:
                u = np.array([1.0, 0.0, 0.0])
            u = u / np.linalg.norm(u)
            return np.array([c[0], c[1], hgt]) + d * u

        return self._camera_task(ctx, "look_from", ag, S.Placement(eye, tf))

    def p_over_shoulder(self, ctx, camera, actor_a, actor_b):
        cam = self._camera(camera)
        fa, va = self.target(actor_a, "actor")
        fb, vb = self.target(actor_b, "actor", head=True)
        # one side of the line of interest for a pair, whoever is in front: the two
        # reverse angles of a dialogue never cross the line (the 180-degree rule)
        side = 1.0 if str(actor_a) <= str(actor_b) else -1.0
        return self._camera_task(ctx, "over_shoulder", cam,
                                 S.OverShoulder(fa, fb, side, axis_vel=va, head_vel=vb),
                                 args=(actor_a, actor_b))

    def p_look_at_painting(self, ctx, agent, painting, distance=2.0, hold=1.5):
        d = self.number(distance, "look_at_painting distance")
        hold = self.number(hold, "look_at_painting hold", positive=False)
        ag = self._agent(agent)
        if not S.is_painting(self.world, painting):
            pool = [n for n in self.world.objects if S.is_painting(self.world, n)]
            raise BridgeError(f"unknown painting {painting!r}{_mean(painting, pool)}; "
                              f"paintings: {', '.join(pool) or 'none'}")
        if isinstance(ag, HumanoidAgent):
            tf, _ = self.target(painting)
            g = self._handle(ctx, "look_at_painting", ag, "gaze", args=(painting,))
            ag.set_gaze(tf, 0.01, g)
            return g
        return self._camera_task(ctx, "look_at_painting", ag,
                                 S.painting_shot(self.world, painting, d, hold),
                                 args=(painting, d))

    def p_frame(self, ctx, camera, target, distance=3.0):
        cam = self._camera(camera)
        d = self.number(distance, "frame distance")
        tf, vf = self.target(target)
        task = S.pursuit(tf, vf, d)
        task.converge_done, task.timeout = True, 20.0
        task.precision = 0.02
        return self._camera_task(ctx, "frame", cam, task)

    def p_pursuit(self, ctx, camera, target, distance=None):
        cam = self._camera(camera)
        d = None if distance is None else self.number(distance, "pursuit distance")
        tf, vf = self.target(target)
        return self._camera_task(ctx, "pursuit", cam, S.pursuit(tf, vf, d),
                                 args=(target,) if isinstance(target, str) else ())

    def p_pursuit_avoid(self, ctx, camera, target, distance=4.0):
        cam = self._camera(camera)
        d = self.number(distance, "pursuit distance")
        tf, vf = self.target(target)
        ignore = [target] if isinstance(target, str) else []
        ignore += [o.name for o in self.world.objects.values()
                   if o.kind == "plane" or o.info.get("on_enter") or o.info.get("on_exit")]
        task = S.pursuit(tf, vf, d, scene=self.world, avoid_occlusion=True, ignore=ignore)
        return self._camera_task(ctx, "pursuit_avoid", cam, task)

    def p_pan(self, ctx, camera, targets, hold=1.5):
        cam = self._camera(camera)
        if not isinstance(targets, list) or not targets:
            raise BridgeError(f"pan needs a non-empty list of targets, got {targets!r}")
        fns = [self.target(x)[0] for x in targets]
        return self._camera_task(ctx, "pan", cam,
                                 S.Pan(fns, self.number(hold, "pan hold", positive=False)))

    def p_travelling(self, ctx, camera, target, duration=4.0):
        cam = self._camera(camera)
        tf, vf = self.target(target)
        return self._camera_task(ctx, "travelling", cam, S.travelling(
            tf, vf, self.number(duration, "travelling duration"), cam.camera))

    def p_rails(self, ctx, camera, points, duration=5.0, target=None):
        cam = self._camera(camera)
        if not isinstance(points, list) or len(points) < 2:
            raise BridgeError(f"rails need a list of at least 2 points, got {points!r}")
        pts = [self.point(p, "rails point") for p in points]
        tf = None if target is None else self.target(target)[0]
        return self._camera_task(ctx, "rails", cam, S.Rails(
            pts, self.number(duration, "rails duration"), tf))

    # -- humanoid primitives -------------------------------------------------------
    def _gaze(self, ctx, prim, actor, target_fn, precision, cls=TaskHandle):
        a = self._actor(actor)
        h = self._handle(ctx, prim, a, "gaze", cls)
        a.set_gaze(target_fn, precision, h)
        return h

    def p_look_at_point(self, ctx, actor, point, precision=0.02):
        p = self.point(point)
        return self._gaze(ctx, "look_at_point", actor, lambda t: p,
                          self.number(precision, "precision"))

    def p_look_at_object(self, ctx, agent, target):
        if isinstance(agent, str) and agent in self.cameras:
            return self.p_frame(ctx, agent, target)
        tf, _ = self.target(target, "object", head=True)
        return self._gaze(ctx, "look_at_object", agent, tf, 0.02)

    def p_look_at_horizon(self, ctx, actor):
        a = self._actor(actor)

        def ahead(t):
            e = a.head()
            hd = a.heading()
            return np.array([e[0] + 30 * math.cos(hd), e[1] + 30 * math.sin(hd), e[2]])

        return self._gaze(ctx, "look_at_horizon", actor, ahead, 0.02)

    def p_walk_to(self, ctx, actor, place, stop=0.25):
        a = self._actor(actor)
        if isinstance(place, str):
            tf, _ = self.target(place, "place")
        else:
            p = self.point(place, "place")

            def tf(t):
                return p
        h = self._handle(ctx, "walk_to", a, "walk")
        a.set_walk(tf, self.number(stop, "stop distance"), False, h)
        return h

    def p_follow(self, ctx, actor, target, distance=1.5):
        a = self._actor(actor)
        tf, vf = self.target(target)
        h = self._handle(ctx, "follow", a, "walk")
        a.set_walk(tf, self.number(distance, "follow distance"), True, h, goal_vel=vf)
        return h

    def p_eyelids(self, ctx, actor, level):
        a = self._actor(actor)
        try:
            a.eyelids.guide(level)
        except (ValueError, TypeError) as exc:
            raise BridgeError(str(exc)) from None
        return None

    def p_saliency_map(self, ctx, actor, fov=120):
        """The objects in the actor's field of view, nearest to the gaze axis first
        (a geometric stand-in for the thesis's saliency map: documented as such)."""
        a = self._actor(actor)
        self.number(fov, "fov")
        h = self._handle(ctx, "saliency_map", a, "walk", SaliencyJob)
        eyes = a.eyes_pose()
        z = eyes[:3, 2]
        scored = []
        for o in self.world.objects.values():
            if not o.visible or o.kind == "plane" or o.info.get("on_enter"):
                continue
            d = o.aabb().center - eyes[:3, 3]
            n = np.linalg.norm(d)
            if n < 1e-6:
                continue
            ang = math.degrees(math.acos(float(np.clip(z @ d / n, -1, 1))))
            if ang <= fov / 2:
                scored.append((ang, o.name, o.aabb().center.copy()))
        scored.sort(key=lambda s: (s[0], s[1]))
        h.names = [s[1] for s in scored]
        h.points = [s[2] for s in scored]
        self.tasks = [it for it in self.tasks if it[0] is not h]
        if h.points:
            h.finish(0.0)
        else:
            h.fail(1.0)
        return h

    # -- object primitives ---------------------------------------------------------
    def p_move_object(self, ctx, obj, to, duration=2.0):
        """Move a scene object from where it is now to ``to`` (a point) or through a
        list of waypoints in ``duration`` s: a Kochanek--Bartels path (Annex C) at
        constant speed along the curve with ease-in / ease-out, so its velocity is
        exact and continuous (the object starts and ends at rest)."""
        if not isinstance(obj, str) or obj not in self.world.objects or \
                self.world.objects[obj].kind == "actor":
            pool = [n for n, o in self.world.objects.items() if o.kind != "actor"]
            raise BridgeError(f"unknown object {obj!r}{_mean(obj, pool)}; move_object moves "
                              f"the scene's objects (an actor walks: walk_to)")
        d = self.number(duration, "move_object duration")
        if isinstance(to, list) and to and all(isinstance(p, (list, tuple)) for p in to):
            pts = [self.point(p, "move_object waypoint") for p in to]
        else:
            pts = [self.point(to, "move_object destination")]
        o = self.world.objects[obj]
        start = o.path.position(self.world.time) if o.path is not None else o.pose[:3, 3]
        keys = [np.asarray(start, dtype=float)]
        for q in pts:  # a waypoint where the object already is adds nothing
            if np.linalg.norm(q - keys[-1]) > 1e-9:
                keys.append(q)
        h = TaskHandle("move_object", ctx.time)
        if len(keys) < 2:  # already there
            h.finish(0.0)
            return h
        # a newer move of this object replaces the older one (its handle: stopped)
        for it in self.tasks:
            if isinstance(it[1], ObjectMotion) and it[1].name == obj and \
                    it[0].status == RUNNING:
                it[0].status = STOPPED
        motion = ObjectMotion(self.world, obj, _Travel(keys, ctx.time, d))
        h.on_cancel = lambda _h: motion.stop(self.world.time)
        self.tasks.append((h, motion, "move_object", obj, ctx.machine))
        self.args[id(h)] = [obj]
        return h

    # -- light primitives ----------------------------------------------------------
    CRITERIA = {"intensity": "luminance", "luminance": "luminance", "contrast": "contrast"}

    def p_light_target(self, ctx, light, target, criterion="intensity", camera=None):
        """Move ``light`` as a virtual camera focused on ``target`` so that the camera
        (default: the live one) sees the target better lit (thesis §2.6.2, eq 2.29):
        :class:`director.agents.LightTask`.  Never done; a newer ``light_target`` of
        the same light replaces it (the old handle reads ``stopped``); ``stop h``
        leaves the light where it is."""
        if not isinstance(light, str) or light not in self.world.lights:
            raise BridgeError(f"unknown light {light!r}{_mean(light, self.world.lights)}; "
                              f"lights: {', '.join(self.world.lights) or 'none'}")
        li = self.world.lights[light]
        if li.bound_to is not None:
            raise BridgeError(f"light {light} is bound to camera {li.bound_to}: it moves with "
                              "it; light_target moves a free light")
        if not isinstance(target, str) or target not in self.world.objects or \
                self.world.objects[target].kind in ("actor", "plane"):
            pool = [n for n, o in self.world.objects.items() if o.kind not in ("actor", "plane")]
            raise BridgeError(f"unknown object {target!r}{_mean(target, pool)}; light_target "
                              "lights a scene object")
        if criterion not in self.CRITERIA:
            raise BridgeError(f"light_target criterion must be 'intensity' or 'contrast', "
                              f"got {criterion!r}")
        if camera is not None:
            self._camera(camera)

            def cam():
                return camera
        else:
            def cam():
                return self.live_camera()
        if cam() is None:
            raise BridgeError("light_target needs a camera: the story has none")
        try:
            task = LightTask(self.world, light, target, cam, self.CRITERIA[criterion])
        except AgentError as exc:
            raise BridgeError(str(exc)) from None
        self._count += 1
        old = self.lights.get(light)
        for it in self.tasks:
            if it[1] is old and it[0].status == RUNNING:
                it[0].status = STOPPED
        h = TaskHandle("light_target", ctx.time)

        def cancel(_h, task=task):
            if self.lights.get(light) is task:
                del self.lights[light]

        h.on_cancel = cancel
        self.lights[light] = task
        self.tasks.append((h, task, "light_target", light, ctx.machine))
        self.args[id(h)] = [light, target, criterion]
        return h

    def p_look_at_fixation(self, ctx, actor, job, k=0):
        if not isinstance(job, SaliencyJob):
            raise BridgeError("look_at_fixation needs the handle returned by saliency_map")
        if not job.points:
            raise BridgeError("the saliency job has no fixations")
        i = int(k) % len(job.points)
        p = job.points[i]
        return self._gaze(ctx, "look_at_fixation", actor, lambda t: p, 0.02)


__all__ = ["Bridge", "BridgeError", "SaliencyJob"]
