"""Start-up cost of the ``director`` command (issue 12 §2): what a command imports, the
caches of data once rebuilt at every start (the anthropometry's decimated meshes, the
humanoid's visual placements), and (``-m bench``) the wall-clock goals
``director run --help`` < 0.5 s and a story's first tick < 1.5 s."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
MUSEUM = ROOT / "stories" / "museum"
HEAVY = ("pyrender", "trimesh", "scipy", "pydantic", "rerun", "dask", "pinocchio", "cv2")

# Runs director.cli.main in a fresh interpreter, then prints the top-level packages
# imported, as JSON, on the last line (the command's own output goes before it).
_PROBE = """
import json, sys, time
from director.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print(json.dumps({"code": code, "modules": sorted({m.split('.')[0] for m in sys.modules}),
                  "cpu": time.process_time()}))
"""


def _director(args, cache: Path, timeout=600):
    env = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(cache))
    proc = subprocess.run([sys.executable, "-c", _PROBE, *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=timeout)
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    _director.cpu = out["cpu"]  # CPU seconds of that process (interpreter start excluded)
    return out["code"], set(out["modules"]), proc


def test_run_help_imports_no_heavy_library(tmp_path):
    code, modules, proc = _director(["run", "--help"], tmp_path)
    assert code == 0 and "--no-render" in proc.stdout
    assert not modules & set(HEAVY), sorted(modules & set(HEAVY))


def test_a_second_start_reads_the_meshes_from_the_cache_and_imports_no_renderer(tmp_path):
    """run --no-render never imports the renderer; the first start decimates the body
    meshes (trimesh) for the anthropometry and keeps them, the second reads them back
    and imports no trimesh (nor scipy) at all, within a CPU-time bound — and both
    simulate the same tick bit for bit."""
    cache = tmp_path / "cache"
    recs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        code, modules, proc = _director(
            ["run", str(MUSEUM), "--no-render", "--duration", "0.04", "--out", str(out)], cache)
        assert code == 0, proc.stderr[-2000:]
        assert "pyrender" not in modules
        assert ("trimesh" in modules) == (k == 0)  # built once, then read
        if k == 1:
            # the museum's cameras take the fused servo step, its saliency no FFT yet:
            # no scipy once trimesh (the first start's meshes) is not needed
            assert "scipy" not in modules
            # CPU s: ≈ 1.1 with bytecode caching, ≈ 1.5 compiling every module
            assert _director.cpu < 3.0, _director.cpu
        recs.append((out / "trace.jsonl").read_bytes())
    assert any((cache / "director").iterdir())
    assert recs[0] == recs[1]


@pytest.mark.bench
def test_start_up_wall_clock_goals(tmp_path):
    """The issue's goals, wall clock (a quiet machine): ``run --help`` < 0.5 s, the
    museum's first tick done < 1.5 s after the command (warm disk cache)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), XDG_CACHE_HOME=str(tmp_path / "c"))
    cmd = [sys.executable, "-m", "director.cli"]
    t0 = time.perf_counter()
    subprocess.run([*cmd, "run", "--help"], env=env, cwd=ROOT, check=True, capture_output=True)
    help_s = time.perf_counter() - t0
    tick = [*cmd, "run", str(MUSEUM), "--no-render", "--duration", "0.04"]
    subprocess.run([*tick, "--out", str(tmp_path / "warm")], env=env, cwd=ROOT, check=True,
                   capture_output=True)
    t0 = time.perf_counter()
    subprocess.run([*tick, "--out", str(tmp_path / "run")], env=env, cwd=ROOT, check=True,
                   capture_output=True)
    tick_s = time.perf_counter() - t0
    assert help_s < 0.5, help_s
    assert tick_s < 1.5, tick_s


def test_visual_frames_pose_the_parts_as_the_visual_model_and_are_kept(tmp_path, monkeypatch):
    """Humanoid.visual_frames (what BodyPlacements poses) places every part exactly where
    the full visual model (meshes parsed) does; a second humanoid reads the placements
    from the cache without parsing a mesh; a corrupted cache file is rebuilt."""
    import pinocchio as pin

    from servo.humanoid.model import load_humanoid

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    h = load_humanoid()
    vf, vm = h.visual_frames, h.visual_model
    q = h.q_neutral.copy()
    q[4:20] = np.linspace(-0.4, 0.4, 16)
    d = h.model.createData()
    pin.forwardKinematics(h.model, d, q)
    ga, gb = pin.GeometryData(vm), pin.GeometryData(vf)
    pin.updateGeometryPlacements(h.model, d, vm, ga)
    pin.updateGeometryPlacements(h.model, d, vf, gb)
    assert vf.ngeoms == vm.ngeoms > 10
    for a, b, oa, ob in zip(vm.geometryObjects, vf.geometryObjects, ga.oMg, gb.oMg):
        assert (a.name, a.meshPath, a.parentFrame) == (b.name, b.meshPath, b.parentFrame)
        np.testing.assert_array_equal(oa.homogeneous, ob.homogeneous)

    def no_parse(*args, **kwargs):
        raise AssertionError("the URDF's meshes were parsed again")

    monkeypatch.setattr(pin, "buildGeomFromUrdf", no_parse)
    assert load_humanoid().visual_frames.ngeoms == vm.ngeoms  # read from the cache
    (f,) = (tmp_path / "director" / "visual-frames").glob("*.json")
    f.write_text('[{"name": 1}]')
    monkeypatch.undo()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert load_humanoid().visual_frames.ngeoms == vm.ngeoms  # rebuilt, not an error


_LAZY_SCIPY = """
import json, sys, time
import numpy as np
t0 = time.process_time()
import director.perception.saliency as S
cpu = time.process_time() - t0
before = sorted(m for m in ("scipy.fft", "scipy.ndimage") if m in sys.modules)
rgb = np.zeros((64, 64, 3), np.uint8)
rgb[20:40, 24:44] = (255, 40, 0)  # a red square: the map peaks on it
res = S.saliency(rgb)
after = sorted(m for m in ("scipy.fft", "scipy.ndimage") if m in sys.modules)
peak = np.unravel_index(int(np.argmax(res.map)), res.map.shape)
print(json.dumps({"cpu": cpu, "before": before, "after": after,
                  "peak": [float(p) / s for p, s in zip(peak, res.map.shape)]}))
"""


def test_the_saliency_module_imports_scipy_fft_and_ndimage_only_for_a_map():
    """Importing the perception's saliency module (every story run does) loads neither
    scipy.fft nor scipy.ndimage (≈ 0.5 s of CPU); the first map loads them and is right
    (its peak on the red square)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", _LAZY_SCIPY], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["before"] == [], out
    assert "scipy.fft" in out["after"], out
    y, x = out["peak"]
    assert 20 / 64 - 0.1 <= y <= 40 / 64 + 0.1 and 24 / 64 - 0.1 <= x <= 44 / 64 + 0.1, out
    assert out["cpu"] < 0.3, out  # CPU time of the import (numpy loaded; scipy.fft: ≈ 0.45 s)
