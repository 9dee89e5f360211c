"""The path a run took through its scenario: the scenes visited and the ending.

A scenario machine announces each scene it enters with the hpts event
``scene(NAME)`` and its ending with ``ending(NAME)`` (the night grocery's
``behaviours/scenario.hpts``); the run's trace (``trace.jsonl``) keeps them with
their times.  :func:`scenario_path` reads them back::

    {"scenes": ["credits", "shop_walk", ...],        # in order, repeats kept
     "scene_times": [0.04, 4.56, ...],
     "ending": "family",                              # None if the run stopped before
     "user_events": [{"t": 30.0, "event": "phone_ring"}]}

``director report RUN --json`` includes ``scenes`` and ``ending`` (``director/report.py``
calls :func:`report_fields`); ``python -m director.scenario_report RUN`` prints the
same JSON on its own.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from director.errors import DirectorError


class ScenarioReportError(DirectorError, ValueError):
    """A run folder with no scenario path to report (clean message)."""


def scenario_path(folder: str | Path) -> dict:
    folder = Path(folder)
    trace = folder / "trace.jsonl"
    if not trace.is_file():
        raise ScenarioReportError(f"{folder}: not a run folder (no trace.jsonl)")
    scenes, times, ending = [], [], None
    with trace.open(encoding="utf-8") as fh:
        for raw in fh:
            try:
                rec = json.loads(raw)
            except ValueError:
                continue  # a killed run's last line
            if not isinstance(rec, dict):
                continue
            ev, args = rec.get("event"), rec.get("args") or []
            if ev == "scene" and args:
                scenes.append(str(args[0]))
                times.append(float(rec.get("t", 0.0)))
            elif ev == "ending" and args:
                ending = str(args[0])
    user = []
    ev_file = folder / "events.json"
    if ev_file.is_file():
        try:
            user = json.loads(ev_file.read_text(encoding="utf-8"))
        except ValueError:
            user = []
    return {"scenes": scenes, "scene_times": times, "ending": ending, "user_events": user}


def report_fields(folder: str | Path) -> dict:
    """The keys ``director report --json`` adds: ``scenes`` and ``ending``."""
    p = scenario_path(folder)
    return {"scenes": p["scenes"], "ending": p["ending"]}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m director.scenario_report RUN", file=sys.stderr)
        return 2
    try:
        print(json.dumps(scenario_path(argv[0]), indent=1))
    except ScenarioReportError as exc:
        print(f"director: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
