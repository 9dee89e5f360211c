"""Story sweeps on Dask distributed: every parameter set, every moment an event may come.

``director sweep STORY --param NAME=V1,V2,... --event NAME@uniform(A,B) [--runs N]
[--render] [--scheduler ADDRESS] [--workers W] --out DIR``

What is run:

- ``--param NAME=V1,V2,...`` (repeatable): the values a story parameter takes;
  without ``--runs`` every combination of every ``--param`` is run (a grid);
- ``--event NAME@T`` (a fixed time, seconds), ``NAME@T1,T2,...`` (one of these times:
  part of the grid) or ``NAME@uniform(A,B)`` (a time drawn uniformly in [A, B]) --
  repeatable; every run receives these as user events (the run folder's
  ``events.json``, exactly as ``director run --events`` replays them);
- ``--runs N``: N runs in all, drawn at random instead of the grid (each parameter
  drawn among its values, each event time from its distribution); without it, a
  ``uniform`` event time is drawn once per grid point.

Draws come from one RNG seeded by ``--seed`` (default 0): the same command plans
the same runs.  Each run is identified by a hash of the story, its parameters and
its event times: ``DIR/runs/<id>/`` holds the run folder (``run/``), the events it
received and ``result.json``, written atomically by the worker when the run ends.
Re-running the same command skips the runs whose ``result.json`` exists (resume);
a crashed or killed worker loses no finished result; a failed run is retried
(``--retries``, default 1) and then recorded with its error.

Runs are independent ``director run`` processes executed by Dask workers: a
``LocalCluster`` of ``--workers`` processes on this machine by default, or the
cluster whose scheduler listens at ``--scheduler tcp://HOST:8786`` (start one with
``dask scheduler`` and ``dask worker tcp://HOST:8786`` on each machine; every
worker needs this project installed and the story folder at the same path).

Results: ``DIR/results.csv`` and ``DIR/results.parquet`` (one row per run:
``run_id``, ``param.<name>``, ``event.<name>`` (its time), ``status``, ``ending``,
``scenes``, the film report's figures when ``director report`` is available, and
``wall_s``), and ``DIR/summary.txt`` (which endings occur for which parameters; runs
with rule violations; failures), also printed.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from director.errors import DirectorError


class SweepError(DirectorError):
    """A sweep that cannot be planned or run (clean message for the CLI)."""


_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*$")
_UNIFORM = re.compile(r"^uniform\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)$")
MAX_RUNS = 100_000


@dataclass(frozen=True)
class EventSpec:
    """One ``--event``: fixed times (a grid axis) or a uniform distribution."""

    name: str
    times: tuple[float, ...] = ()
    uniform: tuple[float, float] | None = None


@dataclass
class RunSpec:
    run_id: str
    params: dict[str, str]
    events: list[tuple[float, str]]
    index: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def _finite(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise SweepError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v) or v < 0 or v > 1e9:
        raise SweepError(f"{what}: {text!r} must be a finite time in [0, 1e9] s")
    return v


def parse_param(spec: str) -> tuple[str, list[str]]:
    name, eq, values = spec.partition("=")
    name = name.strip()
    if not eq or not _NAME.match(name):
        raise SweepError(f"--param {spec!r}: expected NAME=V1,V2,...")
    vals = [v.strip() for v in values.split(",")]
    if not vals or any(not v for v in vals):
        raise SweepError(f"--param {spec!r}: empty value")
    return name, vals


def parse_event(spec: str) -> EventSpec:
    name, at, when = spec.partition("@")
    name = name.strip()
    if not at or not _NAME.match(name):
        raise SweepError(f"--event {spec!r}: expected NAME@T, NAME@T1,T2 or "
                         "NAME@uniform(A,B)")
    m = _UNIFORM.match(when.strip())
    if m:
        a = _finite(m.group(1), f"--event {spec}")
        b = _finite(m.group(2), f"--event {spec}")
        if b < a:
            raise SweepError(f"--event {spec!r}: uniform(A,B) needs A <= B")
        return EventSpec(name, uniform=(a, b))
    times = tuple(_finite(t.strip(), f"--event {spec}") for t in when.split(","))
    return EventSpec(name, times=times)


def _run_id(story: Path, params: dict[str, str], events: list[tuple[float, str]],
            render: bool, duration: float | None = None) -> str:
    key = json.dumps({"story": str(story), "params": sorted(params.items()),
                      "events": [[repr(t), e] for t, e in events], "render": render,
                      "duration": None if duration is None else repr(duration)})
    return hashlib.sha1(key.encode()).hexdigest()[:12]


def plan(story: Path, params: list[tuple[str, list[str]]], events: list[EventSpec],
         runs: int | None, seed: int = 0, render: bool = False,
         duration: float | None = None) -> list[RunSpec]:
    """The runs of a sweep, in a stable order (see the module docstring)."""
    names = [n for n, _ in params]
    if len(set(names)) != len(names):
        raise SweepError("a --param is given twice")
    rng = np.random.default_rng(seed)
    out: list[RunSpec] = []

    def draw_event(e: EventSpec, grid_t: float | None) -> float:
        if e.uniform is not None:
            a, b = e.uniform
            return float(round(rng.uniform(a, b), 3))
        return grid_t if grid_t is not None else e.times[int(rng.integers(len(e.times)))]

    if runs is None:
        grid_axes: list[list[Any]] = [vals for _, vals in params] + [
            list(e.times) if e.uniform is None else [None] for e in events]
        total = math.prod(len(a) for a in grid_axes) if grid_axes else 1
        if total > MAX_RUNS:
            raise SweepError(f"the grid has {total} runs (more than {MAX_RUNS}); "
                             "use --runs N to draw some of them")
        for combo in itertools.product(*grid_axes):
            p = dict(zip(names, combo[:len(names)]))
            ev = sorted((draw_event(e, t), e.name) for e, t in zip(events, combo[len(names):]))
            out.append(RunSpec("", p, ev))
    else:
        if not 1 <= runs <= MAX_RUNS:
            raise SweepError(f"--runs must be in [1, {MAX_RUNS}], got {runs}")
        for _ in range(runs):
            p = {n: vals[int(rng.integers(len(vals)))] for n, vals in params}
            ev = sorted((draw_event(e, None), e.name) for e in events)
            out.append(RunSpec("", p, ev))
    seen: dict[str, int] = {}
    for i, r in enumerate(out):
        r.index = i
        rid = _run_id(story, r.params, r.events, render, duration)
        seen[rid] = seen.get(rid, 0) + 1
        r.run_id = rid if seen[rid] == 1 else f"{rid}-{seen[rid]}"
    return out


def _write_json_atomic(path: Path, obj: Any) -> None:
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True, default=str))
    os.replace(tmp, path)


def _report(run: Path, env: dict) -> dict[str, Any]:
    """The film report's figures (``director report RUN --json``) when that command
    exists; ``{}`` otherwise."""
    r = subprocess.run([sys.executable, "-m", "director.cli", "report", str(run), "--json"],
                       capture_output=True, text=True, env=env, timeout=600)
    if r.returncode != 0 or not r.stdout.strip():
        return {}
    try:
        rep = json.loads(r.stdout.strip().splitlines()[-1])
    except ValueError:
        return {}
    return rep if isinstance(rep, dict) else {}


def run_one(story: str, out: str, spec: dict[str, Any], render: bool,
            duration: float | None = None, timeout_s: float = 3600.0) -> dict[str, Any]:
    """Run one sweep point in a fresh ``director run`` process (on a Dask worker),
    write its ``result.json`` atomically and return it. Raises on a failed run so
    that Dask retries it."""
    folder = Path(out) / "runs" / spec["run_id"]
    folder.mkdir(parents=True, exist_ok=True)
    events = folder / "events.json"
    _write_json_atomic(events, [{"t": t, "event": e} for t, e in spec["events"]])
    cmd = [sys.executable, "-m", "director.cli", "run", story, "--out", str(folder / "run"),
           "--events", str(events)]
    for k, v in spec["params"].items():
        cmd += ["--param", f"{k}={v}"]
    if not render:
        cmd.append("--no-render")
    if duration is not None:
        cmd += ["--duration", repr(duration)]
    env = {**os.environ, "PYOPENGL_PLATFORM": os.environ.get("PYOPENGL_PLATFORM", "egl")}
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout_s)
    wall = time.perf_counter() - t0
    (folder / "stderr.txt").write_text(r.stderr[-20000:])
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise RuntimeError(f"run {spec['run_id']} failed (exit {r.returncode}): {last}")
    result = {"run_id": spec["run_id"], "params": spec["params"],
              "events": spec["events"], "status": "ok", "wall_s": round(wall, 3),
              "report": _report(folder / "run", env)}
    _write_json_atomic(folder / "result.json", result)
    return result


def _row(res: dict[str, Any], params: list[str], events: list[str]) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": res["run_id"]}
    for p in params:
        row[f"param.{p}"] = res["params"].get(p)
    times = {e: t for t, e in res["events"]}
    for e in events:
        row[f"event.{e}"] = times.get(e)
    row["status"] = res["status"]
    rep = res.get("report") or {}
    row["ending"] = rep.get("ending")
    row["scenes"] = " > ".join(rep.get("scenes") or []) or None
    for k, v in sorted(rep.items()):
        if k in ("ending", "scenes"):
            continue
        if isinstance(v, (int, float, str, bool)) or v is None:
            row[k] = v
        elif k == "shot_length_s" and isinstance(v, dict):
            for kk, vv in v.items():
                if isinstance(vv, (int, float)):
                    row[f"shot_length_s.{kk}"] = vv
    row["wall_s"] = res.get("wall_s")
    row["error"] = res.get("error")
    return row


def write_tables(out: Path, rows: list[dict[str, Any]]) -> None:
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    tmp = out / "results.csv.partial"
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow(r)
    os.replace(tmp, out / "results.csv")
    import pyarrow as pa
    import pyarrow.parquet as pq

    data = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {int, float} and kinds:
            data[c] = pa.array([None if v is None else float(v) for v in vals], pa.float64())
        elif kinds == {bool}:
            data[c] = pa.array(vals, pa.bool_())
        else:
            data[c] = pa.array([None if v is None else str(v) for v in vals], pa.string())
    tmpq = out / "results.parquet.partial"
    pq.write_table(pa.table(data), tmpq)
    os.replace(tmpq, out / "results.parquet")


def summary(rows: list[dict[str, Any]], params: list[str]) -> str:
    lines = [f"{len(rows)} runs: {sum(r['status'] == 'ok' for r in rows)} ok, "
             f"{sum(r['status'] != 'ok' for r in rows)} failed"]
    by: dict[tuple, dict[str, int]] = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        key = tuple((p, r.get(f"param.{p}")) for p in params)
        end = r.get("ending") or "(no ending reported)"
        by.setdefault(key, {}).setdefault(end, 0)
        by[key][end] += 1
    if by:
        lines.append("endings by parameters:")
        for key, ends in sorted(by.items(), key=lambda kv: str(kv[0])):
            ps = ", ".join(f"{p}={v}" for p, v in key) or "(no parameters)"
            lines.append(f"  {ps}: " + ", ".join(f"{e} x{n}" for e, n in sorted(ends.items())))
    viol = [r for r in rows if any(isinstance(r.get(k), (int, float)) and r.get(k)
                                   for k in ("line_of_action_violations", "jump_cuts",
                                             "short_shots"))]
    lines.append(f"runs with rule violations: {len(viol)}"
                 + (": " + ", ".join(r["run_id"] for r in viol) if viol else ""))
    failed = [r for r in rows if r["status"] != "ok"]
    for r in failed:
        lines.append(f"  failed {r['run_id']}: {r.get('error')}")
    return "\n".join(lines) + "\n"


def sweep(story: str | Path, out: str | Path, params: list[tuple[str, list[str]]],
          events: list[EventSpec], runs: int | None = None, render: bool = False,
          scheduler: str | None = None, workers: int = 2, retries: int = 1, seed: int = 0,
          duration: float | None = None, log=print) -> list[dict[str, Any]]:
    """Plan and run a sweep (see the module docstring); returns the result rows."""
    story = Path(story).resolve()
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    specs = plan(story, params, events, runs, seed, render, duration)
    results: dict[str, dict[str, Any]] = {}
    todo = []
    for s in specs:
        done = out / "runs" / s.run_id / "result.json"
        if done.is_file():
            try:
                results[s.run_id] = json.loads(done.read_text())
                continue
            except ValueError:
                pass
        todo.append(s)
    log(f"director: sweep of {len(specs)} runs ({len(specs) - len(todo)} already done) "
        f"into {out}/")
    if todo:
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            import logging

            # a failed run is reported by us, in one line: not as the workers' tracebacks
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.CRITICAL)
            client = Client(cluster)
        try:
            futs = {}
            for s in todo:
                spec = {"run_id": s.run_id, "params": s.params, "events": s.events}
                f = client.submit(run_one, str(story), str(out), spec, render, duration,
                                  key=f"run-{s.run_id}", retries=retries, pure=False)
                futs[f] = s
            n = 0
            for f in as_completed(futs):
                s = futs[f]
                n += 1
                try:
                    results[s.run_id] = f.result()
                    log(f"director: [{n}/{len(todo)}] {s.run_id} ok "
                        f"({results[s.run_id]['wall_s']:.1f} s)")
                except Exception as exc:  # noqa: BLE001 - a failed run is a result
                    results[s.run_id] = {"run_id": s.run_id, "params": s.params,
                                         "events": s.events, "status": "failed",
                                         "error": str(exc)}
                    log(f"director: [{n}/{len(todo)}] {s.run_id} FAILED: {exc}")
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    pnames = [n for n, _ in params]
    enames = list(dict.fromkeys(e.name for e in events))
    rows = [_row(results[s.run_id], pnames, enames) for s in specs]
    write_tables(out, rows)
    text = summary(rows, pnames)
    (out / "summary.txt").write_text(text)
    log(text.rstrip())
    return rows
