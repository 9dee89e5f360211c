"""The engine loop: a story played tick by tick, deterministically, into a run folder.

One tick k (time t = k dt, dt fixed, t computed from the integer tick):

1. objects on paths are moved to t (``World.set_time``); behaviours whose ``start``
   has come are launched; user events typed during a ``--live`` run are stamped at t;
2. the hpts runtime steps (events, transitions, resources; actions call the bridge's
   primitives, which start servo tasks on agents);
3. the **live camera** is read from the ``viewpoint`` holder: the camera that machine
   ``show``\\s, else the camera it last commanded, else the story's agent of it;
4. the tick is **recorded** (the state at time t): poses of cameras, objects and
   lights, every actor's joint configuration and eyelids, signals (camera twists and
   image errors, gaze errors, walking speeds), the live camera, machine states,
   resource holders, task statuses and errors (with current / desired image points),
   the events delivered;
5. every agent steps its servo tasks from t to t + dt (cameras in story order, then
   actors), the bridge copies the tasks' statuses into the behaviours' task handles
   (read by the next tick's guards) and checks the zones (scene triggers).

Determinism: one seed (the story's) feeds the hpts runtime and, through
``numpy.random.SeedSequence(seed).spawn``, every actor's eyelids; nothing reads the
wall clock; the same story, seed and user events give the same recording bit for bit.

A run folder holds ``recording/`` (:mod:`director.recording`), ``story.yaml`` (a
copy), ``trace.jsonl`` (the hpts trace, :mod:`hpts.trace`), ``events.json`` (the
user events with their times: ``director run STORY --events events.json`` replays a
live run exactly; rewritten atomically as each typed event arrives) and, once
rendered, ``film.mp4``.  The trace is flushed whenever a recording chunk is written,
so a killed run keeps its trace and its events up to its last chunk.

Actor parameters (story ``actors[].params``) fill the parameters of the same name of
the machines the actor drives, unless the behaviour's ``args`` give them.
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from director.actor_body import SHIRT, ActorBody
from director.agents import CameraAgent
from director.bridge import Bridge
from director.editing import JUMP_BLEND_S, Editor
from director.errors import DirectorError
from director.events_file import EventsFileError, read_events
from director.framing import anthropometry
from director.humanoid_agent import HumanoidAgent, actor_humanoid
from director.perception.eyes import Perception
from director.recording import PackedTick, Recording, RecordingWriter, Tick, write_atomic
from director.scenario_prims import ScenarioPrims, story_dialogue
from director.scene_build import build_world
from director.shot_quality import GOOD_VISIBLE, ShotQuality
from director.shots.base import RUNNING
from director.shots.blend import Blend, Cut
from director.shots.placement import Placement
from director.shots.shot import ShotTask
from director.shots.two_shot import TwoShot
from director.story import LIBRARY_DIR, Story, StoryError
from director.story_params import ParamError, resolve, specs
from director.world import SceneObject, World
from hpts.compiler import compile_files
from hpts.diagnostics import CompileError
from hpts.expr import HptsRuntimeError, Record
from hpts.runtime import Runtime
from hpts.trace import TraceWriter, clean
from servo.scene import AABB
from servo.se3 import look_at_pose

#: the phases of a tick, in order (:attr:`Engine.phases`): world time and launches,
#: the hpts runtime, the shot-quality perception of every camera
#: (:mod:`director.shot_quality`, measured on the tick's state before it is recorded),
#: the tick's snapshot + the recording writer (the live camera, poses, channels, task
#: table, machines), the camera agents, the humanoid agents, the bridge's sync (light
#: tasks, task statuses), the world after the step (paths, zones), the characters'
#: perception (eye renders, saliency)
PHASES = ("world", "hpts", "quality", "recording", "cameras", "actors", "bridge",
          "perception")


#: a coverage camera whose subject is smaller on screen than this fraction of the frame
#: height (a far tiny figure) comes after the others (Engine._coverage_cut)
COVER_MIN_SIZE = 0.15


class EngineError(DirectorError):
    """A story that cannot be played (bad behaviour, unknown name at run time...)."""


class EngineWorld(World):
    """The world of a run: actors' body parts are rendered but are not objects of the
    geometry queries (ray casts, closest points, visibility); :meth:`boxes` (used by
    the occlusion tasks) adds one box per actor around its body, named after it."""

    ACTOR_HALF_WIDTH = 0.3  # m, half the side of an actor's box (height 1.8 m)

    def __init__(self, *a: Any, **kw: Any) -> None:
        super().__init__(*a, **kw)
        self.actors: dict[str, HumanoidAgent] = {}

    def _candidates(self, ignore: Iterable[str]) -> list[SceneObject]:
        ex = set(ignore)
        return [o for o in self.objects.values()
                if o.visible and o.name not in ex and o.kind != "actor"]

    def boxes(self, ignore: Iterable[str] = ()) -> list[AABB]:
        out = super().boxes(ignore)
        ex = set(ignore)
        r = self.ACTOR_HALF_WIDTH
        for name, a in self.actors.items():
            if name not in ex:
                f = a.feet
                out.append(AABB(f + np.array([-r, -r, 0.0]), f + np.array([r, r, 1.8]), name))
        return out


# --------------------------------------------------------------------------- the engine


@dataclass
class RunResult:
    folder: Path | None
    ticks: int
    duration: float
    wall: float


class Engine:
    """Plays a story (see the module docstring).  ``duration`` overrides the story's;
    ``user_events`` are ``(time, name)`` pairs posted at their time (a replayed live
    run); ``event_source`` (live runs) is called before every tick and returns the
    event names typed since the last call."""

    rt: Runtime  # the behaviours' runtime (made in __init__, after the bridge)

    def __init__(self, story: Story, *, duration: float | None = None,
                 user_events: Iterable[tuple[float, str]] = (),
                 event_source: Callable[[], list[str]] | None = None,
                 bodies: bool = True, profile: bool = False,
                 params: dict | None = None) -> None:
        self.story = story
        #: with ``profile``: seconds spent in each phase of the ticks so far
        #: (:data:`PHASES`; ``tools/bench/engine_bench.py`` prints them)
        self.phases: dict[str, float] | None = dict.fromkeys(PHASES, 0.0) if profile else None
        #: the clock of :attr:`phases` (``time.process_time``: CPU seconds, what a shared
        #: machine can compare; ``tools/bench/engine_bench.py --cpu-phases``)
        self.phase_clock: Callable[[], float] = time.perf_counter
        self.dt = float(story.dt)
        self.duration = float(duration if duration is not None else story.duration)
        self.n_ticks = int(round(self.duration / self.dt))
        try:
            self.world: EngineWorld = build_world(story, EngineWorld)  # type: ignore[assignment]
        except StoryError as exc:
            raise EngineError(str(exc)) from None
        seeds = np.random.SeedSequence(story.seed).spawn(max(1, len(story.actors)))
        self.cameras = {c: CameraAgent(cam, self.world) for c, cam in self.world.cameras.items()}
        self.actors: dict[str, HumanoidAgent] = {}
        self.bodies: dict[str, ActorBody] = {}
        for spec, ss in zip(story.actors, seeds):
            h = actor_humanoid(spec)
            a = HumanoidAgent(spec.name, h, spec.position, spec.heading,
                                np.random.Generator(np.random.PCG64(ss)), spec.eyelids,
                                spec.blink_rate, spec.params)
            self.actors[spec.name] = a
            # the actor's silhouette model for the shots framing it, built with the
            # engine (loading), not by the first tick's launches: the museum's world
            # phase (where the launches are timed) went 0.029 -> 0.016 ms a tick
            # (`tools/bench/phase_cpu.py museum`, min of 3 alternated, load 1.4)
            anthropometry(h)
            if bodies:
                shirt = spec.params.get("shirt") if isinstance(spec.params.get("shirt"),
                                                               list) else SHIRT
                self.bodies[spec.name] = ActorBody(self.world, spec.name, h, a.ground,
                                                   tuple(shirt) + (1.0,) * (4 - len(shirt)),
                                                   look=spec.look.as_dict())
        self.world.actors = self.actors
        self.bridge = Bridge(self.world, self.cameras, self.actors)
        # the characters' perception (thesis ch 6): eye renders whether or not the film
        # is rendered (director/perception/eyes.py)
        self.perception = Perception(self.world, self.actors, self.dt,
                                     lambda n, a: self.bridge.pending.append((n, a)),
                                     live=event_source is not None)
        self.bridge.perception = self.perception
        if self.perception.visions:
            # the eye renderer of the story's attentive actors is made with the world
            # (loading pyrender is loading, not simulating: ~1 s of CPU)
            self.perception._setup_render()
        self.bridge.live_camera = lambda: self.live  # light_target lights for it
        self.editor = Editor(self.bridge, self.cameras, self.actors)
        # is a machine still running (not stopped, not finished)? (the coverage's master)
        self.bridge.machine_alive = lambda name: any(
            i.name == name and not i.stopped and not i.finished for i in self.rt.instances)
        # shot-quality perception of every camera, every tick (director/shot_quality.py)
        self.quality = ShotQuality(self.world, self.cameras, self.actors, self.bridge,
                                   lambda e, a, at: self.rt.post(e, a, at=at))
        # story parameters (declared in the story, set by `--param`): checked here
        try:
            self.params = resolve(specs(story), dict(params or {}))
        except ParamError as exc:
            raise EngineError(str(exc)) from None
        try:
            ink = story_dialogue(story, self.params)
        except ValueError as exc:  # InkError
            raise EngineError(str(exc)) from None
        self.scenario = ScenarioPrims(self.world, self.bridge, self.actors, ink,
                                      folder=story.folder, given=dict(params or {}))
        files: list[Path | str] = sorted({b.file for b in story.behaviours})
        # the default coverage (no dead air): launched last at t = 0, lowest priority
        self.coverage = bool(story.film.coverage) and bool(story.cameras) and any(
            r.name == "viewpoint" for r in story.resources)
        if self.coverage:

            lib = str(LIBRARY_DIR / "coverage.hpts")
            if lib not in files:
                files.append(lib)
        if story.storyboard:  # the storyboard mode: @behaviours/storyboard.hpts plays it

            lib = str(LIBRARY_DIR / "storyboard.hpts")
            if lib not in files:
                files.append(lib)
        try:
            self.program = compile_files(files, primitives=set(self.bridge.primitives))
        except CompileError as exc:
            raise EngineError(str(exc)) from None
        self.listeners: list[Callable[[dict], None]] = [self._on_record]
        self.rt = Runtime(self.program, self.bridge, self.dt, seed=story.seed,
                          listeners=[self._dispatch])
        for e in story.timeline:
            if e.event is not None:
                self.rt.post(e.event, list(e.args.values()), at=e.at)
        self.user_events: list[tuple[float, str]] = []
        for t, name in sorted(user_events, key=lambda x: x[0]):
            self.rt.post(str(name), [], at=float(t))
            self.user_events.append((float(t), str(name)))
        self.event_source = event_source
        self.launches = sorted(story.behaviours, key=lambda b: b.start)
        self.actor_params = {a.name: dict(a.params) for a in story.actors}
        self._check_launches()
        self.agent_of: dict[str, str] = {}
        self.behaviour_of: dict[str, str] = {}  # top-level instance -> behaviour
        self.live: str | None = None
        self._cut_at: float | None = None  # time of the last cut (None: no frame yet)
        self._last_holder: str | None = None  # the last `viewpoint` holder's name
        film = story.film
        self.min_shot = float(film.min_shot)
        self.max_shot = float(film.max_shot)
        self._max_told: float | None = None  # the cut whose max_shot event was posted
        self._max_due: float | None = None  # when the director covers an unanswered one
        self.coverage_cuts: list[tuple[float, str, str]] = []  # (t, from, to)
        #: (time, camera, reason) of every cut the editing rules refused or delayed
        self.refusals: list[tuple[float, str, str]] = []
        self.interrupt_cuts = bool(film.interrupt_cuts)
        #: film.end_on: the time the run ends (set when the behaviours emit the event)
        self.end_on, self.end_hold = film.end_on, float(film.end_hold)
        self.end_at: float | None = None
        self._capsules: list = [None]  # this tick's actor capsules (CameraAgent.capsules)
        for c in self.cameras.values():
            c.accel, c.angular_accel = float(film.accel), float(film.angular_accel)
            c.clearance = float(film.clearance)
            c.capsules = self._capsules
        for cs in story.cameras:  # a camera's own bounds (cameras[].accel, angular_accel)
            if cs.name in self.cameras:
                self.cameras[cs.name].own_bounds(cs)
        for r in story.resources:
            if r.name == "viewpoint" and r.initial in self.cameras:
                self.live = r.initial
        if self.live is None and self.cameras:
            self.live = next(iter(self.cameras))
        self.tick = 0
        self._pose_srcs: tuple | None = None  # (sizes, names, things) of the recorded poses
        self._chan_keys: tuple | None = None  # (names key, actors, signal names): _record
        self._tick_names: tuple | None = None  # PackedTick.names, the same while unchanged
        self._res_items: list | None = None  # the resources' holders last recorded
        self._res_names: dict[str, str | None] = {}  # ... by name (_record)
        self._events_now: list[Any] = []  # the events of this tick (clean()ed dicts)
        self._events_path: Path | None = None  # the run folder's events.json, while running
        # the perception worker started with the world (above): ready before the first
        # tick (its renderer was built while the rest of the engine was)
        self.perception.wait_ready()

    def _write_events(self) -> None:
        """(Re)write ``events.json`` atomically with the user events so far: written at
        the start of a run and as each typed event arrives, so a killed run keeps them."""
        if self._events_path is None:
            return

        text = json.dumps([{"t": t, "event": n} for t, n in self.user_events], indent=1)
        # whole or not at all; on a full disk the .partial goes and the error names the path
        write_atomic(self._events_path, lambda f: f.write((text + "\n").encode("utf-8")),
                     sync=False)

    # -- trace -------------------------------------------------------------------
    def _dispatch(self, rec: dict) -> None:
        for f in self.listeners:
            f(rec)

    def _on_record(self, rec: dict) -> None:
        if "event" in rec:
            self._events_now.append(clean({"name": rec["event"], "args": rec["args"]}))

    # -- helpers ------------------------------------------------------------------
    def _launch_args(self, b) -> dict:
        """The arguments behaviour ``b`` is launched with: its ``args``, its agent as the
        machine's first parameter, and its actor's ``params`` filling the machine's
        parameters of the same name that ``args`` do not give."""
        args = dict(b.args)
        params = [p.name for p in self.program.machines[b.machine].params]
        if b.agent is not None and params and params[0] not in args:
            args[params[0]] = b.agent
        for k, v in self.actor_params.get(b.agent, {}).items():
            if k in params and k not in args:
                args[k] = v
        for k, v in self.params.items():  # story parameters, by name
            if k in params and k not in args:
                args[k] = v
        return args

    def _check_launches(self) -> None:
        """Every behaviour gets every parameter without a default -- checked before the run
        folder is touched, so a mistake never costs the previous run."""
        for b in self.launches:
            args = self._launch_args(b)
            missing = [p.name for p in self.program.machines[b.machine].params
                       if p.default is None and p.name not in args]
            if missing:
                raise EngineError(f"{self.story.file}:{b.line}: behaviour '{b.name}': machine "
                                  f"{b.machine} needs {', '.join(missing)} (give it in args)")

    def _launch_due(self, t: float) -> None:
        if self.coverage and self.tick == 0:
            self._launch_coverage = True
        while self.launches and self.launches[0].start <= t + 1e-9:
            b = self.launches.pop(0)
            args = self._launch_args(b)
            try:
                # priority None (not given in the story): the machine's own priority
                h = self.rt.launch(b.machine, args, priority=b.priority,
                                   resources=self.bindings(b.agent))
            except HptsRuntimeError as exc:
                raise EngineError(f"{self.story.file}:{b.line}: behaviour '{b.name}': "
                                  f"{exc}") from None
            self.behaviour_of[h.name] = b.name  # recorded: the story's name of it
            if b.agent is not None:
                self.agent_of[h.name] = b.agent
        if self.tick == 0 and self.story.storyboard:
            board = [Record({"at": e.at, "camera": e.camera, "subject": e.subject,
                             "other": e.other or "", "size": e.size, "angle": e.angle,
                             "side": e.side, "transition": e.transition,
                             "duration": e.duration}) for e in self.story.storyboard]
            h = self.rt.launch("Storyboard", {"board": board}, priority=None, resources={})
            self.behaviour_of[h.name] = "storyboard"
        if getattr(self, "_launch_coverage", False):
            self._launch_coverage = False
            h = self.rt.launch("DirectorCoverage", {}, priority=None, resources={})
            self.behaviour_of[h.name] = "coverage"

    def bindings(self, agent: str | None) -> dict[str, str]:
        """The hpts resource bindings of a machine driving ``agent``: every per-actor
        (per-camera) resource of the story, e.g. ``vision``, is that agent's own,
        ``AGENT.vision`` (:meth:`Story.resource_names`).  So a behaviour written with
        ``uses vision`` competes with the other behaviours of its actor, never with
        another actor's; the machines it starts inherit the bindings.  Shared
        resources (``viewpoint``) are not bound."""
        kind = ("actor" if agent in self.actors else "camera" if agent in self.cameras
                else None)
        return {r.name: f"{agent}.{r.name}" for r in self.story.resources
                if kind is not None and r.per == kind}

    def _live_camera(self) -> str | None:
        t = self.tick * self.dt
        # the shot reaches film.max_shot: say so once, two ticks ahead -- the event is
        # delivered next tick, a behaviour answering it cuts then, and when none does
        # the director covers on the tick the shot is max_shot long
        if (self._cut_at is not None
                and t - self._cut_at >= self.max_shot - 2.0 * self.dt - 1e-9
                and self._max_told != self._cut_at):
            self._max_told = self._cut_at
            self.rt.post("max_shot", [self.live or ""], at=t + self.dt)
            self._max_due = self._cut_at + self.max_shot
        holder = self.rt.holders.get("viewpoint")
        # with film.interrupt_cuts, a new holder of `viewpoint` (the scheduler preempted
        # the last one: the phone rings) cuts at once; else min_shot holds for every cut
        force = (self.interrupt_cuts and holder is not None
                 and getattr(holder, "name", None) != self._last_holder)
        self._last_holder = getattr(holder, "name", None)
        if holder is not None:
            inst = holder
            while inst is not None:
                n = inst.name
                cam = (self.bridge.shown.get(n) or self.bridge.drives.get(n)
                       or (self.agent_of.get(n) if self.agent_of.get(n) in self.cameras
                           else None))
                if cam is not None:
                    self._cut(cam, force=force)
                    break
                inst = inst.parent
        if self._max_due is not None and t >= self._max_due - 1e-9:
            self._max_due = None
            if self._cut_at == self._max_told:  # nobody answered max_shot: cover it
                self._coverage_cut(t)
        return self.live

    def _coverage_cut(self, t: float) -> None:
        """The live shot passed ``film.max_shot`` and no behaviour cut on the
        ``max_shot`` event: the director cuts to coverage -- another camera showing the
        shot's subject (or the story's first actors), as it stands or, when no running
        behaviour owns its task, given a sized shot of it (a ``full`` shot of an actor,
        a ``full`` two-shot of two, placed before its first frame; an object: a
        look-at from where the camera stands) -- among those that show at least
        shot_quality.GOOD_VISIBLE of the subject's points, first the ones whose subject
        is not a far tiny figure (on-screen height at least :data:`COVER_MIN_SIZE` of the
        frame: a free camera's sized shot always is), then the most visible -- if the
        editing rules allow the cut (line of action, 30 deg).  The viewpoint's holder takes its
        camera back once the coverage shot is ``film.min_shot`` long, so no shot is
        longer than ``max_shot`` while some camera can cover it.  Recorded in
        :attr:`coverage_cuts`."""
        old = self.live
        if old is None or old not in self.cameras:
            return
        q = self.quality
        names = q.subjects(old) or sorted(self.actors)[:2]
        if not names:
            return
        q.refresh()
        alive = self.bridge.machine_alive
        target = np.mean([self.actors[n].head() if n in self.actors
                          else self.world.objects[n].aabb().center for n in names], axis=0)
        # (visibility, big enough, camera, the pose to cut to or None: as it stands)
        options: list[tuple[float, bool, str, np.ndarray | None]] = []
        acts = [n for n in names if n in self.actors][:2]
        for name, ag in self.cameras.items():
            if name == old:
                continue
            owner = next((m for h, _s, _p, _a, m in self.bridge.tasks if h is ag.handle),
                         None)
            busy = ag.handle is not None and ag.handle.status in (RUNNING, "done") and (
                owner is None or alive(owner))
            if busy:  # on a behaviour's task: as it stands
                vis, size = (float(x) for x in q.measure(name, names)[:2])
                options.append((vis, size >= COVER_MIN_SIZE, name, None))
            else:  # free: a sized shot of the actors (or a look-at of an object)
                pose, ok = look_at_pose(ag.camera.pose[:3, 3].copy(), target,
                                        previous_right=ag.camera.pose[:3, 0])
                if ok:
                    options.append((float(q.measure(name, names, pose=pose)[0]), True,
                                    name, pose))
        for vis, _fits, name, pose in sorted(options, key=lambda o: (not o[1], -o[0])):
            if vis < GOOD_VISIBLE:
                continue
            ag = self.cameras[name]
            if pose is not None and acts:  # a sized shot, placed before the cut

                def live(n: str = name) -> bool:
                    return self.live == n

                if len(acts) == 2:
                    lo, hi = sorted(acts)
                    task = TwoShot(self.actors[lo], self.actors[hi], "full", side=-1.0,
                                   live=live)
                    self.bridge.camera_task(_Ctx(t, "director"), "two_shot", ag, task,
                                            args=(lo, hi, "full"))
                else:
                    self.bridge.camera_task(_Ctx(t, "director"), "shot", ag,
                                            ShotTask(self.actors[acts[0]], "full",
                                                     live=live),
                                            args=(acts[0], "full", "eye"))
            elif pose is not None:  # an object: turned to it, placed before the cut
                eye = pose[:3, 3].copy()
                self.bridge.camera_task(_Ctx(t, "director"), "look_at", ag,
                                        Placement(lambda _t, e=eye: e,
                                                  lambda _t, p=target: p),
                                        args=(names[0],))
                ag.camera.pose = pose
            before = self.live
            self._cut(name)
            if self.live != before:
                self.coverage_cuts.append((t, old, name))
                return

    def _cut(self, cam: str, force: bool = False) -> None:
        """Make ``cam`` live -- unless the current shot is younger than the story's
        ``film.min_shot``: then the cut waits until it is that long (the editing
        hysteresis of issue 8; the first frame is not a cut).  ``force`` (a new
        `viewpoint` holder, or ``cut_to(cam, true)``) cuts at once.  A pending
        ``blend_to`` of ``cam`` (:mod:`director.shots.blend`) makes the switch an
        animated transition from the live camera."""
        if cam == self.live:
            self.bridge.transitions.pop(cam, None)
            return
        t = self.tick * self.dt
        req = self.bridge.transitions.get(cam)
        forced = isinstance(req, Cut)
        early = self._cut_at is not None and t - self._cut_at < self.min_shot - 1e-9
        if not (force or forced) and early:
            return
        old = self.live
        if not (force or forced) and self.tick > 0:
            verdict, why = self.editor.judge(old, cam, t)
            if verdict in ("wait", "refuse"):
                if not self.refusals or self.refusals[-1][1:] != (cam, why):
                    self.refusals.append((t, cam, why))
                    if verdict == "refuse":  # the behaviours may adapt (a neutral shot)
                        self.rt.post("cut_refused", [cam, why], at=t + self.dt)
                return
            if verdict == "blend" and not isinstance(req, Blend):

                req = Blend(cam, JUMP_BLEND_S)
                self.bridge.transitions[cam] = req
                self.bridge.handle(_Ctx(t, "director"), "blend_to", self.cameras[cam], req,
                                   args=(cam, JUMP_BLEND_S, "30 deg rule"))
        self.live = cam
        self._cut_at = t
        self.bridge.transitions.pop(cam, None)
        if forced and isinstance(req, Cut):  # (req is the Cut that forced it)
            req.start(t, early)
        elif isinstance(req, Blend):
            if old in self.cameras and self.tick > 0:
                self.cameras[cam].start_blend(req, self.cameras[old], t)
            else:  # nothing to blend from: a cut
                req.start(old or cam, t, 0.0, 0.0)
                req.finish()

    def machines(self) -> dict[str, str]:
        out = {}
        for inst in self.rt.instances:
            if inst.stopped:
                continue
            top = inst.top
            # one active region (the commonest): its state, what "/".join of the
            # configuration (MachineHandle.configuration) gives
            name = top.state.name if top is not None and not top.subs else None
            if type(name) is str:
                out[inst.name] = name
                continue
            cfg = inst.handle.configuration()
            if len(cfg) == 1 and type(v := next(iter(cfg.values()))) is str:
                out[inst.name] = v  # "/".join of one name is the name
            else:
                out[inst.name] = "/".join([cfg[k] for k in sorted(cfg)])
        return out

    def snapshot(self, k: int, t: float) -> Tick:
        """The state at tick ``k`` (time ``t``) as recorded: the live camera first (a
        blend starting now sets the frame's pose), then the shot-quality step
        (:meth:`ShotQuality.step`), then :meth:`_record`.  (:meth:`step` does the same
        three, timing the shot quality as its own phase.)"""
        live = self._live_camera()
        return self._record(k, t, live, self.quality.step(t, self.dt))

    def _record(self, k: int, t: float, live: str | None, quality: dict) -> Tick:
        """The tick's :class:`Tick`: ``live`` camera, ``quality`` signals (by camera).
        Its poses are the rows of one array and its joints, eyelids and signals slices
        of one vector (:attr:`Tick.packed`: the writer copies each at once), their
        dicts made when read (:class:`~director.recording.PackedTick`)."""
        w = self.world
        srcs = self._pose_srcs
        if srcs is None or srcs[0] != (len(w.cameras), len(w.objects), len(w.lights)):
            # the things with a recorded pose (objects are only ever added to a world)
            things = (list(w.cameras.items())
                      + [(n, o) for n, o in w.objects.items() if o.kind != "actor"]
                      + list(w.lights.items()))
            self._pose_srcs = srcs = ((len(w.cameras), len(w.objects), len(w.lights)),
                                      [n for n, _ in things], [o for _, o in things])
        block = np.empty((len(srcs[2]), 4, 4))
        try:  # every pose a 4x4 array: copied side by side at once
            np.concatenate([o.pose for o in srcs[2]], out=block.reshape(-1, 4))
        except ValueError:
            for j, o in enumerate(srcs[2]):
                block[j] = o.pose
        actors, cameras = self.actors, self.cameras
        # the channels' names, in the writer's order (joints, eyelids, signals), made
        # again only when the actors, cameras or quality signals change
        names_key = (tuple(actors), tuple(cameras), tuple(quality))
        keys = self._chan_keys
        if keys is None or keys[0] != names_key:
            sig = [f"{c}.{s}" for c in cameras for s in ("twist", "error")]
            sig += list(quality)
            sig += [f"{a}.{s}" for a in actors for s in ("gaze_error", "speed", "eye_fine")]
            self._chan_keys = keys = (names_key, tuple(actors) * 2 + tuple(sig))
        # the channels' values in that order
        xs: list = [a.q for a in actors.values()]
        xs += [a.lids() for a in actors.values()]
        for c in cameras.values():
            rep = c.task.report if c.task is not None else None
            xs.append(c.twist)
            xs.append(rep.error if rep else 0.0)
        xs += quality.values()
        for a in actors.values():
            xs.append(a.gaze_report.error)
            xs.append(a.speed)
            # the eye angles at sub-steps of the last tick while a saccade flew (flag
            # first, then yaw, pitch pairs; director.humanoid_agent.HumanoidAgent.eye_fine)
            xs.append(a.eye_fine)
        # side by side in one vector (Python floats: float64 to float64 is exact, and
        # np.array converts any other number as the copy into a float64 slice did)
        flat: list = []
        sizes_l: list = []
        vector = True
        for x in xs:
            tx = type(x)
            if tx is np.ndarray:
                if x.ndim != 1:
                    vector = False
                    break
                flat += x.tolist()
                sizes_l.append(x.shape[0])
            elif tx is tuple:  # floats (the shot quality's: ShotQuality.measure)
                flat += x
                sizes_l.append(len(x))
            else:
                flat.append(x)
                sizes_l.append(1)
        values = np.array(flat, dtype=np.float64) if vector else None
        na = len(actors)
        chan_names = keys[1]
        tasks = self.bridge.task_table()
        # the resources' holders by name, made again when a holder changes (an instance's
        # name is set when it is made; instances compare by identity): the same dict
        # while unchanged, as the task records, so not to be changed by its readers
        items = list(self.rt.holders.items())
        if items != self._res_items:
            self._res_items = items
            self._res_names = {r: (h.name if h else None) for r, h in sorted(items)}
        meta: dict[str, Any] = {"live_camera": live, "machines": self.machines(),
                "resources": self._res_names,
                "tasks": tasks, "events": list(self._events_now),
                "behaviours": dict(self.behaviour_of)}
        if values is not None and values.shape == (len(flat),):
            # the usual tick: the dicts of poses and channels made only if read
            # (PackedTick; the writer copies the two blocks)
            packed: tuple = (block, values, tuple(sizes_l))
            if self.bridge.task_pack is not None:
                packed += self.bridge.task_pack  # the task table as the writer stores it
            names = self._tick_names
            if names is None or names[0] is not srcs[1] or names[1] is not chan_names:
                names = self._tick_names = (srcs[1], chan_names, na)
            return PackedTick.of_blocks(k, t, names, packed, **meta)
        # each channel as it is
        vals = [np.array(x, dtype=np.float64) if type(x) in (np.ndarray, tuple)
                else np.array([x]) for x in xs]
        return Tick(tick=k, time=t, poses=dict(zip(srcs[1], block)),
                    joints=dict(zip(chan_names[:na], vals[:na])),
                    eyelids=dict(zip(chan_names[na:2 * na], vals[na:2 * na])),
                    signals=dict(zip(chan_names[2 * na:], vals[2 * na:])), **meta)

    # -- the loop -------------------------------------------------------------------
    def step(self) -> Tick:
        """One tick (module docstring); returns what was recorded for it."""
        k = self.tick
        t = k * self.dt
        ph = self.phases
        clock = self.phase_clock
        t0 = clock() if ph is not None else 0.0
        self.world.set_time(t)
        self._launch_due(t)
        if self.event_source is not None:
            typed = self.event_source()
            for name in typed:
                self.rt.post(name, [], at=t)
                self.user_events.append((t, name))
            if typed:
                self._write_events()
        self._events_now = []
        if ph is not None:
            t1 = clock()
            ph["world"] += t1 - t0
            t0 = t1
        try:
            self.rt.step()
        except HptsRuntimeError as exc:
            raise EngineError(f"at t={t:.2f} s: {exc}") from None
        if ph is not None:
            t1 = clock()
            ph["hpts"] += t1 - t0
            t0 = t1
        if self.end_on is not None and self.end_at is None and any(
                e["name"] == self.end_on for e in self._events_now):
            self.end_at = t + self.end_hold
        live = self._live_camera()  # first: a blend starting now sets the frame's pose
        if ph is not None:
            t1 = clock()
            ph["recording"] += t1 - t0
            t0 = t1
        quality = self.quality.step(t, self.dt)
        if ph is not None:
            t1 = clock()
            ph["quality"] += t1 - t0
            t0 = t1
        rec = self._record(k, t, live, quality)
        if ph is not None:
            t1 = clock()
            ph["recording"] += t1 - t0
            t0 = t1
        if self._cut_at is None:
            self._cut_at = t  # the film's first frame starts the first shot
        for name, c in self.cameras.items():
            c.live = name == rec.live_camera
        self._capsules[0] = None  # the actors are where this tick's snapshot saw them
        for c in self.cameras.values():
            c.step(t, self.dt)
        if ph is not None:
            t1 = clock()
            ph["cameras"] += t1 - t0
            t0 = t1
        for a in self.actors.values():
            a.step(t, self.dt)
        self.scenario.step(t, self.dt)
        if ph is not None:
            t1 = clock()
            ph["actors"] += t1 - t0
            t0 = t1
        self.bridge.sync()
        if ph is not None:
            t1 = clock()
            ph["bridge"] += t1 - t0
            t0 = t1
        self.world.set_time(t + self.dt)
        self.bridge.check_zones()
        if ph is not None:
            t1 = clock()
            ph["world"] += t1 - t0
            t0 = t1
        self.perception.step(k, t)
        if ph is not None:
            ph["perception"] += clock() - t0
        self.tick = k + 1
        return rec

    def run(self, folder: str | Path | None = None, progress: bool = False,
            pace: Callable[[float], None] | None = None) -> RunResult:
        """Play the whole story; with ``folder``, write the run folder."""
        writer = trace = None
        if folder is not None:
            folder = Path(folder)
            prepare_run_folder(folder)
            meta = {"story": str(self.story.file), "title": self.story.title,
                    "seed": self.story.seed, "duration": self.duration,
                    "cameras": list(self.world.cameras), "actors": list(self.actors),
                    "fps": self.story.render.fps, "params": dict(self.params),
                    "size": [self.story.render.width, self.story.render.height]}
            writer = RecordingWriter(folder / "recording", self.dt, meta)
            trace = TraceWriter(folder / "trace.jsonl")
            self.listeners.append(trace)
            (folder / "story.yaml").write_text(self.story.source, encoding="utf-8")
            (folder / "params.json").write_text(json.dumps(self.params, indent=1) + "\n",
                                                encoding="utf-8")
            self._events_path = folder / "events.json"
            self._write_events()
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=self.n_ticks, desc="simulate", unit="tick", leave=False)
        t0 = time.perf_counter()
        finished = False
        try:
            for _ in range(self.n_ticks):
                rec = self.step()
                if writer is not None:
                    chunks = writer.chunks
                    if self.phases is not None:
                        tw = self.phase_clock()
                        writer.append(rec)
                        self.phases["recording"] += self.phase_clock() - tw
                    else:
                        writer.append(rec)
                    if writer.chunks != chunks:  # a chunk is written: the trace too
                        trace.flush()
                if bar is not None:
                    bar.update(1)
                if pace is not None:
                    pace(rec.time + self.dt)
                if self.end_at is not None and rec.time + self.dt > self.end_at - 1e-9:
                    break  # film.end_on: the story is over
            finished = True
        finally:
            if bar is not None:
                bar.close()
            if writer is not None:
                # a run stopped by an error or ^C keeps what it recorded, unmarked
                # as complete (no footer): readable up to its last tick
                writer.close() if finished else writer.flush()
            if trace is not None:
                trace.close()
            self.perception.close()
            if folder is not None:
                self._write_events()
                self.perception.write(folder)
            self._events_path = None
        return RunResult(folder, self.tick, self.tick * self.dt, time.perf_counter() - t0)


def prepare_run_folder(folder: Path) -> None:
    """Make ``folder`` ready for a run: a previous run's products (recording, trace,
    story copy, events, film) are replaced; anything else there is left alone."""
    folder.mkdir(parents=True, exist_ok=True)
    rec = folder / "recording"
    if rec.exists():
        if not (rec / "header.json").exists() and any(rec.iterdir()):
            raise EngineError(f"{rec} exists and is not a recording: not overwriting it")
        shutil.rmtree(rec)
    for name in ("trace.jsonl", "story.yaml", "events.json", "film.mp4", "params.json",
                 "film.srt", "film.partial.mp4", "events.json.partial", "director-error.log"):
        p = folder / name
        if p.is_file():
            p.unlink()


def read_user_events(path: str | Path, declared=None) -> list[tuple[float, str]]:
    """The user events of a run (``events.json``: ``[{"t": 3.2, "event": "x"}, ...]``),
    every edge checked by :func:`director.events_file.read_events` (regular file, size,
    nesting, names, times; with ``declared``, the story's interactive events only)."""
    try:
        return read_events(path, declared)
    except EventsFileError as exc:
        raise EngineError(str(exc)) from None


def run_story(story: Story, folder: str | Path | None = None, **kw) -> RunResult:
    return Engine(story, **{k: v for k, v in kw.items() if k != "progress"}).run(
        folder, progress=kw.get("progress", False))


__all__ = ["Engine", "EngineError", "EngineWorld", "ActorBody", "RunResult", "Recording",
           "run_story", "read_user_events", "prepare_run_folder"]


class _Ctx:
    """The call context of a task the director itself starts (a 30-degree-rule blend)."""

    def __init__(self, time: float, machine: str) -> None:
        self.time, self.machine = time, machine
