"""Run traces: one JSON object per line, byte-identical for the same seed.

Record kinds (every record has ``"t"``, seconds, rounded to :data:`DIGITS`):

* state change ``{"t": 1.24, "machine": "Room#2", "from": "Observe",
  "to": "Pause", "why": "preempted: viewpoint taken by Dialogue#3 (2.0 > 1.0)"}``
  -- plus ``"path"`` (``"Room#2/Shoot.Left"``: machine, composite state and
  region) when the change happens inside a region of a composite state;
* resource change ``{"t": ..., "resource": "viewpoint", "holder": "Dialogue#3"}``
  (``null`` when released);
* event ``{"t": ..., "event": "dialogue_start", "args": [...]}``;
* launch ``{"t": ..., "launch": "Dialogue#3", "machine_type": "Dialogue",
  "parent": "Director#1" | null}``, stop ``{"t": ..., "stop": "Dialogue#3"}``,
  a launch waiting for its initial resources ``{"t": ..., "waiting": "Room#4",
  "for": ["viewpoint"]}``, hot reloads ``{"t": ..., "reload": "ok" | "error", ...}``;
* with ``Runtime(trace_vars=True)`` (``hpts run --trace-vars``), variable writes
  ``{"t": ..., "write": "Room#2", "var": "i", "value": 3}`` (a value longer than
  200 characters of JSON is cut and ends with ``...``).

The records are written from the tick's :class:`hpts.steps.StepRecord`.

Machine names are ``Name#k`` with ``k`` the launch counter of the run (unique
and stable).  Floats are rounded to 6 decimals everywhere in a record, keys
keep their insertion order, so two runs with the same inputs and seed write the
same bytes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any, cast

DIGITS = 6


MAX_DEPTH = 64  # deeper values are cut in the trace (see the resource budget)


def clean(value: object, _depth: int = 0) -> object:
    """Round floats (recursively) and turn runtime values into JSON-able text.
    A non-finite float becomes the string ``"inf"`` / ``"-inf"`` / ``"nan"``
    (never the non-JSON token ``Infinity``); values nested deeper than
    :data:`MAX_DEPTH` become ``"..."``."""
    if isinstance(value, float):
        if value != value or value in (math.inf, -math.inf):
            return str(value)
        r = round(value, DIGITS)
        return 0.0 if r == 0 else r
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if _depth >= MAX_DEPTH:
        return "..."
    if isinstance(value, (list, tuple)):
        return [clean(v, _depth + 1) for v in value]
    if isinstance(value, dict):
        return {str(k): clean(v, _depth + 1) for k, v in value.items()}
    try:
        return {str(k): clean(v, _depth + 1)
                for k, v in dict(cast(Any, value)).items()}  # a Record, or TypeError
    except (TypeError, ValueError):
        return repr(value)


def clean_bounded(value: object, chars: int) -> object:
    """:func:`clean`, but a value whose JSON text would exceed ``chars``
    characters becomes the start of that text followed by ``...`` (at most
    ``chars`` elements are looked at, so a huge value costs no more than a small
    one)."""
    out: list[str] = []
    n = 0

    def walk(v, depth):
        nonlocal n
        if n > chars:
            return
        if isinstance(v, (list, tuple)) or isinstance(v, dict) or (
                not isinstance(v, (str, int, float, bool)) and v is not None and
                hasattr(v, "keys")):
            if depth >= MAX_DEPTH:
                out.append('"..."')
                n += 5
                return
            items = list(v.items()) if hasattr(v, "items") else None
            seq = items if items is not None else v
            out.append("{" if items is not None else "[")
            n += 1
            for k, x in enumerate(seq):
                if n > chars:
                    break
                if k:
                    out.append(", ")
                    n += 2
                if items is not None:
                    key = json.dumps(str(x[0]), ensure_ascii=False)
                    out.append(key + ": ")
                    n += len(key) + 2
                    walk(x[1], depth + 1)
                else:
                    walk(x, depth + 1)
            out.append("}" if items is not None else "]")
            n += 1
            return
        if isinstance(v, str) and len(v) > chars:
            v = v[: chars + 1]
        text = json.dumps(clean(v), ensure_ascii=False)
        out.append(text)
        n += len(text)

    walk(value, 0)
    text = "".join(out)
    if n <= chars:
        return clean(value)
    return text[:chars] + "..."


def dumps(record: dict) -> str:
    return json.dumps(clean(record), separators=(", ", ": "), ensure_ascii=False)


class TraceWriter:
    """A record listener writing JSON lines to a file (parent folder created)."""

    def __init__(self, target: str | Path | IO[str]):
        if isinstance(target, (str, Path)):
            p = Path(target)
            p.parent.mkdir(parents=True, exist_ok=True)
            self._fh: IO[str] = p.open("w", encoding="utf-8", newline="\n")
            self._own = True
        else:
            self._fh, self._own = target, False

    def __call__(self, record: dict) -> None:
        self._fh.write(dumps(record) + "\n")

    def flush(self) -> None:
        """Push the lines written so far to the file (a killed run keeps them)."""
        self._fh.flush()

    def close(self) -> None:
        if self._own:
            self._fh.close()
        else:
            self._fh.flush()


class TraceMemory:
    """A record listener keeping the (cleaned) records in a list."""

    def __init__(self) -> None:
        self.records: list[dict] = []

    def __call__(self, record: dict) -> None:
        self.records.append(cast(dict, clean(record)))

    def states(self, machine: str | None = None) -> list[dict]:
        return [r for r in self.records if "to" in r and (machine is None or
                                                           r["machine"] == machine)]

    def holders(self, resource: str) -> list[tuple[float, str | None]]:
        return [(r["t"], r["holder"]) for r in self.records if r.get("resource") == resource]


def read_trace(path: str | Path) -> list[dict]:
    with open(path, encoding="utf-8") as fh:
        return [json.loads(line) for line in fh if line.strip()]


def timeline_line(r: dict) -> str:
    """One human-readable line of the timeline printed by ``hpts run``."""
    t = f"{r['t']:8.2f}s"
    if "event" in r:  # before transitions: an event sent to a machine has a "to" too
        args = r.get("args")
        text = (f"({', '.join(json.dumps(clean(a), ensure_ascii=False) for a in args)})"
                if args else "")
        to = f" to {r['to']}" if r.get("to") else ""
        return f"{t}  event {r['event']}{text}{to}"
    if "to" in r:
        where = r.get("path", r["machine"])
        why = f"  ({r['why']})" if r.get("why") else ""
        if r["from"] is None:
            return f"{t}  {where}: enter {r['to']}{why}"
        return f"{t}  {where}: {r['from']} -> {r['to']}{why}"
    if "resource" in r:
        h = r["holder"]
        return f"{t}  [{r['resource']}] " + (f"held by {h}" if h else "released")
    if "launch" in r:
        par = f" by {r['parent']}" if r.get("parent") else ""
        return f"{t}  launch {r['launch']}{par}"
    if "stop" in r:
        return f"{t}  stop {r['stop']}"
    if "waiting" in r:
        return f"{t}  launch of {r['waiting']} waits for {', '.join(r['for'])}"
    if "reload" in r:
        return f"{t}  reload: {r['reload']}"
    if "write" in r:
        return f"{t}  {r['write']}.{r['var']} = {json.dumps(r['value'], ensure_ascii=False)}"
    return f"{t}  {dumps(r)}"


Listener = Callable[[dict], None]
