"""A run's user events file (``events.json``): reading it back, every edge checked.

``events.json`` is ``[{"t": 3.2, "event": "phone_ring"}, ...]``: the events a user
typed during a ``--live`` run, stamped with the simulation time, so that ``director
run STORY --events DIR/events.json`` replays them exactly.  The file may come from
anyone, so :func:`read_events` refuses, with the file's path and the entry's index:

- anything but a regular file (a FIFO would block the run for ever), files over
  :data:`MAX_BYTES`, text that is not UTF-8 JSON, JSON nested deeper than Python's
  parser goes (``[[[[...]]]]``);
- entries that are not ``{"t": number, "event": name}``; times that are not finite
  or outside ``[0, 1e9]`` s; more than :data:`MAX_EVENTS` entries;
- event names that are empty, longer than :data:`MAX_NAME`, hold control
  characters (newline, NUL...), spaces, ``/``, ``\\`` or ``:``;
- with ``declared`` (the story's ``interactive`` events): names the story does not
  declare -- the same rule as typing them live.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path

from director import safe_io
from director.errors import DirectorError

MAX_BYTES = 10_000_000
MAX_EVENTS = 100_000
MAX_NAME = 200
MAX_TIME = 1e9


class EventsFileError(DirectorError, ValueError):
    """An events file that cannot be replayed (the message names the file)."""


def name_problem(name: object) -> str | None:
    """Why ``name`` cannot be an event name, or None."""
    if not isinstance(name, str):
        return "an event name must be a text"
    if not name.strip():
        return "an event name cannot be empty"
    if len(name) > MAX_NAME:
        return f"an event name is at most {MAX_NAME} characters"
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return "an event name cannot hold control characters (newline, NUL, ...)"
    if any(c in name for c in " /\\:"):
        return "an event name cannot hold spaces, '/', '\\' or ':'"
    return None


def read_events(path: str | Path, declared: Iterable[str] | None = None
                ) -> list[tuple[float, str]]:
    """The ``(time, name)`` pairs of an events file (see the module docstring)."""
    path = Path(path)
    try:
        text = safe_io.read_text(path, MAX_BYTES)
    except OSError as exc:
        raise EventsFileError(f"{path}: cannot read the events file: "
                              f"{exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except RecursionError:
        raise EventsFileError(f"{path}: not an events file (JSON nested too deeply)") from None
    except ValueError as exc:
        raise EventsFileError(f"{path}: not an events file ({exc})") from None
    if not isinstance(data, list):
        raise EventsFileError(f"{path}: not an events file (expected a JSON list of "
                              '{"t": seconds, "event": name})')
    if len(data) > MAX_EVENTS:
        raise EventsFileError(f"{path}: more than {MAX_EVENTS} events")
    known = None if declared is None else set(declared)
    out = []
    for i, d in enumerate(data):
        where = f"{path}: entry {i}"
        if not isinstance(d, dict) or "t" not in d or "event" not in d:
            raise EventsFileError(f"{where}: expected {{\"t\": seconds, \"event\": name}}")
        t = d["t"]
        if isinstance(t, bool) or not isinstance(t, int | float):
            raise EventsFileError(f"{where}: 't' must be a number of seconds")
        t = float(t) if abs(t) < 1e300 else math.inf
        if not math.isfinite(t) or not 0 <= t <= MAX_TIME:
            raise EventsFileError(f"{where}: event times must be finite, >= 0 and <= "
                                  f"{MAX_TIME:g} s")
        name = d["event"]
        why = name_problem(name)
        if why is not None:
            raise EventsFileError(f"{where}: {why} (got {str(name)[:60]!r})")
        out.append((t, name))
    if known is not None:
        for i, (_, name) in enumerate(out):
            if name not in known:
                listing = ", ".join(sorted(known)) if known else "none"
                raise EventsFileError(f"{path}: entry {i}: the story declares no interactive "
                                      f"event {name!r} (interactive events: {listing})")
    return out


__all__ = ["EventsFileError", "read_events", "name_problem", "MAX_EVENTS", "MAX_NAME"]
