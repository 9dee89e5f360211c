"""`director replay RUN --rerun FILE.rrd`: the file opens with Rerun's own reader
(its dataframe API) and holds the run's entities on the simulation time line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYOPENGL_PLATFORM": "egl", "PYTHONPATH": str(ROOT)}


def _director(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "director.cli", *args], cwd=cwd, env=ENV,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def museum_rrd(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rerun")
    run = tmp / "run"
    r = _director("run", str(ROOT / "stories/museum/story.yaml"), "--no-render",
                  "--duration", "3", "--out", str(run), cwd=tmp)
    assert r.returncode == 0, r.stderr
    rrd = tmp / "museum.rrd"
    r = _director("replay", str(run), "--rerun", str(rrd), "--rerun-fps", "2", cwd=tmp)
    assert r.returncode == 0, r.stderr
    return rrd


def test_rerun_file_opens_with_rerun_reader_and_holds_the_run(museum_rrd):
    import pyarrow.compute as pc
    import rerun.chunk as rc

    store = rc.RrdReader(museum_rrd).stream().collect()
    paths = set(store.schema().entity_paths())
    for must in ("/world/cameras/cam_room", "/world/cameras/cam_follow",
                 "/world/actors/visitor/skeleton", "/world/actors/visitor/gaze",
                 "/world/actors/visitor/eyes", "/resources/viewpoint",
                 "/director/live_camera"):
        assert must in paths, (must, sorted(paths)[:20])
    assert any(p.startswith("/world/objects/") for p in paths)
    assert any(p.startswith("/tasks/") and p.endswith("/error") for p in paths)
    table = store.reader("sim", contents="/world/cameras/cam_room").to_arrow_table()
    sim = pc.cast(table.column("sim"), "int64").to_pylist()
    # 3 s at 25 Hz: ticks 0 .. 2.96 s on the sim timeline (nanoseconds)
    assert min(sim) == 0
    assert abs(max(sim) / 1e9 - 2.96) < 1e-6
    # camera images were logged (pinhole + image at the chosen rate)
    cols = [c for c in table.column_names if "Image" in c]
    assert cols, table.column_names


def test_rerun_refuses_a_bad_file_name(tmp_path):
    run = tmp_path / "run"
    r = _director("run", str(ROOT / "stories/museum/story.yaml"), "--no-render",
                  "--duration", "0.2", "--out", str(run), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _director("replay", str(run), "--rerun", str(tmp_path / "x.txt"), cwd=tmp_path)
    assert r.returncode == 2
    assert "must end in .rrd" in r.stderr
    assert "Traceback" not in r.stderr


def _texts(store, entity: str) -> list[str]:
    t = store.reader("sim", contents=entity).to_arrow_table()
    col = [c for c in t.column_names if c.endswith(":TextLog:text")]
    assert col, t.column_names
    return [x for row in t.column(col[0]).to_pylist() if row for x in row]


def test_rerun_holds_vision_holders_events_and_features_of_the_street(tmp_path):
    """The street story's two attentive walkers: each actor's `vision` holder and the
    events (`seen ...`) are text logs on the sim time line, the camera's current and
    desired servo features are 2-D points on its image."""
    import rerun.chunk as rc

    r = _director("run", str(ROOT / "stories/street"), "--no-render", "--duration", "2",
                  "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rrd = tmp_path / "street.rrd"
    r = _director("replay", str(tmp_path / "run"), "--rerun", str(rrd), "--rerun-fps", "1",
                  cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    store = rc.RrdReader(rrd).stream().collect()
    paths = set(store.schema().entity_paths())
    for must in ("/resources/ana.vision", "/resources/ben.vision", "/events",
                 "/world/cameras/cam_street/features", "/world/cameras/cam_street/desired"):
        assert must in paths, (must, sorted(p for p in paths if "objects" not in p))
    assert any(t.startswith("ana.vision: WalkSurveillance") for t in
               _texts(store, "/resources/ana.vision"))
    assert any(t.startswith("seen ") for t in _texts(store, "/events"))
    pts = store.reader("sim", contents="/world/cameras/cam_street/features").to_arrow_table()
    assert any(c.endswith("Points2D:positions") for c in pts.column_names), pts.column_names
