"""`director sweep`: planned runs on a Dask LocalCluster, results tables, resume."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from director.sweep import SweepError, parse_event, parse_param, plan

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYOPENGL_PLATFORM": "egl", "PYTHONPATH": str(ROOT)}


def _sweep(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "director.cli", "sweep", *args], cwd=cwd,
                          env=ENV, capture_output=True, text=True, timeout=900)


def test_plan_grid_is_every_combination_and_stable():
    params = [parse_param("a=1,2"), parse_param("b=x,y,z")]
    events = [parse_event("ring@3,7")]
    runs = plan(Path("s.yaml"), params, events, None)
    assert len(runs) == 2 * 3 * 2
    combos = {(r.params["a"], r.params["b"], r.events[0][0]) for r in runs}
    assert len(combos) == 12
    again = plan(Path("s.yaml"), params, events, None)
    assert [r.run_id for r in runs] == [r.run_id for r in again]
    assert len({r.run_id for r in runs}) == 12


def test_plan_random_draws_follow_the_distribution_and_seed():
    ev = [parse_event("phone_ring@uniform(2,9)")]
    a = plan(Path("s.yaml"), [parse_param("shy=0,1")], ev, runs=50, seed=3)
    b = plan(Path("s.yaml"), [parse_param("shy=0,1")], ev, runs=50, seed=3)
    c = plan(Path("s.yaml"), [parse_param("shy=0,1")], ev, runs=50, seed=4)
    times = [r.events[0][0] for r in a]
    assert all(2 <= t <= 9 for t in times)
    assert max(times) - min(times) > 4  # spread over the interval
    assert {r.params["shy"] for r in a} == {"0", "1"}
    assert [r.run_id for r in a] == [r.run_id for r in b]
    assert [r.run_id for r in a] != [r.run_id for r in c]


@pytest.mark.parametrize("bad", ["x", "x@", "x@uniform(3,1)", "x@nan", "x@-1", "1x@2",
                                 "x@uniform(a,b)"])
def test_bad_event_specs_are_clean_errors(bad):
    with pytest.raises(SweepError):
        parse_event(bad)


def test_sweep_runs_on_a_local_cluster_writes_tables_and_resumes(tmp_path):
    out = tmp_path / "sw"
    args = (str(ROOT / "stories/museum"), "--event", "visitor_in_zone@uniform(0.2,0.8)",
            "--runs", "2", "--duration", "1", "--out", str(out))
    r = _sweep(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "sweep of 2 runs (0 already done)" in r.stderr
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 2
    assert {row["status"] for row in rows} == {"ok"}
    assert all(0.2 <= float(row["event.visitor_in_zone"]) <= 0.8 for row in rows)
    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 2 and "wall_s" in table.column_names
    for row in rows:  # each run is a real run folder with the events it received
        run = out / "runs" / row["run_id"] / "run"
        assert (run / "recording" / "footer.json").is_file()
    # resume: the same command skips the finished runs
    r2 = _sweep(*args, cwd=tmp_path)
    assert r2.returncode == 0, r2.stderr
    assert "sweep of 2 runs (2 already done)" in r2.stderr
    assert "2 runs: 2 ok, 0 failed" in (out / "summary.txt").read_text()


def test_a_failing_run_is_recorded_not_fatal(tmp_path):
    out = tmp_path / "sw"
    # a parameter `director run` refuses: the run fails, the sweep records it
    r = _sweep(str(ROOT / "stories/museum"), "--event", "visitor_in_zone@0.5",
               "--param", "nosuch=1", "--duration", "0.4", "--retries", "0",
               "--out", str(out), cwd=tmp_path)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert rows[0]["status"] == "failed" and rows[0]["error"]
    assert "1 failed" in (out / "summary.txt").read_text()


def test_a_parameterised_story_sweeps_its_parameters(tmp_path):
    out = tmp_path / "sw"
    r = _sweep(str(ROOT / "stories/night_grocery"), "--param", "mistress=true,false",
               "--duration", "1", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert sorted(row["param.mistress"] for row in rows) == ["false", "true"]
    assert {row["status"] for row in rows} == {"ok"}
    for row in rows:  # each run received its parameter (recorded in its run folder)
        params = out / "runs" / row["run_id"] / "run" / "params.json"
        assert params.is_file(), list((out / "runs" / row["run_id"] / "run").iterdir())
        assert str(json.loads(params.read_text()).get("mistress")).lower() == \
            row["param.mistress"]


@pytest.mark.bench  # two whole night grocery runs (~1 CPU min each): `pytest -m bench`
def test_a_sweep_of_the_night_grocery_gives_different_endings_by_parameter(tmp_path):
    out = tmp_path / "sw"
    r = _sweep(str(ROOT / "stories/night_grocery"), "--param", "mistress=true,false",
               "--event", "phone_ring@uniform(60,70)", "--out", str(out),  # the 2-run grid
               cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((out / "results.csv").open()))
    ending = {row["param.mistress"].lower(): row["ending"] for row in rows}
    assert len(ending) == 2, rows
    assert ending["true"] == "doubt"  # the mistress calls at home: Sara doubts Jean
    assert ending["false"] not in ("doubt", "", None)  # his mother calls instead
    assert "endings by parameters" in (out / "summary.txt").read_text()
