"""Host primitives an interactive fiction needs beyond the camera and gaze ones:
walking somewhere through the set, staging, handling props, sitting, speaking Ink.

:class:`ScenarioPrims` holds their state (one per run, ``bridge.scenario``); they are
declared at the end of :mod:`director.primitives` (the primitive registry), and the
engine steps it every tick after the actors (its tasks then post their handles'
statuses, read by the next tick's guards, like the bridge's).

The primitives themselves -- ``go_to``, ``place``, ``pick``, ``put_down``,
``hold_to_ear``, ``sit`` / ``stand``, ``say``, ``ink_get`` / ``ink_set`` -- are declared
once, with their parameters and what ends them, in :mod:`director.primitives`; their
table is ``stories/README.md``'s, written from that registry by
``tools/primitives_table.py`` (never by hand).

``stop h`` ends any of them where it is (a held object stays held); ``suspend h``
pauses a dialogue between lines.  An unknown name, an object that is not
``graspable`` (its ``info``), a knot the Ink file lacks: an error at the call.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from director.errors import BridgeError, did_you_mean
from director.face_input import (
    FaceCamera,
    FaceInputError,
    FaceTrack,
    StdinBoxes,
    detect_faces,
    read_boxes,
)
from director.humanoid_agent import HumanoidAgent
from director.ink_dialogue import InkError, InkScript
from director.navigation import NavGrid, NavigationError, PathFollower, turn_toward
from director.shots.base import DONE
from hpts.host import RUNNING, TaskHandle
from servo.humanoid.reach import ReachTask

SIT_TIME = 1.2  # s, the pose blend
TURN_RATE = 1.8  # rad/s, turning on the spot at the end of a walk


class SayHandle(TaskHandle):
    __slots__ = ("ending", "knot")
    kind = "task handle"

    def __init__(self, name, started=0.0):
        super().__init__(name, started)
        self.ending = ""
        self.knot = ""

    def hpts_field(self, name):
        if name == "ending":
            return self.ending
        if name == "knot":
            return self.knot
        return super().hpts_field(name)


class FaceHandle(TaskHandle):
    __slots__ = ("track", "clock")
    kind = "task handle"

    def __init__(self, name, started=0.0):
        super().__init__(name, started)
        self.track = None
        self.clock = None

    def hpts_field(self, name):
        if name == "lost":
            return self.track is None or self.track.lost(self.clock())
        return super().hpts_field(name)


class _Task:
    """One running task of these primitives: its handle, and a ``step(t, dt)``."""

    def __init__(self, handle: TaskHandle, actor: str | None):
        self.handle = handle
        self.actor = actor

    def step(self, t: float, dt: float) -> None:
        """One tick of the task (every task class defines it)."""
        raise NotImplementedError


class ScenarioPrims:
    """See the module docstring.  ``ink``: a :class:`director.ink_dialogue.InkScript`
    (or None when the story has no dialogue)."""

    def __init__(self, world, bridge, actors: dict, ink=None, folder=None, given=()):
        self.folder = Path(folder).resolve() if folder is not None else None
        self.given = dict(given or {})  # parameters set on the command line
        self.faces: dict[tuple, object] = {}  # (source, camera) -> FaceTrack
        self.world = world
        self.bridge = bridge
        self.actors = actors
        self.ink = ink
        self._grid: NavGrid | None = None
        self.tasks: list[_Task] = []
        self.arm: dict[str, dict] = {}  # actor -> {"reach": ReachTask, "held": obj, ...}
        self.pose: dict[str, dict] = {}  # actor -> sitting blend state
        # object -> (its resting pose, the object it rested on) when last picked: put
        # down on that object again, it goes back to that spot (a handset on its base)
        self.origins: dict[str, tuple[np.ndarray, str | None]] = {}
        self.time = 0.0
        self.lines: list[dict] = []  # every line said: t, speaker, text, duration
        bridge.scenario = self  # the declarations at the end of director.primitives call it

    # -- helpers --------------------------------------------------------------------
    @property
    def grid(self) -> NavGrid:
        if self._grid is None:
            self._grid = NavGrid.from_world(self.world, radius=0.25)
        return self._grid

    def _actor(self, name) -> HumanoidAgent:
        return self.bridge.actor_agent(name)

    def _obj(self, name, what="object"):
        if not isinstance(name, str) or name not in self.world.objects:
            raise BridgeError(f"unknown {what} {name!r}"
                              f"{did_you_mean(name, self.world.objects)}")
        return self.world.objects[name]

    def _point(self, ref, what="place") -> np.ndarray:
        if isinstance(ref, str):
            if ref in self.actors:
                return self.actors[ref].feet.copy()
            o = self._obj(ref, what)
            c = o.aabb().center.copy()
            c[2] = 0.0
            return c
        return self.bridge.point(ref, what)

    def _handle(self, prim, ctx, cls=TaskHandle) -> TaskHandle:
        h = cls(prim, ctx.time)
        return h

    def _start(self, task: _Task) -> TaskHandle:
        # a new task of the same actor and kind replaces the old one
        for old in self.tasks:
            if (old.actor == task.actor and type(old) is type(task) and task.actor is not None
                    and old.handle.status == RUNNING):
                old.handle.cancel()
        self.tasks.append(task)
        return task.handle

    def _arm(self, a: HumanoidAgent, side: str = "right") -> dict:
        """The arm of ``side`` (a hand the primitives checked: ``director.primitives.HANDS``)."""
        key = f"{a.name}/{side}"
        st = self.arm.get(key)
        if st is None:
            st = {"reach": ReachTask(a.h, side), "held": None, "mode": "rest", "target": None,
                  "actor": a.name}
            self.arm[key] = st
        return st

    def _holding(self, a: HumanoidAgent, hand) -> dict:
        """The arm of ``hand``, or (None) the one holding something (right first)."""
        if hand is not None:
            return self._arm(a, hand)
        for side in ("right", "left"):
            st = self.arm.get(f"{a.name}/{side}")
            if st is not None and st["held"] is not None:
                return st
        return self._arm(a, "right")

    # -- primitives ---------------------------------------------------------------
    def p_go_to(self, ctx, actor, place, facing=None):
        a = self._actor(actor)
        goal = self._point(place)
        heading = None
        if facing is None and isinstance(place, str) and place in self.world.objects:
            info = self.world.objects[place].info or {}
            if isinstance(info.get("heading"), (int, float)):
                heading = math.radians(float(info["heading"]))
        elif isinstance(facing, (int, float)) and not isinstance(facing, bool):
            heading = math.radians(float(facing))
        elif facing is not None:
            heading = ("target", self._point(facing, "facing"))
        h = self._handle("go_to", ctx)
        try:
            path = self.grid.plan(a.feet, goal)
        except NavigationError as exc:
            h.fail(0.0)
            h.error = 0.0
            self.bridge.pending.append(("no_way", [actor, str(exc)]))
            return h
        return self._start(_GoTo(h, a, path, heading))

    def p_place(self, ctx, actor, place, heading=None):
        a = self._actor(actor)
        p = self._point(place)
        if heading is None and isinstance(place, str) and place in self.world.objects:
            info = self.world.objects[place].info or {}
            heading = info.get("heading")
        hd = a.heading() if heading is None else math.radians(
            self.bridge.number(heading, "heading", positive=False))
        a.q[a.h.q_index("root_x")] = float(p[0])
        a.q[a.h.q_index("root_z")] = -float(p[1])
        a.q[a.yaw_i] = hd
        a.velocity = np.zeros(3)
        a.speed = 0.0
        a._pose_cache = None
        if a.walk_handle is not None:
            a.walk_handle.cancel()
        self.pose.pop(a.name, None)
        a.loco.reset()  # the feet stand where the legs are now, not where they were
        return None

    def p_pick(self, ctx, actor, obj, hand="right"):
        a = self._actor(actor)
        o = self._obj(obj)
        if not (isinstance(o.info, dict) and o.info.get("graspable")):
            raise BridgeError(f"{obj!r} is not graspable (its info has no `graspable: true`)")
        st = self._arm(a, hand)
        if st["held"] is not None and st["held"] != obj:
            raise BridgeError(f"{actor} already holds {st['held']}: put it down first")
        if st["held"] != obj:
            self.origins[obj] = (o.pose.copy(), _support_of(self.world, o))
        return self._start(_Pick(self._handle("pick", ctx), a, st, o))

    def p_put_down(self, ctx, actor, place, hand=None):
        a = self._actor(actor)
        st = self._holding(a, hand)
        if st["held"] is None:  # nothing in the hand: nothing to do
            h = self._handle("put_down", ctx)
            h.finish(0.0)
            return h
        held = self.world.objects[st["held"]]
        half = 0.5 * float(held.aabb().hi[2] - held.aabb().lo[2])
        origin = self.origins.get(held.name)
        if isinstance(place, str) and origin is not None and origin[1] == place:
            # back where it was taken from (the handset on its base, the packet in its
            # slot), as it lay there
            return self._start(_PutDown(self._handle("put_down", ctx), a, st, held,
                                        origin[0][:3, 3].copy(), self.world,
                                        rotation=origin[0][:3, :3].copy()))
        if isinstance(place, str):
            # the spot of the object's top nearest to the hand's shoulder, 6 cm in from
            # its edges -- or nearer the edge (down to on it) when that is out of reach
            box = self._obj(place, "place").aabb()
            s = a.to_world(st["reach"].shoulder_position(a.q))
            grip = st.get("grip", np.zeros(3))
            for m in (0.06, 0.03, 0.0):
                c = np.array([np.clip(s[0], box.lo[0] + m, box.hi[0] - m)
                              if box.hi[0] - box.lo[0] > 2 * m else box.center[0],
                              np.clip(s[1], box.lo[1] + m, box.hi[1] - m)
                              if box.hi[1] - box.lo[1] > 2 * m else box.center[1], box.hi[2]])
                target = c + np.array([0.0, 0.0, half + 0.002]) - grip
                if np.linalg.norm(target - s) < 0.98 * st["reach"].reach:
                    break
        else:
            c = self.bridge.point(place, "place")
        spot = c + np.array([0.0, 0.0, half + 0.002])
        return self._start(_PutDown(self._handle("put_down", ctx), a, st, held, spot,
                                    self.world))

    def p_hold_to_ear(self, ctx, actor, hand=None):
        a = self._actor(actor)
        st = self._holding(a, hand)
        h = self._handle("hold_to_ear", ctx)
        if st["held"] is None:  # nothing in the hand (the pick failed): nothing to do
            h.fail(0.0)
            return h
        st["mode"] = "ear"
        h.finish(0.0)
        return h

    def p_glance_down(self, ctx, actor, distance=1.5):
        """Gaze at the floor ``distance`` m ahead of the actor (read as it walks)."""
        a = self._actor(actor)
        d = self.bridge.number(distance, "glance distance")

        def fn(t):
            f, hd = a.feet, a.heading()
            return np.array([f[0] + d * math.cos(hd), f[1] + d * math.sin(hd), 0.0])

        return self.bridge.gaze(ctx, "glance_down", actor, fn, 0.05)

    def p_look_at_random(self, ctx, actor, obj):
        """Gaze at a random point of the object's box face turned to the actor (the
        thesis's search of a cupboard: random targets on it), from the run's RNG."""
        a = self._actor(actor)
        box = self._obj(obj).aabb()
        u = ctx.rng.uniform(0.1, 0.9, size=3)
        p = box.lo + u * (box.hi - box.lo)
        # onto the face nearest to the actor (x or y), so the point is visible
        f = a.feet
        near = np.clip(f, box.lo, box.hi)
        k = int(np.argmax(np.abs((f - box.center)[:2]) / np.maximum(box.hi - box.lo, 1e-6)[:2]))
        p[k] = near[k]
        return self.bridge.gaze(ctx, "look_at_random", actor, lambda t: p, 0.05)

    def _face_source(self, source: str):
        if source == "-":
            return None, StdinBoxes()
        if source.startswith("webcam:"):
            try:
                return detect_faces(source), None
            except FaceInputError as exc:
                raise BridgeError(str(exc)) from None
        p = Path(source)
        if not p.is_absolute() and self.folder is not None:
            p = (self.folder / p).resolve()
        from_cli = source in self.given.values()
        if self.folder is not None and not from_cli and self.folder not in p.parents:
            raise BridgeError(f"face source {source!r} is outside the story's folder")
        try:
            if p.suffix.lower() in (".jsonl", ".json", ".txt"):
                return read_boxes(p), None
            return detect_faces(str(p)), None
        except FaceInputError as exc:
            raise BridgeError(str(exc)) from None

    def p_look_at_face(self, ctx, actor, source, camera):
        """Gaze on the user's face (:mod:`director.face_input`): ``source`` a JSON-lines
        file of face boxes, ``-`` (standard input), a video file or ``webcam:N``;
        ``camera`` the story camera standing for the user camera (its pose, size and
        field of view).  ``h.lost``: no box for a second."""
        self._actor(actor)  # checked: an unknown actor is an error at the call
        cam = self.bridge.camera_agent(camera).camera
        key = (str(source), str(camera))
        track = self.faces.get(key)
        if track is None:
            boxes, live = self._face_source(str(source))
            fc = FaceCamera(cam.width, cam.height, cam.fov, pose=cam.pose.copy())
            ahead = cam.pose[:3, 3] + 1.0 * cam.pose[:3, 2]
            track = FaceTrack(fc, boxes, live, default=None)
            track.fallback = ahead
            self.faces[key] = track

        def fn(t, track=track):
            p = track.point(t)
            return track.fallback if p is None else p

        h = self.bridge.gaze(ctx, "look_at_face", actor, fn, 0.02, cls=FaceHandle)
        h.track = track
        h.clock = lambda: self.time
        return h

    def p_sit(self, ctx, actor, seat):
        a = self._actor(actor)
        o = self._obj(seat, "seat")
        return self._start(_Sit(self._handle("sit", ctx), a, self, o))

    def p_stand(self, ctx, actor):
        a = self._actor(actor)
        return self._start(_Sit(self._handle("stand", ctx), a, self, None))

    def p_say(self, ctx, knot):
        if self.ink is None:
            raise BridgeError("this story has no Ink dialogue (parameters: dialogue file)")
        try:
            kn = self.ink.play(str(knot), deferred=True)
        except InkError as exc:
            raise BridgeError(str(exc)) from None
        h = SayHandle("say", ctx.time)
        h.knot = kn.name
        h.ending = kn.ending or ""
        return self._start(_Say(h, self, kn))

    def p_ink_get(self, ctx, name):
        if self.ink is None:
            raise BridgeError("this story has no Ink dialogue")
        try:
            return self.ink.get(str(name))
        except InkError as exc:
            raise BridgeError(str(exc)) from None

    def p_ink_set(self, ctx, name, value):
        if self.ink is None:
            raise BridgeError("this story has no Ink dialogue")
        try:
            self.ink.set(str(name), value)
        except InkError as exc:
            raise BridgeError(str(exc)) from None
        return value

    # -- the tick ---------------------------------------------------------------------
    def step(self, t: float, dt: float) -> None:
        """After the actors' step: advance every task, hold the arms and the seated
        poses, carry the held objects."""
        self.time = t
        for task in self.tasks:
            if task.handle.status == RUNNING and not task.handle.suspended:
                task.step(t, dt)
        self.tasks = [k for k in self.tasks if k.handle.status == RUNNING]
        for name, ps in self.pose.items():
            _apply_sit(self.actors[name], ps)
        for name, a in self.actors.items():  # a seated pose holds the legs: no leg IK
            a.legs_posed = name in self.pose
        for st in self.arm.values():
            a = self.actors[st["actor"]]
            reach = st["reach"]
            if st["mode"] == "carry":
                a.q, _, _ = reach.step(a.q, _carry_point(a, reach, a.name in self.pose), dt)
            elif st["mode"] == "ear":
                a.q, _, _ = reach.step(a.q, _ear_point(a, reach.side), dt)
            elif st["mode"] == "target" and st["target"] is not None:
                a.q, st["status"], st["info"] = reach.step(a.q, a.to_humanoid(st["target"]), dt)
            elif st["mode"] == "rest":
                a.q, _ = reach.rest_step(a.q, dt)
            a._pose_cache = None
            if st["held"] is not None:
                o = self.world.objects[st["held"]]
                hand = a.to_world(reach.hand(a.q))
                M = o.pose.copy()
                M[:3, 3] = hand + st.get("grip", np.zeros(3))
                o.pose = M


# ------------------------------------------------------------------------------- tasks


def _carry_point(a, reach, seated: bool = False) -> np.ndarray:
    """In front of the chest, on the hand's side (model frame: X fwd, Y up, Z right);
    seated, nearer and lower: the elbow bent, the glass held close to the chest (not
    held out toward the one he talks to, across an over-the-shoulder shot)."""
    s = reach.shoulder_position(a.q)
    yaw = a.q[a.yaw_i]
    fwd = np.array([math.cos(yaw), 0.0, -math.sin(yaw)])
    k = getattr(a, "scale", 1.0)  # a taller actor carries higher and farther out
    if seated:
        return s + k * (0.14 * fwd + np.array([0.0, -0.24, 0.0]))
    return s + k * (0.32 * fwd + np.array([0.0, -0.3, 0.0]))


def _ear_point(a, side: str = "right") -> np.ndarray:
    """Beside the head, at the ear of the hand's side, a little below the eyes."""
    oMe = a.h.eyes_pose(a.q)
    e = oMe[:3, 3]
    right = oMe[:3, 0] * (1.0 if side == "right" else -1.0)
    k = getattr(a, "scale", 1.0)
    return e + k * (0.11 * right - 0.07 * a.h.up - 0.04 * oMe[:3, 2])


class _GoTo(_Task):
    def __init__(self, handle, a, path, heading):
        super().__init__(handle, a.name)
        self.a = a
        self.follow = PathFollower(path, lookahead=1.3)
        self.heading = heading
        self.turning = False
        handle.on_cancel = self._cancel
        a.set_walk(lambda t: np.r_[self.follow.carrot(a.feet), 0.0], 0.12, False, handle)

    def _cancel(self, h):
        self.a.drop_walk(h)

    def step(self, t, dt):
        a, h = self.a, self.handle
        if not self.turning:
            if a.walk_handle is not h:
                return
            h.error = float(np.linalg.norm(self.follow.goal - a.feet[:2]))
            if a.walk_report.status == DONE:
                a.drop_walk(h)
                self.turning = True
            else:
                return
        if self.heading is None:
            h.finish(h.error)
            return
        if isinstance(self.heading, tuple):
            d = self.heading[1][:2] - a.feet[:2]
            want = math.atan2(d[1], d[0])
        else:
            want = self.heading
        a.q[a.yaw_i], ok = turn_toward(a.q[a.yaw_i], want, TURN_RATE, dt)
        a._pose_cache = None
        if ok:
            h.finish(h.error)


class _Pick(_Task):
    def __init__(self, handle, a, st, obj):
        super().__init__(handle, a.name)
        self.a, self.st, self.obj = a, st, obj
        self.phase = "reach"
        st["reach"].reset()
        handle.on_cancel = self._cancel

    def _cancel(self, h):
        if self.st["held"] is None:
            self.st["mode"] = "rest"

    def step(self, t, dt):
        st, h = self.st, self.handle
        if self.phase == "reach":
            box = self.obj.aabb()
            c = box.center.copy()
            # the near face, half-way up: where a hand closes on a packet or a glass
            d = c[:2] - self.a.feet[:2]
            n = np.linalg.norm(d)
            if n > 1e-6:
                half = 0.5 * float(np.min(box.hi[:2] - box.lo[:2]))
                c[:2] -= d / n * min(half, 0.05)
            st["mode"], st["target"] = "target", c
            status = st.get("status")
            info = st.get("info")
            if info is not None:
                h.error = float(info.error)
            if status is not None and status.name == "CONVERGED":
                st["held"] = self.obj.name
                hand = self.a.to_world(st["reach"].hand(self.a.q))
                st["grip"] = self.obj.pose[:3, 3] - hand
                st["mode"] = "carry"
                self.phase = "lift"
                self.t_lift = t
                st["status"] = st["info"] = None
            elif status is not None and status.name == "IMPOSSIBLE":
                st["mode"], st["status"], st["info"] = "rest", None, None
                h.fail(h.error)
        elif t - self.t_lift >= 0.6:
            h.finish(0.0)


class _PutDown(_Task):
    def __init__(self, handle, a, st, obj, spot, world, rotation=None):
        super().__init__(handle, a.name)
        self.a, self.st, self.obj, self.spot, self.world = a, st, obj, spot, world
        self.rotation = rotation  # laid as it was (back on its origin), else as held
        self.phase = "reach"
        st["reach"].reset()
        handle.on_cancel = lambda h: None

    def step(self, t, dt):
        st, h = self.st, self.handle
        a = self.a
        if self.phase == "reach" and not getattr(self, "_checked", False):
            # out of the arm's reach from where he stands (e.g. turned away while on the
            # phone): turn to face the spot first, then reach
            self._checked = True
            s = a.to_world(st["reach"].shoulder_position(a.q))
            target = self.spot - st.get("grip", np.zeros(3))
            if np.linalg.norm(target - s) > 0.95 * st["reach"].reach:
                # the yaw bringing the shoulder nearest the spot: the shoulder's offset
                # from the feet (body frame, angle phi from the heading) pointing at it
                o = s[:2] - a.feet[:2]
                phi = math.atan2(o[1], o[0]) - a.q[a.yaw_i]
                d = self.spot[:2] - a.feet[:2]
                self.want = math.atan2(d[1], d[0]) - phi
                self.phase = "turn"
        if self.phase == "turn":
            a.q[a.yaw_i], ok = turn_toward(a.q[a.yaw_i], self.want, TURN_RATE, dt)
            a._pose_cache = None
            if not ok:
                return
            self.phase = "reach"
            st["reach"].reset()
        if self.phase == "reach":
            st["mode"], st["target"] = "target", self.spot - st.get("grip", np.zeros(3))
            status = st.get("status")
            if st.get("info") is not None:
                h.error = float(st["info"].error)
            if status is not None and status.name in ("CONVERGED", "IMPOSSIBLE"):
                # let go: on the spot if reached, else where the hand is, dropped level
                M = self.obj.pose.copy()
                if status.name == "CONVERGED":
                    M[:3, 3] = self.spot
                    if self.rotation is not None:
                        M[:3, :3] = self.rotation
                else:  # out of reach: it falls onto what is under it (never hangs in the air)
                    M[2, 3] = _support_top(self.world, self.obj) + 0.5 * float(
                        self.obj.aabb().hi[2] - self.obj.aabb().lo[2]) + 0.002
                self.obj.pose = M
                st["held"], st["mode"], st["status"], st["info"] = None, "rest", None, None
                self.phase = "rest"
                if status.name == "IMPOSSIBLE":
                    h.fail(h.error)
        else:
            _, at_rest = st["reach"].rest_step(self.a.q, dt)
            if at_rest:
                h.finish(0.0)


def _support_of(world, obj) -> str | None:
    """The name of the object ``obj`` rests on: the highest top under its centre, within
    5 cm of its bottom (None: the floor or nothing)."""
    box = obj.aabb()
    x, y, bottom = float(box.center[0]), float(box.center[1]), float(box.lo[2])
    best, top = None, -np.inf
    for b in world.boxes(ignore=(obj.name,)):
        if (b.lo[0] <= x <= b.hi[0] and b.lo[1] <= y <= b.hi[1]
                and abs(float(b.hi[2]) - bottom) <= 0.05 and b.hi[2] > top):
            best, top = b.name, float(b.hi[2])
    return best or None


def _support_top(world, obj) -> float:
    """Height of the highest top under ``obj``'s centre that is not above its bottom
    (a table, a counter; the floor, z = 0, else)."""
    box = obj.aabb()
    x, y, bottom = float(box.center[0]), float(box.center[1]), float(box.lo[2])
    top = 0.0
    for b in world.boxes(ignore=(obj.name,)):
        if b.lo[0] <= x <= b.hi[0] and b.lo[1] <= y <= b.hi[1] and b.hi[2] <= bottom + 0.05:
            top = max(top, float(b.hi[2]))
    return top


def _sit_pose(a, seat_top: float) -> dict:
    """Joint targets of a seated pose: thighs level, shins vertical, pelvis above the
    seat's top (human.urdf: hip and knee flexion about Z)."""
    return {"left_hip_Z": 1.5, "right_hip_Z": 1.5, "left_knee_Z": 1.5, "right_knee_Z": 1.5,
            "left_ankle_Z": 0.0, "right_ankle_Z": 0.0}


def _apply_sit(a, ps: dict) -> None:
    u = ps["u"]
    s = u * u * (3 - 2 * u)  # smoothstep: starts and ends at rest
    for j, v in ps["joints"].items():
        i = a.h.q_index(j)
        a.q[i] = (1 - s) * a.q[i] + s * v if ps.get("blend_from") is None else \
            (1 - s) * ps["blend_from"][j] + s * v
    root = ps["stand_root"] + s * (ps["seat_root"] - ps["stand_root"])
    a.q[a.root_i] = root
    a._pose_cache = None


class _Sit(_Task):
    def __init__(self, handle, a, prims, seat):
        super().__init__(handle, a.name)
        self.a, self.prims, self.seat = a, prims, seat
        self.t0 = None
        if seat is not None:
            box = seat.aabb()
            info = seat.info if isinstance(seat.info, dict) else {}
            top = float(info.get("seat_height", box.hi[2]))
            # pelvis over the seat: between the feet and the seat's centre, above its top
            feet = a.feet
            c = box.center
            d = c[:2] - feet[:2]
            n = float(np.linalg.norm(d))
            back = min(0.42 * a.scale, n) if n > 1e-6 else 0.0
            pelvis_xy = feet[:2] + (d / n * back if n > 1e-6 else 0.0)
            stand_root = a.q[a.root_i].copy()
            seat_root = stand_root.copy()
            w = np.array([pelvis_xy[0], pelvis_xy[1], top + 0.1 * a.scale])
            h_seat = a.to_humanoid(w)
            seat_root[0], seat_root[2] = h_seat[0], h_seat[2]
            seat_root[1] = h_seat[1]
            self.state = {"u": 0.0, "joints": _sit_pose(a, top), "stand_root": stand_root,
                          "seat_root": seat_root,
                          "blend_from": {j: float(a.q[a.h.q_index(j)])
                                         for j in _sit_pose(a, top)}}
            prims.pose[a.name] = self.state
        else:
            self.state = prims.pose.get(a.name)
        handle.on_cancel = lambda h: None

    def step(self, t, dt):
        if self.state is None:  # standing already
            self.handle.finish(0.0)
            return
        sitting = self.seat is not None
        self.state["u"] = float(np.clip(self.state["u"] + (dt if sitting else -dt) / SIT_TIME,
                                        0.0, 1.0))
        if sitting and self.state["u"] >= 1.0:
            self.handle.finish(0.0)
        elif not sitting and self.state["u"] <= 0.0:
            _apply_sit(self.a, self.state)
            self.prims.pose.pop(self.a.name, None)
            self.handle.finish(0.0)


class _Say(_Task):
    def __init__(self, handle, prims, knot):
        super().__init__(handle, None)
        self.prims, self.knot = prims, knot
        self.k = -1
        self.next_at = None
        self.said: tuple | None = None  # (time the current line is said, its changes)
        # stopped mid-line (the phone): the subtitle ends now (event line_end)
        handle.on_cancel = lambda h: prims.bridge.pending.append(("line_end", []))

    def step(self, t, dt):
        ink = self.prims.ink
        if self.next_at is None:
            self.next_at = t
            ink.apply(self.knot.first)  # what the knot sets before its first line
        if self.said is not None and t + 1e-9 >= self.said[0]:
            ink.apply(self.said[1])  # the line has been said: what the knot sets after it
            self.said = None
        if t + 1e-9 < self.next_at:
            return
        self.k += 1
        if self.k >= len(self.knot.lines):
            self.handle.finish(0.0)
            return
        ln = self.knot.lines[self.k]
        dur = ln.duration
        self.prims.bridge.pending.append(("line", [ln.speaker, ln.text, ln.look or "",
                                                   ln.shot, round(dur, 3)]))
        self.prims.lines.append({"t": t + dt, "speaker": ln.speaker, "text": ln.text,
                                 "duration": dur})
        self.next_at = t + dur + ln.wait
        # (said at the end of its time; a line cut short by the phone is not)
        self.said = (t + dur, ln.then) if ln.then else None


def story_dialogue(story, values: dict):
    """The story's Ink script, when its folder has ``dialogue/*.json`` (one file)."""
    folder = Path(story.folder) / "dialogue"
    files = sorted(folder.glob("*.json")) if folder.is_dir() else []
    if not files:
        return None
    return InkScript(files[0], values)
