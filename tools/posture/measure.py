"""Head pitch and trunk flexion of a run's actors, per scene of its scenario.

    PYTHONPATH=$PWD .venv/bin/python tools/posture/measure.py RUN [--actors jean,sara] [--json]

RUN is a ``director run`` folder.  Per actor and per state of the scenario machine
(the trace's ``Scenario#...`` moves; the whole run for stories without one): the
largest head pitch, trunk flexion and neck flexion (deg), as
:mod:`servo.humanoid.posture` defines them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import yaml

from director.recording import Recording
from servo.humanoid.posture import posture_series


def scenes(run: Path) -> list[tuple[str, float, float]]:
    """(state, entered, left) of the scenario machine's states, from the trace (its
    regions run in parallel: a state lasts until the move out of it)."""
    rows = [json.loads(x) for x in (run / "trace.jsonl").read_text().splitlines()]
    moves = [r for r in rows if str(r.get("machine", "")).startswith("Scenario#") and "to" in r]
    end = max((r.get("t", 0.0) for r in rows), default=0.0) + 1.0
    out = []
    for i, a in enumerate(moves):
        t1 = next((float(b["t"]) for b in moves[i + 1:] if b.get("from") == a["to"]), end)
        out.append((a["to"], float(a["t"]), t1))
    return out


def measure(run: Path, actors=None) -> dict:
    from director.humanoid_agent import actor_humanoid

    run = Path(run)
    # the run's copy of story.yaml, read for its actors' heights only (its meshes and
    # behaviour files stay in the story's folder)
    doc = yaml.safe_load((run / "story.yaml").read_text(encoding="utf-8"))
    specs = {a["name"]: SimpleNamespace(height=a.get("height")) for a in doc.get("actors", [])}
    rec = Recording.open(run / "recording")
    t = np.asarray(rec.times)
    names = actors or list(specs)
    windows = scenes(run) or [("run", float(t[0]), float(t[-1]) + 1.0)]
    out: dict = {}
    for name in names:
        h = actor_humanoid(specs[name])
        s = posture_series(h, rec.joints(name))
        per = {}
        for state, t0, t1 in windows:
            m = (t >= t0) & (t < t1)
            if not m.any():
                continue
            per[state] = {k: round(float(v[m].max()), 1) for k, v in s.items()}
        per["*"] = {k: round(float(v.max()), 1) for k, v in s.items()}
        out[name] = per
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--actors", default="")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = measure(a.run, [x for x in a.actors.split(",") if x] or None)
    if a.json:
        print(json.dumps(res, indent=1))
        return
    for name, per in res.items():
        print(f"{name}: max head pitch / trunk flexion / neck flexion (deg)")
        for state, v in per.items():
            print(f"  {state:18s} {v['head_pitch']:6.1f} {v['trunk_flexion']:6.1f} "
                  f"{v['neck_flexion']:6.1f}")


if __name__ == "__main__":
    main()
