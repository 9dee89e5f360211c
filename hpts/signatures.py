"""Host primitive signatures (contract 1 of the project): what a host offers a
behaviour -- its primitives (names, parameters with kinds and defaults, the
fields of the handle they return) and the events it raises::

    {"host": "director",
     "primitives": [{"name": "look_at", "doc": "...",
                     "params": [{"name": "actor", "kind": "actor"},
                                {"name": "gain", "kind": "number", "default": 1.0},
                                {"name": "size", "kind": "string",
                                 "choices": ["close", "full"]}],
                     "handle": ["status", "error"]}],
     "events": [{"name": "zone_enter", "doc": "..."}]}

A parameter's ``choices`` (optional) are the values an enumerated string takes
(the host checks them; hpts only carries them).  ``hpts check --host NAME|FILE.json``
reads them: NAME through the ``hpts.hosts``
entry-point group (hpts never imports the host), FILE.json as the same dict in
JSON.  The compiler then checks every primitive call's name, arity and the
kinds of its arguments whose type is known; the stub host (``hpts run --host``)
offers exactly these primitives.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import NoReturn

from hpts.errors import HptsError
from hpts.files import file_problem

KINDS = ("camera", "actor", "object", "light", "place", "number", "string", "bool", "list",
         "map", "any")
# which kinds a value of a known type may be given to (a name of a camera, an
# actor, an object or a place is written as a string, or a parameter holding one;
# a place may also be a point, a list [x, y, z])
ACCEPTS = {
    "number": {"number", "any"},
    "string": {"string", "camera", "actor", "object", "light", "place", "any"},
    "bool": {"bool", "any"},
    "list": {"list", "place", "any"},
    "map": {"map", "any"},
}


class SignatureError(HptsError):
    """A host's signatures cannot be read (usage error of ``--host``)."""


def load_host(spec: str) -> dict:
    """The signatures dict of ``--host spec``: a JSON file, or an entry point of the
    ``hpts.hosts`` group (a callable returning the dict)."""
    if spec.endswith(".json") or Path(spec).is_file():
        problem = file_problem(spec)
        if problem is not None:
            raise SignatureError(f"--host {spec}: {problem}")
        try:
            with open(spec, "rb") as f:
                data = json.loads(f.read(10_000_001).decode("utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
            raise SignatureError(f"--host {spec}: cannot read the signatures: {e}") from None
    else:
        from importlib.metadata import entry_points

        found = [ep for ep in entry_points(group="hpts.hosts") if ep.name == spec]
        if not found:
            known = sorted(ep.name for ep in entry_points(group="hpts.hosts"))
            raise SignatureError(f"--host {spec}: no such host (installed: "
                                 f"{', '.join(known) or 'none'}; or give a FILE.json)")
        try:
            data = found[0].load()()
        except Exception as e:  # the host's own failure: said cleanly
            raise SignatureError(f"--host {spec}: the host's signatures failed: "
                                 f"{type(e).__name__}: {e}") from None
    return validate(data, spec)


def validate(data: object, where: str = "signatures") -> dict:
    """Check the shape of a signatures dict (names, kinds); return it."""
    def bad(msg: str) -> NoReturn:
        raise SignatureError(f"--host {where}: {msg}")

    if not isinstance(data, dict) or not isinstance(data.get("primitives", []), list):
        bad('expected {"host": ..., "primitives": [...], "events": [...]}')
    for p in data.get("primitives", []):
        if not isinstance(p, dict) or not isinstance(p.get("name"), str):
            bad("every primitive needs a name")
        params = p.get("params", [])
        if not isinstance(params, list):
            bad(f"primitive {p['name']}: params must be a list")
        for q in params:
            if not isinstance(q, dict) or not isinstance(q.get("name"), str):
                bad(f"primitive {p['name']}: every parameter needs a name")
            if q.get("kind", "any") not in KINDS:
                bad(f"primitive {p['name']}: parameter {q['name']} has an unknown kind "
                    f"{q.get('kind')!r} (kinds: {', '.join(KINDS)})")
    for e in data.get("events", []):
        if not isinstance(e, dict) or not isinstance(e.get("name"), str):
            bad("every event needs a name")
    return data


def by_name(data: dict) -> dict[str, dict]:
    return {p["name"]: p for p in data.get("primitives", [])}


def check_call(sig: dict, n_args: int, kwargs: list[str], types: list[str | None],
               kw_types: dict[str, str | None]) -> list[str]:
    """Problems of one call of primitive ``sig`` (messages without the place)."""
    name = sig["name"]
    params = sig.get("params", [])
    names = [q["name"] for q in params]
    out = []
    if n_args > len(params):
        out.append(f"{name}() takes at most {len(params)} argument"
                   f"{'s' if len(params) != 1 else ''} ({n_args} given)")
    given = set(names[:n_args])
    for k in kwargs:
        if k not in names:
            out.append(f"{name}() has no parameter '{k}' (parameters: "
                       f"{', '.join(names) or 'none'})")
        elif k in given:
            out.append(f"{name}(): parameter '{k}' given twice")
        given.add(k)
    missing = [q["name"] for q in params if "default" not in q and q["name"] not in given]
    if missing:
        out.append(f"{name}() needs {', '.join(repr(m) for m in missing)}")
    for q, t in [*zip(params, types), *((next((p for p in params if p["name"] == k), None), t)
                                         for k, t in kw_types.items())]:
        if q is None or t in (None, "any", "none"):
            continue
        kind = q.get("kind", "any")
        if kind not in ACCEPTS.get(t, {kind}):
            out.append(f"{name}(): parameter '{q['name']}' is {_a(kind)}, got {_a(t)}")
    return out


def _a(word: str) -> str:
    return ("an " if word[0] in "aeiou" else "a ") + word
