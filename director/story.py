"""Story scripts: one YAML file declaring a scene, its actors, cameras and behaviours.

The format is documented in ``stories/README.md`` (with a complete example);
this module is its reference.  :func:`load_story` reads a file and returns a
:class:`Story` (plain dataclasses), or raises :class:`StoryError` listing
**every** mistake found, each as ``story.yaml:LINE: message`` -- unknown keys
(with "did you mean"), wrong types or ranges, missing files, unknown names (a
camera, actor or object referenced but not declared), paths escaping the
story's folder.  A user never sees a traceback for a mistake in a story.

Safety: the file is read with PyYAML's **SafeLoader** only (no Python tags, no
code): ``yaml.compose`` builds the node tree -- whose marks give the line
numbers -- and SafeLoader's own constructor turns scalars into values.  Every
file a story names (paintings, meshes, behaviour files) must lie inside the
story's folder (after resolving ``..`` and symbolic links), so a story from a
stranger cannot read anything else; the one exception is the project's own
behaviour library, named with the prefix ``@behaviours/`` (``stories/behaviours``).

Units: metres, seconds, degrees for angles (``fov``, ``rotation``,
``heading``, spot cones), colours as 3 or 4 numbers in [0, 1].
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from director.errors import DirectorError
from director.primitives import name_kinds
from hpts.analysis import machine_name_params, machine_resources
from hpts.compiler import compile_files
from hpts.diagnostics import CompileError
from servo.humanoid.eyelids import PRESETS

FORMAT_VERSION = 1
MAX_BYTES = 2_000_000
MAX_TICKS = 10_000_000
LIBRARY_PREFIX = "@behaviours/"
LIBRARY_DIR = Path(__file__).resolve().parents[1] / "stories" / "behaviours"
IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp"}
MESH_SUFFIXES = {".gltf", ".glb", ".obj", ".stl", ".ply", ".off"}
OBJECT_TYPES = ("box", "sphere", "cylinder", "plane", "painting", "text", "mesh")
LIGHT_TYPES = ("directional", "point", "spot")
ACTOR_MODELS = ("human",)


# --------------------------------------------------------------------------- errors


@dataclass(frozen=True, order=True)
class Problem:
    """One mistake in a story: where (file, 1-based line) and what."""

    line: int
    message: str
    file: str = ""

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.message}"


class StoryError(DirectorError):
    """A story with mistakes; ``problems`` lists all of them, in line order."""

    def __init__(self, problems: list[Problem]):
        self.problems = sorted(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


# --------------------------------------------------------------------------- model


@dataclass
class PathSpec:
    """Keys of a Kochanek--Bartels motion; ``times`` are absolute seconds."""

    points: list[tuple[float, ...]]
    times: list[float]
    tension: float = 0.0
    continuity: float = 0.0
    bias: float = 0.0
    loop: bool = False
    line: int = 0


@dataclass
class ObjectSpec:
    name: str
    type: str
    line: int
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] | None = None  # roll, pitch, yaw (deg)
    facing: tuple[float, float, float] | None = None
    color: tuple[float, float, float, float] | None = None  # None: grey; a text panel: black
    size: tuple[float, ...] | None = None  # box (3), plane (2)
    radius: float | None = None
    height: float | None = None  # cylinder, painting/text (None: from the image)
    width: float | None = None  # painting, text
    image: Path | None = None
    text: str | None = None
    text_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    font_size: int = 64
    file: Path | None = None
    scale: float = 1.0
    faces: int = 5000
    hidden: bool = False
    info: dict[str, Any] = field(default_factory=dict)
    path: PathSpec | None = None


@dataclass
class LightSpec:
    name: str
    type: str
    line: int
    position: tuple[float, float, float] | None = None  # None: (0, 0, 3), or the camera's
    direction: tuple[float, float, float] | None = None
    look_at: tuple[float, float, float] | None = None
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 3.0
    inner_cone: float = 0.0
    outer_cone: float = 45.0
    bound_to: str | None = None


@dataclass
class CameraSpec:
    name: str
    line: int
    position: tuple[float, float, float]
    look_at: tuple[float, float, float] | None = None
    rotation: tuple[float, float, float] | None = None
    fov: float = 60.0
    size: tuple[int, int] | None = None


@dataclass
class ActorSpec:
    name: str
    line: int
    model: str = "human"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading: float = 0.0
    eyelids: float | str = "open"
    blink_rate: float = 17.0
    params: dict[str, Any] = field(default_factory=dict)


@dataclass
class BehaviourSpec:
    name: str
    line: int
    file: Path
    machine: str
    agent: str | None = None
    args: dict[str, Any] = field(default_factory=dict)
    priority: float | None = None  # None: the machine's own priority
    start: float = 0.0


@dataclass
class ResourceSpec:
    name: str
    line: int
    per: str | None = None  # None: one shared resource; "actor" / "camera": one each
    initial: str | None = None


@dataclass
class TimelineEntry:
    at: float
    line: int
    event: str | None = None
    args: dict[str, Any] = field(default_factory=dict)
    move: str | None = None
    path: PathSpec | None = None


@dataclass
class InteractiveEvent:
    event: str
    line: int
    help: str = ""


@dataclass
class RenderSettings:
    width: int = 640
    height: int = 360
    fps: float = 25.0
    shadows: bool = False


@dataclass
class Story:
    """A validated story (see ``stories/README.md``)."""

    file: Path
    folder: Path
    source: str
    title: str = ""
    description: str = ""
    version: int = FORMAT_VERSION
    duration: float = 10.0
    dt: float = 0.04
    seed: int = 0
    render: RenderSettings = field(default_factory=RenderSettings)
    background: tuple[float, float, float] = (0.1, 0.1, 0.12)
    ambient: tuple[float, float, float] = (0.3, 0.3, 0.3)
    objects: list[ObjectSpec] = field(default_factory=list)
    lights: list[LightSpec] = field(default_factory=list)
    cameras: list[CameraSpec] = field(default_factory=list)
    actors: list[ActorSpec] = field(default_factory=list)
    behaviours: list[BehaviourSpec] = field(default_factory=list)
    resources: list[ResourceSpec] = field(default_factory=list)
    timeline: list[TimelineEntry] = field(default_factory=list)
    interactive: list[InteractiveEvent] = field(default_factory=list)

    @property
    def ticks(self) -> int:
        """Number of simulation ticks: round(duration / dt)."""
        return int(round(self.duration / self.dt))

    def resource_names(self) -> list[str]:
        """Concrete resource names: shared ones as is, per-actor/camera ones as
        ``NAME.RESOURCE`` (e.g. ``visitor.vision``)."""
        out = []
        for r in self.resources:
            if r.per is None:
                out.append(r.name)
            else:
                owners = self.actors if r.per == "actor" else self.cameras
                out.extend(f"{o.name}.{r.name}" for o in owners)
        return out


# --------------------------------------------------------------------------- YAML nodes


@dataclass
class Node:
    """A YAML value with its 1-based line: ``value`` is a dict of Nodes for a
    mapping, a list of Nodes for a sequence, a Python scalar otherwise."""

    kind: str  # "map" | "seq" | "scalar"
    value: Any
    line: int

    def plain(self) -> Any:
        if self.kind == "map":
            return {k: v.plain() for k, v in self.value.items()}
        if self.kind == "seq":
            return [v.plain() for v in self.value]
        return self.value


def compose(text: str, problems: list[Problem], file: str) -> Node | None:
    """Parse YAML text into a :class:`Node` tree with SafeLoader (safe tags only)."""
    from director.safe_yaml import YamlBudgetError, check_budget

    loader = None
    try:
        # the budget first (director.safe_yaml): nodes after alias expansion, depth,
        # number literals -- so the tree below is small and shallow
        check_budget(text)
        loader = yaml.SafeLoader(text)  # its reader already refuses control characters
        root = loader.get_single_node()
        if root is None:
            problems.append(Problem(1, "the file is empty", file))
            return None
        return _convert(root, loader, problems, file, {}, set())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        what = " ".join(s for s in (exc.context, exc.problem) if s)
        problems.append(Problem(line, f"not valid YAML: {what}", file))
    except yaml.YAMLError as exc:
        problems.append(Problem(1, f"not valid YAML: {exc}", file))
    except YamlBudgetError as exc:
        problems.append(Problem(exc.line, exc.message, file))
    except (RecursionError, ValueError, OverflowError) as exc:  # a value PyYAML cannot build
        problems.append(Problem(1, f"not valid YAML: {type(exc).__name__}", file))
    finally:
        if loader is not None:
            loader.dispose()
    return None


def _bad_value(exc: Exception) -> str:
    if isinstance(exc, yaml.constructor.ConstructorError):
        return str(exc.problem)
    text = str(exc) or type(exc).__name__
    return text if len(text) <= 100 else text[:97] + "..."


def _convert(node, loader, problems, file, memo, active) -> Node | None:
    key = id(node)
    if key in memo:
        return memo[key]
    if key in active:
        problems.append(Problem(node.start_mark.line + 1, "recursive YAML alias", file))
        return None
    line = node.start_mark.line + 1
    active.add(key)
    try:
        if isinstance(node, yaml.MappingNode):
            loader.flatten_mapping(node)  # merge keys (<<)
            out: dict[str, Node] = {}
            for knode, vnode in node.value:
                kline = knode.start_mark.line + 1
                if not isinstance(knode, yaml.ScalarNode):
                    problems.append(Problem(kline, "a key must be a plain name", file))
                    continue
                try:
                    k = loader.construct_object(knode)
                except (yaml.constructor.ConstructorError, ValueError, IndexError,
                        OverflowError, TypeError) as exc:  # `!!int "" : x`, `!!float x: 1`
                    problems.append(Problem(kline, f"bad key: {_bad_value(exc)}", file))
                    continue
                if not isinstance(k, str):
                    k = str(k)
                if k in out:
                    problems.append(Problem(kline, f"duplicate key '{k}' (first at line "
                                                   f"{out[k].key_line})", file))
                    continue
                v = _convert(vnode, loader, problems, file, memo, active)
                if v is not None:
                    v.key_line = kline  # type: ignore[attr-defined]
                    out[k] = v
            res = Node("map", out, line)
        elif isinstance(node, yaml.SequenceNode):
            items = [_convert(n, loader, problems, file, memo, active) for n in node.value]
            res = Node("seq", [i for i in items if i is not None], line)
        else:
            try:
                res = Node("scalar", loader.construct_object(node), line)
            except (yaml.constructor.ConstructorError, ValueError, IndexError, OverflowError,
                    TypeError) as exc:  # a tag its text does not fit: `!!float text`
                problems.append(Problem(line, f"bad value: {_bad_value(exc)}", file))
                return None
    finally:
        active.discard(key)
    memo[key] = res
    return res


# --------------------------------------------------------------------------- checking


def _did_you_mean(word: str, choices) -> str:
    m = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean '{m[0]}'?)" if m else ""


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return f"the text {v!r}" if len(v) < 40 else "a text"
    if v is None:
        return "nothing"
    return type(v).__name__


class _Checker:
    """Collects problems while reading Nodes into plain values."""

    def __init__(self, file: str, folder: Path, library: Path):
        self.file = file
        self.folder = folder.resolve()
        self.library = library.resolve()
        self.problems: list[Problem] = []
        self.declared: list[tuple[str, str, int]] = []  # (kind, name, line), even if invalid

    def declare(self, kind: str, name: str, line: int) -> None:
        self.declared.append((kind, name, line))

    def err(self, where: Node | int, message: str) -> None:
        line = where.line if isinstance(where, Node) else int(where)
        self.problems.append(Problem(line, message, self.file))

    # -- structure ---------------------------------------------------------
    def mapping(self, node: Node, what: str, allowed, required=()) -> dict[str, Node] | None:
        if node.kind != "map":
            self.err(node, f"{what}: expected a mapping of keys, got {self._got(node)}")
            return None
        for k, v in node.value.items():
            if k not in allowed:
                self.err(v.key_line, f"{what}: unknown key '{k}'{_did_you_mean(k, allowed)}")
        for k in required:
            if k not in node.value:
                self.err(node, f"{what}: missing key '{k}'")
        return {k: v for k, v in node.value.items() if k in allowed}

    def sequence(self, node: Node, what: str) -> list[Node]:
        if node.kind != "seq":
            self.err(node, f"{what}: expected a list, got {self._got(node)}")
            return []
        return node.value

    @staticmethod
    def _got(node: Node) -> str:
        if node.kind == "map":
            return "a mapping"
        if node.kind == "seq":
            return "a list"
        return _type_name(node.value)

    # -- scalars -----------------------------------------------------------
    def number(self, node: Node, what: str, lo=None, hi=None, positive=False) -> float | None:
        v = node.value if node.kind == "scalar" else None
        if node.kind != "scalar" or isinstance(v, bool) or not isinstance(v, (int, float)):
            self.err(node, f"{what}: expected a number, got {self._got(node)}")
            return None
        v = float(v)
        if not math.isfinite(v):
            self.err(node, f"{what}: must be a finite number")
            return None
        if positive and v <= 0:
            self.err(node, f"{what}: must be > 0, got {v:g}")
            return None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            rng = f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
            self.err(node, f"{what}: must be in {rng}, got {v:g}")
            return None
        return v

    def integer(self, node: Node, what: str, lo=None, hi=None) -> int | None:
        v = node.value if node.kind == "scalar" else None
        if node.kind != "scalar" or isinstance(v, bool) or not isinstance(v, int):
            self.err(node, f"{what}: expected a whole number, got {self._got(node)}")
            return None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            self.err(node, f"{what}: must be in [{lo}, {hi}], got {v}")
            return None
        return int(v)

    def string(self, node: Node, what: str) -> str | None:
        if node.kind != "scalar" or not isinstance(node.value, str) or not node.value.strip():
            self.err(node, f"{what}: expected a text, got {self._got(node)}")
            return None
        return node.value

    def name(self, node: Node, what: str) -> str | None:
        s = self.string(node, what)
        if s is None:
            return None
        from director.limits import control_character

        bad = control_character(s)
        if bad is not None:
            self.err(node, f"{what}: {s[:40]!r} holds the control character {bad}; a name "
                           "cannot")
            return None
        if len(s) > 200:
            self.err(node, f"{what}: a name is at most 200 characters")
            return None
        if any(c in s for c in " \t\n/\\:") or s.startswith("@"):
            self.err(node, f"{what}: '{s}' is not a valid name (no spaces, '/', '\\', ':')")
            return None
        return s

    def boolean(self, node: Node, what: str) -> bool | None:
        if node.kind != "scalar" or not isinstance(node.value, bool):
            self.err(node, f"{what}: expected true or false, got {self._got(node)}")
            return None
        return node.value

    def vector(self, node: Node, what: str, n: int | tuple[int, ...], lo=None, hi=None,
               nonzero=False) -> tuple[float, ...] | None:
        sizes = (n,) if isinstance(n, int) else n
        label = " or ".join(str(s) for s in sizes)
        if node.kind != "seq" or len(node.value) not in sizes:
            self.err(node, f"{what}: expected a list of {label} numbers, got {self._got(node)}"
                     + (f" of {len(node.value)}" if node.kind == "seq" else ""))
            return None
        vals = [self.number(x, what, lo, hi) for x in node.value]
        if any(v is None for v in vals):
            return None
        if nonzero and all(v == 0 for v in vals):
            self.err(node, f"{what}: must not be the zero vector")
            return None
        return tuple(vals)  # type: ignore[arg-type]

    def color(self, node: Node, what: str) -> tuple[float, ...] | None:
        c = self.vector(node, what, (3, 4), 0.0, 1.0)
        if c is None:
            return None
        return c if len(c) == 4 else (*c, 1.0)

    # -- files -------------------------------------------------------------
    def path(self, node: Node, what: str, suffixes=None, library_ok=False) -> Path | None:
        s = self.string(node, what)
        if s is None:
            return None
        base = self.folder
        rel = s
        if s.startswith(LIBRARY_PREFIX):
            if not library_ok:
                self.err(node, f"{what}: '{LIBRARY_PREFIX}' names behaviour files only")
                return None
            base, rel = self.library, s[len(LIBRARY_PREFIX):]
        from director import safe_io

        why = safe_io.name_problem(rel)
        if why is not None:
            self.err(node, f"{what}: {s[:60]!r}: {why}")
            return None
        if Path(rel).is_absolute() or rel.startswith("~"):
            self.err(node, f"{what}: '{s}' must be a path relative to the story's folder")
            return None
        try:
            full = (base / rel).resolve()
        except (OSError, RuntimeError) as exc:  # a symbolic-link loop
            self.err(node, f"{what}: '{s}' cannot be resolved ({exc})")
            return None
        if not full.is_relative_to(base):
            where = "the behaviour library" if base == self.library else "the story's folder"
            self.err(node, f"{what}: '{s}' is outside {where}; a story may only read "
                           f"files inside it")
            return None
        why = safe_io.regular_problem(full)  # never opens it: a FIFO cannot block us
        if why == "no such file":
            near = ""
            if full.parent.is_dir():
                near = _did_you_mean(full.name, [p.name for p in full.parent.iterdir()])
            self.err(node, f"{what}: file '{s}' not found{near}")
            return None
        if why is not None:
            self.err(node, f"{what}: '{s}' {why}" if why.startswith("is ") else
                     f"{what}: '{s}': {why}")
            return None
        if suffixes is not None and full.suffix.lower() not in suffixes:
            self.err(node, f"{what}: '{s}' should be one of {', '.join(sorted(suffixes))}")
            return None
        return full


# --------------------------------------------------------------------------- sections

TOP_KEYS = ("version", "title", "description", "duration", "dt", "seed", "render", "scene",
            "actors", "cameras", "behaviours", "resources", "timeline", "interactive")
SCENE_KEYS = ("background", "ambient", "objects", "lights")
RENDER_KEYS = ("width", "height", "fps", "shadows")
COMMON_OBJECT_KEYS = ("name", "type", "position", "rotation", "facing", "color", "hidden",
                      "info", "path")
OBJECT_KEYS = {
    "box": ("size",),
    "sphere": ("radius",),
    "cylinder": ("radius", "height"),
    "plane": ("size",),
    "painting": ("image", "width", "height"),
    "text": ("text", "width", "height", "font_size", "text_color"),
    "mesh": ("file", "scale", "faces"),
}
PATH_KEYS = ("points", "times", "duration", "tension", "continuity", "bias", "loop")
LIGHT_KEYS = ("name", "type", "position", "direction", "look_at", "color", "intensity",
              "inner_cone", "outer_cone", "bound_to")
CAMERA_KEYS = ("name", "position", "look_at", "rotation", "fov", "size")
ACTOR_KEYS = ("name", "model", "position", "heading", "eyelids", "blink_rate", "params")
BEHAVIOUR_KEYS = ("name", "file", "machine", "agent", "args", "priority", "start")
RESOURCE_KEYS = ("name", "per", "initial")
TIMELINE_KEYS = ("at", "event", "args", "move", "path")
INTERACTIVE_KEYS = ("event", "help")


def _path_spec(ck: _Checker, node: Node, what: str, t0: float) -> PathSpec | None:
    m = ck.mapping(node, what, PATH_KEYS, required=("points",))
    if m is None or "points" not in m:
        return None
    pts_nodes = ck.sequence(m["points"], f"{what}.points")
    pts = [ck.vector(p, f"{what}.points", 3) for p in pts_nodes]
    if any(p is None for p in pts):
        return None
    if len(pts) < 2:
        ck.err(m["points"], f"{what}.points: a path needs at least 2 points")
        return None
    loop = ck.boolean(m["loop"], f"{what}.loop") if "loop" in m else False
    if "times" in m and "duration" in m:
        ck.err(m["duration"], f"{what}: give either 'times' or 'duration', not both")
        return None
    if "times" in m:
        times = ck.vector(m["times"], f"{what}.times", len(pts), lo=0.0)
        if times is None:
            return None
        if any(b <= a for a, b in zip(times, times[1:])):
            ck.err(m["times"], f"{what}.times: must be strictly increasing")
            return None
        times = [t0 + t for t in times]
    elif "duration" in m:
        dur = ck.number(m["duration"], f"{what}.duration", positive=True)
        if dur is None:
            return None
        n_seg = len(pts) if loop else len(pts) - 1
        step = dur / n_seg
        times = [t0 + i * step for i in range(len(pts))]
    else:
        ck.err(node, f"{what}: missing 'times' (one per point) or 'duration'")
        return None
    tcb = {}
    for k in ("tension", "continuity", "bias"):
        tcb[k] = ck.number(m[k], f"{what}.{k}", -1.0, 1.0) if k in m else 0.0
        if tcb[k] is None:
            return None
    if loop is None:
        return None
    return PathSpec([tuple(p) for p in pts], list(times), line=node.line, loop=loop,
                    **tcb)  # type: ignore[arg-type]


def _object(ck: _Checker, node: Node, i: int) -> ObjectSpec | None:
    what = f"scene.objects[{i}]"
    if node.kind != "map":
        ck.mapping(node, what, ())
        return None
    typ_node = node.value.get("type")
    typ = ck.string(typ_node, f"{what}.type") if typ_node is not None else None
    if typ is not None and typ not in OBJECT_TYPES:
        ck.err(typ_node, f"{what}.type: unknown object type '{typ}'"
                         f"{_did_you_mean(typ, OBJECT_TYPES)}; one of {', '.join(OBJECT_TYPES)}")
        typ = None
    allowed = COMMON_OBJECT_KEYS + (OBJECT_KEYS[typ] if typ else
                                    tuple(k for ks in OBJECT_KEYS.values() for k in ks))
    m = ck.mapping(node, what, allowed, required=("name", "type"))
    if m is None or "name" not in m:
        return None
    name = ck.name(m["name"], f"{what}.name")
    if name is not None:
        ck.declare("object", name, node.line)
    if name is None or typ is None:
        return None
    what = f"object '{name}'"
    spec = ObjectSpec(name=name, type=typ, line=node.line)
    ok = True

    def get(key, fn, *a, **kw):
        nonlocal ok
        if key not in m:
            return None
        v = fn(m[key], f"{what}.{key}", *a, **kw)
        ok = ok and v is not None
        return v

    spec.position = get("position", ck.vector, 3) or spec.position
    spec.rotation = get("rotation", ck.vector, 3)
    spec.facing = get("facing", ck.vector, 3, nonzero=True)
    if "rotation" in m and "facing" in m:
        ck.err(m["facing"], f"{what}: give either 'rotation' or 'facing', not both")
        ok = False
    spec.color = get("color", ck.color) or spec.color
    spec.hidden = bool(get("hidden", ck.boolean))
    if "info" in m:
        if m["info"].kind != "map":
            ck.err(m["info"], f"{what}.info: expected a mapping")
            ok = False
        else:
            spec.info = m["info"].plain()
            ok = _finite(ck, m["info"], f"{what}.info") and ok
    if "path" in m:
        spec.path = _path_spec(ck, m["path"], f"{what}.path", 0.0)
        ok = ok and spec.path is not None

    def need(key):
        nonlocal ok
        if key not in m:
            ck.err(node, f"{what}: a {typ} needs '{key}'")
            ok = False

    if typ == "box":
        need("size")
        spec.size = get("size", ck.vector, 3, lo=1e-6)
    elif typ == "plane":
        need("size")
        spec.size = get("size", ck.vector, 2, lo=1e-6)
    elif typ == "sphere":
        need("radius")
        spec.radius = get("radius", ck.number, positive=True)
    elif typ == "cylinder":
        need("radius")
        need("height")
        spec.radius = get("radius", ck.number, positive=True)
        spec.height = get("height", ck.number, positive=True)
    elif typ == "painting":
        need("image")
        need("width")
        spec.image = get("image", ck.path, IMAGE_SUFFIXES)
        spec.width = get("width", ck.number, positive=True)
        spec.height = get("height", ck.number, positive=True)
        if spec.image is not None:
            _check_image(ck, m["image"], spec.image, f"{what}.image")
    elif typ == "text":
        need("text")
        need("width")
        spec.text = get("text", ck.string)
        spec.width = get("width", ck.number, positive=True)
        spec.height = get("height", ck.number, positive=True)
        spec.font_size = get("font_size", ck.integer, 6, 512) or spec.font_size
        spec.text_color = get("text_color", ck.color) or spec.text_color
        if spec.text is not None:  # the texture's size, measured before it is ever drawn
            from director.limits import BudgetError, text_panel_size

            try:
                text_panel_size(spec.text, spec.font_size)
            except BudgetError as exc:
                ck.err(m["text"], f"{what}.text: {exc}")
                ok = False
    elif typ == "mesh":
        need("file")
        spec.file = get("file", ck.path, MESH_SUFFIXES)
        spec.scale = get("scale", ck.number, positive=True) or spec.scale
        spec.faces = get("faces", ck.integer, 4, 2_000_000) or spec.faces
    return spec if ok else None


def _finite(ck: _Checker, node: Node, what: str) -> bool:
    """False (and a problem at the value's line) when the free data under ``node`` (the
    ``info``, ``params`` or ``args`` handed to behaviours) holds NaN or an infinity: it
    would fail at run time, seconds later and far from its line."""
    stack, seen = [(node, what)], set()
    while stack:
        n, at = stack.pop()
        if id(n) in seen:  # an alias: checked once
            continue
        seen.add(id(n))
        if n.kind == "scalar":
            if isinstance(n.value, float) and not math.isfinite(n.value):
                ck.err(n, f"{at}: NaN or infinity ({n.value}) cannot be passed to a behaviour")
                return False
        elif n.kind == "map":
            stack.extend((v, f"{at}.{k}") for k, v in reversed(list(n.value.items())))
        else:
            stack.extend((v, f"{at}[{i}]") for i, v in reversed(list(enumerate(n.value))))
    return True


def _check_image(ck: _Checker, node: Node, path: Path, what: str) -> None:
    """A readable image within the pixel budget, read from its header only
    (:func:`director.limits.image_size`: a decompression bomb is refused unread)."""
    from director.limits import BudgetError, image_size

    try:
        image_size(path)
    except (BudgetError, OSError) as exc:
        ck.err(node, f"{what}: {exc}")


def _light(ck: _Checker, node: Node, i: int) -> LightSpec | None:
    what = f"scene.lights[{i}]"
    m = ck.mapping(node, what, LIGHT_KEYS, required=("name", "type"))
    if m is None or "name" not in m or "type" not in m:
        return None
    name = ck.name(m["name"], f"{what}.name")
    typ = ck.string(m["type"], f"{what}.type")
    if typ is not None and typ not in LIGHT_TYPES:
        ck.err(m["type"], f"{what}.type: unknown light type '{typ}'"
                          f"{_did_you_mean(typ, LIGHT_TYPES)}; one of {', '.join(LIGHT_TYPES)}")
        typ = None
    if name is not None:
        ck.declare("light", name, node.line)
    if name is None or typ is None:
        return None
    what = f"light '{name}'"
    spec = LightSpec(name=name, type=typ, line=node.line)
    ok = True
    if "position" in m:
        spec.position = ck.vector(m["position"], f"{what}.position", 3) or spec.position
    if "direction" in m:
        spec.direction = ck.vector(m["direction"], f"{what}.direction", 3, nonzero=True)
        ok = ok and spec.direction is not None
    if "look_at" in m:
        spec.look_at = ck.vector(m["look_at"], f"{what}.look_at", 3)
        ok = ok and spec.look_at is not None
    if spec.direction is not None and spec.look_at is not None:
        ck.err(m["look_at"], f"{what}: give either 'direction' or 'look_at', not both")
        ok = False
    if spec.look_at is not None and spec.look_at == (spec.position or (0.0, 0.0, 3.0)):
        ck.err(m["look_at"], f"{what}.look_at: is the light's own position")
        ok = False
    if "color" in m:
        c = ck.color(m["color"], f"{what}.color")
        spec.color = c[:3] if c else spec.color
    if "intensity" in m:
        spec.intensity = ck.number(m["intensity"], f"{what}.intensity", lo=0.0) or 0.0
    for k in ("inner_cone", "outer_cone"):
        if k in m:
            v = ck.number(m[k], f"{what}.{k}", 0.0, 90.0)
            ok = ok and v is not None
            setattr(spec, k, v if v is not None else getattr(spec, k))
    if spec.inner_cone > spec.outer_cone:
        ck.err(node, f"{what}: inner_cone must not exceed outer_cone")
        ok = False
    if "bound_to" in m:
        spec.bound_to = ck.name(m["bound_to"], f"{what}.bound_to")
        spec.bound_to_line = m["bound_to"].line  # type: ignore[attr-defined]
    return spec if ok else None


def _camera(ck: _Checker, node: Node, i: int) -> CameraSpec | None:
    what = f"cameras[{i}]"
    m = ck.mapping(node, what, CAMERA_KEYS, required=("name", "position"))
    if m is None or "name" not in m or "position" not in m:
        return None
    name = ck.name(m["name"], f"{what}.name")
    if name is None:
        return None
    ck.declare("camera", name, node.line)
    what = f"camera '{name}'"
    pos = ck.vector(m["position"], f"{what}.position", 3)
    if pos is None:
        return None
    spec = CameraSpec(name=name, line=node.line, position=pos)
    ok = True
    if "look_at" in m:
        spec.look_at = ck.vector(m["look_at"], f"{what}.look_at", 3)
        ok = ok and spec.look_at is not None
        if spec.look_at is not None and spec.look_at == pos:
            ck.err(m["look_at"], f"{what}.look_at: is the camera's own position")
            ok = False
    if "rotation" in m:
        spec.rotation = ck.vector(m["rotation"], f"{what}.rotation", 3)
        ok = ok and spec.rotation is not None
    if "look_at" in m and "rotation" in m:
        ck.err(m["rotation"], f"{what}: give either 'look_at' or 'rotation', not both")
        ok = False
    if "fov" in m:
        fov = ck.number(m["fov"], f"{what}.fov", 1.0, 179.0)
        ok = ok and fov is not None
        spec.fov = fov if fov is not None else spec.fov
    if "size" in m:
        s = m["size"]
        if s.kind != "seq" or len(s.value) != 2:
            ck.err(s, f"{what}.size: expected [width, height] in pixels")
            ok = False
        else:
            wh = [ck.integer(x, f"{what}.size", 8, 8192) for x in s.value]
            ok = ok and None not in wh
            spec.size = tuple(wh) if None not in wh else None  # type: ignore[assignment]
    return spec if ok else None


def _actor(ck: _Checker, node: Node, i: int) -> ActorSpec | None:
    what = f"actors[{i}]"
    m = ck.mapping(node, what, ACTOR_KEYS, required=("name",))
    if m is None or "name" not in m:
        return None
    name = ck.name(m["name"], f"{what}.name")
    if name is None:
        return None
    ck.declare("actor", name, node.line)
    what = f"actor '{name}'"
    spec = ActorSpec(name=name, line=node.line)
    ok = True
    if "model" in m:
        model = ck.string(m["model"], f"{what}.model")
        if model is not None and model not in ACTOR_MODELS:
            ck.err(m["model"], f"{what}.model: unknown model '{model}'"
                               f"{_did_you_mean(model, ACTOR_MODELS)}; one of "
                               f"{', '.join(ACTOR_MODELS)}")
            model = None
        ok = ok and model is not None
        spec.model = model or spec.model
    if "position" in m:
        p = ck.vector(m["position"], f"{what}.position", (2, 3))
        ok = ok and p is not None
        if p is not None:
            spec.position = (p[0], p[1], p[2] if len(p) == 3 else 0.0)
    if "heading" in m:
        h = ck.number(m["heading"], f"{what}.heading")
        ok = ok and h is not None
        spec.heading = h if h is not None else 0.0
    if "eyelids" in m:
        e = m["eyelids"]
        if e.kind == "scalar" and isinstance(e.value, str):
            if e.value not in PRESETS:
                ck.err(e, f"{what}.eyelids: unknown preset '{e.value}'"
                          f"{_did_you_mean(e.value, PRESETS)}; one of {', '.join(PRESETS)} "
                          f"or a level in [0, 1]")
                ok = False
            else:
                spec.eyelids = e.value
        else:
            v = ck.number(e, f"{what}.eyelids", 0.0, 1.0)
            ok = ok and v is not None
            spec.eyelids = v if v is not None else spec.eyelids
    if "blink_rate" in m:
        v = ck.number(m["blink_rate"], f"{what}.blink_rate", 0.0, 120.0)
        ok = ok and v is not None
        spec.blink_rate = v if v is not None else spec.blink_rate
    if "params" in m:
        p = m["params"]
        if p.kind != "map":
            ck.err(p, f"{what}.params: expected a mapping of parameter: value")
            ok = False
        else:
            for k, v in p.value.items():
                if v.kind != "scalar" or v.value is None:
                    ck.err(v, f"{what}.params.{k}: expected a number, text or boolean")
                    ok = False
            spec.params = p.plain()
            ok = _finite(ck, p, f"{what}.params") and ok
    return spec if ok else None


def _behaviour(ck: _Checker, node: Node, i: int) -> BehaviourSpec | None:
    what = f"behaviours[{i}]"
    m = ck.mapping(node, what, BEHAVIOUR_KEYS, required=("file", "machine"))
    if m is None or "file" not in m or "machine" not in m:
        return None
    machine = ck.string(m["machine"], f"{what}.machine")
    name = ck.name(m["name"], f"{what}.name") if "name" in m else machine
    f = ck.path(m["file"], f"{what}.file", {".hpts"}, library_ok=True)
    if machine is None or name is None or f is None:
        return None
    spec = BehaviourSpec(name=name, line=node.line, file=f, machine=machine)
    what = f"behaviour '{name}'"
    ok = True
    if "agent" in m:
        spec.agent = ck.name(m["agent"], f"{what}.agent")
        spec.agent_line = m["agent"].line  # type: ignore[attr-defined]
        ok = ok and spec.agent is not None
    if "args" in m:
        if m["args"].kind != "map":
            ck.err(m["args"], f"{what}.args: expected a mapping of argument: value")
            ok = False
        else:
            spec.args = m["args"].plain()
            ok = _finite(ck, m["args"], f"{what}.args") and ok
            spec.arg_nodes = dict(m["args"].value)  # type: ignore[attr-defined]
    if "priority" in m:
        v = ck.number(m["priority"], f"{what}.priority")
        ok = ok and v is not None
        spec.priority = v
    if "start" in m:
        v = ck.number(m["start"], f"{what}.start", lo=0.0)
        ok = ok and v is not None
        spec.start = v if v is not None else 0.0
    return spec if ok else None


def _resource(ck: _Checker, node: Node, i: int) -> ResourceSpec | None:
    what = f"resources[{i}]"
    if node.kind == "scalar":
        n = ck.name(node, what)
        return ResourceSpec(n, node.line) if n else None
    m = ck.mapping(node, what, RESOURCE_KEYS, required=("name",))
    if m is None or "name" not in m:
        return None
    name = ck.name(m["name"], f"{what}.name")
    if name is None:
        return None
    spec = ResourceSpec(name, node.line)
    if "per" in m:
        per = ck.string(m["per"], f"resource '{name}'.per")
        if per not in ("actor", "camera"):
            if per is not None:
                ck.err(m["per"], f"resource '{name}'.per: must be 'actor' or 'camera'"
                                 f"{_did_you_mean(per, ('actor', 'camera'))}")
            return None
        spec.per = per
    if "initial" in m:
        spec.initial = ck.name(m["initial"], f"resource '{name}'.initial")
        spec.initial_line = m["initial"].line  # type: ignore[attr-defined]
        if spec.initial is None:
            return None
        if spec.per is not None:
            ck.err(m["initial"], f"resource '{name}': 'initial' is for shared resources only")
            return None
    return spec


def _timeline(ck: _Checker, node: Node, i: int, duration: float | None) -> TimelineEntry | None:
    what = f"timeline[{i}]"
    m = ck.mapping(node, what, TIMELINE_KEYS, required=("at",))
    if m is None or "at" not in m:
        return None
    at = ck.number(m["at"], f"{what}.at", lo=0.0)
    if at is None:
        return None
    if duration is not None and at > duration:
        ck.err(m["at"], f"{what}.at: {at:g} s is after the end of the story ({duration:g} s)")
        return None
    entry = TimelineEntry(at=at, line=node.line)
    kinds = [k for k in ("event", "move") if k in m]
    if len(kinds) != 1:
        ck.err(node, f"{what}: needs exactly one of 'event' or 'move'")
        return None
    if "event" in m:
        entry.event = ck.name(m["event"], f"{what}.event")
        if "path" in m:
            ck.err(m["path"], f"{what}: 'path' goes with 'move', not 'event'")
            return None
        if "args" in m:
            if m["args"].kind != "map":
                ck.err(m["args"], f"{what}.args: expected a mapping")
                return None
            entry.args = m["args"].plain()
            if not _finite(ck, m["args"], f"{what}.args"):
                return None
        return entry if entry.event else None
    entry.move = ck.name(m["move"], f"{what}.move")
    entry.move_line = m["move"].line  # type: ignore[attr-defined]
    if "path" not in m:
        ck.err(node, f"{what}: a move needs a 'path' (times relative to 'at')")
        return None
    entry.path = _path_spec(ck, m["path"], f"{what}.path", at)
    return entry if entry.move and entry.path else None


def _render(ck: _Checker, node: Node) -> RenderSettings:
    r = RenderSettings()
    m = ck.mapping(node, "render", RENDER_KEYS)
    if m is None:
        return r
    if "width" in m:
        r.width = ck.integer(m["width"], "render.width", 16, 8192) or r.width
    if "height" in m:
        r.height = ck.integer(m["height"], "render.height", 16, 8192) or r.height
    if "fps" in m:
        r.fps = ck.number(m["fps"], "render.fps", 1.0, 240.0) or r.fps
    if "shadows" in m:
        r.shadows = bool(ck.boolean(m["shadows"], "render.shadows"))
    return r


# --------------------------------------------------------------------------- loading


def check_story(path: str | Path, library: Path | None = None) -> tuple[Story | None,
                                                                        list[Problem]]:
    """Read and validate a story; returns ``(story, [])`` or ``(None, problems)``."""
    path = Path(path)
    label = str(path)
    from director import safe_io

    try:  # a regular file only: a FIFO or a device is refused at once
        raw = safe_io.read_bytes(path, MAX_BYTES + 1)
    except OSError as exc:
        return None, [Problem(0, f"cannot read the story: {exc.strerror or exc}", label)]
    if len(raw) > MAX_BYTES:
        return None, [Problem(1, f"story file larger than {MAX_BYTES} bytes", label)]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None, [Problem(1, "the story is not UTF-8 text", label)]
    ck = _Checker(label, path.resolve().parent, library or LIBRARY_DIR)
    root = compose(text, ck.problems, label)
    if root is None:
        return None, ck.problems
    story = _story(ck, root, path, text)
    if ck.problems:
        return None, sorted(ck.problems)
    return story, []


def load_story(path: str | Path, library: Path | None = None) -> Story:
    """A validated :class:`Story`; raises :class:`StoryError` with every problem."""
    story, problems = check_story(path, library)
    if story is None:
        raise StoryError(problems)
    return story


def _story(ck: _Checker, root: Node, path: Path, text: str) -> Story:
    story = Story(file=path.resolve(), folder=path.resolve().parent, source=text)
    m = ck.mapping(root, "story", TOP_KEYS, required=("duration",))
    if m is None:
        return story
    if "version" in m:
        v = ck.integer(m["version"], "version")
        if v is not None and v != FORMAT_VERSION:
            ck.err(m["version"], f"version: this director reads story format "
                                 f"{FORMAT_VERSION}, the file says {v}")
    for k in ("title", "description"):
        if k in m:
            setattr(story, k, ck.string(m[k], k) or "")
    duration = ck.number(m["duration"], "duration", positive=True) if "duration" in m else None
    story.duration = duration or story.duration
    if "dt" in m:
        dt = ck.number(m["dt"], "dt", positive=True)
        if dt is not None and dt > 1.0:
            ck.err(m["dt"], f"dt: {dt:g} s is too coarse a tick (at most 1 s)")
        story.dt = dt or story.dt
    if duration is not None and duration < story.dt * (1 - 1e-9):
        ck.err(m["duration"], f"duration: {duration:g} s is shorter than one tick "
                              f"(dt = {story.dt:g} s): nothing would run")
    if duration is not None and duration / story.dt > MAX_TICKS:
        ck.err(m["duration"], f"duration: {duration / story.dt:.0f} ticks is too many "
                              f"(at most {MAX_TICKS})")
    if "seed" in m:
        s = ck.integer(m["seed"], "seed", 0, 2**63 - 1)
        story.seed = s if s is not None else 0
    if "render" in m:
        story.render = _render(ck, m["render"])

    if "scene" in m:
        sc = ck.mapping(m["scene"], "scene", SCENE_KEYS)
        if sc is not None:
            for k in ("background", "ambient"):
                if k in sc:
                    c = ck.color(sc[k], f"scene.{k}")
                    if c:
                        setattr(story, k, c[:3])
            if "objects" in sc:
                for i, n in enumerate(ck.sequence(sc["objects"], "scene.objects")):
                    if (o := _object(ck, n, i)) is not None:
                        story.objects.append(o)
            if "lights" in sc:
                for i, n in enumerate(ck.sequence(sc["lights"], "scene.lights")):
                    if (li := _light(ck, n, i)) is not None:
                        story.lights.append(li)
    if "cameras" in m:
        for i, n in enumerate(ck.sequence(m["cameras"], "cameras")):
            if (c := _camera(ck, n, i)) is not None:
                story.cameras.append(c)
    if "actors" in m:
        for i, n in enumerate(ck.sequence(m["actors"], "actors")):
            if (a := _actor(ck, n, i)) is not None:
                story.actors.append(a)
    if "behaviours" in m:
        for i, n in enumerate(ck.sequence(m["behaviours"], "behaviours")):
            if (b := _behaviour(ck, n, i)) is not None:
                story.behaviours.append(b)
    if "resources" in m:
        for i, n in enumerate(ck.sequence(m["resources"], "resources")):
            if (r := _resource(ck, n, i)) is not None:
                story.resources.append(r)
    else:
        story.resources = [ResourceSpec("viewpoint", 0), ResourceSpec("vision", 0, per="actor")]
    if "timeline" in m:
        for i, n in enumerate(ck.sequence(m["timeline"], "timeline")):
            if (e := _timeline(ck, n, i, duration)) is not None:
                story.timeline.append(e)
        story.timeline.sort(key=lambda e: e.at)  # stable: same-time entries keep file order
    if "interactive" in m:
        for i, n in enumerate(ck.sequence(m["interactive"], "interactive")):
            what = f"interactive[{i}]"
            if n.kind == "scalar":
                if (ev := ck.name(n, what)) is not None:
                    story.interactive.append(InteractiveEvent(ev, n.line))
                continue
            im = ck.mapping(n, what, INTERACTIVE_KEYS, required=("event",))
            if im is None or "event" not in im:
                continue
            ev = ck.name(im["event"], f"{what}.event")
            hl = ck.string(im["help"], f"{what}.help") if "help" in im else ""
            if ev is not None:
                story.interactive.append(InteractiveEvent(ev, n.line, hl or ""))
    _cross_check(ck, story)
    return story


def _cross_check(ck: _Checker, story: Story) -> None:
    """Unique names; every name referenced is declared (declarations that had
    mistakes of their own still count, so one mistake is reported once)."""
    seen: dict[str, tuple[str, int]] = {}
    for kind, name, line in ck.declared:
        if name in seen:
            k0, l0 = seen[name]
            ck.err(line, f"{kind} '{name}': the name is already used by the {k0} at line {l0}")
        else:
            seen[name] = (kind, line)
    cams = [n for k, n, _ in ck.declared if k == "camera"]
    actors = [n for k, n, _ in ck.declared if k == "actor"]
    objects = [n for k, n, _ in ck.declared if k == "object"]

    def ref(what, name, line, kinds: str, pool):
        if name not in pool:
            ck.err(line, f"{what}: unknown {kinds} '{name}'{_did_you_mean(name, pool)}")

    for li in story.lights:
        if li.bound_to is not None:
            ref(f"light '{li.name}'.bound_to", li.bound_to, li.bound_to_line,  # type: ignore
                "camera", cams)
    seen_b: dict[str, int] = {}
    for b in story.behaviours:
        if b.name in seen_b:
            ck.err(b.line, f"behaviour '{b.name}': already declared at line {seen_b[b.name]}; "
                           f"give it a distinct 'name'")
        seen_b.setdefault(b.name, b.line)
        if b.agent is not None:
            ref(f"behaviour '{b.name}'.agent", b.agent, b.agent_line,  # type: ignore
                "camera or actor", cams + actors)
        if b.start > story.duration:
            ck.err(b.line, f"behaviour '{b.name}': starts after the end of the story")
    _check_behaviour_files(ck, story.behaviours, story.resources, cams, actors, story)
    seen_r: dict[str, int] = {}
    for r in story.resources:
        if r.name in seen_r:
            ck.err(r.line, f"resource '{r.name}': already declared at line {seen_r[r.name]}")
        seen_r.setdefault(r.name, r.line)
        if r.initial is not None:
            ref(f"resource '{r.name}'.initial", r.initial, r.initial_line,  # type: ignore
                "camera or actor", cams + actors)
    for e in story.timeline:
        if e.move is not None:
            ref(f"timeline move at {e.at:g} s", e.move, e.move_line,  # type: ignore
                "object", objects)
            if e.path is not None and not e.path.loop and e.path.times[-1] > story.duration:
                ck.err(e.line, f"move of '{e.move}' ends at {e.path.times[-1]:g} s, after "
                               f"the end of the story ({story.duration:g} s)")
    seen_i: dict[str, int] = {}
    for ev in story.interactive:
        if ev.event in seen_i:
            ck.err(ev.line, f"interactive event '{ev.event}': already declared at line "
                            f"{seen_i[ev.event]}")
        seen_i.setdefault(ev.event, ev.line)


def _check_behaviour_files(ck: _Checker, behaviours: list[BehaviourSpec],
                           resources: list[ResourceSpec] = (), cams=(), actors=(),
                           story: Story | None = None) -> None:
    """Compile each behaviour file with hpts (any host primitive accepted here: the
    engine checks its own); the machine must exist and take the arguments given; a
    machine using a per-actor (per-camera) resource, itself or through the machines
    it starts, must drive an actor (a camera): the engine binds ``vision`` to
    ``AGENT.vision`` for it (``director.engine``)."""
    per = {r.name: r.per for r in resources if r.per is not None}
    programs: dict[Path, Any] = {}
    for b in behaviours:
        if b.file not in programs:
            try:
                programs[b.file] = compile_files([b.file])
            except CompileError as exc:
                errs = exc.errors
                first = errs[0].headline() if errs else str(exc).splitlines()[0]
                more = f" (and {len(errs) - 1} more; run `hpts check`)" if len(errs) > 1 else ""
                ck.err(b.line, f"behaviour '{b.name}': {b.file.name} does not compile: "
                               f"{first}{more}")
                programs[b.file] = None
        prog = programs[b.file]
        if prog is None:
            continue
        if b.machine not in prog.machines:
            ck.err(b.line, f"behaviour '{b.name}': no machine '{b.machine}' in {b.file.name}"
                           f"{_did_you_mean(b.machine, prog.machines)}")
            continue
        params = [p.name for p in prog.machines[b.machine].params]
        for k in b.args:
            if k not in params:
                ck.err(b.line, f"behaviour '{b.name}'.args: machine {b.machine} has no "
                               f"parameter '{k}'{_did_you_mean(k, params)}")
        if story is not None:
            _check_arg_names(ck, b, prog, story, cams, actors)
        kind = "actor" if b.agent in actors else "camera" if b.agent in cams else None
        for r, owner in sorted(machine_resources(prog, b.machine).items()):
            want = per.get(r)
            if want is None or want == kind or (b.agent is not None and kind is None):
                continue  # shared, right kind, or an unknown agent (reported already)
            via = "" if owner == b.machine else f" (through the machine {owner} it starts)"
            if b.agent is None:
                ck.err(b.line, f"behaviour '{b.name}': machine {b.machine} uses '{r}'{via}, "
                               f"one per {want}: give it the {want} it drives "
                               f"(agent: {want.upper()})")
            else:
                ck.err(b.line, f"behaviour '{b.name}': machine {b.machine} uses '{r}'{via}, "
                               f"one per {want}, but its agent '{b.agent}' is a {kind}")


def _check_arg_names(ck: _Checker, b: BehaviourSpec, prog, story: Story, cams, actors):
    """At load time, the string arguments (and lists of strings) of a behaviour that
    name scene things must be declared names of the right kind (a run would fail
    at the call, seconds later, pointing at the behaviour file)."""
    try:
        kinds = machine_name_params(prog, b.machine, name_kinds())
    except Exception:  # pragma: no cover - an unexpected model shape: checked at run time
        return
    objects = [o.name for o in story.objects]
    pools = {
        "camera": list(cams), "actor": list(actors),
        "camera or actor": list(cams) + list(actors),
        "painting": [o.name for o in story.objects if o.type == "painting"],
        "object": objects, "target": objects + list(actors) + list(cams),
    }
    nodes = getattr(b, "arg_nodes", {})
    for k, v in b.args.items():
        if k not in kinds:
            continue
        # the narrowest of the kinds this parameter is used as decides first
        order = sorted(kinds[k], key=lambda kd: (len(pools[kd]), kd))
        node = nodes.get(k)
        items = [(v, node)] if isinstance(v, str) else (
            list(zip(v, node.value if node is not None and node.kind == "seq" else
                     [node] * len(v))) if isinstance(v, list) else [])
        for x, n in items:
            kind = next((kd for kd in order if x not in pools[kd]), None)
            if isinstance(x, str) and kind is not None:
                pool = pools[kind]
                listing = (f"; {kind}s: {', '.join(pool)}" if kind == "painting" and pool
                           else "")
                typ = next((o.type for o in story.objects if o.name == x), None)
                if typ is not None:  # a declared object of another kind (the floor)
                    listing = f" ('{x}' is a {typ}){listing}"
                ck.err(n if n is not None else b.line,
                       f"behaviour '{b.name}'.args.{k}: unknown {kind} '{x}'"
                       f"{_did_you_mean(x, pool)}{listing}")
