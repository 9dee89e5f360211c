"""Story parameters: declared in a story, set on the command line.

A story declares the knobs a player may turn before the run::

    parameters:
      sara_pregnant: {type: bool, default: true, doc: Sara is expecting a child}
      jean_shy: {type: number, default: 0.1, min: 0, max: 1, doc: Jean's shyness}
      caller: {type: choice, choices: [mother, mistress], default: mother}

and ``director run STORY --param sara_pregnant=false --param jean_shy=0.7`` sets
them.  Types: ``bool`` (``true``/``false``, ``yes``/``no``, ``1``/``0``), ``number``
(with optional ``min``/``max``), ``integer`` (idem), ``text``, ``choice`` (one of
``choices``).  Every parameter has a default.  An unknown parameter or a value of
the wrong type is a clean error naming the parameter (and, for a typo, the
parameter meant); the values a run used are written to its folder
(``params.json``).

Where the values go: every behaviour whose machine has a parameter of the same
name gets the value (unless the behaviour's ``args`` give it), and the Ink
dialogue binds its global variables of the same name (``director.ink_dialogue``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from director.errors import DirectorError, did_you_mean

TYPES = ("bool", "number", "integer", "text", "choice")
TRUE = ("true", "yes", "on", "1")
FALSE = ("false", "no", "off", "0")


class ParamError(DirectorError, ValueError):
    """A parameter value that does not fit its declaration (clean message)."""


@dataclass
class ParamSpec:
    name: str
    type: str
    default: Any
    doc: str = ""
    min: float | None = None
    max: float | None = None
    choices: list[str] = field(default_factory=list)
    line: int = 0

    def describe(self) -> str:
        rng = ""
        if self.type in ("number", "integer") and (self.min is not None or self.max is not None):
            lo = "-inf" if self.min is None else f"{self.min:g}"
            hi = "inf" if self.max is None else f"{self.max:g}"
            rng = f" in [{lo}, {hi}]"
        if self.type == "choice":
            rng = f" one of {', '.join(self.choices)}"
        return f"{self.name} ({self.type}{rng}, default {format_value(self.default)})"

    def check(self, value: Any, where: str = "") -> Any:
        """The value converted to the parameter's type, or :class:`ParamError`.
        Strings (from the command line) are parsed; Python values are checked."""
        what = f"{where}parameter {self.name}"
        t = self.type
        if t == "bool":
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.strip().lower() in TRUE + FALSE:
                return value.strip().lower() in TRUE
            raise ParamError(f"{what}: expected true or false, got {value!r}")
        if t in ("number", "integer"):
            v = value
            if isinstance(v, str):
                try:
                    v = int(v) if t == "integer" else float(v)
                except ValueError:
                    raise ParamError(f"{what}: expected a{'' if t == 'number' else 'n'} "
                                     f"{'number' if t == 'number' else 'integer'}, "
                                     f"got {value!r}") from None
            if isinstance(v, bool) or not isinstance(v, (int, float)) or (
                    t == "integer" and not float(v).is_integer()):
                raise ParamError(f"{what}: expected a{'n integer' if t == 'integer' else ' number'}"
                                 f", got {value!r}")
            if not math.isfinite(float(v)):
                raise ParamError(f"{what}: must be finite, got {value!r}")
            if (self.min is not None and v < self.min) or (self.max is not None and v > self.max):
                raise ParamError(f"{what}: {v:g} is out of range "
                                 f"[{'-inf' if self.min is None else f'{self.min:g}'}, "
                                 f"{'inf' if self.max is None else f'{self.max:g}'}]")
            return int(v) if t == "integer" else float(v)
        if t == "text":
            if not isinstance(value, str):
                raise ParamError(f"{what}: expected a text, got {value!r}")
            return value
        if not isinstance(value, str) or value not in self.choices:
            raise ParamError(f"{what}: expected one of {', '.join(self.choices)}, got {value!r}"
                             + did_you_mean(value, self.choices))
        return value


def format_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def specs(story) -> dict[str, ParamSpec]:
    """A story's declared parameters (``story.parameters``, the schema's
    ``ParamDecl``) as :class:`ParamSpec` (their checks, their descriptions)."""
    out = {}
    for name, d in (getattr(story, "parameters", None) or {}).items():
        if isinstance(d, ParamSpec):
            out[name] = d
            continue
        out[name] = ParamSpec(name, d.type, d.default, d.doc or "", d.min, d.max,
                              list(d.choices or []))
    return out


def parse_assignments(items: list[str]) -> dict[str, str]:
    """``["a=1", "b=true"]`` (the command line's ``--param``) -> ``{"a": "1", ...}``."""
    out: dict[str, str] = {}
    for it in items:
        name, sep, value = it.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParamError(f"--param {it!r}: expected NAME=VALUE")
        if name in out:
            raise ParamError(f"--param {name} is given twice")
        out[name] = value.strip()
    return out


def resolve(declared: dict[str, ParamSpec], given: dict[str, Any]) -> dict[str, Any]:
    """Every declared parameter's value: the given one (checked) or its default."""
    unknown = [k for k in given if k not in declared]
    if unknown:
        k = unknown[0]
        known = ", ".join(declared) or "none"
        raise ParamError(f"unknown parameter {k!r}{did_you_mean(k, declared)}; this story's "
                         f"parameters: {known}")
    return {name: (p.check(given[name]) if name in given else p.default)
            for name, p in declared.items()}


def help_text(declared: dict[str, ParamSpec]) -> str:
    """One line per parameter (for ``director run STORY --param help``)."""
    if not declared:
        return "this story declares no parameters"
    return "\n".join(f"  {p.describe()}" + (f": {p.doc}" if p.doc else "")
                     for p in declared.values())
