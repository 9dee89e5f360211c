"""The director's host primitives: each declared once, next to its code.

A primitive is a function ``fn(bridge, ctx, *params)`` decorated with
:func:`primitive`, which declares its parameters' kinds and documentation, what
its task handle exposes, when its task is done and when it is impossible.  That one
declaration feeds

* the engine's host (:class:`director.bridge.Bridge` registers every primitive of
  :data:`PRIMITIVES`),
* the story's load-time name checks (:func:`name_kinds`, read by
  :mod:`director.story` through :mod:`hpts.analysis`),
* the host signatures of ``hpts check --host director`` (:func:`host_signatures`,
  the ``hpts.hosts`` entry point), and
* the primitive tables of ``stories/README.md`` (:func:`markdown_table`; written
  by ``tools/primitives_table.py``, checked by ``tests/test_director_primitives.py``).

Parameter kinds (the host-signatures contract): ``camera actor object light place
number string bool list map any``; a *place* is an object, actor or camera name or a
point ``[x, y, z]`` (``[x, y]`` on the ground).  Defaults are read from the
function's signature (a parameter with a default is optional).  ``names`` refines
what a string must name at load time (``camera``, ``actor``, ``camera or actor``,
``painting``, ``object``, ``light``, ``target`` = an object, actor or camera, ``knot``
= a knot of the story's Ink dialogue, ``dialogue/*.json``): it
defaults to the kind for camera / actor / object / light and to ``target`` for a
place.  An enumerated string parameter (a shot size, a hand) declares its
``choices`` (:class:`Choices`): the function validates its value with them at run
time (:func:`check_choice`), the story's load checks the story's arguments and the
behaviour files' literals reaching it against them (``names`` is then the choices'
``what``), and the host signatures and the primitive tables list them.

Adding a primitive is one function here (ARCHITECTURE.md, "Adding a primitive").
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from director import framing as F
from director import shots as S
from director.errors import AgentError, BridgeError, did_you_mean
from director.humanoid_agent import HumanoidAgent
from director.lights import LightTask
from director.motion import ObjectMotion, Travel
from director.perception.keys import look_point
from director.shots.blend import Blend, Cut
from director.shots.shot import ShotTask
from director.shots.two_shot import GroupShot, TwoShot, outermost_pair
from hpts.host import RUNNING, STOPPED, CallContext, TaskHandle
from servo.humanoid.eyelids import PRESETS

if TYPE_CHECKING:  # type hints only: the bridge imports this module
    from director.bridge import Bridge

KINDS = ("camera", "actor", "object", "light", "place", "number", "string", "bool", "list",
         "map", "any")
#: what a string may be checked to name at load time (``P.names``; director.story)
NAMES = ("camera", "actor", "object", "light", "camera or actor", "painting", "target",
         "knot")
#: the fields every task handle exposes (hpts.host.TaskHandle.hpts_field)
TASK = ("status", "error", "done", "impossible", "running", "name")
GROUPS = ("camera", "actor", "object", "light")
_NO_DEFAULT = inspect.Parameter.empty


@dataclass(frozen=True)
class Choices:
    """The values an enumerated string parameter takes: ``what`` names one in the
    messages (``unknown shot size 'fulll'``), ``plural`` lists them (``shot sizes:
    ...``; default ``what`` + s)."""

    what: str
    values: tuple[str, ...]
    plural: str = ""

    def __post_init__(self) -> None:
        if not self.plural:
            object.__setattr__(self, "plural", self.what + "s")
        if self.what in NAMES:
            raise ValueError(f"choices {self.what!r}: the name of a name kind")


SHOT_SIZES = Choices("shot size", tuple(F.SIZE_ORDER))
SHOT_ANGLES = Choices("shot angle", tuple(F.ANGLES))
SHOT_SIDES = Choices("shot side", tuple(F.SIDES))
THIRDS = Choices("thirds placement", ("centre", "left", "right", "auto"))
HANDS = Choices("hand", ("right", "left"))
EYELID_PRESETS = Choices("eyelid preset", tuple(PRESETS))
#: light_target criteria -> servo.secondary.lighting criteria
CRITERIA = {"intensity": "luminance", "luminance": "luminance", "contrast": "contrast"}
LIGHT_CRITERIA = Choices("lighting criterion", tuple(CRITERIA), "lighting criteria")


@dataclass(frozen=True)
class P:
    """One parameter of a primitive: name, kind, documentation, what a string
    given to it must name at load time (``names``) and, for an enumerated string,
    its ``choices`` (see the module docstring)."""

    name: str
    kind: str
    doc: str = ""
    names: str | None = None
    choices: Choices | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"parameter {self.name}: unknown kind {self.kind!r}")
        if self.choices is not None:
            if self.names is not None:
                raise ValueError(f"parameter {self.name}: names and choices both given")
            object.__setattr__(self, "names", self.choices.what)
        elif self.names is None and self.kind in ("camera", "actor", "object", "light",
                                                  "place"):
            object.__setattr__(self, "names", "target" if self.kind == "place" else self.kind)
        elif self.names is not None and self.names not in NAMES:
            raise ValueError(f"parameter {self.name}: unknown names {self.names!r}")


@dataclass(frozen=True)
class Primitive:
    """A declared primitive (see :func:`primitive`)."""

    name: str
    fn: Callable[..., Any]
    params: tuple[P, ...]
    defaults: tuple[Any, ...]  # per parameter, _NO_DEFAULT when required
    doc: str
    group: str
    done: str
    impossible: str
    handle: tuple[str, ...]

    def signature(self) -> str:
        """``name(a, b, c=1.0[, d])`` -- a default of None reads as ``[, d]``."""
        out, opt = [], []
        for p, d in zip(self.params, self.defaults):
            if d is _NO_DEFAULT:
                out.append(p.name)
            elif d is None:
                opt.append(p.name)
            else:
                out.append(f"{p.name}={d!r}".replace("'", '"'))
        tail = "".join(f"[, {n}]" for n in opt)
        return f"{self.name}({', '.join(out)}{tail})"


#: every primitive, in declaration order
PRIMITIVES: dict[str, Primitive] = {}


def primitive(*params: P, group: str, done: str, impossible: str,
              handle: tuple[str, ...] = TASK) -> Callable[[Callable], Callable]:
    """Declare ``fn(bridge, ctx, *params)`` as the primitive named like it.  The
    declared parameters must be the function's (after ``bridge, ctx``), in order:
    a mismatch fails at import, so no parameter goes unchecked."""
    if group not in GROUPS:
        raise ValueError(f"unknown primitive group {group!r}")

    def deco(fn: Callable) -> Callable:
        sig = list(inspect.signature(fn).parameters.values())[2:]
        if [s.name for s in sig] != [p.name for p in params]:
            raise TypeError(f"primitive {fn.__name__}: declared parameters "
                            f"{[p.name for p in params]} but the function takes "
                            f"{[s.name for s in sig]}")
        if fn.__name__ in PRIMITIVES:
            raise ValueError(f"primitive {fn.__name__} declared twice")
        PRIMITIVES[fn.__name__] = Primitive(
            fn.__name__, fn, tuple(params), tuple(s.default for s in sig),
            " ".join(inspect.getdoc(fn).split()) if fn.__doc__ else "", group, done,
            impossible, tuple(handle))
        return fn

    return deco


class SaliencyJob(TaskHandle):
    """A saliency task handle that also carries its fixations (world points, the
    objects' names, their saliency, their objects' speeds)."""

    __slots__ = ("points", "names", "values", "speeds")
    kind = "task handle"

    def __init__(self, name, started=0.0):
        super().__init__(name, started)
        self.points: list[np.ndarray] = []
        self.names: list[str] = []
        self.values: list[float] = []
        self.speeds: list[float] = []

    def hpts_field(self, name):
        if name == "fixations":
            return list(self.names)
        if name == "salience":  # the first fixation's saliency, 0 without any
            return float(self.values[0]) if self.values else 0.0
        if name == "moving":  # the first fixation's object moves (> 0.1 m/s)
            return bool(self.speeds and self.speeds[0] > 0.1)
        return super().hpts_field(name)


class StubTimer:
    """The task of a STUB primitive (``reach``: the arm does not move yet): done
    ``duration`` s after its start.  The bridge steps it like an object motion."""

    def __init__(self, end: float):
        self.end = float(end)
        self.report = S.Report()

    def update(self, t: float, dt: float) -> None:
        if t + dt >= self.end - 1e-9 and self.report.status == RUNNING:
            self.report.status = S.DONE


# --------------------------------------------------------------------------- readers


def host_signatures() -> dict[str, Any]:
    """The host-signatures dict of ``hpts check --host director`` (the brief's
    contract 1): every primitive with its documentation, parameters (kind, doc,
    default when optional) and the fields its handle exposes."""
    prims = []
    for p in PRIMITIVES.values():
        params = []
        for q, d in zip(p.params, p.defaults):
            item: dict[str, Any] = {"name": q.name, "kind": q.kind}
            if q.doc:
                item["doc"] = q.doc
            if q.choices is not None:
                item["choices"] = list(q.choices.values)
            if d is not _NO_DEFAULT:
                item["default"] = d
            params.append(item)
        doc = p.doc + (f" Done: {p.done}." if p.done not in ("—", "") else "") + (
            f" Impossible: {p.impossible}." if p.impossible not in ("—", "") else "")
        prims.append({"name": p.name, "doc": doc, "params": params,
                      "handle": list(p.handle)})
    # zones and the timeline raise events the story names; the director's own:
    return {"host": "director", "primitives": prims, "events": [
        {"name": n, "doc": d} for n, d in FILM_EVENTS.items()]}


#: the events the director raises itself (director/editing.py, director/shot_quality.py)
FILM_EVENTS = {
    "cut_refused": "(camera, reason) a cut the editing rules refused (the line of action)",
    "max_shot": "(camera) the live shot has lasted `film.max_shot` s",
    "bad_shot": "(camera, reason) a camera's shot became bad: its subject mostly hidden "
                "or out of frame, or an occlusion of it is predicted (raised ahead of "
                "it, reason `occlusion predicted in S s`)",
}


def name_kinds() -> dict[str, list[tuple[str, str | None]]]:
    """For :mod:`hpts.analysis`: every primitive's parameters, each with what a
    string given to it must name (``P.names``: a name kind of :data:`NAMES` or the
    ``what`` of its choices), or None."""
    return {p.name: [(q.name, q.names) for q in p.params] for p in PRIMITIVES.values()}


def choice_kinds() -> dict[str, Choices]:
    """Every enumerated parameter's choices, by their ``what`` (a kind of
    :func:`name_kinds`)."""
    return {q.choices.what: q.choices for p in PRIMITIVES.values() for q in p.params
            if q.choices is not None}


def markdown_table(group: str) -> str:
    """The ``stories/README.md`` table of one group of primitives (an enumerated
    parameter's values follow the task)."""
    rows = ["| primitive | task | done | impossible |", "|---|---|---|---|"]
    for p in PRIMITIVES.values():
        if p.group == group:
            enum = "; ".join(f"`{q.name}`: " + ", ".join(f"`{v}`" for v in q.choices.values)
                             for q in p.params if q.choices is not None)
            doc = f"{p.doc} ({enum})" if enum else p.doc
            rows.append(f"| `{p.signature()}` | {doc} | {p.done} | {p.impossible} |")
    return "\n".join(rows)


# --------------------------------------------------------------------------- camera


@primitive(
    P("camera", "camera", "the camera"),
    P("target", "place", "what it looks at"),
    P("eye", "place", "where it stands (default: where the camera is)"),
    group="camera",
    done="at once",
    impossible="the eye is on the target or straight above it",
)
def look_at(b: Bridge, ctx: CallContext, camera, target, eye=None):
    """placement at `eye` looking at `target`, level (Annex A); keeps looking at it
    (an actor: its chest, aimed higher when it comes near enough for the top of its head
    to leave less than 10 % of headroom)"""
    cam = b.camera_agent(camera)
    tf, _ = b.target(target)
    if isinstance(target, str) and target in b.actors:
        tf = _headroom_aim(cam, b.actors[target])
    if eye is None:
        e = cam.camera.pose[:3, 3].copy()

        def ef(t):
            return e
    else:
        ef, _ = b.target(eye, "eye")
    return b.camera_task(ctx, "look_at", cam, S.Placement(ef, tf, live=_live_of(b, cam)))


@primitive(
    P("agent", "any", "a camera or an actor", names="camera or actor"),
    P("target", "place", "what it looks at"),
    P("distance", "number", "m from the target"),
    P("height", "number", "m, the camera's height"),
    group="camera",
    done="camera: at once; actor: on arrival",
    impossible="as `look_at`",
)
def look_from(b: Bridge, ctx: CallContext, agent, target, distance=3.0, height=1.6):
    """camera: placed `distance` m from the target, on its current side, at `height`,
    looking at it; actor: walks to `distance` m from the target (walk slot) and looks at
    it (gaze slot); the handle is the walk's"""
    d = b.number(distance, "look_from distance")
    ag = b.agent(agent)
    tf, vf = b.target(target)
    if isinstance(ag, HumanoidAgent):
        h = b.handle(ctx, "look_from", ag, "walk")
        ag.set_walk(tf, d, False, h)
        g = b.handle(ctx, "look_from", ag, "gaze")
        ag.set_gaze(tf, 0.02, g)
        return h
    cam = ag.camera
    hgt = b.number(height, "look_from height", positive=False)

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

    return b.camera_task(ctx, "look_from", ag, S.Placement(eye, tf, live=_live_of(b, ag)))


@primitive(
    P("camera", "camera", "the camera"),
    P("actor_a", "actor", "the actor whose shoulder is in the foreground"),
    P("actor_b", "actor", "the speaker, on the other third"),
    P("size", "string", "a shot size of `actor_b` (as `shot`); default: the one the "
                        "lens gives at a 0.45 m shoulder offset", choices=SHOT_SIZES),
    group="camera",
    done="at convergence",
    impossible="the two are at the same place, the field of view is too wide, or the "
               "size too tight for the pair",
)
def over_shoulder(b: Bridge, ctx: CallContext, camera, actor_a, actor_b, size=None):
    """dialogue shot (Fig 5.9, Arijon's external reverse angles): behind `actor_a`'s
    shoulder, `actor_b`'s head on one third of the image (at his eye height, tilted down
    to put his eyes on the upper third line; no roll) and `actor_a` a sliver of
    shoulder at the other edge (his body axis, vertical, just inside the frame, his
    silhouette within a quarter of the width; a pair too close for that: his axis on
    the other third); then a servo on that point and line, every tick, live or not;
    both reverse angles of a pair stand on one side of the line of interest"""
    cam = b.camera_agent(camera)
    fa, va = b.target(actor_a, "actor")
    fb, vb = b.target(actor_b, "actor", head=True)
    # one side of the line of interest for a pair, whoever is in front: the two
    # reverse angles of a dialogue never cross the line (the 180-degree rule)
    side = 1.0 if str(actor_a) <= str(actor_b) else -1.0
    if size is not None:
        check_choice(size, SHOT_SIZES)
    # the near actor's width scales with the actor (a story's `height`)
    near = b.actors.get(actor_a) if isinstance(actor_a, str) else None
    scale = float(getattr(getattr(near, "h", None), "scale", 1.0) or 1.0)
    return b.camera_task(ctx, "over_shoulder", cam,
                             S.OverShoulder(fa, fb, side, axis_vel=va, head_vel=vb,
                                            size=size,
                                            half_width=S.NEAR_HALF_WIDTH * scale),
                             args=(actor_a, actor_b) + ((size,) if size else ()))


@primitive(
    P("agent", "any", "a camera or an actor", names="camera or actor"),
    P("painting", "object", "an object of type painting", names="painting"),
    P("distance", "number", "m from the painting's front"),
    P("hold", "number", "s the shot lasts after convergence"),
    group="camera",
    done="camera: `hold` s after convergence; actor: at convergence",
    impossible="at once when that viewpoint is blocked (reason names the obstacle) or the "
               "painting faces up or down; a corner lost from the image; no convergence in "
               "20 s",
)
def look_at_painting(b: Bridge, ctx: CallContext, agent, painting, distance=2.0, hold=1.5):
    """camera: servo of the painting's 4 corners to its front view from `distance` m (Fig
    4.4); actor: gaze on its centre"""
    d = b.number(distance, "look_at_painting distance")
    hold = b.number(hold, "look_at_painting hold", positive=False)
    ag = b.agent(agent)
    if not S.is_painting(b.world, painting):
        pool = [n for n in b.world.objects if S.is_painting(b.world, n)]
        raise BridgeError(f"unknown painting {painting!r}{did_you_mean(painting, pool)}; "
                          f"paintings: {', '.join(pool) or 'none'}")
    if isinstance(ag, HumanoidAgent):
        tf, _ = b.target(painting)
        g = b.handle(ctx, "look_at_painting", ag, "gaze", args=(painting,))
        ag.set_gaze(tf, 0.01, g)
        return g
    return b.camera_task(ctx, "look_at_painting", ag,
                             S.painting_shot(b.world, painting, d, hold),
                             args=(painting, d))


@primitive(
    P("camera", "camera", "the camera"),
    P("target", "place", "what it centres"),
    P("distance", "number", "m from the target"),
    group="camera",
    done="at convergence (image error < 0.02)",
    impossible="no convergence in 20 s; the target lost",
)
def frame(b: Bridge, ctx: CallContext, camera, target, distance=3.0):
    """point servo centring the target + distance secondary task (eq 2.14)"""
    cam = b.camera_agent(camera)
    d = b.number(distance, "frame distance")
    tf, vf = b.target(target)
    task = S.pursuit(tf, vf, d)
    task.converge_done, task.timeout = True, 20.0
    task.precision = 0.02
    return b.camera_task(ctx, "frame", cam, task)


@primitive(
    P("camera", "camera", "the camera"),
    P("target", "place", "the moving target"),
    P("distance", "number", "m to keep from it (default: none)"),
    group="camera",
    done="never",
    impossible="the target lost (behind the camera, out of the image)",
)
def pursuit(b: Bridge, ctx: CallContext, camera, target, distance=None):
    """keep a moving target centred, its motion compensated (eq 2.10–2.11), optionally at
    `distance` m"""
    cam = b.camera_agent(camera)
    d = None if distance is None else b.number(distance, "pursuit distance")
    tf, vf = b.target(target)
    return b.camera_task(ctx, "pursuit", cam, S.pursuit(tf, vf, d),
                             args=(target,) if isinstance(target, str) else ())


@primitive(
    P("camera", "camera", "the camera"),
    P("target", "place", "the moving target"),
    P("distance", "number", "m to keep from it"),
    group="camera",
    done="never",
    impossible="as `pursuit`",
)
def pursuit_avoid(b: Bridge, ctx: CallContext, camera, target, distance=4.0):
    """`pursuit` + occlusion avoidance (eq 2.21–2.23); planes and zones are not occluders"""
    cam = b.camera_agent(camera)
    d = b.number(distance, "pursuit distance")
    tf, vf = b.target(target)
    ignore = [target] if isinstance(target, str) else []
    ignore += [o.name for o in b.world.objects.values()
               if o.kind == "plane" or o.info.get("on_enter") or o.info.get("on_exit")]
    task = S.pursuit(tf, vf, d, scene=b.world, avoid_occlusion=True, ignore=ignore)
    return b.camera_task(ctx, "pursuit_avoid", cam, task)


@primitive(
    P("camera", "camera", "the camera"),
    P("targets", "list", "the targets, in turn", names="target"),
    P("hold", "number", "s on each"),
    group="camera",
    done="after the last",
    impossible="—",
)
def pan(b: Bridge, ctx: CallContext, camera, targets, hold=1.5):
    """rotation only, level: centre each target in turn, `hold` s each"""
    cam = b.camera_agent(camera)
    if not isinstance(targets, list) or not targets:
        raise BridgeError(f"pan needs a non-empty list of targets, got {targets!r}")
    fns = [b.target(x)[0] for x in targets]
    return b.camera_task(ctx, "pan", cam,
                             S.Pan(fns, b.number(hold, "pan hold", positive=False)))


@primitive(
    P("camera", "camera", "the camera"),
    P("target", "place", "the moving target"),
    P("duration", "number", "s"),
    group="camera",
    done="after `duration` s",
    impossible="the target lost",
)
def travelling(b: Bridge, ctx: CallContext, camera, target, duration=4.0):
    """rigid 4-point link to the target (the camera translates with it)"""
    cam = b.camera_agent(camera)
    tf, vf = b.target(target)
    return b.camera_task(ctx, "travelling", cam, S.travelling(
        tf, vf, b.number(duration, "travelling duration"), cam.camera))


@primitive(
    P("camera", "camera", "the camera"),
    P("points", "list", "the rails: at least 2 points [x, y, z]"),
    P("duration", "number", "s along the rails"),
    P("target", "place", "what it looks at (default: along the rails)"),
    group="camera",
    done="at the end of the rails",
    impossible="—",
)
def rails(b: Bridge, ctx: CallContext, camera, points, duration=5.0, target=None):
    """position along a Kochanek–Bartels spline through the points (ease in/out) in
    `duration` s, looking at `target` (or along the rails)"""
    cam = b.camera_agent(camera)
    if not isinstance(points, list) or len(points) < 2:
        raise BridgeError(f"rails need a list of at least 2 points, got {points!r}")
    pts = [b.point(p, "rails point") for p in points]
    tf = None if target is None else b.target(target)[0]
    return b.camera_task(ctx, "rails", cam, S.Rails(
        pts, b.number(duration, "rails duration"), tf, live=_live_of(b, cam)))

@primitive(
    P("camera", "camera", "the camera"),
    group="camera",
    done="—",
    impossible="—",
    handle=(),
)
def show(b: Bridge, ctx: CallContext, camera):
    """no task (returns none): while the calling machine holds `viewpoint`, `camera` is
    the live one"""
    b.camera_agent(camera)
    b.shown[ctx.machine] = camera
    return None


# --------------------------------------------------------------------------- actor


@primitive(
    P("actor", "actor", "the actor"),
    P("point", "list", "a point [x, y, z]"),
    P("precision", "number", "image error of the eyes counted as converged"),
    group="actor",
    done="at convergence (image error of the eyes < `precision`)",
    impossible="out of reach within the joint limits",
)
def look_at_point(b: Bridge, ctx: CallContext, actor, point, precision=0.02):
    """gaze (eyes, neck, torso: eq 2.6 on the eyes) on a point"""
    p = b.point(point)
    return b.gaze(ctx, "look_at_point", actor, lambda t: p,
                      b.number(precision, "precision"))


@primitive(
    P("agent", "any", "an actor (a camera: `frame(camera, target)`)", names="camera or actor"),
    P("target", "place", "an object (its centre) or an actor (its head)"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def look_at_object(b: Bridge, ctx: CallContext, agent, target):
    """actor: gaze on an object's centre or an actor's head -- or where an informed
    object's `info.look` hint says (a face's `eyes`, a product's `label`, a sign's
    `corners`); camera: `frame(camera, target)`"""
    if isinstance(agent, str) and agent in b.cameras:
        return frame(b, ctx, agent, target)
    if isinstance(target, str) and target in b.world.objects:
        o = b.world.objects[target]
        local = look_point(o.info)
        if local is not None:
            def tf(t, o=o, local=local):
                return (o.pose @ np.r_[local, 1.0])[:3]

            return b.gaze(ctx, "look_at_object", agent, tf, 0.02)
    tf, _ = b.target(target, "object", head=True)
    return b.gaze(ctx, "look_at_object", agent, tf, 0.02)


@primitive(
    P("actor", "actor", "the actor"),
    P("distance", "number", "m ahead of the actor"),
    P("side", "number", "m to its left"),
    P("precision", "number", "image error of the eyes counted as converged"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def look_at_ground(b: Bridge, ctx: CallContext, actor, distance, side=0.0, precision=0.05):
    """gaze on the ground `distance` m ahead of the actor and `side` m to its left, fixed
    where it is at the call (thesis Fig 6.5's ground targets)"""
    a = b.actor_agent(actor)
    d = b.number(distance, "look_at_ground distance")
    sd = b.number(side, "look_at_ground side", positive=False)
    hd = a.heading()
    f = a.feet
    p = np.array([f[0] + d * math.cos(hd) - sd * math.sin(hd),
                  f[1] + d * math.sin(hd) + sd * math.cos(hd), 0.0])
    return b.gaze(ctx, "look_at_ground", actor, lambda t: p, b.number(precision, "precision"))


@primitive(
    P("actor", "actor", "the actor"),
    P("obj", "object", "the object scanned (a shelf, a cupboard)"),
    P("u", "number", "across its face, -1 .. 1"),
    P("v", "number", "up its face, -1 .. 1"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def look_at_part(b: Bridge, ctx: CallContext, actor, obj, u=0.0, v=0.0):
    """gaze on the point (u across, v up, in [-1, 1]) of the face of `obj`'s box that
    faces the actor: a search scans a shelf with random (u, v)"""
    a = b.actor_agent(actor)
    if not isinstance(obj, str) or obj not in b.world.objects:
        raise BridgeError(f"unknown object {obj!r}{did_you_mean(obj, b.world.objects)}")
    uu = float(np.clip(b.number(u, "u", positive=False), -1, 1))
    vv = float(np.clip(b.number(v, "v", positive=False), -1, 1))
    box = b.world.objects[obj].aabb()
    c, half = box.center, (box.hi - box.lo) / 2
    to = a.head() - c
    ax = 0 if abs(to[0]) * half[1] >= abs(to[1]) * half[0] else 1
    p = c.copy()
    p[ax] += math.copysign(half[ax], to[ax])
    p[1 - ax] += uu * half[1 - ax] * 0.9
    p[2] += vv * half[2] * 0.9
    return b.gaze(ctx, "look_at_part", actor, lambda t: p, 0.02)


@primitive(
    P("actor", "actor", "the actor"),
    P("obj", "place", "what it reaches for (or where it puts it down)"),
    P("duration", "number", "s"),
    group="actor",
    done="after `duration` s",
    impossible="—",
)
def reach(b: Bridge, ctx: CallContext, actor, obj, duration=1.2):
    """a **stub** reach (the arm does not move yet; the night-grocery work brings it): a
    timer for the grasp--attention coupling (looking at the object while reaching)"""
    b.actor_agent(actor)
    b.target(obj, "object")
    d = b.number(duration, "reach duration")
    h = TaskHandle("reach", ctx.time)
    b.tasks.append((h, StubTimer(ctx.time + d), "reach", actor, ctx.machine))
    return h


@primitive(
    P("actor", "actor", "the actor"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def look_at_horizon(b: Bridge, ctx: CallContext, actor):
    """gaze 30 m ahead along the heading, at eye height; the head sees the horizon as a
    line feature (the horizontal line there, across the heading: level in its image)"""
    a = b.actor_agent(actor)

    def ahead(t):  # (in floats: the same sums, without numpy's scalars)
        e0, e1, e2 = a.head().tolist()
        hd = a.heading()
        return np.array((e0 + 30 * math.cos(hd), e1 + 30 * math.sin(hd), e2))

    def across(t):  # to the right (the image's +x: a line's direction is signed)
        hd = a.heading()
        return np.array([math.sin(hd), -math.cos(hd), 0.0])

    return b.gaze(ctx, "look_at_horizon", actor, ahead, 0.02, line_fn=across)


@primitive(
    P("actor", "actor", "the actor"),
    P("place", "place", "a point or a named place"),
    P("stop", "number", "m from the place where it stops"),
    group="actor",
    done="within `stop` m",
    impossible="—",
)
def walk_to(b: Bridge, ctx: CallContext, actor, place, stop=0.25):
    """walk (turning toward the goal) to a point or a named place"""
    a = b.actor_agent(actor)
    if isinstance(place, str):
        tf, _ = b.target(place, "place")
    else:
        p = b.point(place, "place")

        def tf(t):
            return p
    h = b.handle(ctx, "walk_to", a, "walk")
    a.set_walk(tf, b.number(stop, "stop distance"), False, h)
    return h


@primitive(
    P("actor", "actor", "the actor"),
    P("target", "place", "what it follows"),
    P("distance", "number", "m behind it"),
    group="actor",
    done="never",
    impossible="—",
)
def follow(b: Bridge, ctx: CallContext, actor, target, distance=1.5):
    """walk after a (moving) target, keeping pace with it (its velocity fed forward, up to
    1.3× the actor's `speed`) `distance` m behind, and stand there when it stops"""
    a = b.actor_agent(actor)
    tf, vf = b.target(target)
    h = b.handle(ctx, "follow", a, "walk")
    a.set_walk(tf, b.number(distance, "follow distance"), True, h, goal_vel=vf)
    return h


@primitive(
    P("actor", "actor", "the actor"),
    P("level", "any", "0 (closed) .. 1 (open) or a preset name", choices=EYELID_PRESETS),
    group="actor",
    done="—",
    impossible="—",
    handle=(),
)
def eyelids(b: Bridge, ctx: CallContext, actor, level):
    """no task (returns none): the lids' guide, 0 (closed) .. 1 (open) or `open`, `wide`,
    `relaxed`, `sulky`, `sleepy`, `closed`"""
    a = b.actor_agent(actor)
    try:
        a.eyelids.guide(level)
    except (ValueError, TypeError) as exc:
        raise BridgeError(str(exc)) from None
    return None


@primitive(
    P("actor", "actor", "the actor"),
    P("fov", "number", "degrees of the field of view"),
    group="actor",
    done="when the map arrives (a few ticks)",
    impossible="no fixation",
    handle=TASK + ("fixations", "salience", "moving"),
)
def saliency_map(b: Bridge, ctx: CallContext, actor, fov=120):
    """a job filled by the actor's next eye render (its eye view, 128×128, rendered and
    its Itti--Koch saliency map computed by the engine, thesis §6.3; see *Perception*):
    `job.fixations` lists the fixated objects' names, most salient first,
    `job.salience` the first one's saliency (≈ 0.05 in a plain view, ≈ 0.15 for a lone
    bright object), `job.moving` whether it moves"""
    a = b.actor_agent(actor)
    fov = b.number(fov, "fov")
    if not fov < 180:
        raise BridgeError(f"fov must be in (0, 180) degrees, got {fov:g}")
    perception = getattr(b, "perception", None)
    if perception is None:
        raise BridgeError("saliency_map needs the engine's perception (director run)")
    h = SaliencyJob("saliency_map", ctx.time)
    perception.request(a.name, h, fov)
    return h


# -- object primitives ---------------------------------------------------------


@primitive(
    P("actor", "actor", "the actor"),
    P("job", "any", "the handle returned by saliency_map"),
    P("k", "number", "which fixation (modulo their number)"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def look_at_fixation(b: Bridge, ctx: CallContext, actor, job, k=0):
    """gaze on the `k`-th fixation of a `saliency_map` job (modulo their number)"""
    if not isinstance(job, SaliencyJob):
        raise BridgeError("look_at_fixation needs the handle returned by saliency_map")
    if not job.points:
        raise BridgeError("the saliency job has no fixations")
    i = int(k) % len(job.points)
    p = job.points[i]
    return b.gaze(ctx, "look_at_fixation", actor, lambda t: p, 0.02)


# --------------------------------------------------------------------------- object


@primitive(
    P("obj", "object", "a scene object (not an actor)"),
    P("to", "list", "a point [x, y, z] or a list of waypoints"),
    P("duration", "number", "s"),
    group="object",
    done="on arrival (`h.error`: the distance left)",
    impossible="—",
)
def move_object(b: Bridge, ctx: CallContext, obj, to, duration=2.0):
    """move a scene object (not an actor: actors `walk_to`) from where it is now to `to`, a
    point `[x, y, z]`, or through a list of waypoints `[[x, y, z], ...]`, in `duration`
    s, along a Kochanek–Bartels path (Annex C) at constant speed along the curve with
    ease-in / ease-out; it starts and ends at rest, and its velocity is exact, so a
    camera pursuing it compensates its motion (eq 2.10–2.11); a newer `move_object` of
    the same object replaces it (the old handle reads `stopped`), `stop h` holds the
    object where it is"""
    if not isinstance(obj, str) or obj not in b.world.objects or \
            b.world.objects[obj].kind == "actor":
        pool = [n for n, o in b.world.objects.items() if o.kind != "actor"]
        raise BridgeError(f"unknown object {obj!r}{did_you_mean(obj, pool)}; move_object moves "
                          f"the scene's objects (an actor walks: walk_to)")
    d = b.number(duration, "move_object duration")
    if isinstance(to, list) and to and all(isinstance(p, (list, tuple)) for p in to):
        pts = [b.point(p, "move_object waypoint") for p in to]
    else:
        pts = [b.point(to, "move_object destination")]
    o = b.world.objects[obj]
    start = o.path.position(b.world.time) if o.path is not None else o.pose[:3, 3]
    keys = [np.asarray(start, dtype=float)]
    for q in pts:  # a waypoint where the object already is adds nothing
        if np.linalg.norm(q - keys[-1]) > 1e-9:
            keys.append(q)
    h = TaskHandle("move_object", ctx.time)
    if len(keys) < 2:  # already there
        h.finish(0.0)
        return h
    # a newer move of this object replaces the older one (its handle: stopped)
    for it in b.tasks:
        if isinstance(it[1], ObjectMotion) and it[1].name == obj and \
                it[0].status == RUNNING:
            it[0].status = STOPPED
    motion = ObjectMotion(b.world, obj, Travel(keys, ctx.time, d))
    h.on_cancel = lambda _h: motion.stop(b.world.time)
    b.tasks.append((h, motion, "move_object", obj, ctx.machine))
    b.args[id(h)] = [obj]
    return h

# -- light primitives ----------------------------------------------------------


# --------------------------------------------------------------------------- light


@primitive(
    P("light", "light", "a free light (not bound to a camera)"),
    P("target", "object", "the scene object to light"),
    P("criterion", "string", "`intensity` or `contrast`", choices=LIGHT_CRITERIA),
    P("camera", "camera", "the camera it lights for (default: the live one)"),
    group="light",
    done="never",
    impossible="the object leaves the light's view",
)
def light_target(b: Bridge, ctx: CallContext, light, target, criterion="intensity", camera=None):
    """the light (a free one: not `bound_to` a camera) moves as a *virtual camera* focused
    on the object (thesis §2.6.2, eq 2.29, Fig 2.22b): a primary task keeps the object
    centred in the light's view at the distance it had, and in its null space the
    lighting criterion seen by `camera` (default: the **live** camera, followed through
    cuts) improves — `intensity` (mean intensity of the object's pixels, eq 2.24) or
    `contrast` (mean squared image gradient inside its silhouette, eq 2.25–2.28); so the
    light circles the object toward where it lights it best for the film.  One small
    render (64×36) of the object alone per tick, image-gradient form of eq 2.29.  A
    newer `light_target` of the same light replaces it (the old handle reads `stopped`);
    `stop h` leaves the light where it is.  The light's pose is recorded every tick"""
    if not isinstance(light, str) or light not in b.world.lights:
        raise BridgeError(f"unknown light {light!r}{did_you_mean(light, b.world.lights)}; "
                          f"lights: {', '.join(b.world.lights) or 'none'}")
    li = b.world.lights[light]
    if li.bound_to is not None:
        raise BridgeError(f"light {light} is bound to camera {li.bound_to}: it moves with "
                          "it; light_target moves a free light")
    if not isinstance(target, str) or target not in b.world.objects or \
            b.world.objects[target].kind in ("actor", "plane"):
        pool = [n for n, o in b.world.objects.items() if o.kind not in ("actor", "plane")]
        raise BridgeError(f"unknown object {target!r}{did_you_mean(target, pool)}; light_target "
                          "lights a scene object")
    check_choice(criterion, LIGHT_CRITERIA)
    if camera is not None:
        b.camera_agent(camera)

        def cam():
            return camera
    else:
        def cam():
            return b.live_camera()
    if cam() is None:
        raise BridgeError("light_target needs a camera: the story has none")
    try:
        task = LightTask(b.world, light, target, cam, CRITERIA[criterion])
    except AgentError as exc:
        raise BridgeError(str(exc)) from None
    b.count += 1
    old = b.lights.get(light)
    for it in b.tasks:
        if it[1] is old and it[0].status == RUNNING:
            it[0].status = STOPPED
    h = TaskHandle("light_target", ctx.time)

    def cancel(_h, task=task):
        if b.lights.get(light) is task:
            del b.lights[light]

    h.on_cancel = cancel
    b.lights[light] = task
    b.tasks.append((h, task, "light_target", light, ctx.machine))
    b.args[id(h)] = [light, target, criterion]
    return h


# --------------------------------------------------------------------------- film grammar
# (thesis §5.2.1; sizes in director/framing.py, tasks in director/shots/shot.py and two_shot.py)


def check_choice(value, choices: Choices):
    """``value`` if it is one of ``choices``, else the call fails (with a did-you-mean
    and the list): the run-time check of an enumerated parameter."""
    if not isinstance(value, str) or value not in choices.values:
        hint = did_you_mean(value, choices.values) if isinstance(value, str) else ""
        raise BridgeError(f"unknown {choices.what} {value!r}{hint}; {choices.plural}: "
                          f"{', '.join(choices.values)}")
    return value


def _film_actor(b: Bridge, name, what: str):
    if not isinstance(name, str) or name not in b.actors:
        kind = ("a camera" if isinstance(name, str) and name in b.cameras else "an object"
                if isinstance(name, str) and name in b.world.objects else None)
        raise BridgeError(f"{what} must be an actor, got {name!r}"
                          + (f" ({kind})" if kind else "")
                          + f"; actors: {', '.join(b.actors) or 'none'}")
    return b.actors[name]


#: the share of the frame's height kept above an actor's head by a look-at of it (the
#: headroom of thesis §5.2.1, and of every camera operator)
HEADROOM = 0.10
#: the top of the skull above the eyes, at the model's scale 1 (m)
SKULL_ABOVE_EYES = 0.12


def _headroom_aim(cam, actor):
    """The point a look-at of ``actor`` aims at: its chest (``actor.centre()``), raised
    as far as needed for the top of its head to stay :data:`HEADROOM` of the frame's
    height below the frame's top, seen from where the camera stands (a near subject --
    walking up to the camera -- would have its head cut by a chest-centred framing).
    Elevation angles: the head's top must satisfy tan(a_top - aim) <= (1 - 2 HEADROOM)
    tan(fov / 2), fov the camera's vertical field of view."""
    scale = float(getattr(actor, "scale", 1.0))

    def tf(t):
        c = actor.centre()
        e0, e1, e2 = cam.camera.pose[:3, 3].tolist()
        c0, c1, c2 = c.tolist()
        d = math.hypot(c0 - e0, c1 - e1)
        if d < 1e-6:
            return c
        h0, h1, h2 = actor.head().tolist()  # (the eyes stand ahead of the chest)
        top = h2 + SKULL_ABOVE_EYES * scale
        half = math.radians(cam.camera.fov) / 2.0
        a_top = math.atan2(top - e2, max(math.hypot(h0 - e0, h1 - e1), 1e-6))
        aim = max(math.atan2(c2 - e2, d),
                  a_top - math.atan((1.0 - 2.0 * HEADROOM) * math.tan(half)))
        return np.array([c0, c1, e2 + d * math.tan(aim)])
    return tf


def _live_of(b: Bridge, cam):
    return lambda: b.live_camera() == cam.name


def line_of_interest_side(first: str, second: str) -> float:
    """The side of the line of interest that every shot of the pair keeps, for the
    oriented line min(a, b) -> max(a, b): its right (-1), where ``over_shoulder``
    stands for either order (its camera is at ``shoulder * (up x u)``, u from the
    second to the first of the sorted pair) -- so a dialogue's shots never cross it."""
    return -1.0


@primitive(
    P("camera", "camera", "the camera"),
    P("subject", "actor", "the actor framed"),
    P("size", "string", "extreme_close, close, medium_close, medium, medium_long, full, long",
      choices=SHOT_SIZES),
    P("angle", "string", "eye, high (+25 deg) or low (-20 deg)", choices=SHOT_ANGLES),
    P("side", "string", "left, right (35 deg off the subject's facing) or auto",
      choices=SHOT_SIDES),
    P("thirds", "string", "centre, left, right or auto: the head's column (on a third: "
                          "the face's; auto: the third opposite the way the subject "
                          "looks, leaving looking room)", choices=THIRDS),
    group="camera",
    done="at convergence (image error < 0.015); keeps servoing",
    impossible="the subject behind the camera",
)
def shot(b: Bridge, ctx: CallContext, camera, subject, size="medium", angle="eye",
         side="auto", thirds="centre"):
    """frame an actor at a shot size (thesis §5.2.1): the size's two anthropometric
    points on two frame lines and the head on the centre or a third (on a third the
    face -- the eyeballs' middle -- is what sits on the line; `thirds="auto"` picks the
    third opposite the way the subject looks, leaving looking room), held by a visual
    servo (eq 2.6, the subject's motion compensated, eq 2.10-2.11); the camera orbits in
    the null space (eq 2.13) to the `angle` and `side`; an unseen camera is placed at
    once, the live one moves and turns together toward the framing, eased (sizes:
    "Shot grammar" below)"""
    cam = b.camera_agent(camera)
    a = _film_actor(b, subject, "shot subject")
    check_choice(size, SHOT_SIZES)
    check_choice(angle, SHOT_ANGLES)
    check_choice(side, SHOT_SIDES)
    check_choice(thirds, THIRDS)
    task = ShotTask(a, size, angle=angle, side=side, thirds=thirds, live=_live_of(b, cam))
    return b.camera_task(ctx, "shot", cam, task, args=(subject, size, angle))


@primitive(
    P("camera", "camera", "the camera"),
    P("a", "actor", "one actor"),
    P("b", "actor", "the other actor"),
    P("size", "string", "the size of the pair (widened until both heads fit)",
      choices=SHOT_SIZES),
    P("angle", "string", "eye, high or low", choices=SHOT_ANGLES),
    group="camera",
    done="at convergence",
    impossible="as `shot`",
)
def two_shot(br: Bridge, ctx: CallContext, camera, a, b, size="medium", angle="eye"):
    """both actors in one frame: the higher skull and the lower bottom point of the size
    on its lines, the middle of the two heads centred, seen square to their line of
    interest from the side every shot of the pair keeps (the rule of `over_shoulder`);
    the frame widens until both heads are within 38 % of the width from the centre"""
    cam = br.camera_agent(camera)
    _film_actor(br, a, "two_shot actor")
    _film_actor(br, b, "two_shot actor")
    if a == b:
        raise BridgeError(f"two_shot needs two different actors, got {a!r} twice")
    check_choice(size, SHOT_SIZES)
    check_choice(angle, SHOT_ANGLES)
    lo, hi = (a, b) if a <= b else (b, a)
    task = TwoShot(br.actors[lo], br.actors[hi], size, side=line_of_interest_side(lo, hi),
                   angle=angle, live=_live_of(br, cam))
    return br.camera_task(ctx, "two_shot", cam, task, args=(lo, hi, size))


@primitive(
    P("camera", "camera", "the camera"),
    P("actors", "list", "2 to 4 different actors", names="actor"),
    P("size", "string", "the size of the group (widened until every head fits)",
      choices=SHOT_SIZES),
    P("angle", "string", "eye, high or low", choices=SHOT_ANGLES),
    group="camera",
    done="at convergence",
    impossible="as `shot`",
)
def group_shot(br: Bridge, ctx: CallContext, camera, actors, size="medium", angle="eye"):
    """a group framing (issue 8: 2 to 4 actors): as `two_shot` for the group's outermost
    pair -- the two heads farthest apart, whose line is the group's line of interest,
    seen square to it from the side every shot of the pair keeps -- with the highest
    skull and the lowest bottom point of all on the size's lines and the middle of the
    heads' extent centred; the frame widens until every head is within 38 % of the width
    from the centre (recorded as a two-shot of the outermost pair, for the editing
    rules)"""
    cam = br.camera_agent(camera)
    if not isinstance(actors, list):
        raise BridgeError(f"group_shot needs a list of 2 to 4 actors, got {actors!r}")
    if not 2 <= len(actors) <= 4:
        raise BridgeError(f"group_shot frames 2 to 4 actors, got {len(actors)}"
                          + (" (use shot for one)" if len(actors) == 1 else ""))
    for a in actors:
        _film_actor(br, a, "group_shot actor")
    dup = sorted({a for a in actors if actors.count(a) > 1})
    if dup:
        raise BridgeError(f"group_shot needs different actors, got {', '.join(map(repr, dup))}"
                          " more than once")
    check_choice(size, SHOT_SIZES)
    check_choice(angle, SHOT_ANGLES)
    i, j = outermost_pair([br.actors[a] for a in actors])
    lo, hi = sorted((actors[i], actors[j]))
    rest = [a for a in actors if a not in (lo, hi)]
    group = [lo, hi] + rest  # the outermost pair first: the line of interest
    task = GroupShot([br.actors[a] for a in group], size,
                     side=line_of_interest_side(lo, hi), angle=angle, live=_live_of(br, cam))
    return br.camera_task(ctx, "group_shot", cam, task, args=tuple(group) + (size,))


@primitive(
    P("camera", "camera", "the camera cut to"),
    P("force", "bool", "cut at once, even before `film.min_shot` (recorded by the report "
                       "as a forced cut, a rule violation)"),
    group="camera",
    done="—",
    impossible="—",
    handle=(),
)
def cut_to(b: Bridge, ctx: CallContext, camera, force=False):
    """no task (returns none): while the calling machine holds `viewpoint`, `camera` is
    live from the next frame (a cut; as `show`) -- once the current shot is
    `film.min_shot` long, unless `force`"""
    cam = b.camera_agent(camera)
    if not isinstance(force, bool):
        raise BridgeError(f"cut_to force must be true or false, got {force!r}")
    b.shown[ctx.machine] = camera
    b.transitions.pop(camera, None)  # a cut replaces a pending blend into the camera
    if force:
        req = Cut(camera)
        b.handle(ctx, "cut_to", cam, req, args=(camera, "force"))
        b.transitions[camera] = req
    return None


@primitive(
    P("camera", "camera", "a camera; default (\"\"): the live one"),
    group="camera",
    done="at convergence",
    impossible="as `shot`",
)
def master(b: Bridge, ctx: CallContext, camera=""):
    """the master / establishing shot (the default coverage's,
    `@behaviours/coverage.hpts`): none while the camera is on the task of a running
    behaviour (running, or done and still servoing: it keeps it); else -- no task, an
    impossible one, or its behaviour ended -- from where the camera is, a `full`
    two-shot of the story's first two actors, a `long` shot of a lone actor, or -- no
    actor -- the camera turned to the middle of the scene's objects"""
    name = camera or b.live_camera()
    if not name and not b.cameras:
        return None  # no camera to cover with
    cam = b.camera_agent(name)
    owner = next((m for h, _s, _p, _a, m in b.tasks if h is cam.handle), None)
    alive = getattr(b, "machine_alive", lambda name: True)
    if cam.handle is not None and cam.handle.status in (RUNNING, "done") and (
            owner is None or alive(owner)):
        # the camera is on another behaviour's task, running or settled and still
        # servoing (rails, a pursuit, a held shot): not dead air -- it keeps it, shown
        b.shown[ctx.machine] = cam.name
        return None
    names = sorted(b.actors)
    live = _live_of(b, cam)
    if len(names) >= 2:
        lo, hi = names[0], names[1]
        task = TwoShot(b.actors[lo], b.actors[hi], "full",
                       side=line_of_interest_side(lo, hi), live=live)
        return b.camera_task(ctx, "master", cam, task, args=(lo, hi, "full"))
    if names:
        task = ShotTask(b.actors[names[0]], "long", live=live)
        return b.camera_task(ctx, "master", cam, task, args=(names[0], "long"))
    solids = [o for o in b.world.objects.values()
              if o.kind not in ("plane", "marker", "actor")]
    centre = (np.mean([o.aabb().center for o in solids], axis=0) if solids
              else cam.camera.pose[:3, 3] + cam.camera.pose[:3, 2])
    eye = cam.camera.pose[:3, 3].copy()
    return b.camera_task(ctx, "master", cam, S.Placement(lambda t: eye, lambda t: centre))


@primitive(
    P("camera", "camera", "the camera blended to"),
    P("duration", "number", "s of the transition (stretched when the camera's "
                            "`film.accel` needs longer)"),
    group="camera",
    done="at the end of the transition",
    impossible="—",
)
def blend_to(b: Bridge, ctx: CallContext, camera, duration=1.5):
    """an animated transition (recorded as `blend`): while the calling machine holds
    `viewpoint`, the film moves from the live camera's pose to `camera`'s in
    `duration` s (smoothstep of positions, slerp of orientations, both cameras still
    on their tasks), then `camera` is live"""
    cam = b.camera_agent(camera)
    d = b.number(duration, "blend_to duration")
    b.shown[ctx.machine] = camera
    blend = Blend(camera, d)
    h = b.handle(ctx, "blend_to", cam, blend, args=(camera, d))
    b.transitions[camera] = blend
    return h
# --------------------------------------------------------------------------- the fiction's
# Walking through the set, staging, props, sitting, Ink dialogue, the user's face: each
# calls the run's director.scenario_prims.ScenarioPrims (``bridge.scenario``), which
# holds their state and steps their tasks every tick (the engine makes it).


def _s(b: Bridge):
    sc = getattr(b, "scenario", None)
    if sc is None:
        raise BridgeError("this host runs no scenario primitives (engine only)")
    return sc


@primitive(
    P("actor", "actor", "who walks"),
    P("place", "place", "where to: an object (its centre on the floor), an actor, a point"),
    P("facing", "any", "the heading on arrival (degrees) or a place to face; default the "
                       "place's `info.heading`"),
    group="actor",
    done="on arrival, facing the heading",
    impossible="no way there (closed doors, furniture)",
)
def go_to(b: Bridge, ctx: CallContext, actor, place, facing=None):
    """walk along a path planned round the furniture and through doors (A* on an
    occupancy grid of the floors, `director.navigation`), then turn on the spot"""
    return _s(b).p_go_to(ctx, actor, place, facing)


@primitive(
    P("actor", "actor", "who"),
    P("place", "place", "where"),
    P("heading", "number", "degrees; default the place's `info.heading`"),
    group="actor",
    done="— (returns none)",
    impossible="—",
)
def place(b: Bridge, ctx: CallContext, actor, place, heading=None):
    """stage an actor there at once (between scenes, out of shot)"""
    return _s(b).p_place(ctx, actor, place, heading)


@primitive(
    P("actor", "actor", "who"),
    P("obj", "object", "a `graspable` object"),
    P("hand", "string", "`right` or `left`", choices=HANDS),
    group="actor",
    done="held, in the carry pose",
    impossible="out of the arm's reach, or blocked by the joint limits",
)
def pick(b: Bridge, ctx: CallContext, actor, obj, hand="right"):
    """reach the object with a hand-frame position task (`servo.humanoid.reach`), take
    it, bring it to the carry pose; it then follows the hand"""
    return _s(b).p_pick(ctx, actor, obj, check_choice(hand, HANDS))


@primitive(
    P("actor", "actor", "who"),
    P("place", "place", "an object (on its top, the spot nearest the shoulder) or a point"),
    P("hand", "string", "`right` / `left`; default the hand holding something",
      choices=HANDS),
    group="actor",
    done="let go, the arm back at rest (at once when the hand is empty)",
    impossible="the spot out of reach (the object is left on it anyway)",
)
def put_down(b: Bridge, ctx: CallContext, actor, place, hand=None):
    """reach the spot with the held object, let go, arm back to rest"""
    return _s(b).p_put_down(ctx, actor, place,
                            None if hand is None else check_choice(hand, HANDS))


@primitive(
    P("actor", "actor", "who"),
    P("hand", "string", "the hand holding the handset", choices=HANDS),
    group="actor",
    done="at once",
    impossible="the hand holds nothing",
)
def hold_to_ear(b: Bridge, ctx: CallContext, actor, hand=None):
    """the held object (a handset) to the ear of the hand's side"""
    return _s(b).p_hold_to_ear(ctx, actor, None if hand is None else check_choice(hand, HANDS))


@primitive(
    P("actor", "actor", "who"),
    P("seat", "object", "the seat (`info.seat_height`, default its top)"),
    group="actor",
    done="seated (a 1.2 s pose blend)",
    impossible="—",
)
def sit(b: Bridge, ctx: CallContext, actor, seat):
    """a scripted pose blend onto the seat: pelvis over it, thighs level, shins down"""
    return _s(b).p_sit(ctx, actor, seat)


@primitive(
    P("actor", "actor", "who"),
    group="actor",
    done="standing (at once when not seated)",
    impossible="—",
)
def stand(b: Bridge, ctx: CallContext, actor):
    """the sitting blend played back"""
    return _s(b).p_stand(ctx, actor)


@primitive(
    P("actor", "actor", "who"),
    P("distance", "number", "m ahead"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def glance_down(b: Bridge, ctx: CallContext, actor, distance=1.5):
    """gaze on the floor `distance` m ahead (follows the actor as it walks)"""
    return _s(b).p_glance_down(ctx, actor, distance)


@primitive(
    P("actor", "actor", "who"),
    P("obj", "object", "a shelf, a cupboard"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
)
def look_at_random(b: Bridge, ctx: CallContext, actor, obj):
    """gaze on a random point (the run's RNG) of the object's face turned to the actor:
    searching a cupboard (thesis §7.2)"""
    return _s(b).p_look_at_random(ctx, actor, obj)


@primitive(
    P("actor", "actor", "who"),
    P("source", "string", "face boxes: a .jsonl file, `-` (stdin), a video, `webcam:N`"),
    P("camera", "camera", "the story camera standing for the user camera"),
    group="actor",
    done="at convergence",
    impossible="as `look_at_point`",
    handle=TASK + ("lost",),
)
def look_at_face(b: Bridge, ctx: CallContext, actor, source, camera):
    """gaze on the user's face (`director.face_input`): boxes carried into the world by
    the user camera, re-registered between detections; `h.lost`: no box for 1 s"""
    return _s(b).p_look_at_face(ctx, actor, source, camera)


@primitive(
    P("knot", "string", "a knot of the story's Ink dialogue", names="knot"),
    group="object",
    done="after the last line",
    impossible="—",
    handle=TASK + ("ending", "knot"),
)
def say(b: Bridge, ctx: CallContext, knot):
    """play an Ink knot (`director.ink_dialogue`): each line posts the event
    `line(speaker, text, look, shot, duration)` as it starts; `h.ending` is the knot's
    `#ending` tag"""
    return _s(b).p_say(ctx, knot)


@primitive(
    P("name", "string", "an Ink variable"),
    group="object",
    done="— (returns its value)",
    impossible="—",
)
def ink_get(b: Bridge, ctx: CallContext, name):
    """read a variable of the story's Ink dialogue"""
    return _s(b).p_ink_get(ctx, name)


@primitive(
    P("name", "string", "an Ink variable"),
    P("value", "any", "its new value"),
    group="object",
    done="— (returns the value)",
    impossible="—",
)
def ink_set(b: Bridge, ctx: CallContext, name, value):
    """write a variable of the story's Ink dialogue"""
    return _s(b).p_ink_set(ctx, name, value)
