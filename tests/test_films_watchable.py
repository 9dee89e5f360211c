"""Films people want to watch: anti-aliasing (story key ``render.msaa`` and
``--msaa``, on by default) and rooms with ceilings (no black band)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYOPENGL_PLATFORM": "egl", "PYTHONPATH": str(ROOT)}
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("watch")
    r = subprocess.run([sys.executable, "-m", "director.cli", "run",
                        str(ROOT / "stories/museum"), "--no-render", "--duration", "8",
                        "--out", str(tmp / "run")], env=ENV, capture_output=True, text=True,
                       timeout=900, cwd=tmp)
    assert r.returncode == 0, r.stderr
    return tmp / "run"


def _blended_edges(img: np.ndarray) -> tuple[int, int]:
    """(pixels between the two sides of a strong edge, strong edges): along x and y,
    a pixel whose neighbours differ by > 120 levels (RGB summed) is on an edge; an
    anti-aliased edge shows an intermediate colour there, an aliased one a hard step."""
    f = img.astype(int).sum(axis=2)
    blended = edges = 0
    for a, b, c in ((f[:, :-2], f[:, 1:-1], f[:, 2:]), (f[:-2], f[1:-1], f[2:])):
        big = np.abs(a - c) > 120
        mid = (b > np.minimum(a, c) + 25) & (b < np.maximum(a, c) - 25)
        blended += int((big & mid).sum())
        edges += int(big.sum())
    return blended, edges


def test_films_are_anti_aliased_by_default_and_msaa_0_turns_it_off(run):
    from director.replay import Replay

    share = {}
    for msaa in (None, 0):
        rp = Replay(run, msaa=msaa)
        try:
            assert rp.msaa == (4 if msaa is None else 0)
            counts = [_blended_edges(rp.frame("camera:cam_room", i, (320, 180)))
                      for i in (0, 60, 120, 180)]
        finally:
            rp.world.close()
        blended, edges = (sum(c[k] for c in counts) for k in (0, 1))
        assert edges > 1000  # the frames have edges (paintings, walls, the visitor)
        share[msaa] = blended / edges
    assert share[None] > 0.3 and share[None] > 2.5 * share[0], share


def test_museum_rooms_have_a_ceiling_no_black_band(run):
    from director.replay import Replay

    rp = Replay(run)
    try:
        bg = np.array(rp.story.background) * 255
        for t in (0.0, 2.0, 4.0, 6.0, 7.9):
            img = rp.frame("camera:cam_room", rp.index_at(t), (320, 180)).astype(float)
            near_bg = np.all(np.abs(img - bg) < 6, axis=2)
            assert near_bg.mean() < 0.005, (t, near_bg.mean())
    finally:
        rp.world.close()


def test_bad_msaa_is_a_story_error(tmp_path):
    src = (ROOT / "stories/museum/story.yaml").read_text()
    src = src.replace("render: {width: 640, height: 360, fps: 25}",
                      "render: {width: 640, height: 360, fps: 25, msaa: 3}")
    assert "msaa: 3" in src
    bad = ROOT / "stories/museum" / "_bad_msaa_test.yaml"
    try:
        bad.write_text(src)
        r = subprocess.run([sys.executable, "-m", "director.cli", "run", str(bad),
                            "--no-render", "--out", str(tmp_path / "r")], env=ENV,
                           capture_output=True, text=True, timeout=300)
    finally:
        bad.unlink()
    assert r.returncode != 0
    line = next(i for i, s in enumerate(src.splitlines(), 1) if "msaa: 3" in s)
    assert f"_bad_msaa_test.yaml:{line}:" in r.stderr
    assert "0, 2, 4 or 8" in r.stderr and "Traceback" not in r.stderr
