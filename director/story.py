"""Story scripts: one YAML file declaring a scene, its actors, cameras and behaviours.

The format is documented in ``stories/README.md`` (with a complete example) and
**declared once, here, as a pydantic schema**: the models below (:class:`Story`,
:class:`ObjectSpec`, ...) give every key its type, range, default and
documentation; the JSON Schema editors use (``stories/story.schema.json``) is
generated from them (:func:`json_schema`; ``tools/story_schema.py`` writes it, a
test checks it is up to date).  Adding a story key is adding one field to its
model (and reading it where it is used, e.g. :mod:`director.scene_build`).

:func:`load_story` reads a file and returns a :class:`Story`, or raises
:class:`StoryError` listing **every** mistake found, each as ``story.yaml:LINE:
message`` -- unknown keys (with "did you mean"), wrong types or ranges, missing
files, unknown names (a camera, actor or object referenced but not declared),
paths escaping the story's folder.  pydantic's errors are mapped back to the line
of the YAML node they are about (:func:`_problem`).  A user never sees a traceback
for a mistake in a story.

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

import math
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PlainValidator,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError, core_schema

from director import safe_io
from director.errors import DirectorError, did_you_mean
from director.framing import SIZE_ORDER
from director.humanoid_agent import HUMAN_STATURE
from director.limits import BudgetError, control_character, image_size, text_panel_size
from director.perception.keys import (
    ACTOR_KEY_SCHEMA,
    ACTOR_KEYS,
    check_actor_params,
    check_info,
    check_interest,
)
from director.primitives import choice_kinds, name_kinds
from director.safe_yaml import YamlBudgetError, check_budget
from director.story_params import ParamError, ParamSpec
from hpts.analysis import NameFlow, machine_resources
from hpts.compiler import compile_files
from hpts.diagnostics import CompileError, Diagnostic
from hpts.model import Loc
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
#: the keys of an actor's ``params`` the director reads itself: the perception keys
#: (director.perception.keys) and the walking speed (director.humanoid_agent)
ENGINE_ACTOR_KEYS = (*ACTOR_KEYS, "speed")
#: the defaults of object type keys not given (ObjectSpec.model_post_init)
TEXT_COLOR = (1.0, 1.0, 1.0, 1.0)
FONT_SIZE = 64
MESH_SCALE = 1.0
MESH_FACES = 5000


def _shown_default(value: Any) -> Callable[[dict[str, Any]], None]:
    """``json_schema_extra`` of a key whose None in the model means "not given": the
    schema shows the default it then takes (None: no one default -- none shown,
    rather than a ``null`` the key's type refuses)."""
    def extra(schema: dict[str, Any]) -> None:
        if value is None:
            schema.pop("default", None)
        else:
            schema["default"] = list(value) if isinstance(value, tuple) else value
    return extra
_did_you_mean = did_you_mean  # the one hint (director.errors)


# --------------------------------------------------------------------------- errors


class Problem(Diagnostic):
    """One mistake in a story: hpts's :class:`~hpts.diagnostics.Diagnostic` (the one
    diagnostic type of behaviour files and stories) at a 1-based line of the story
    file, column 0 (a whole line): ``str()`` is ``story.yaml:LINE: message``."""

    def __init__(self, line: int, message: str, file: str = "") -> None:
        super().__init__(Loc(file, int(line), 0), message)

    def __lt__(self, other: Problem) -> bool:
        return (self.line, self.message) < (other.line, other.message)


class StoryError(DirectorError):
    """A story with mistakes; ``problems`` lists all of them, in line order."""

    def __init__(self, problems: list[Problem]):
        self.problems = sorted(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


# --------------------------------------------------------------------------- value types
#
# Each is a PlainValidator (our own check, our own message, no coercion: a quoted
# "1.5" is a text, not a number) with the JSON Schema editors see.  A failing check
# raises _bad(message); the label ("object 'ball'.radius") is prefixed by _problem.


class Check:
    """Annotation metadata: validate with ``fn`` (no coercion) and show ``schema`` in
    the JSON Schema.  ``Annotated[float, Num(positive=True)]``."""

    def __init__(self, fn: Callable[..., Any], schema: dict[str, Any],
                 with_info: bool = False) -> None:
        self.fn, self.schema, self.with_info = fn, schema, with_info

    def __get_pydantic_core_schema__(self, source: Any, handler: Any) -> Any:
        if self.with_info:
            return core_schema.with_info_plain_validator_function(self.fn)
        return core_schema.no_info_plain_validator_function(self.fn)

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> dict[str, Any]:
        return dict(self.schema)


def _bad(message: str) -> PydanticCustomError:
    return PydanticCustomError("story", "{message}", {"message": message})


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return f"the text {v!r}" if len(v) < 40 else "a text"
    if v is None:
        return "nothing"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    return type(v).__name__


def _number(v: Any, lo=None, hi=None, positive=False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _bad(f"expected a number, got {_type_name(v)}")
    v = float(v)
    if not math.isfinite(v):
        raise _bad("must be a finite number")
    if positive and v <= 0:
        raise _bad(f"must be > 0, got {v:g}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = f"[{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
        raise _bad(f"must be in {rng}, got {v:g}")
    return v


def _bounds(lo, hi, positive) -> dict:
    out: dict[str, Any] = {}
    if positive:
        out["exclusiveMinimum"] = 0
    if lo is not None:
        out["minimum"] = lo
    if hi is not None:
        out["maximum"] = hi
    return out


def Num(lo=None, hi=None, positive=False):  # noqa: N802 - a type
    """A finite number (an integer is a number), optionally in [lo, hi] or > 0."""
    return Check(lambda v: _number(v, lo, hi, positive),
                 {"type": "number", **_bounds(lo, hi, positive)})


def _integer(v: Any, lo=None, hi=None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise _bad(f"expected a whole number, got {_type_name(v)}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise _bad(f"must be in [{lo}, {hi}], got {v}")
    return int(v)


def Int(lo=None, hi=None):  # noqa: N802 - a type
    """A whole number, optionally in [lo, hi]."""
    return Check(lambda v: _integer(v, lo, hi), {"type": "integer", **_bounds(lo, hi, False)})


def _text(v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _bad(f"expected a text, got {_type_name(v)}")
    return v


Text = Check(_text, {"type": "string", "minLength": 1})


def _name(v: Any) -> str:
    s = _text(v)
    bad = control_character(s)
    if bad is not None:
        raise _bad(f"{s[:40]!r} holds the control character {bad}; a name cannot")
    if len(s) > 200:
        raise _bad("a name is at most 200 characters")
    if any(c in s for c in " \t\n/\\:") or s.startswith("@"):
        raise _bad(f"'{s}' is not a valid name (no spaces, '/', '\\', ':')")
    return s


Name = Check(_name, {"type": "string",
                     "pattern": "^[^@ \\t\\n/\\\\:][^ \\t\\n/\\\\:]*$"})


def _boolean(v: Any) -> bool:
    if not isinstance(v, bool):
        raise _bad(f"expected true or false, got {_type_name(v)}")
    return v


Bool = Check(_boolean, {"type": "boolean"})


def _vector(v: Any, sizes: tuple[int, ...], lo=None, hi=None, nonzero=False) -> tuple:
    label = " or ".join(str(s) for s in sizes)
    if not isinstance(v, list) or len(v) not in sizes:
        raise _bad(f"expected a list of {label} numbers, got {_type_name(v)}"
                   + (f" of {len(v)}" if isinstance(v, list) else ""))
    vals = tuple(_number(x, lo, hi) for x in v)
    if nonzero and all(x == 0 for x in vals):
        raise _bad("must not be the zero vector")
    return vals


def _room(v: Any) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A light's room: two opposite corners of a box, read as (lo, hi)."""
    if not isinstance(v, list) or len(v) != 2:
        raise _bad("expected two opposite corners [[x, y, z], [x, y, z]] (metres), got "
                   + _type_name(v) + (f" of {len(v)}" if isinstance(v, list) else ""))
    a, b = (_vector(c, (3,)) for c in v)
    lo = tuple(min(p, q) for p, q in zip(a, b))
    hi = tuple(max(p, q) for p, q in zip(a, b))
    if any(h - l <= 0.0 for l, h in zip(lo, hi)):  # noqa: E741
        raise _bad("the room's corners must differ in x, y and z (a box with a volume)")
    return lo, hi  # type: ignore[return-value]


Room = Check(_room, {"type": "array", "minItems": 2, "maxItems": 2,
                     "items": {"type": "array", "items": {"type": "number"},
                               "minItems": 3, "maxItems": 3},
                     "description": "two opposite corners of the box the light lights"})


def Vec(*sizes: int, lo=None, hi=None, nonzero=False):  # noqa: N802 - a type
    """A list of ``sizes`` numbers (each in [lo, hi]), read as a tuple."""
    item = {"type": "number", **_bounds(lo, hi, False)}
    return Check(lambda v: _vector(v, sizes, lo, hi, nonzero),
                 {"type": "array", "items": item, "minItems": min(sizes),
                  "maxItems": max(sizes)})


def _color(v: Any) -> tuple:
    c = _vector(v, (3, 4), 0.0, 1.0)
    return c if len(c) == 4 else (*c, 1.0)


Color = Check(_color, {"type": "array", "items": {"type": "number", "minimum": 0,
                                                 "maximum": 1},
                       "minItems": 3, "maxItems": 4, "description": "RGB or RGBA in [0, 1]"})


MAX_DATA_NUMBER = 1e6  # |x| of a number in info / params / args (metres, seconds...)


def _finite_data(v: Any) -> None:
    """The free data handed to behaviours (``info``, ``params``, ``args``) holds no NaN
    or infinity, and no number beyond :data:`MAX_DATA_NUMBER` (``1e300`` squared is
    infinity): either would fail at run time, seconds later and far from its line."""
    stack, seen = [(v, "")], set()
    while stack:
        x, where = stack.pop()
        if id(x) in seen:  # an alias: checked once
            continue
        seen.add(id(x))
        if isinstance(x, float) and not math.isfinite(x):
            raise _bad(f"NaN or infinity ({x}) at {where} cannot be passed to a behaviour")
        if isinstance(x, int | float) and not isinstance(x, bool) and abs(x) > MAX_DATA_NUMBER:
            raise _bad(f"{x:g} at {where} is beyond the resource budget (numbers handed to "
                       f"behaviours are at most {MAX_DATA_NUMBER:g} in size: arithmetic on "
                       "them must not overflow to infinity)")
        if isinstance(x, dict):
            stack.extend((v, f"{where}.{k}") for k, v in x.items())
        elif isinstance(x, list):
            stack.extend((v, f"{where}[{i}]") for i, v in enumerate(x))


def _mapping(what: str) -> Callable[[Any], dict]:
    def check(v: Any) -> dict:
        if not isinstance(v, dict):
            raise _bad(f"expected a mapping{what}")
        _finite_data(v)
        return v
    return check


def Mapping(what: str = ""):  # noqa: N802 - a type
    return Check(_mapping(what), {"type": "object"})


def _one_of(choices: tuple[str, ...], what: str) -> Callable[[Any], str]:
    def check(v: Any) -> str:
        s = _text(v)
        if s not in choices:
            raise _bad(f"unknown {what} '{s}'{did_you_mean(s, choices)}; one of "
                       f"{', '.join(choices)}")
        return s
    return check


def OneOf(choices: tuple[str, ...], what: str):  # noqa: N802 - a type
    return Check(_one_of(choices, what), {"type": "string", "enum": list(choices)})


def _file(v: Any, info: ValidationInfo, suffixes, library_ok: bool) -> Path:
    """A file inside the story's folder (or, with ``library_ok``, the behaviour
    library): never outside it, after resolving ``..`` and symbolic links."""
    s = _text(v)
    ctx = info.context or {}
    folder, library = ctx["folder"], ctx["library"]
    base, rel = folder, s
    if s.startswith(LIBRARY_PREFIX):
        if not library_ok:
            raise _bad(f"'{LIBRARY_PREFIX}' names behaviour files only")
        base, rel = library, s[len(LIBRARY_PREFIX):]

    why = safe_io.name_problem(rel)
    if why is not None:
        raise _bad(f"{s[:60]!r}: {why}")
    if Path(rel).is_absolute() or rel.startswith("~"):
        raise _bad(f"'{s}' must be a path relative to the story's folder")
    try:
        full = (base / rel).resolve()
    except (OSError, RuntimeError) as exc:  # a symbolic-link loop
        raise _bad(f"'{s}' cannot be resolved ({exc})") from None
    if not full.is_relative_to(base):
        where = "the behaviour library" if base == library else "the story's folder"
        raise _bad(f"'{s}' is outside {where}; a story may only read files inside it")
    why = safe_io.regular_problem(full)  # never opens it: a FIFO cannot block us
    if why == "no such file":
        near = ""
        if full.parent.is_dir():
            near = did_you_mean(full.name, [p.name for p in full.parent.iterdir()])
        raise _bad(f"file '{s}' not found{near}")
    if why is not None:
        raise _bad(f"'{s}' {why}" if why.startswith("is ") else f"'{s}': {why}")
    if suffixes is not None and full.suffix.lower() not in suffixes:
        raise _bad(f"'{s}' should be one of {', '.join(sorted(suffixes))}")
    return full


def File(suffixes=None, library_ok: bool = False, image: bool = False):  # noqa: N802
    """A file named relative to the story's folder."""
    def check(v, info):
        path = _file(v, info, suffixes, library_ok)
        if image:  # read from its header only: a decompression bomb is refused unread
            try:
                image_size(path)
            except (BudgetError, OSError) as exc:
                raise _bad(str(exc)) from None
        return path
    return Check(check, {"type": "string", "description": "a file relative to the story's "
                         "folder" + (f" ({LIBRARY_PREFIX}NAME: the behaviour library)"
                                     if library_ok else "")}, with_info=True)


class Spec(BaseModel):
    """Base of every story item: unknown keys are errors; :attr:`line` (1-based) and
    :attr:`lines` (key -> line of its value) say where the item and its keys are in
    the file (set by the loader; not story keys)."""

    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True)

    _line: int = PrivateAttr(0)
    _lines: dict[str, int] = PrivateAttr(default_factory=dict)

    @property
    def line(self) -> int:
        return self._line

    @property
    def lines(self) -> dict[str, int]:
        return self._lines

    def place(self, line: int, lines: dict[str, int] | None = None) -> Spec:
        """Set where this item is in the file (returns it)."""
        self._line = int(line)
        self._lines = dict(lines or {})
        return self


# --------------------------------------------------------------------------- the schema


class ForTypes:
    """Annotation metadata of an object key that only objects of ``types`` take
    (and, with ``required``, need); ``check(value, type)`` adds a type-dependent
    check.  Put it after the value's own check: ``Annotated[float | None,
    Num(positive=True), ForTypes("sphere")]`` (a default of None, validated)."""

    def __init__(self, *types: str, required: bool = False,
                 check: Callable[[Any, str], None] | None = None) -> None:
        self.types, self.required, self.check = types, required, check

    def validate(self, v: Any, handler: Any, info: ValidationInfo) -> Any:
        typ = info.data.get("type")
        if v is None:
            if required_missing := (self.required and typ in self.types):
                assert required_missing
                raise _bad(f"a {typ} needs '{info.field_name}'")
            return None
        if typ is not None and typ not in self.types:
            allowed = [k for k, f in ObjectSpec.model_fields.items()
                       if typ in _types_of(f)]
            raise _bad(f"unknown key '{info.field_name}' for a {typ}"
                       f"{did_you_mean(info.field_name, allowed)}")
        v = handler(v)
        if self.check is not None and typ is not None:
            self.check(v, typ)
        return v

    def __get_pydantic_core_schema__(self, source: Any, handler: Any) -> Any:
        return core_schema.with_info_wrap_validator_function(self.validate, handler(source))

    def __get_pydantic_json_schema__(self, schema: Any, handler: Any) -> dict[str, Any]:
        out = dict(handler(schema))
        out["object_types"] = list(self.types)
        if self.required:
            out["required_for"] = list(self.types)
        return out


def _types_of(f: Any) -> tuple[str, ...]:
    """The object types a field of :class:`ObjectSpec` is for (all: a common key)."""
    for m in f.metadata:
        if isinstance(m, ForTypes):
            return m.types
    return OBJECT_TYPES


#: the default of an object type key (None: not given; checked by its ForTypes)
_TYPE_KEY: Any = Field(None, validate_default=True)


def _size_of(v: Any, typ: str) -> None:
    n = 3 if typ == "box" else 2
    if len(v) != n:
        raise _bad(f"expected a list of {n} numbers, got a list of {len(v)}")


class PathSpec(Spec):
    """Keys of a Kochanek--Bartels motion: ``times`` (one per point, relative to the
    path's start) or a ``duration`` spread evenly; read as absolute ``times``."""

    points: list[Annotated[tuple[float, ...], Vec(3)]] = Field(
        description="the keys, [x, y, z] each, at least 2")
    times: Annotated[tuple[float, ...] | None, Vec(*range(2, 10001), lo=0.0)] = Field(
        None, description="s, one per point, strictly increasing")
    duration: Annotated[float | None, Num(positive=True)] = Field(
        None, description="s, instead of times")
    tension: Annotated[float, Num(-1.0, 1.0)] = 0.0
    continuity: Annotated[float, Num(-1.0, 1.0)] = 0.0
    bias: Annotated[float, Num(-1.0, 1.0)] = 0.0
    loop: Annotated[bool, Bool] = Field(False, description="close the path and repeat it")

    @model_validator(mode="after")
    def _times(self) -> PathSpec:
        if len(self.points) < 2:
            raise _bad("a path needs at least 2 points")
        if self.times is not None and self.duration is not None:
            raise _bad("give either 'times' or 'duration', not both")
        if self.times is not None:
            if len(self.times) != len(self.points):
                raise _bad(f"times: expected a list of {len(self.points)} numbers "
                           f"(one per point), got a list of {len(self.times)}")
            if any(b <= a for a, b in zip(self.times, self.times[1:])):
                raise _bad("times: must be strictly increasing")
            self.times = typing.cast(Any, list(self.times))  # a list once validated
        elif self.duration is not None:
            step = self.duration / (len(self.points) if self.loop else len(self.points) - 1)
            self.times = typing.cast(Any, [i * step for i in range(len(self.points))])
            self.duration = None
        else:
            raise _bad("missing 'times' (one per point) or 'duration'")
        self.points = [tuple(p) for p in self.points]
        return self

    def shifted(self, t0: float) -> PathSpec:
        self.times = typing.cast(Any, [t0 + t for t in self.times])
        return self


class ObjectSpec(Spec):
    """A scene object; its ``type`` decides which of the type keys it takes."""

    name: Annotated[str, Name] = Field(description="unique name of the object")
    type: Annotated[str, OneOf(OBJECT_TYPES, "object type")]
    position: Annotated[tuple[float, ...], Vec(3)] = (0.0, 0.0, 0.0)
    rotation: Annotated[tuple[float, ...] | None, Vec(3)] = Field(
        None, description="[roll, pitch, yaw] degrees")
    facing: Annotated[tuple[float, ...] | None, Vec(3, nonzero=True)] = Field(
        None, description="the normal of the face a viewer sees (flat objects)")
    color: Annotated[tuple[float, ...] | None, Color] = Field(
        None, description="default grey; a text panel: black")
    hidden: Annotated[bool, Bool] = False
    info: Annotated[dict[str, Any], Mapping(), AfterValidator(_info)] = Field(
        default_factory=dict, description="informed-object data: tags, look hints, zones")
    path: PathSpec | None = None
    size: Annotated[tuple[float, ...] | None, Vec(2, 3, lo=1e-6),
                    ForTypes("box", "plane", required=True, check=_size_of)] = Field(
        None, validate_default=True, description="box [x, y, z], plane [width, height]")
    radius: Annotated[float | None, Num(positive=True),
                      ForTypes("sphere", "cylinder", required=True)] = _TYPE_KEY
    height: Annotated[float | None, Num(positive=True),
                      ForTypes("cylinder", "painting", "text")] = Field(
        None, validate_default=True, description="cylinder (required); painting, text: "
        "default from the image")
    width: Annotated[float | None, Num(positive=True),
                     ForTypes("painting", "text", required=True)] = _TYPE_KEY
    image: Annotated[Path | None, File(IMAGE_SUFFIXES, image=True),
                     ForTypes("painting", required=True)] = _TYPE_KEY
    text: Annotated[str | None, Text, ForTypes("text", required=True)] = _TYPE_KEY
    text_color: Annotated[tuple[float, ...] | None, Color, ForTypes("text")] = Field(
        None, validate_default=True, description="default white",
        json_schema_extra=_shown_default(TEXT_COLOR))
    font_size: Annotated[int | None, Int(6, 512), ForTypes("text")] = Field(
        None, validate_default=True, description=f"default {FONT_SIZE}",
        json_schema_extra=_shown_default(FONT_SIZE))
    file: Annotated[Path | None, File(MESH_SUFFIXES), ForTypes("mesh", required=True)] = \
        _TYPE_KEY
    scale: Annotated[float | None, Num(positive=True), ForTypes("mesh")] = Field(
        None, validate_default=True, description=f"default {MESH_SCALE:g}",
        json_schema_extra=_shown_default(MESH_SCALE))
    faces: Annotated[int | None, Int(4, 2_000_000), ForTypes("mesh")] = Field(
        None, validate_default=True, description=f"face budget, default {MESH_FACES}",
        json_schema_extra=_shown_default(MESH_FACES))

    @field_validator("facing")
    @classmethod
    def _one_orientation(cls, v, info: ValidationInfo):
        if v is not None and info.data.get("rotation") is not None:
            raise _bad("give either 'rotation' or 'facing', not both")
        return v

    @model_validator(mode="after")
    def _panel_budget(self) -> ObjectSpec:
        """A text panel's texture size, measured with the font before it is ever drawn
        (director.limits): a huge text at a huge font is refused, even --no-render."""
        if self.type == "text" and self.text:
            try:
                text_panel_size(self.text, self.font_size or FONT_SIZE)
            except BudgetError as exc:
                raise _bad(f"text: {exc}") from None
        return self

    def model_post_init(self, _ctx: Any) -> None:
        # defaults of the type keys (None in the file: the key was not given)
        if self.text_color is None:
            self.text_color = TEXT_COLOR
        if self.font_size is None:
            self.font_size = FONT_SIZE
        if self.scale is None:
            self.scale = MESH_SCALE
        if self.faces is None:
            self.faces = MESH_FACES


class LightSpec(Spec):
    """A light; z of its frame is the direction it shines along."""

    name: Annotated[str, Name]
    type: Annotated[str, OneOf(LIGHT_TYPES, "light type")]
    position: Annotated[tuple[float, ...] | None, Vec(3)] = Field(
        None, description="default [0, 0, 3]; bound: offset "
                                    "in the camera frame")
    direction: Annotated[tuple[float, ...] | None, Vec(3, nonzero=True)] = None
    look_at: Annotated[tuple[float, ...] | None, Vec(3)] = None
    color: Annotated[tuple[float, float, float], PlainValidator(lambda v: _color(v)[:3]),
                     WithJsonSchema({"type": "array", "items": {"type": "number"},
                                     "minItems": 3, "maxItems": 4})] = (1.0, 1.0, 1.0)
    intensity: Annotated[float, Num(lo=0.0)] = 3.0
    inner_cone: Annotated[float, Num(0.0, 90.0)] = 0.0
    outer_cone: Annotated[float, Num(0.0, 90.0)] = 45.0
    bound_to: Annotated[str | None, Name] = Field(
        None, description="a camera: the light moves with it")
    room: Annotated[tuple[tuple[float, float, float], tuple[float, float, float]] | None,
                    Room] = Field(
        None, description="[[x, y, z], [x, y, z]]: opposite corners of the box (the room) "
                          "the light lights; nothing outside it (default: everything)")

    @field_validator("look_at")
    @classmethod
    def _aim(cls, v, info: ValidationInfo):
        if v is not None and info.data.get("direction") is not None:
            raise _bad("give either 'direction' or 'look_at', not both")
        if v is not None and v == (info.data.get("position") or (0.0, 0.0, 3.0)):
            raise _bad("is the light's own position")
        return v

    @field_validator("outer_cone")
    @classmethod
    def _cones(cls, v, info: ValidationInfo):
        if info.data.get("inner_cone", 0.0) > v:
            raise _bad("inner_cone must not exceed outer_cone")
        return v


def _pixels(v: Any) -> tuple[int, int]:
    if not isinstance(v, list) or len(v) != 2:
        raise _bad("expected [width, height] in pixels")
    return (_integer(v[0], 8, 8192), _integer(v[1], 8, 8192))


class CameraSpec(Spec):
    name: Annotated[str, Name]
    position: Annotated[tuple[float, ...], Vec(3)]
    look_at: Annotated[tuple[float, ...] | None, Vec(3)] = None
    rotation: Annotated[tuple[float, ...] | None, Vec(3)] = Field(
        None, description="[roll, pitch, yaw] degrees")
    fov: Annotated[float, Num(1.0, 179.0)] = Field(
        60.0, description="vertical field of view, degrees")
    size: Annotated[tuple[int, int], PlainValidator(_pixels), WithJsonSchema(
        {"type": "array", "items": {"type": "integer", "minimum": 8, "maximum": 8192},
         "minItems": 2, "maxItems": 2})] | None = Field(None, description="[width, height]")
    accel: Annotated[float | None, Num(0.01, 100.0)] = Field(
        None, description="m/s^2, this camera's acceleration bound (default: film.accel)")
    angular_accel: Annotated[float | None, Num(1.0, 10000.0)] = Field(
        None, description="deg/s^2, this camera's angular acceleration bound (default: "
                          "film.angular_accel)")

    @field_validator("look_at")
    @classmethod
    def _not_here(cls, v, info: ValidationInfo):
        if v is not None and v == info.data.get("position"):
            raise _bad("is the camera's own position")
        return v

    @field_validator("rotation")
    @classmethod
    def _one_aim(cls, v, info: ValidationInfo):
        if v is not None and info.data.get("look_at") is not None:
            raise _bad("give either 'look_at' or 'rotation', not both")
        return v


def _eyelids(v: Any) -> float | str:
    if isinstance(v, str):
        if v not in PRESETS:
            raise _bad(f"unknown preset '{v}'{did_you_mean(v, PRESETS)}; one of "
                       f"{', '.join(PRESETS)} or a level in [0, 1]")
        return v
    return _number(v, 0.0, 1.0)


def _params(v: Any) -> dict:
    if not isinstance(v, dict):
        raise _bad("expected a mapping of parameter: value")
    for k, x in v.items():
        if isinstance(x, (dict, list)) or x is None:
            raise _bad(f"{k}: expected a number, text or boolean")

    check_actor_params(v, _raise)
    if "speed" in v:
        x = v["speed"]
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not \
                math.isfinite(x) or x <= 0:
            raise _bad(f"speed: the walking speed must be a positive number (m/s), got {x!r}")
    return v


def _raise(_key: str, message: str) -> None:
    raise _bad(message)


def _info(v: Any) -> Any:
    """Informed objects' tags and "how to look at me" hints (director.perception.keys)."""
    if isinstance(v, dict):
        check_info(v, _raise)
    return v


HAIR_STYLES = ("short", "long", "bald")


class LookSpec(Spec):
    """How an actor is told apart at a glance (clothes and hair)."""

    shirt: Annotated[tuple[float, ...] | None, Color] = Field(
        None, description="the shirt's colour")
    trousers: Annotated[tuple[float, ...] | None, Color] = Field(
        None, description="the trousers' colour")
    hair: Annotated[tuple[float, ...] | None, Color] = Field(
        None, description="the hair's colour")
    hair_style: Annotated[str, OneOf(HAIR_STYLES, "hair style")] = "short"

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in ("shirt", "trousers", "hair", "hair_style")
                if getattr(self, k) is not None}


class ParamDecl(Spec):
    """A story parameter (``director.story_params``): set with ``--param NAME=VALUE``."""

    type: Annotated[str, OneOf(("bool", "number", "integer", "text", "choice"),
                               "parameter type")]
    default: Any = Field(description="the value when not given")
    min: Annotated[float | None, Num()] = None
    max: Annotated[float | None, Num()] = None
    choices: list[Annotated[str, Text]] | None = None
    doc: Annotated[str | None, Text] = None

    @model_validator(mode="after")
    def _default_fits(self) -> ParamDecl:
        if (self.min is not None or self.max is not None) and self.type not in (
                "number", "integer"):
            raise _bad("only numbers have a range (min, max)")
        if self.type == "choice" and not self.choices:
            raise _bad("a choice needs its choices")
        try:
            self.default = ParamSpec("default", self.type, None, min=self.min, max=self.max,
                                     choices=list(self.choices or [])).check(self.default)
        except ParamError as exc:
            raise _bad(str(exc).replace("parameter default", "default")) from None
        return self


class ActorSpec(Spec):
    name: Annotated[str, Name]
    model: Annotated[str, OneOf(ACTOR_MODELS, "model")] = "human"
    position: Annotated[tuple[float, float, float], PlainValidator(
        lambda v: (lambda p: (p[0], p[1], p[2] if len(p) == 3 else 0.0))(_vector(v, (2, 3)))),
        WithJsonSchema({"type": "array", "items": {"type": "number"}, "minItems": 2,
                        "maxItems": 3})] = (0.0, 0.0, 0.0)
    heading: Annotated[float, Num()] = Field(0.0, description="degrees, counter-clockwise from +x")
    eyelids: Annotated[float | str, PlainValidator(_eyelids), WithJsonSchema(
        {"oneOf": [{"type": "number", "minimum": 0, "maximum": 1},
                   {"type": "string", "enum": list(PRESETS)}]})] = "open"
    blink_rate: Annotated[float, Num(0.0, 120.0)] = Field(17.0, description="blinks per minute")
    params: Annotated[dict[str, Any], PlainValidator(_params), WithJsonSchema({
        "type": "object",
        "description": "the perception keys and `speed` (m/s), read by the director, and "
                       "any parameter of a machine launched on the actor",
        "properties": {**ACTOR_KEY_SCHEMA, "speed": {
            "type": "number", "exclusiveMinimum": 0, "description": "walking speed, m/s"}},
        "additionalProperties": {"type": ["number", "string", "boolean"]}})] = Field(
        default_factory=dict)
    look: LookSpec = Field(default_factory=LookSpec, description="clothes and hair")
    height: Annotated[float | None, Num(1.3, 2.1)] = Field(
        None, description="m, soles to the top of the skull, standing: the human model is "
        f"scaled uniformly from its own {HUMAN_STATURE} m (joints, meshes, eyes, reach, "
        "steps); default: that size", json_schema_extra=_shown_default(HUMAN_STATURE))


class BehaviourSpec(Spec):
    name: Annotated[str | None, Name] = Field(None, description="default: the machine's name")
    file: Annotated[Path, File({".hpts"}, library_ok=True)]
    machine: Annotated[str, Text]
    agent: Annotated[str | None, Name] = Field(None, description="the camera or actor it drives")
    args: Annotated[dict[str, Any], Mapping(" of argument: value")] = Field(default_factory=dict)
    priority: Annotated[float | None, Num()] = Field(None, description="default: the machine's own")
    start: Annotated[float, Num(lo=0.0)] = Field(0.0, description="s")

    def model_post_init(self, _ctx: Any) -> None:
        if self.name is None:
            self.name = self.machine


def _per(v: Any) -> str:
    s = _text(v)
    if s not in ("actor", "camera"):
        raise _bad(f"must be 'actor' or 'camera'{did_you_mean(s, ('actor', 'camera'))}")
    return s


def _or_a_name(schema: dict[str, Any]) -> None:
    """JSON Schema of an item that may also be written as a bare name."""
    obj = dict(schema)
    schema.clear()
    schema.update({"title": obj.get("title"), "description": obj.pop("description", ""),
                   "anyOf": [{"type": "string"}, obj]})


class ResourceSpec(Spec):
    """A resource (a bare name is ``{name: NAME}``): shared, or one per actor/camera."""

    model_config = ConfigDict(json_schema_extra=_or_a_name)

    name: Annotated[str, Name]
    per: Annotated[str, PlainValidator(_per), WithJsonSchema(
        {"type": "string", "enum": ["actor", "camera"]})] | None = None
    initial: Annotated[str | None, Name] = Field(None, description="its first holder (shared ones)")

    @model_validator(mode="before")
    @classmethod
    def _bare(cls, v: Any) -> Any:
        return {"name": v} if isinstance(v, str) else v

    @field_validator("initial")
    @classmethod
    def _shared(cls, v, info: ValidationInfo):
        if v is not None and info.data.get("per") is not None:
            raise _bad("'initial' is for shared resources only")
        return v


class StoryboardEntry(Spec):
    """One shot of the storyboard (issue 8, the director's storyboard mode): from
    ``at`` s, ``camera`` frames ``subject`` at ``size`` (a two-shot with ``other``),
    reached by a cut or a blend of ``duration`` s; it lasts until the next entry."""

    at: Annotated[float, Num(lo=0.0)]
    camera: Annotated[str, Name]
    subject: Annotated[str, Name]
    other: Annotated[str | None, Name] = Field(None, description="a second actor: a two-shot")
    size: str = Field("medium", description="a shot size (stories/README.md, Shot grammar)")
    angle: str = Field("eye", description="eye, high or low")
    side: str = Field("auto", description="left, right or auto")
    transition: str = Field("cut", description="cut or blend")
    duration: Annotated[float, Num(positive=True)] = Field(1.5, description="s of a blend")

    @field_validator("size")
    @classmethod
    def _size(cls, v):
        if v not in SIZE_ORDER:
            raise _bad(f"unknown shot size '{v}'; sizes: {', '.join(SIZE_ORDER)}")
        return v

    @field_validator("angle")
    @classmethod
    def _angle(cls, v):
        if v not in ("eye", "high", "low"):
            raise _bad(f"unknown shot angle '{v}'; angles: eye, high, low")
        return v

    @field_validator("side")
    @classmethod
    def _side(cls, v):
        if v not in ("left", "right", "auto"):
            raise _bad(f"unknown shot side '{v}'; sides: left, right, auto")
        return v

    @field_validator("transition")
    @classmethod
    def _transition(cls, v):
        if v not in ("cut", "blend"):
            raise _bad(f"unknown transition '{v}'; transitions: cut, blend")
        return v


class TimelineEntry(Spec):
    """An event posted at ``at`` s, or a ``move`` of an object along a path."""

    at: Annotated[float, Num(lo=0.0)]
    event: Annotated[str | None, Name] = None
    args: Annotated[dict[str, Any], Mapping()] = Field(default_factory=dict)
    move: Annotated[str | None, Name] = None
    path: PathSpec | None = Field(None, description="times relative to 'at'")

    @field_validator("at")
    @classmethod
    def _in_story(cls, v, info: ValidationInfo):
        d = (info.context or {}).get("duration")
        if d is not None and v > d:
            raise _bad(f"{v:g} s is after the end of the story ({d:g} s)")
        return v

    @model_validator(mode="after")
    def _kind(self) -> TimelineEntry:
        given = self.model_fields_set
        if ("event" in given) == ("move" in given):
            raise _bad("needs exactly one of 'event' or 'move'")
        if "event" in given and "path" in given:
            raise _bad("'path' goes with 'move', not 'event'")
        if "move" in given:
            if self.path is None:
                raise _bad("a move needs a 'path' (times relative to 'at')")
            self.path.shifted(self.at)
        return self


class InteractiveEvent(Spec):
    """An event a user may type during a live run (a bare name is ``{event: NAME}``)."""

    model_config = ConfigDict(json_schema_extra=_or_a_name)

    event: Annotated[str, Name]
    help: Annotated[str | None, Text] = None

    @model_validator(mode="before")
    @classmethod
    def _bare(cls, v: Any) -> Any:
        return {"event": v} if isinstance(v, str) else v

    def model_post_init(self, _ctx: Any) -> None:
        if self.help is None:
            self.help = ""


def _msaa(v: Any) -> int:
    v = _integer(v)
    if v not in (0, 2, 4, 8):
        raise _bad(f"msaa must be 0, 2, 4 or 8 samples per pixel, got {v}")
    return v


class RenderSettings(Spec):
    width: Annotated[int, Int(16, 8192)] = 640
    height: Annotated[int, Int(16, 8192)] = 360
    fps: Annotated[float, Num(1.0, 240.0)] = 25.0
    shadows: Annotated[bool, Bool] = False
    msaa: Annotated[int, Field(description="anti-aliasing samples per pixel of films and "
                                           "replays: 0 (off), 2, 4 or 8"),
                    PlainValidator(lambda v: _msaa(v)),
                    WithJsonSchema({"type": "integer", "enum": [0, 2, 4, 8]})] = 4


class FilmSettings(Spec):
    """The film's editing and camera-work keys (issue 8; used by the engine and
    ``director report``)."""

    min_shot: Annotated[float, Num(0.0, 60.0)] = Field(
        1.5, description="s, the shortest shot: an earlier cut waits (editing hysteresis)")
    interrupt_cuts: Annotated[bool, Bool] = Field(
        False, description="a new holder of `viewpoint` (an interruption: the phone rings) "
                           "cuts at once, even before min_shot (the short shot is reported)")
    max_shot: Annotated[float, Num(0.5, 600.0)] = Field(
        12.0, description="s, the longest shot the report accepts")
    clearance: Annotated[float, Num(0.0, 5.0)] = Field(
        0.5, description="m, no camera comes closer to an actor")
    accel: Annotated[float, Num(0.01, 100.0)] = Field(
        2.0, description="m/s^2, the live camera's acceleration bound")
    angular_accel: Annotated[float, Num(1.0, 10000.0)] = Field(
        180.0, description="deg/s^2, the live camera's angular acceleration bound")
    coverage: Annotated[bool, Bool] = Field(
        True, description="the default coverage (`@behaviours/coverage.hpts`, lowest "
                          "priority) gives the live camera a master shot whenever nobody "
                          "holds `viewpoint` (no dead air)")
    end_on: Annotated[str | None, Name] = Field(
        None, description="an event the behaviours emit (e.g. the thanks panel's): the run "
                          "ends `end_hold` s after it, before `duration` (a short path of a "
                          "story does not end on a long static shot)")
    end_hold: Annotated[float, Num(0.0, 600.0)] = Field(
        4.0, description="s, the run goes on after `end_on`")

    @model_validator(mode="after")
    def _shot_lengths(self) -> FilmSettings:
        if self.min_shot >= self.max_shot:
            raise _bad(f"min_shot ({self.min_shot:g} s) must be shorter than max_shot "
                       f"({self.max_shot:g} s)")
        return self


def _rgb(v: Any) -> tuple:
    return _color(v)[:3]


RGB = Check(_rgb, {"type": "array", "items": {"type": "number", "minimum": 0, "maximum": 1},
                   "minItems": 3, "maxItems": 4})


class Scene(Spec):
    background: Annotated[tuple[float, ...], RGB] = (0.1, 0.1, 0.12)
    ambient: Annotated[tuple[float, ...], RGB] = (0.3, 0.3, 0.3)
    objects: list[ObjectSpec] = Field(default_factory=list)
    lights: list[LightSpec] = Field(default_factory=list)


def _default_resources() -> list[ResourceSpec]:
    return [ResourceSpec(name="viewpoint"), ResourceSpec(name="vision", per="actor")]


def _version(v: Any) -> int:
    v = _integer(v)
    if v != FORMAT_VERSION:
        raise _bad(f"this director reads story format {FORMAT_VERSION}, the file says {v}")
    return v


class StoryFile(Spec):
    """A story file (see ``stories/README.md``)."""

    model_config = ConfigDict(extra="forbid", arbitrary_types_allowed=True,
                              title="director story",
                              json_schema_extra={"$id": "story.schema.json"})

    version: Annotated[int, PlainValidator(_version), WithJsonSchema(
        {"type": "integer", "const": FORMAT_VERSION})] = FORMAT_VERSION
    title: Annotated[str | None, Text] = None
    description: Annotated[str | None, Text] = None
    duration: Annotated[float, Num(positive=True)] = Field(description="seconds of story")
    dt: Annotated[float, Num(positive=True)] = Field(
        0.04, description="s per tick (at most 1)", json_schema_extra={"maximum": 1})
    seed: Annotated[int, Int(0, 2**63 - 1)] = 0
    render: RenderSettings = Field(default_factory=RenderSettings)
    film: FilmSettings = Field(default_factory=FilmSettings)
    scene: Scene = Field(default_factory=Scene)
    actors: list[ActorSpec] = Field(default_factory=list)
    cameras: list[CameraSpec] = Field(default_factory=list)
    behaviours: list[BehaviourSpec] = Field(default_factory=list)
    resources: list[ResourceSpec] = Field(default_factory=_default_resources)
    timeline: list[TimelineEntry] = Field(default_factory=list)
    storyboard: list[StoryboardEntry] = Field(
        default_factory=list, description="the director's storyboard mode: a linear shot "
        "list, played by @behaviours/director.hpts's Storyboard (holds viewpoint)")
    interactive: list[InteractiveEvent] = Field(default_factory=list)
    parameters: dict[Annotated[str, Name], ParamDecl] = Field(
        default_factory=dict, description="the story's knobs: director run --param NAME=VALUE")

    @field_validator("dt")
    @classmethod
    def _tick(cls, v, info: ValidationInfo):
        if v > 1.0:
            raise _bad(f"{v:g} s is too coarse a tick (at most 1 s)")
        d = info.data.get("duration")
        if d is not None and d < v * (1 - 1e-9):
            raise _bad(f"duration: {d:g} s is shorter than one tick (dt = {v:g} s): "
                       "nothing would run")
        if d is not None and d / v > MAX_TICKS:
            raise _bad(f"duration: {d / v:.3g} ticks is too many (at most {MAX_TICKS})")
        return v

    def model_post_init(self, _ctx: Any) -> None:
        self.title = self.title or ""
        self.description = self.description or ""


class Story(StoryFile):
    """A validated story: the file's keys, plus where it was read from."""

    file: Path = Path()
    folder: Path = Path()
    source: str = ""

    @property
    def objects(self) -> list[ObjectSpec]:
        return self.scene.objects

    @property
    def lights(self) -> list[LightSpec]:
        return self.scene.lights

    @property
    def background(self) -> tuple[float, ...]:
        return self.scene.background

    @property
    def ambient(self) -> tuple[float, ...]:
        return self.scene.ambient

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


def json_schema() -> dict[str, Any]:
    """The JSON Schema of story files (``stories/story.schema.json``)."""
    schema = StoryFile.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    # a key whose None in the model means "not given" (its own check refuses a null):
    # no `default: null` the schema's own type would refuse -- in the top level's
    # properties and every definition's, their `anyOf` branches included
    objects = [schema, *schema.get("$defs", {}).values()]
    while objects:
        d = objects.pop()
        objects.extend(b for b in d.get("anyOf", []) if isinstance(b, dict))
        for prop in d.get("properties", {}).values():
            typ = prop.get("type")
            if "default" in prop and prop["default"] is None and typ is not None and \
                    typ != "null" and not (isinstance(typ, list) and "null" in typ):
                del prop["default"]
    return schema
# --------------------------------------------------------------------------- YAML nodes


@dataclass
class Node:
    """A YAML value with its 1-based line: ``value`` is a dict of Nodes for a
    mapping, a list of Nodes for a sequence, a Python scalar otherwise."""

    kind: str  # "map" | "seq" | "scalar"
    value: Any
    line: int
    key_line: int = 0  # a mapping's value: the line of its key

    def at(self, loc) -> tuple[Node, bool]:
        """The node at ``loc`` (keys and indices), or the deepest one on the way
        (second value False when ``loc`` does not exist)."""
        node = self
        for part in loc:
            if node.kind == "map" and isinstance(part, str) and part in node.value:
                node = node.value[part]
            elif node.kind == "seq" and isinstance(part, int) and 0 <= part < len(node.value):
                node = node.value[part]
            else:
                return node, False
        return node, True

    def lines(self, prefix: str = "") -> dict[str, int]:
        """Line of every value under this node, by dotted path (``args.paintings[1]``)."""
        out: dict[str, int] = {}
        items = (self.value.items() if self.kind == "map" else
                 ((f"[{i}]", v) for i, v in enumerate(self.value)) if self.kind == "seq"
                 else ())
        for k, v in items:
            path = f"{prefix}{k}" if k.startswith("[") or not prefix else f"{prefix}.{k}"
            out[path] = v.line
            out.update(v.lines(path))
        return out

    def plain(self) -> Any:
        if self.kind == "map":
            return {k: v.plain() for k, v in self.value.items()}
        if self.kind == "seq":
            return [v.plain() for v in self.value]
        return self.value


def compose(text: str, problems: list[Problem], file: str) -> Node | None:
    """Parse YAML text into a :class:`Node` tree with SafeLoader (safe tags only)."""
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
                    v.key_line = kline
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




# --------------------------------------------------------------------------- errors -> lines

#: list sections whose items are named in messages ("object 'ball'.radius: ...")
_SECTIONS = {("scene", "objects"): "object", ("scene", "lights"): "light",
             ("cameras",): "camera", ("actors",): "actor", ("behaviours",): "behaviour",
             ("resources",): "resource"}


def _valid_name(v: Any) -> str | None:
    try:
        return _name(v)
    except PydanticCustomError:
        return None


def _item_name(kind: str, item: Any) -> str | None:
    if kind == "resource" and isinstance(item, str):
        return _valid_name(item)
    if not isinstance(item, dict):
        return None
    n = item.get("name")
    if kind == "behaviour" and n is None:
        n = item.get("machine")
    return _valid_name(n)


def _label(loc: tuple, data: Any) -> str:
    """How a message names the place ``loc``: ``object 'ball'.path``, ``dt``,
    ``timeline[2]``..."""
    label, cur = "", data
    i = 0
    while i < len(loc):
        part = loc[i]
        kind = _SECTIONS.get(tuple(loc[:i]))
        if kind is not None and isinstance(part, int):
            item = cur[part] if isinstance(cur, list) and part < len(cur) else None
            name = _item_name(kind, item)
            label = f"{kind} '{name}'" if name else f"{'.'.join(map(str, loc[:i]))}[{part}]"
        elif isinstance(part, int):
            label += f"[{part}]"
        else:
            label = f"{label}.{part}" if label else str(part)
        if isinstance(cur, dict):
            cur = cur.get(part)
        elif isinstance(cur, list) and isinstance(part, int) and part < len(cur):
            cur = cur[part]
        else:
            cur = None
        i += 1
    return label


def _find_model(t: Any) -> type[BaseModel] | None:
    if isinstance(t, type) and issubclass(t, BaseModel):
        return t
    for a in typing.get_args(t):
        if (m := _find_model(a)) is not None:
            return m
    return None


def _model_at(loc: tuple) -> type[BaseModel] | None:
    cls: type[BaseModel] | None = StoryFile
    for part in loc:
        if isinstance(part, int) or cls is None:
            continue
        f = cls.model_fields.get(part)
        cls = _find_model(f.annotation) if f is not None else None
    return cls


def _problem(err: typing.Mapping[str, Any], root: Node, data: Any, file: str) -> Problem:
    """One pydantic error as ``story.yaml:LINE: message`` (the line of the YAML
    node it is about; of the key for an unknown key)."""
    loc = tuple(err["loc"])
    typ = err["type"]
    node, found = root.at(loc)
    if typ == "extra_forbidden":
        key = str(loc[-1])
        model = _model_at(loc[:-1])
        allowed = list(model.model_fields) if model is not None else []
        where = _label(loc[:-1], data) or "story"
        return Problem(node.key_line or node.line if found else node.line,
                       f"{where}: unknown key '{key}'{did_you_mean(key, allowed)}", file)
    if typ == "missing":
        where = _label(loc[:-1], data) or "story"
        return Problem(node.line, f"{where}: missing key '{loc[-1]}'", file)
    where = _label(loc, data)
    if typ == "story":
        msg = err["ctx"]["message"]
    elif typ in ("model_type", "model_attributes_type", "dict_type"):
        msg = f"expected a mapping of keys, got {_type_name(err.get('input'))}"
    elif typ == "list_type":
        msg = f"expected a list, got {_type_name(err.get('input'))}"
    else:  # pragma: no cover - every other error of the schema is one of ours
        msg = err["msg"]
    return Problem(node.line, f"{where}: {msg}" if where else msg, file)


# --------------------------------------------------------------------------- loading


class _Report:
    """Problems found after the schema: cross references, behaviour files."""

    def __init__(self, file: str):
        self.file = file
        self.problems: list[Problem] = []
        self.declared: list[tuple[str, str, int]] = []  # (kind, name, line), even if invalid

    def err(self, line: int, message: str) -> None:
        self.problems.append(Problem(int(line), message, self.file))


def check_story(path: str | Path, library: Path | None = None) -> tuple[Story | None,
                                                                        list[Problem]]:
    """Read and validate a story; returns ``(story, [])`` or ``(None, problems)``."""
    path = Path(path)
    label = str(path)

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
    rep = _Report(label)
    root = compose(text, rep.problems, label)
    if root is None:
        return None, rep.problems
    data = root.plain()
    folder = path.resolve().parent
    duration = data.get("duration") if isinstance(data, dict) else None
    ctx = {"folder": folder, "library": (library or LIBRARY_DIR).resolve(),
           "duration": float(duration) if isinstance(duration, (int, float)) and
           not isinstance(duration, bool) and math.isfinite(duration) else None}
    try:
        sf: StoryFile | None = StoryFile.model_validate(data, context=ctx)
    except ValidationError as exc:
        sf = None
        rep.problems.extend(_problem(e, root, data, label) for e in exc.errors())
    story = _partial(data, ctx) if sf is None else Story.model_construct(
        **{k: getattr(sf, k) for k in StoryFile.model_fields})
    story.file, story.folder, story.source = path.resolve(), folder, text
    _place(story, root, "resources" in data if isinstance(data, dict) else False)
    _declare(rep, root, data)
    _cross_check(rep, story)
    if rep.problems:
        return None, sorted(rep.problems)
    return story, []


def load_story(path: str | Path, library: Path | None = None) -> Story:
    """A validated :class:`Story`; raises :class:`StoryError` with every problem."""
    story, problems = check_story(path, library)
    if story is None:
        raise StoryError(problems)
    return story


def _valid_items(cls: type[Spec], items: Any, ctx: dict) -> list:
    """The items of a list section that are valid on their own (None for the
    others: positions are kept for the lines)."""
    out = []
    for it in items if isinstance(items, list) else []:
        try:
            out.append(cls.model_validate(it, context=ctx))
        except ValidationError:
            out.append(None)
    return out


def _partial(data: Any, ctx: dict) -> Story:
    """A story of the valid parts of an invalid file, for the cross checks (its own
    mistakes are reported by the schema already)."""
    d = data if isinstance(data, dict) else {}
    sc = d.get("scene") if isinstance(d.get("scene"), dict) else {}
    num = ctx["duration"] if ctx["duration"] is not None and ctx["duration"] > 0 else 10.0
    sections: dict[str, type[Spec]] = {
        "actors": ActorSpec, "cameras": CameraSpec, "behaviours": BehaviourSpec,
        "resources": ResourceSpec, "timeline": TimelineEntry, "interactive": InteractiveEvent}
    kw: dict[str, Any] = {k: _valid_items(c, d.get(k), ctx) for k, c in sections.items()}
    if "resources" not in d:
        kw["resources"] = _default_resources()
    scene = Scene.model_construct(objects=_valid_items(ObjectSpec, sc.get("objects"), ctx),
                                  lights=_valid_items(LightSpec, sc.get("lights"), ctx))
    return Story.model_construct(duration=num, scene=scene, **kw)


def _place(story: Story, root: Node, resources_given: bool) -> None:
    """Set every item's lines from the node tree, drop the invalid items (None), and
    sort the timeline (stable: same-time entries keep the file's order)."""
    def place(items: list, loc: tuple) -> list:
        out = []
        for i, it in enumerate(items):
            if it is None:
                continue
            node, found = root.at((*loc, i))
            if found:
                it.place(node.line, node.lines())
                for k in ("path",):
                    sub = getattr(it, k, None)
                    if isinstance(sub, PathSpec) and k in node.value:
                        sub.place(node.value[k].line, node.value[k].lines())
            out.append(it)
        return out

    story.scene.objects[:] = place(story.scene.objects, ("scene", "objects"))
    story.scene.lights[:] = place(story.scene.lights, ("scene", "lights"))
    for k in ("actors", "cameras", "behaviours", "timeline", "interactive", "storyboard"):
        setattr(story, k, place(getattr(story, k), (k,)))
    if resources_given:
        story.resources = place(story.resources, ("resources",))
    story.timeline.sort(key=lambda e: e.at)


def _declare(rep: _Report, root: Node, data: Any) -> None:
    """The names declared (valid names, even in items with other mistakes: one
    mistake is reported once)."""
    d = data if isinstance(data, dict) else {}
    sc = d.get("scene") if isinstance(d.get("scene"), dict) else {}
    for kind, loc, items in (("object", ("scene", "objects"), sc.get("objects")),
                             ("light", ("scene", "lights"), sc.get("lights")),
                             ("camera", ("cameras",), d.get("cameras")),
                             ("actor", ("actors",), d.get("actors"))):
        for i, it in enumerate(items if isinstance(items, list) else []):
            name = _item_name(kind, it)
            if name is not None:
                rep.declared.append((kind, name, root.at((*loc, i))[0].line))


def _cross_check(rep: _Report, story: Story) -> None:
    """Unique names; every name referenced is declared (declarations that had
    mistakes of their own still count, so one mistake is reported once)."""
    seen: dict[str, tuple[str, int]] = {}
    for kind, name, line in rep.declared:
        if name in seen:
            k0, l0 = seen[name]
            rep.err(line, f"{kind} '{name}': the name is already used by the {k0} at line {l0}")
        else:
            seen[name] = (kind, line)
    cams = [n for k, n, _ in rep.declared if k == "camera"]
    actors = [n for k, n, _ in rep.declared if k == "actor"]
    objects = [n for k, n, _ in rep.declared if k == "object"]

    def ref(what, name, line, kinds: str, pool):
        if name not in pool:
            rep.err(line, f"{what}: unknown {kinds} '{name}'{_did_you_mean(name, pool)}")

    for li in story.lights:
        if li.bound_to is not None:
            ref(f"light '{li.name}'.bound_to", li.bound_to, li.lines.get("bound_to", li.line),
                "camera", cams)
    seen_b: dict[str, int] = {}
    for b in story.behaviours:
        if b.name in seen_b:
            rep.err(b.line, f"behaviour '{b.name}': already declared at line {seen_b[b.name]}; "
                           f"give it a distinct 'name'")
        seen_b.setdefault(b.name, b.line)
        if b.agent is not None:
            ref(f"behaviour '{b.name}'.agent", b.agent, b.lines.get("agent", b.line),
                "camera or actor", cams + actors)
        if b.start > story.duration:
            rep.err(b.line, f"behaviour '{b.name}': starts after the end of the story")
    launched = _check_behaviour_files(rep, story.behaviours, story.resources, cams, actors,
                                      story)
    _check_actor_params(rep, story.actors, launched)
    seen_r: dict[str, int] = {}
    for r in story.resources:
        if r.name in seen_r:
            rep.err(r.line, f"resource '{r.name}': already declared at line {seen_r[r.name]}")
        seen_r.setdefault(r.name, r.line)
        if r.initial is not None:
            ref(f"resource '{r.name}'.initial", r.initial, r.lines.get("initial", r.line),
                "camera or actor", cams + actors)
    for e in story.timeline:
        if e.move is not None:
            ref(f"timeline move at {e.at:g} s", e.move, e.lines.get("move", e.line),
                "object", objects)
            if e.path is not None and not e.path.loop and e.path.times[-1] > story.duration:
                rep.err(e.line, f"move of '{e.move}' ends at {e.path.times[-1]:g} s, after "
                               f"the end of the story ({story.duration:g} s)")
    last = -1.0
    for e in story.storyboard:
        line = e.line
        ref(f"storyboard shot at {e.at:g} s", e.camera, e.lines.get("camera", line),
            "camera", cams)
        ref(f"storyboard shot at {e.at:g} s", e.subject, e.lines.get("subject", line),
            "actor", actors)
        if e.other is not None:
            ref(f"storyboard shot at {e.at:g} s", e.other, e.lines.get("other", line),
                "actor", actors)
            if e.other == e.subject:
                rep.err(line, f"storyboard shot at {e.at:g} s: a two-shot needs two "
                              f"different actors, got '{e.other}' twice")
        if e.at <= last:
            rep.err(line, f"storyboard shot at {e.at:g} s: the shots must be in time order "
                          f"(the one before is at {last:g} s)")
        if e.at > story.duration:
            rep.err(line, f"storyboard shot at {e.at:g} s: after the end of the story "
                          f"({story.duration:g} s)")
        last = e.at
    if story.storyboard and not any(r.name == "viewpoint" for r in story.resources):
        rep.err(story.storyboard[0].line, "a storyboard needs the `viewpoint` resource")

    check_interest(story.actors, story.objects, lambda a, msg: rep.err(a.line, msg))
    seen_i: dict[str, int] = {}
    for ev in story.interactive:
        if ev.event in seen_i:
            rep.err(ev.line, f"interactive event '{ev.event}': already declared at line "
                            f"{seen_i[ev.event]}")
        seen_i.setdefault(ev.event, ev.line)



def _check_behaviour_files(rep: _Report, behaviours: list[BehaviourSpec],
                           resources: list[ResourceSpec] | tuple[()] = (), cams=(), actors=(),
                           story: Story | None = None) -> dict[str, set[str] | None]:
    """Compile each behaviour file with hpts (any host primitive accepted here: the
    engine checks its own); the machine must exist and take the arguments given; a
    machine using a per-actor (per-camera) resource, itself or through the machines
    it starts, must drive an actor (a camera): the engine binds ``vision`` to
    ``AGENT.vision`` for it (``director.engine``).  Returns, per agent, the
    parameters of the machines launched on it (None: one of them could not be
    read -- its file does not compile, no such machine)."""
    per = {r.name: r.per for r in resources if r.per is not None}
    programs: dict[Path, Any] = {}
    flows: dict[int, Any] = {}
    launched: dict[str, set[str] | None] = {}
    # the Ink dialogue's knots (`say`), read once for every behaviour
    knots = _story_knots(story) if story is not None and behaviours else []
    for b in behaviours:
        if b.file not in programs:
            try:
                programs[b.file] = compile_files([b.file])
            except CompileError as exc:
                errs = exc.errors
                first = errs[0].headline() if errs else str(exc).splitlines()[0]
                more = f" (and {len(errs) - 1} more; run `hpts check`)" if len(errs) > 1 else ""
                rep.err(b.line, f"behaviour '{b.name}': {b.file.name} does not compile: "
                               f"{first}{more}")
                programs[b.file] = None
        prog = programs[b.file]
        if prog is None or b.machine not in prog.machines:
            if b.agent is not None:
                launched[b.agent] = None
            if prog is not None:
                rep.err(b.line, f"behaviour '{b.name}': no machine '{b.machine}' in "
                               f"{b.file.name}{_did_you_mean(b.machine, prog.machines)}")
            continue
        params = [p.name for p in prog.machines[b.machine].params]
        if b.agent is not None and launched.get(b.agent, set()) is not None:
            launched.setdefault(b.agent, set()).update(params)
        for k in b.args:
            if k not in params:
                rep.err(b.line, f"behaviour '{b.name}'.args: machine {b.machine} has no "
                               f"parameter '{k}'{_did_you_mean(k, params)}")
        if story is not None:
            _check_arg_names(rep, b, prog, story, cams, actors, flows, knots)
        kind = "actor" if b.agent in actors else "camera" if b.agent in cams else None
        for r, owner in sorted(machine_resources(prog, b.machine).items()):
            want = per.get(r)
            if want is None or want == kind or (b.agent is not None and kind is None):
                continue  # shared, right kind, or an unknown agent (reported already)
            via = "" if owner == b.machine else f" (through the machine {owner} it starts)"
            if b.agent is None:
                rep.err(b.line, f"behaviour '{b.name}': machine {b.machine} uses '{r}'{via}, "
                               f"one per {want}: give it the {want} it drives "
                               f"(agent: {want.upper()})")
            else:
                rep.err(b.line, f"behaviour '{b.name}': machine {b.machine} uses '{r}'{via}, "
                               f"one per {want}, but its agent '{b.agent}' is a {kind}")
    return launched


def _check_actor_params(rep: _Report, actors: list[ActorSpec],
                        launched: dict[str, set[str] | None]) -> None:
    """Every key of an actor's ``params`` is read by someone: the director
    (:data:`ENGINE_ACTOR_KEYS`) or a machine launched on the actor, which gets the
    params of its parameters' names (``director.engine`` ``_launch_args``) -- else
    it is a misspelling (``atentive``), silently ignored by a run.  Not checked
    for an actor one of whose behaviours could not be read (reported already)."""
    for a in actors:
        machine = launched.get(a.name, set())
        if machine is None:
            continue
        known = sorted(set(ENGINE_ACTOR_KEYS) | machine)
        for k in a.params:
            if k not in known:
                rep.err(a.lines.get(f"params.{k}", a.lines.get("params", a.line)),
                        f"actor '{a.name}'.params: unknown key '{k}'"
                        f"{_did_you_mean(k, known)}: neither a perception key nor `speed` "
                        f"nor a parameter of a machine launched on it")


def _story_knots(story: Story) -> list[str] | None:
    """The knots of the story's Ink dialogue (``dialogue/*.json`` in its folder, the first
    file, as :func:`director.scenario_prims.story_dialogue` reads it); [] with no such
    file; None when the file cannot be read as a compiled story (the run says why)."""
    import json

    from director.ink_dialogue import knots_of

    folder = Path(story.folder) / "dialogue" if story.folder is not None else None
    files = sorted(folder.glob("*.json")) if folder is not None and folder.is_dir() else []
    if not files:
        return []
    try:
        data = json.loads(safe_io.read_bytes(files[0], MAX_BYTES * 10).decode("utf-8-sig"))
    except (OSError, ValueError, RecursionError, DirectorError):
        return None
    return knots_of(data) or None


def _check_arg_names(rep: _Report, b: BehaviourSpec, prog, story: Story, cams, actors,
                     flows: dict[int, Any] | None = None, knots: list[str] | None = None):
    """At load time, the string arguments (and lists of strings) of a behaviour that
    name scene things must be declared names of the right kind (a run would fail
    at the call, seconds later, pointing at the behaviour file); so must the string
    literals of the behaviour file that reach a primitive's name parameter from the
    launched machine (``look_at(cam, "jean")``, a parameter's default the story does
    not override), reported at the behaviour's line as ``FILE:LINE:COL: ...``.
    ``flows`` caches one :class:`~hpts.analysis.NameFlow` per program; ``knots``: the
    story's Ink knots (:func:`_story_knots`, read once by the caller)."""
    try:
        cache = {} if flows is None else flows
        flow = cache.get(id(prog))
        if flow is None:
            flow = cache[id(prog)] = NameFlow(prog, name_kinds())
        kinds, must = flow.params(b.machine), flow.must(b.machine)
        literals = flow.literals(b.machine)
    except Exception:  # pragma: no cover - an unexpected model shape: checked at run time
        return
    objects = [o.name for o in story.objects]
    # the objects declared with a mistake of their own (refused, reported once)
    refused = {n for k, n, _ in rep.declared if k == "object"} - set(objects)
    choices = choice_kinds()
    pools = {
        "camera": list(cams), "actor": list(actors),
        "camera or actor": list(cams) + list(actors),
        "painting": [o.name for o in story.objects if o.type == "painting"],
        "object": objects, "target": objects + list(actors) + list(cams),
        "light": [n for k, n, _ in rep.declared if k == "light"],
        "knot": knots or [],
        # an enumerated string parameter's values (director.primitives.Choices)
        **{what: list(c.values) for what, c in choices.items()},
    }

    def unknown(x: str, ks, must) -> str | None:
        """The message for a name ``x`` that may be used as the kinds ``ks``, and
        certainly as ``must`` (see hpts.analysis.NameFlow), or None: it must name
        every kind of ``must`` and one of ``ks`` at least (a variable holding
        several values may lead each to another use).  A declared object refused for
        a mistake of its own (reported there) is not reported again."""
        if x in refused or (knots is None and ("knot" in must or "knot" in ks)):
            return None  # (no readable dialogue: `say` tells at run time)

        def order(kinds):  # the narrowest first
            return sorted((kd for kd in kinds if kd in pools), key=lambda kd: (len(pools[kd]), kd))
        kind = next((kd for kd in order(must) if x not in pools[kd]), None)
        may = order(ks)
        if kind is None and may and not any(x in pools[kd] for kd in may):
            kind = may[-1]  # named as none of them: said as the widest
        if kind is None:
            return None
        pool = pools[kind] if kind in must else list(dict.fromkeys(
            n for kd in may for n in pools[kd]))
        listing = f"; {kind}s: {', '.join(pool)}" if kind in ("painting", "knot") and pool else ""
        if kind in choices:
            listing = f"; {choices[kind].plural}: {', '.join(pools[kind])}"
        if kind == "knot" and not pools["knot"]:
            listing = ": this story has no Ink dialogue (no dialogue/*.json in its folder)"
        typ = next((f"a {o.type}" for o in story.objects if o.name == x), None)
        typ = typ or ("an actor" if x in actors else "a camera" if x in cams else None)
        if typ is not None:  # a declared thing of another kind (the floor, a walker)
            listing = f" ('{x}' is {typ}){listing}"
        return f"unknown {kind} '{x}'{_did_you_mean(x, pool)}{listing}"

    for k, v in b.args.items():
        if k not in kinds:
            continue
        here = b.lines.get(f"args.{k}", b.line)
        items = [(v, here)] if isinstance(v, str) else (
            [(x, b.lines.get(f"args.{k}[{j}]", here)) for j, x in enumerate(v)]
            if isinstance(v, list) else [])
        for x, n in items:
            msg = unknown(x, kinds[k], must.get(k, ())) if isinstance(x, str) else None
            if msg is not None:
                rep.err(n, f"behaviour '{b.name}'.args.{k}: {msg}")
    # the launched machine's parameters the story gives (director.engine._launch_args:
    # args, the agent as the first one, the agent actor's params, story parameters)
    params = [p.name for p in prog.machines[b.machine].params]
    given = set(b.args) | set(story.parameters) | set(params[:1] if b.agent else ())
    given |= {k for a in story.actors if a.name == b.agent for k in a.params}
    for lit in literals:
        # a default the story gives a value for is not used; "" is the files' "none"
        if (lit.param is not None and lit.machine == b.machine and lit.param in given) \
                or lit.value == "":
            continue
        msg = unknown(lit.value, lit.kinds, lit.must)
        if msg is not None:
            via = "" if lit.machine == b.machine else f" (machine {lit.machine})"
            rep.err(b.line, f"behaviour '{b.name}': {lit.loc}: {msg}{via}")
