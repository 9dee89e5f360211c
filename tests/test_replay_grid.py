"""`director replay RUN --view grid`: every camera tiled, the live one framed in yellow;
`director run` takes a story folder as well as its story.yaml."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYOPENGL_PLATFORM": "egl", "PYTHONPATH": str(ROOT)}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("grid")
    r = subprocess.run([sys.executable, "-m", "director.cli", "run",
                        str(ROOT / "stories/museum"), "--no-render", "--duration", "1",
                        "--out", str(tmp / "run")], env=ENV, capture_output=True, text=True,
                       timeout=600, cwd=tmp)
    assert r.returncode == 0, r.stderr
    return tmp / "run"


def test_grid_tiles_every_camera_and_frames_the_live_one(run):
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    from director.replay import LIVE, Replay

    rp = Replay(run)
    try:
        img = rp.frame("grid", 10, (640, 360))
        live = rp.rec.meta_at(10)["live_camera"]
        names = list(rp.world.cameras)
    finally:
        rp.world.close()
    assert img.shape == (360, 640, 3)
    assert len(names) >= 2 and live in names
    # the tiles as Replay.grid lays them out: ceil(sqrt(n)) columns
    import math

    cols = math.ceil(math.sqrt(len(names)))
    rows = math.ceil(len(names) / cols)
    tw, th = 640 // cols, 360 // rows

    def tile(k):
        return img[(k // cols) * th:(k // cols + 1) * th, (k % cols) * tw:(k % cols + 1) * tw]

    def yellow(a):
        return int(np.all(np.abs(a.astype(int) - LIVE) < 30, axis=2).sum())

    k = names.index(live)
    assert yellow(tile(k)) > 2 * 200  # the frame around the live tile
    for j in range(len(names)):
        if j != k:
            assert yellow(tile(j)) < yellow(tile(k)) / 5
        assert (tile(j).max(axis=2) > 40).mean() > 0.2  # a render, not the background


def test_grid_view_renders_to_a_file(run, tmp_path):
    out = tmp_path / "grid.gif"
    r = subprocess.run([sys.executable, "-m", "director.cli", "replay", str(run), "--view",
                        "grid", "--fps", "2", "--size", "320x180", "--out", str(out)],
                       env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 1000
