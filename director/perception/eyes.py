"""What the characters see: eye renders, saliency maps, fixations, ``seen`` events, visual memory.

Thesis §6.3 (THESIS.md §2.3).  Perception is part of the simulation (``director run
--no-render`` skips the film only): every **attentive** actor (one whose story
``params`` ask for it -- ``attentive: true`` or any perception key below -- or one a
behaviour called ``saliency_map`` for) gets its eye view rendered at its own rate:

* **the eye view**: 128×128, ≈ 120° field of view (actor key ``fov``), colour + depth
  + item buffer, from the ``eyes`` frame (:meth:`HumanoidAgent.eyes_pose`), the
  actor's own body, eyeballs and lids hidden for that render, the other actors'
  bodies posed as they are now;
* **the rate**: ``eye_rate`` Hz (default 5; 5--10 is human-like, a capture every
  ``round(1 / (rate dt))`` ticks, staggered between actors by ``DELAY_TICKS + 1``
  ticks, so that one worker finishes a map before the next one is due);
* **asynchronous** (thesis §6.3.2: the 2003 map took ≈ 1 s and ran in a parallel
  process): the simulation thread describes the view (the poses of the objects in
  it, the inhibition zones and memory discs: a few kB), a worker process forked with
  the world (:func:`_saliency_pool`: on the second core, while the simulation goes
  on) renders it and computes the saliency map and its fixations, through one pipe
  and a shared-memory block (:class:`_ProcessWorker`: no thread of the simulation's
  process pickles or waits for it); the eye pose and the object poses at
  capture are stored with the capture and each fixation is re-registered when the
  result arrives (a point on an object follows that object's motion since the
  capture).  A result is consumed :data:`DELAY_TICKS` ticks after its capture: a
  non-live run waits for it then (deterministic: same seed, same recording); a
  ``--live`` run never waits (a late result is used at the first tick it is ready;
  a capture due while the worker is :data:`SLOTS` maps behind is skipped);
* **fixations** (:func:`director.perception.saliency.find_fixations`), with inhibition
  of return across maps (:class:`~director.perception.saliency.InhibitionOfReturn`,
  world zones) and **visual memory** (:class:`VisualMemory`): a remembered static
  object is suppressed in the next maps until its memory decays
  (``confidence_in_memory`` sets the decay time);
* **``seen`` events**: when an attentive actor's gaze task converges, one ray cast
  along its optical axis names the gazed object; the behaviours receive
  ``seen(actor, object, tags)`` and the object enters the actor's visual memory.

Actor keys (story ``actors[].params``; checked by :mod:`director.perception.keys`):
``fov`` (deg), ``eye_rate`` (Hz), ``depth_weight`` [0, 1], ``centre_sigma`` (deg),
``distractibility``, ``anticipation``, ``self_confidence``, ``confidence_in_memory``
(all in [0, 1]), ``interest`` (a tag the actor is drawn to: its objects weigh
double in the map).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import sys
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from director.perception import saliency as S
from director.world import Box, Camera, SceneObject, Sphere
from servo.scene import segments_miss_boxes
from servo.se3 import inv, transform_points

if TYPE_CHECKING:
    from director.render import Renderer

SIZE = 128
#: ticks between a capture and the use of its map (2 ticks = 80 ms at 25 Hz: a
#: human's latency from image to saccade is ≈ 150--250 ms, so this is never the
#: bottleneck of believability)
DELAY_TICKS = 2
#: a fixation of an object the actor looked at less than this long ago is a refixation
REFIX_WINDOW_S = 10.0
PERCEPTION_KEYS = ("attentive", "fov", "eye_rate", "depth_weight", "centre_sigma",
                   "distractibility", "anticipation", "self_confidence",
                   "confidence_in_memory", "interest")


def memory_decay_s(confidence_in_memory: float) -> float:
    """Time constant (s) of the visual memory: 1 s for no confidence in one's memory,
    up to 31 s for full confidence (a remembered static object is not looked at again
    while its remembered confidence exceeds 1/2, i.e. for ≈ 0.7 τ)."""
    return 1.0 + 30.0 * float(confidence_in_memory)


def _masks(msg: dict) -> tuple[np.ndarray, np.ndarray]:
    """The two multiplicative maps of a capture, from its message (:meth:`Perception.
    _capture`): the inhibition of return (the zones of earlier maps, as ``(point,
    level)`` at capture, :meth:`~director.perception.saliency.InhibitionOfReturn.factor`)
    and the memory and interest weights (``(direction, cos radius, factor)``: angular
    discs around the objects)."""
    pose = msg["pose"]
    rays_w = S.pixel_rays(SIZE, msg["fov"]) @ pose[:3, :3].T
    inhibit = S.inhibition_factor(rays_w, pose[:3, 3], msg["zones"], msg["ior_cos"])
    weight = np.ones((SIZE, SIZE))
    for u, cos_r, conf in msg["discs"]:
        weight[rays_w @ u >= cos_r] *= conf
    return inhibit, weight


def _saliency_job(state: dict, msg: dict, rgb, depth):
    """The asynchronous part of a capture (run by the perception worker): the map of
    the eye view (``rgb``, ``depth``), the motion channel from the actor's previous
    view (kept in ``state``, the worker's own), times the memory and interest weights,
    and its fixations.  Returns (the map's peak, the fixations, the weighted
    full-resolution map, the depth buffer, the map at 32x32 as 0..255 for
    ``perception.jsonl``)."""
    params, actor = msg["params"], msg["actor"]
    prev = state.get(actor)
    res = S.saliency(rgb, depth, params, prev_intensity=prev, prev_homography=msg["H"])
    state[actor] = res.intensity
    inhibit, weight = _masks(msg)
    full = res.full * weight
    fix = S.find_fixations(full, params, depth, None, eye_pose=msg["pose"], inhibit=inhibit)
    small = S._to_level(full.astype(np.float32), 0, 2)  # the log's 32x32 map, 0..255
    small = np.clip(small / max(float(small.max()), 1e-9) * 255, 0, 255).astype(np.uint8)
    return res.peak, fix, full, depth, small


#: the worker process's own state: the world as it was at the fork (kept up to date by
#: the captures' messages), its eye renderer (:func:`_eye_job`), each actor's previous
#: eye image (the motion channel)
_WORKER: dict = {}


def _init_worker(world) -> None:
    """In the forked worker: the engine's world, inherited with the fork (not copied
    through a pipe)."""
    _WORKER.clear()
    _WORKER["world"] = world
    _WORKER["prev"] = {}


def _worker_renderer():
    r = _WORKER.get("renderer")
    if r is None:
        from director.render import Renderer  # render-only: pyrender, on the first eye view

        r = _WORKER["renderer"] = Renderer(_WORKER["world"], SIZE, SIZE)
    return r


def _warm(views=()) -> int:
    """The worker process's first job, while the engine is still being built: its
    renderer (pyrender, its GL context), the actors' first eye views (``views``:
    messages as :func:`_eye_job`'s; every object they show uploaded, the shaders
    compiled) and two maps of each (scipy's FFT and resampling imported, the filter
    banks built) -- ≈ 0.5 s of CPU that would otherwise stall the simulation at its
    first maps.  The actors' previous images are then forgotten (the first map of a
    run has no motion channel)."""
    if not views:
        views = [{"actor": "__warm", "params": S.SaliencyParams(), "pose": np.eye(4),
                  "fov": 120.0, "H": None, "discs": [], "zones": [], "ior_cos": 1.0,
                  "view": None}]
    for msg in views:
        for _ in range(2):  # the second with the first as its previous image
            if msg["view"] is None:
                rgb, depth = _worker_renderer().render(
                    Camera("__eyes_warm", msg["pose"], fov=msg["fov"], width=SIZE,
                           height=SIZE), SIZE, SIZE, depth=True)
                _saliency_job(_WORKER["prev"], msg, rgb, depth)
            else:
                _eye_job(msg)
    _WORKER["prev"].clear()
    return os.getpid()


def _eye_job(msg: dict):
    """In the worker process: render the eye view described by ``msg["view"]``
    (:meth:`Perception._remote_view`) on its copy of the world, then
    :func:`_saliency_job`."""
    world = _WORKER["world"]
    view = msg["view"]
    for o in view["new"]:
        world.objects[o.name] = o
    for li in view["new_lights"]:
        world.lights[li.name] = li
    objects = view["objects"]  # the objects drawn in this view; every other one hidden
    for name, o in world.objects.items():
        p = objects.get(name)
        if p is None:
            o.visible = False
        else:
            o.pose, o.visible = p, True
    for name, p in view["lights"].items():
        world.lights[name].pose = p
    cam = Camera("__eyes__", msg["pose"], fov=msg["fov"], width=SIZE, height=SIZE)
    rgb, depth = _worker_renderer().render(cam, SIZE, SIZE, depth=True)
    return _saliency_job(_WORKER["prev"], msg, rgb, depth)


def _gl_in_process() -> bool:
    """Has this process already made a GL context (a film frame, a render in a test)?
    A GL driver's threads and locks do not survive a fork (Mesa's llvmpipe: the child
    hangs in its first context), so the worker is then a thread."""
    return any(m in sys.modules for m in ("pyrender.platforms.egl",
                                          "pyrender.platforms.osmesa", "pyglet.gl"))


#: how long the worker process may take to start (its renderer, a first frame) before
#: it is given up for a thread (s): a hung worker must not hang the run
WORKER_START_TIMEOUT_S = 60.0


def _one_blas_thread() -> None:
    """In the worker process: its BLAS (OpenBLAS, numpy's and scipy's) computes on this
    thread only.  The worker has the second core; a product the BLAS splits over both
    cores (OpenBLAS does for M N K >= 4 x 65536, or a matrix-vector product over the
    16384 rays of an eye view) makes its threads spin on the simulation's core.  The
    libraries' own ``*_set_num_threads`` entry points, found in the loaded libraries
    (Linux's /proc/self/maps); nothing is done where there is none."""
    import ctypes

    try:
        with open("/proc/self/maps", encoding="utf-8") as f:
            libs = {line.split()[-1] for line in f if "blas" in line.lower()}
    except OSError:
        return
    for path in sorted(libs):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "openblas_set_num_threads"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(ctypes.c_int(1))
                break


def _worker_main(conn, world, shm, views=()) -> None:
    """The perception worker process's loop: warm up (:func:`_warm`), then for each
    ``(job id, message)`` received, :func:`_eye_job`; the two 128x128 float32 arrays
    of the result (the map, the depth buffer) are written to the job's slot of the
    shared memory ``shm``, the rest (small: peak, fixations, the 32x32 map) sent back
    as ``(job id, peak, fixations, map32)``; ``None`` ends it."""
    import signal
    import traceback

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the simulation's to handle
    _one_blas_thread()
    _init_worker(world)
    try:
        conn.send(("ready", _warm(views)))
    except Exception as e:  # noqa: BLE001 - told to the engine, which falls back
        conn.send(("failed", repr(e)))
        return
    while True:
        try:
            item = conn.recv()
        except (EOFError, OSError):
            return
        if item is None:
            return
        jid, msg = item
        try:
            peak, fix, full, depth, small = _eye_job(msg)
            slot = _slot(shm, jid)
            slot[0] = full
            slot[1] = depth
            conn.send((jid, peak, fix, small))
        except Exception:  # noqa: BLE001 - raised in the simulation with its traceback
            conn.send((-1 - jid, traceback.format_exc(), None, None))


#: result slots of the worker process's shared memory (job id modulo: a slot is read by
#: the simulation as soon as its result message arrives, and a job is sent only when
#: the one SLOTS before it has arrived)
SLOTS = 16


def _slot(shm, jid: int) -> np.ndarray:
    n = 2 * SIZE * SIZE
    return np.frombuffer(shm, dtype=np.float32, count=n,
                         offset=(jid % SLOTS) * n * 4).reshape(2, SIZE, SIZE)


class _ProcessWorker:
    """The perception worker as a forked process (see :func:`_saliency_pool`): one
    pipe (small messages, pickled by this thread: no executor threads competing with
    the simulation for the interpreter lock), one shared-memory block for the
    results' arrays."""

    def __init__(self, world, views=()):
        import mmap

        self.shm = mmap.mmap(-1, SLOTS * 2 * SIZE * SIZE * 4)  # anonymous, shared by fork
        self.conn, child = mp.Pipe(duplex=True)
        self.proc = mp.get_context("fork").Process(
            target=_worker_main, args=(child, world, self.shm, views), daemon=True,
            name="perception")
        self.proc.start()
        child.close()
        self.next = 0
        self.arrived: dict[int, tuple] = {}
        self.received = 0  # results 0 .. received - 1 have arrived
        self.ready = False  # its start not yet confirmed (wait_ready)
        self.slot_waits = 0  # submits that had to read a result first (maybe waiting)

    def wait_ready(self, timeout: float) -> None:
        if not self.conn.poll(timeout):
            raise TimeoutError(f"the perception worker did not start in {timeout:g} s")
        kind, info = self.conn.recv()
        if kind != "ready":
            raise RuntimeError(f"the perception worker could not render: {info}")
        self.ready = True

    def submit(self, msg: dict) -> int:
        jid = self.next
        while jid - SLOTS >= self.received:
            self.slot_waits += 1
            self._receive()  # its slot is about to be reused: read it first
        self.conn.send((jid, msg))
        self.next += 1
        return jid

    def can_submit(self) -> bool:
        """Can a job be sent without waiting (its slot free, the results that arrived
        read)?"""
        while self.next - SLOTS >= self.received and self.conn.poll():
            self._receive()
        return self.next - SLOTS < self.received

    def _receive(self) -> None:
        """The next result (one worker, jobs in order: job ``self.received``), its
        arrays copied out of their slot."""
        try:
            jid, peak, fix, small = self.conn.recv()
        except (EOFError, OSError) as e:
            raise RuntimeError(f"the perception worker (process {self.proc.pid}) died "
                               f"(exit code {self.proc.exitcode})") from e
        if jid < 0:
            raise RuntimeError(f"the perception worker failed:\n{peak}")
        slot = _slot(self.shm, jid)
        self.arrived[jid] = (peak, fix, slot[0].copy(), slot[1].copy(), small)
        self.received = jid + 1

    def result(self, jid: int, wait: bool):
        """The job's result, waiting for it if ``wait``; None when not ready (no wait)."""
        while jid not in self.arrived:
            if not wait and not self.conn.poll():
                return None
            self._receive()
        return self.arrived.pop(jid)

    def close(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.proc.join(timeout=5.0)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=5.0)
        self.conn.close()

    def kill(self) -> None:
        self.proc.terminate()
        self.proc.join(timeout=5.0)
        self.conn.close()


class _ThreadWorker:
    """The perception worker as a thread (no ``fork`` here, or a GL context already in
    this process): the eye views are rendered by the simulation thread, their maps
    computed by this thread (the same :func:`_saliency_job`)."""

    def __init__(self):
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="saliency")
        self.state: dict = {}
        self.ready = True

    def submit(self, msg: dict, rgb, depth) -> Future:
        return self.pool.submit(_saliency_job, self.state, msg, rgb, depth)

    def can_submit(self) -> bool:
        return True

    def result(self, fut: Future, wait: bool):
        if not wait and not fut.done():
            return None
        return fut.result()

    def close(self) -> None:
        self.pool.shutdown(wait=True)


def _saliency_pool(world, views=()):
    """The perception worker (thesis §6.3.2: the map is computed in a parallel
    process): one **process** forked from the engine (``fork``: the world and the
    modules are inherited, nothing is imported again), which renders the eye views
    and computes their maps on the second core while the simulation runs on the
    first -- a thread would share the interpreter's lock with the simulation, each
    waiting for the other (the map is numpy on small arrays, the render PyOpenGL
    calls: as much Python as C).  It builds its renderer and draws ``views`` (the
    actors' first eye views, :func:`_warm`) while the engine is still being built.
    Returns a :class:`_ProcessWorker`; on a platform without ``fork`` or in a process
    that already rendered, a :class:`_ThreadWorker` (the renders are then the
    simulation thread's).  The results are the same either way (the same
    code, the same inputs)."""
    if "fork" in mp.get_all_start_methods() and not _gl_in_process():
        try:
            return _ProcessWorker(world, views)
        except OSError:  # no processes here: a thread will do
            pass
    return _ThreadWorker()


def _missed_boxes(world, origin: np.ndarray, points: list, beyond: float) -> list[set[str]]:
    """For each segment from ``origin`` to ``beyond`` metres past one of ``points``: the
    visible objects whose ray-cast box (:meth:`World.ray_cast`'s own) it misses -- the
    slab test of :meth:`servo.scene.AABB.ray` on every box and segment at once, with a
    margin of 1e-9 (a box the segment might touch is kept).  An object lies inside its
    box: the ray cast need not try the others (the same hit, fewer tests)."""
    if not points:
        return []
    objs = [o for o in world.objects.values() if o.visible]
    if not objs:
        return [set() for _ in points]
    boxes = [o._boxes()[1] for o in objs]
    miss = segments_miss_boxes(origin, points, np.array([b.lo for b in boxes]),
                               np.array([b.hi for b in boxes]), beyond)  # (m, n)
    return [{o.name for o, m in zip(objs, row) if m} for row in miss]


@dataclass
class Memory:
    name: str
    position: np.ndarray
    time: float
    tags: tuple[str, ...] = ()


class VisualMemory:
    """Remembered objects: name -> (position, time seen, tags); confidence
    exp(-(t - t_seen)/τ).  An object that moved more than ``moved_m`` since it was
    remembered is news (no suppression)."""

    def __init__(self, tau_s: float, moved_m: float = 0.1):
        self.tau = float(tau_s)
        self.moved = float(moved_m)
        self.items: dict[str, Memory] = {}

    def remember(self, name: str, position, t: float, tags=()) -> None:
        self.items[name] = Memory(name, np.asarray(position, dtype=float).copy(), float(t),
                                  tuple(tags))

    def confidence(self, name: str, t: float, position=None) -> float:
        m = self.items.get(name)
        if m is None:
            return 0.0
        if position is not None and np.linalg.norm(np.asarray(position) - m.position) > \
                self.moved:
            return 0.0
        return math.exp(-max(0.0, t - m.time) / self.tau)


@dataclass
class Capture:
    actor: str
    tick: int
    time: float
    eye_pose: np.ndarray
    q: np.ndarray
    object_poses: dict[int, np.ndarray]
    job: object  # the worker's handle of its map (a job id, a future)
    jobs: list = field(default_factory=list)


@dataclass
class Vision:
    """Per-actor perception state."""

    actor: str
    params: S.SaliencyParams
    period: int
    phase: int
    ior: S.InhibitionOfReturn
    memory: VisualMemory | None
    interest: str | None = None
    prev_rot: np.ndarray | None = None
    pending: deque = field(default_factory=deque)
    fixations: list = field(default_factory=list)  # latest: list of dict
    last_map: np.ndarray | None = None
    last_depth: np.ndarray | None = None  # the depth buffer of the latest map's eye view
    waiting: list = field(default_factory=list)  # SaliencyJob handles to fill
    seen_handle: object = None  # the gaze report already named
    # statistics for the gaze report
    n_fixations: int = 0
    n_refixations: int = 0
    n_maps: int = 0  # maps with a fixation
    n_map_refix: int = 0  # ... whose strongest fixation is an object seen < 10 s ago
    fixated: dict = field(default_factory=dict)  # object -> last time fixated


class Perception:
    """The perception of every attentive actor of one engine (see the module
    docstring).  ``post(name, args)`` queues an event for the behaviours."""

    def __init__(self, world, actors: dict, dt: float, post, live: bool = False,
                 memory: bool = True):
        self.world = world
        self.actors = actors
        self.dt = float(dt)
        self.post = post
        self.live = bool(live)
        self.memory_on = bool(memory)
        self.visions: dict[str, Vision] = {}
        self._worker: _ProcessWorker | _ThreadWorker | None = None
        self._renderer: Renderer | None = None  # the eye views' renderer, thread way
        self._closed = False
        self._names: dict[int, str] = {}
        self.captures = 0
        self.skipped = 0  # live captures skipped, the worker too far behind
        self.log: list[dict] = []  # one entry per consumed map (recorded in signals)
        for name, a in actors.items():
            p = a.params
            if any(k in p for k in PERCEPTION_KEYS if k != "attentive") or p.get("attentive"):
                self.enable(name)

    # -- set-up -------------------------------------------------------------------
    def enable(self, actor: str, fov: float | None = None) -> Vision:
        v = self.visions.get(actor)
        if v is not None:
            if fov is not None and abs(fov - v.params.fov_deg) > 1e-9:
                v.params = S.SaliencyParams(**{**v.params.__dict__, "fov_deg": float(fov)})
            return v
        p = self.actors[actor].params
        sp = S.SaliencyParams(
            fov_deg=float(fov if fov is not None else p.get("fov", 120.0)),
            depth_weight=float(p.get("depth_weight", 0.5)),
            centre_sigma_deg=float(p.get("centre_sigma", 40.0)),
            n_fixations=5)
        rate = float(p.get("eye_rate", 5.0))
        period = max(1, int(round(1.0 / (rate * self.dt))))
        cim = float(p.get("confidence_in_memory", 0.5))
        mem = VisualMemory(memory_decay_s(cim)) if self.memory_on else None
        # the actors' captures spaced DELAY_TICKS + 1 ticks apart within the period: the
        # worker has one map done before the next capture's is due
        v = Vision(actor, sp, period, (len(self.visions) * (DELAY_TICKS + 1)) % period,
                   S.InhibitionOfReturn(sp.ior_radius_deg, tau_s=2.0), mem,
                   interest=p.get("interest"))
        self.visions[actor] = v
        return v

    #: the eye views' stand-in of another actor's body (an eye-view level of detail:
    #: 3 draw calls instead of the ~29 of its meshes, which cost ≈ 8 ms of CPU per
    #: 128x128 render here): head, torso, legs; colours of ActorBody's skin / shirt /
    #: trousers; hidden in every other render
    PROXY = (("head", "sphere", 0.11, (0.86, 0.67, 0.55)),
             ("torso", "box", (0.38, 0.24, 0.62), (0.25, 0.35, 0.6)),
             ("legs", "box", (0.3, 0.2, 0.85), (0.2, 0.2, 0.25)))

    def _setup_render(self) -> None:
        if self._worker is not None or self._closed:
            return

        self.proxies: dict[str, list] = {}
        for name in self.actors:
            parts = []
            for part, _kind, size, color in self.PROXY:
                shape = Sphere(size) if isinstance(size, float) else Box(size)
                o = SceneObject(f"{name}/__eyes_{part}", shape, color=color, kind="actor",
                                info={"actor": name, "proxy": True}, visible=False)
                parts.append(self.world.add(o))
            self.proxies[name] = parts

        # the worker first: its process is forked before any GL context exists here
        self._sent = set(self.world.objects) | set(self.world.lights)
        self._worker = _saliency_pool(self.world, self._first_views())
        if isinstance(self._worker, _ThreadWorker):  # the eye views are rendered here
            self._local_renderer()

    def _first_views(self) -> list[dict]:
        """Each attentive actor's eye view as it stands now, as :func:`_eye_job`'s
        messages (the worker's warm-up, :func:`_warm`)."""
        out = []
        for v in self.visions.values():
            pose = self.actors[v.actor].eyes_pose()
            drawn = {n: np.array(p) for n, (p, vis) in self._view(v, pose).items() if vis}
            out.append({"actor": v.actor, "params": v.params, "pose": pose.copy(),
                        "fov": v.params.fov_deg, "H": None, "discs": [], "zones": [],
                        "ior_cos": 1.0, "view": {"objects": drawn, "lights": {},
                                                 "new": [], "new_lights": []}})
        return out

    def _local_renderer(self) -> None:
        from director.render import Renderer  # render-only: pyrender, on the first eye view

        self._renderer = Renderer(self.world, SIZE, SIZE)

    def wait_ready(self) -> None:
        """Wait for the worker process's start (its renderer built, a first frame drawn:
        loading, not simulating).  A worker that cannot render (no GL in a forked
        process here) is replaced by a thread, the eye views then rendered here."""
        w = self._worker
        if not isinstance(w, _ProcessWorker) or w.ready:  # a thread is always ready
            return
        try:
            w.wait_ready(WORKER_START_TIMEOUT_S)
        except Exception:  # noqa: BLE001 - any failure of the worker: the thread way
            w.kill()  # a worker stuck in its start would never exit
            self._worker = _ThreadWorker()
            self._local_renderer()

    def name_of(self, item: int) -> str | None:
        if item == 0:
            return None
        if not self._names or item not in self._names:
            self._names = {o.id: (o.info.get("actor") if o.kind == "actor" and
                                  isinstance(o.info, dict) and o.info.get("actor") else o.name)
                           for o in self.world.objects.values()}
        return self._names.get(item)

    def tags_of(self, name: str | None) -> list[str]:
        o = self.world.objects.get(name) if name else None
        if o is None or not isinstance(o.info, dict):
            return ["actor"] if name in self.actors else []
        t = o.info.get("tags", [])
        return [str(x) for x in t] if isinstance(t, list) else [str(t)]

    # -- the tick -------------------------------------------------------------------
    def step(self, tick: int, t: float) -> None:
        """After the agents' step of tick ``tick`` (state at t + dt): name what a gaze
        that came to rest looks at, consume the maps that are due, then capture the
        eye views that are due."""
        for v in self.visions.values():
            a = self.actors[v.actor]
            rep = a.gaze_report
            if rep.status == "done" and v.seen_handle is not rep:
                v.seen_handle = rep
                self.on_converged(v.actor, t + self.dt)
        for v in self.visions.values():
            self._consume(v, tick, t + self.dt)
        for v in self.visions.values():
            if (tick - v.phase) % v.period == 0:
                self.capture(v, tick, t + self.dt)

    @property
    def worker(self) -> _ProcessWorker | _ThreadWorker | None:
        """The saliency worker (``None`` before the first capture): read-only."""
        return self._worker

    @property
    def worker_kind(self) -> str | None:
        """``"process"`` (the forked worker rendering the eye views), ``"thread"`` (the
        views rendered here) or ``None`` (no capture yet)."""
        if self._worker is None:
            return None
        return "process" if isinstance(self._worker, _ProcessWorker) else "thread"

    def view_message(self, v: Vision, eye: np.ndarray) -> dict:
        """What a capture of ``v`` from eye pose ``eye`` sends the worker process to
        render its view (``msg["view"]``)."""
        return self._remote_view(self._view(v, eye))

    def close(self) -> None:
        self._closed = True
        if self._worker is not None:
            self._worker.close()
            self._worker = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _eye_camera(self, v: Vision, pose: np.ndarray):
        return Camera(f"__eyes_{v.actor}", pose, fov=v.params.fov_deg, width=SIZE, height=SIZE)

    def _view(self, v: Vision, eye: np.ndarray) -> dict[str, tuple[np.ndarray, bool]]:
        """What the actor's eye view (eye pose ``eye``) shows, by object: ``name ->
        (pose, visible)``.  The actor's own body, eyeballs and lids are not in its view
        (every actor object is hidden); the others are seen as their stand-ins
        (:data:`PROXY`), posed now.  An object whose bounding sphere lies wholly outside
        the cone around the view's frustum is not drawn (it has no pixel in it: the
        image is the same, the render cheaper -- behind the eyes is half the world)."""
        o_e, axis = eye[:3, 3], eye[:3, 2]
        # the frustum's corner rays are this far off the axis (a square image)
        half = math.atan(math.tan(math.radians(v.params.fov_deg) / 2.0) * math.sqrt(2.0))
        out = {}
        for o in self.world.objects.values():
            vis = o.visible and o.kind != "actor"
            if vis:
                box = o.aabb()
                d = 0.5 * (box.lo + box.hi) - o_e
                r = 0.5 * float(np.linalg.norm(box.hi - box.lo))
                nd = float(np.linalg.norm(d))
                if nd > r + 1e-6:
                    off = math.acos(max(-1.0, min(1.0, float(d @ axis) / nd)))
                    vis = off - math.asin(r / nd) < half + math.radians(1.0)
            out[o.name] = (o.pose, vis)
        for name, other in self.actors.items():
            if name == v.actor:
                continue
            f, e = other.feet, other.eyes_pose()
            hd = other.heading()
            R = np.array([[math.cos(hd), -math.sin(hd), 0], [math.sin(hd), math.cos(hd), 0],
                          [0, 0, 1.0]])
            head, torso, legs = self.proxies[name]
            for o, c in ((head, e[:3, 3] - 0.05 * e[:3, 2] + np.array([0, 0, 0.03])),
                         (torso, f + np.array([0, 0, 1.13])), (legs, f + np.array([0, 0, 0.43]))):
                M = np.eye(4)
                M[:3, :3] = R
                M[:3, 3] = c
                out[o.name] = (M, True)
        return out

    def _render_here(self, view: dict, cam) -> tuple[np.ndarray, np.ndarray]:
        """The eye view rendered on this thread (the thread worker's case): the world
        set as ``view`` for the render, then restored."""
        objs = list(self.world.objects.values())
        saved = [(o.pose, o.visible) for o in objs]
        try:
            for o in objs:
                o.pose, o.visible = view[o.name]
            assert self._renderer is not None  # _local_renderer made it
            return self._renderer.render(cam, SIZE, SIZE, depth=True)
        finally:
            for o, (p, vis) in zip(objs, saved):
                o.pose, o.visible = p, vis

    def _remote_view(self, view: dict) -> dict:
        """What lets the worker process render the view: the poses of the objects drawn
        in it (copied: the simulation goes on before the worker reads them; every other
        object is hidden there), the lights' poses, the drawn objects and the lights
        the worker has not got yet (added to the world since its fork)."""
        drawn = {n: np.array(p) for n, (p, vis) in view.items() if vis}
        new = [self.world.objects[n] for n in drawn if n not in self._sent]
        new_lights = [li for li in self.world.lights.values() if li.name not in self._sent]
        self._sent.update(o.name for o in new)
        self._sent.update(li.name for li in new_lights)
        return {"objects": drawn,
                "lights": {li.name: li.pose.copy() for li in self.world.lights.values()},
                "new": new, "new_lights": new_lights}

    def capture(self, v: Vision, tick: int, t: float) -> None:
        """Capture ``v``'s eye view now (what :meth:`step` does when its period comes):
        sent to the worker, its map consumed by a later step (or skipped, live, when
        the worker is :data:`SLOTS` maps behind)."""
        self._setup_render()
        self.wait_ready()
        if self.live and not self._worker.can_submit():
            # live, the worker SLOTS maps behind: this capture is skipped (the eyes see
            # less often while the machine is short of CPU) rather than waited for
            self.skipped += 1
            return
        a = self.actors[v.actor]
        pose = a.eyes_pose()
        view = self._view(v, pose)
        # inhibition (zones of earlier maps), memory and interest, from the world now:
        # angular discs around the objects (no item-buffer pass: one render a capture),
        # made into maps by the worker (:func:`_masks`)
        discs = []
        for name, conf in self._weights(v, t):
            c, radius = self._extent(name)
            if radius > self.MEMORY_MAX_RADIUS:
                # a surface (a 40 m pavement): its bounding disc covers the whole view,
                # so remembering it would damp everything seen over it
                continue
            d = c - pose[:3, 3]
            nd = float(np.linalg.norm(d))
            if nd < 1e-6 or float(d @ pose[:3, 2]) <= 0:
                continue
            ang = math.atan2(radius, nd) + math.radians(2.0)
            discs.append((d / nd, math.cos(ang), conf))
        H = None
        if v.prev_rot is not None:
            H = S.rotation_homography(pose[:3, :3].T @ v.prev_rot, SIZE, v.params.fov_deg)
        msg = {"actor": v.actor, "params": v.params, "pose": pose.copy(),
               "fov": v.params.fov_deg, "H": H, "discs": discs,
               "zones": v.ior.active(t), "ior_cos": math.cos(v.ior.radius)}
        if isinstance(self._worker, _ThreadWorker):  # the render is ours
            rgb, depth = self._render_here(view, self._eye_camera(v, pose))
            job = self._worker.submit(msg, rgb, depth)
        else:  # the worker process renders the view, then computes its map
            msg["view"] = self._remote_view(view)
            job = self._worker.submit(msg)
        poses = {o.id: o.pose.copy() for o in self.world.objects.values() if o.kind != "actor"}
        v.pending.append(Capture(v.actor, tick, t, pose.copy(), a.q.copy(), poses, job,
                                 jobs=list(v.waiting)))
        v.waiting = []
        v.prev_rot = pose[:3, :3].copy()
        self.captures += 1

    #: objects larger than this (m, half their bounding box's diagonal) are surfaces,
    #: not damped as remembered objects (nor doubled by interest) over the whole view
    MEMORY_MAX_RADIUS = 3.0

    def _weights(self, v: Vision, t: float):
        """(object, factor) of the map: remembered static objects damped by their
        memory's confidence (1 - c), objects carrying the actor's interest doubled."""
        out = []
        names = list(self.actors) + [o.name for o in self.world.objects.values()
                                     if o.kind not in ("actor", "plane") and o.visible]
        for name in names:
            if name == v.actor:
                continue
            f = 1.0
            if v.memory is not None and name in v.memory.items:
                f *= 1.0 - v.memory.confidence(name, t, self._position(name))
            if v.interest and v.interest in self.tags_of(name):
                f *= 2.0
            if f != 1.0:
                out.append((name, f))
        return out

    def _extent(self, name: str) -> tuple[np.ndarray, float]:
        if name in self.actors:
            return self.actors[name].head(), 0.15
        box = self.world.objects[name].aabb()
        return box.center, 0.5 * float(np.linalg.norm(box.hi - box.lo))

    def name_at(self, eye: np.ndarray, point: np.ndarray, exclude: str = "",
                missed: set[str] | tuple = ()) -> str | None:
        """The object a fixation's 3D point lies on: a ray cast from the eye at capture
        through it (an actor's body when the point is inside its 0.35 m x 1.9 m
        cylinder).  ``missed``: objects known not to be on that ray
        (:func:`_missed_boxes`), not tested again."""
        for name, a in self.actors.items():
            if name == exclude:
                continue
            f = a.feet
            if np.linalg.norm(point[:2] - f[:2]) < 0.35 and -0.05 < point[2] - f[2] < 1.95:
                return name
        d = point - eye
        nd = float(np.linalg.norm(d))
        if nd < 1e-9:
            return None
        hit = self.world.ray_cast(eye, d, max_dist=nd + 0.3, ignore=missed)
        if hit is not None and hit.distance > nd - 0.3:
            return hit.name
        return None if hit is None else hit.name

    def _distance(self, eye, name: str) -> float:
        p = self._position(name)
        return 3.0 if p is None else float(np.linalg.norm(p - eye))

    def _position(self, name: str):
        if name in self.actors:
            return self.actors[name].head()
        o = self.world.objects.get(name)
        return None if o is None else o.aabb().center

    def _consume(self, v: Vision, tick: int, t: float) -> None:
        while v.pending:
            cap = v.pending[0]
            if tick < cap.tick + DELAY_TICKS:
                return
            res = self._worker.result(cap.job, wait=not self.live)  # non-live: wait
            if res is None:
                return  # live: never wait, use it when it is ready
            v.pending.popleft()
            peak, fix, full, depth, map32 = res
            v.last_depth = depth
            v.last_map = full
            out = []
            eye = cap.eye_pose[:3, 3]
            points = [f.point_world for f in fix if f.point_world is not None]
            missed = _missed_boxes(self.world, eye, points, 0.3)
            for f, miss in zip((f for f in fix if f.point_world is not None), missed):
                point = f.point_world
                name = self.name_at(eye, point, v.actor, miss)
                o = self.world.objects.get(name) if name else None
                if o is not None and o.id in cap.object_poses:
                    # re-registered (thesis §6.3.2): the point rides its object since capture
                    M0 = cap.object_poses[o.id]
                    point = transform_points(o.pose, transform_points(inv(M0), point))
                elif name in self.actors:
                    point = point + (self.actors[name].head() - self._head_at(cap, name))
                speed = 0.0
                if o is not None:
                    speed = float(np.linalg.norm(self.world.twist(name)[0]))
                elif name in self.actors:
                    speed = float(self.actors[name].speed)
                out.append({"point": np.asarray(point, dtype=float), "object": name,
                            "tags": self.tags_of(name), "value": float(f.value) * peak,
                            "u": f.u, "v": f.v, "depth": f.depth, "speed": speed})
            v.fixations = out
            if out:
                v.n_maps += 1
                top, last = out[0]["object"], v.fixated.get(out[0]["object"])
                if top is not None and last is not None and t - last < REFIX_WINDOW_S:
                    v.n_map_refix += 1
            self.log.append({
                "actor": v.actor, "t": round(t, 6), "captured": round(cap.time, 6),
                "eye_pose": np.round(cap.eye_pose, 6).tolist(), "fov": v.params.fov_deg,
                "fixations": [{"u": o["u"], "v": o["v"], "value": round(o["value"], 4),
                               "object": o["object"],
                               "point": np.round(o["point"], 4).tolist()} for o in out],
                "zones": [np.round(p, 4).tolist() for p, _lv in v.ior.active(t)],
                "ior_radius_deg": v.params.ior_radius_deg,
                "map32": map32.ravel().tolist()})
            for job in cap.jobs:
                job.points = [o["point"] for o in out]
                job.names = [o["object"] or "" for o in out]
                job.values = [o["value"] for o in out]
                job.speeds = [o["speed"] for o in out]
                if job.status == "running":
                    if out:
                        job.finish(0.0)
                    else:
                        job.fail(1.0)

    def write(self, folder) -> None:
        """``perception.jsonl`` in the run folder: one line per map consumed (actor,
        time, capture time, eye pose at capture, fixations with pixel, value, object
        and world point, the inhibition zones, the map at 32x32 as 0..255) and a
        last line of per-actor statistics (fixations, refixations)."""
        import json
        from pathlib import Path

        if not self.visions:
            return
        with open(Path(folder) / "perception.jsonl", "w", encoding="utf-8") as f:
            for e in self.log:
                f.write(json.dumps(e) + "\n")
            stats = {n: {"fixations": v.n_fixations, "refixations": v.n_refixations,
                         "maps": v.n_maps, "map_refixations": v.n_map_refix,
                         "memory": v.memory is not None,
                         "captures_per_s": 1.0 / (v.period * self.dt)}
                     for n, v in self.visions.items()}
            f.write(json.dumps({"stats": stats}) + "\n")

    def _head_at(self, cap: Capture, name: str) -> np.ndarray:
        return self.actors[name].head()  # no history of other actors' heads: no shift

    # -- requests from the bridge ------------------------------------------------------
    def request(self, actor: str, job, fov: float | None = None) -> None:
        """A behaviour asked for a saliency map: the job is filled by the next capture."""
        v = self.enable(actor, fov)
        v.waiting.append(job)

    def gazed(self, actor: str, t: float) -> tuple[str, list[str]] | None:
        """One ray cast along the actor's optical axis: the gazed object and its tags
        (another actor counts when the ray passes within 0.15 m of its head)."""
        a = self.actors[actor]
        e = a.eyes_pose()
        o, d = e[:3, 3], e[:3, 2]
        hit = self.world.ray_cast(o, d, max_dist=60.0)
        best, dist = (hit.name, hit.distance) if hit is not None else (None, math.inf)
        for name, other in self.actors.items():
            if name == actor:
                continue
            h = other.head() - o
            s = float(h @ d)
            if 0 < s < dist and np.linalg.norm(h - s * d) < 0.15:
                best, dist = name, s
        if best is None:
            return None
        return best, self.tags_of(best)

    def on_converged(self, actor: str, t: float) -> None:
        """An attentive actor's gaze came to rest: name what it looks at, post ``seen``,
        remember it, count refixations."""
        v = self.visions.get(actor)
        if v is None:
            return
        g = self.gazed(actor, t)
        if g is None:
            return
        name, tags = g
        e = self.actors[actor].eyes_pose()
        v.ior.add(e[:3, 3] + e[:3, 2] * max(0.3, self._distance(e[:3, 3], name)), t)
        v.n_fixations += 1
        last = v.fixated.get(name)
        if last is not None and t - last < REFIX_WINDOW_S:
            v.n_refixations += 1
        v.fixated[name] = t
        if v.memory is not None:
            v.memory.remember(name, self._position(name), t, tags)
        self.post("seen", [actor, name, tags])


__all__ = ["Perception", "VisualMemory", "Vision", "PERCEPTION_KEYS", "DELAY_TICKS",
           "memory_decay_s"]
