"""Engine benchmark (issue 5 §7): simulation speed and director's-cut render speed.

``sim_speed`` -- simulated seconds per wall second of the museum story, no rendering,
recording written (target >= 20x real time); peer in the same process: the same
behaviours on hpts's stub host (no servo, no humanoid), i.e. the cost of hpts alone.

``render_fps`` -- frames per second of the museum's director's cut at 640x360 (the
live camera, actors posed from the recording; target >= 25); peers in the same
process: the same frames with the actors hidden (the cost of the humans), and the
same frames through pyrender's own renderer as shipped (4x MSAA, depth read back,
uniforms looked up per draw: ``Renderer(lean=False)``), i.e. what
``director.render.LeanPyrenderer`` saves.

``film_fps`` -- the same cut rendered **and encoded** to MP4 (``--film-seconds`` of
it), frames per wall second, with the MP4 writer in its background thread; peer:
the writer in the rendering thread (``FrameWriter(threaded=False)``).

Each measure is the best of ``--repeat`` runs (the machine is shared: the load
average before and after is printed and put in the JSON).

    .venv/bin/python tools/bench/engine_bench.py [--json] [--frames 200] [--repeat 3]

With ``--json`` the last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
MUSEUM = ROOT / "stories" / "museum" / "story.yaml"


def sim_speed(story, folder: Path, repeat: int) -> tuple[float, float]:
    """(sim_speed, wall seconds) of the best run, recording included (actor bodies are
    posed only by the render pass, so the simulation does not build them)."""
    from director.engine import Engine

    best = None
    for k in range(repeat):
        eng = Engine(story, bodies=False)  # bodies are posed only when rendering the film
        t0 = time.perf_counter()
        eng.run(folder / f"run{k}")
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    return story.duration / best, best


def stub_speed(story, repeat: int) -> float:
    """The peer: the story's behaviours on the stub host (hpts alone)."""
    from hpts.compiler import compile_files
    from hpts.runtime import Runtime
    from hpts.stubhost import StubHost

    prog = compile_files(sorted({b.file for b in story.behaviours}))
    best = None
    for _ in range(repeat):
        rt = Runtime(prog, StubHost(), story.dt, seed=story.seed)
        for b in story.behaviours:
            args = dict(b.args)
            params = [p.name for p in prog.machines[b.machine].params]
            if b.agent and params[0] not in args:
                args[params[0]] = b.agent
            rt.launch(b.machine, args)
        t0 = time.perf_counter()
        for _ in range(story.ticks):
            rt.step()
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    return story.duration / best


def render_fps(folder: Path, frames: int, repeat: int, hide_actors: bool = False,
               lean: bool = True) -> float:
    from director.render import Renderer, set_renderer
    from director.replay import Replay

    rp = Replay(folder)
    if not lean:  # the peer: pyrender's own renderer (set before the world's first frame)
        set_renderer(rp.world, Renderer(rp.world, lean=False))
    idx = rp.frame_indices(25.0)
    step = max(1, len(idx) // frames)
    sel = idx[::step][:frames]
    if hide_actors:
        for o in rp.world.objects.values():
            if o.kind == "actor":
                o.visible = False
    rp.frame("cut", sel[0], (640, 360))
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i in sel:
            if hide_actors:
                rp.set_tick(i)
                for o in rp.world.objects.values():
                    if o.kind == "actor":
                        o.visible = False
            rp.frame("cut", i, (640, 360))
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    rp.world.close()
    return len(sel) / best


def film_fps(folder: Path, seconds: float, repeat: int, threaded: bool = True) -> float:
    """Frames per wall second of the cut rendered and encoded to MP4 (first
    ``seconds`` of the film), as ``Replay.render`` does."""
    from director.replay import Replay
    from director.video import FrameWriter

    rp = Replay(folder)
    idx = rp.frame_indices(25.0, end=seconds)
    rp.frame("cut", idx[0], (640, 360))
    best = None
    for k in range(repeat):
        t0 = time.perf_counter()
        with FrameWriter(folder / f"film{k}.mp4", 25.0, threaded=threaded) as fw:
            for i in idx:
                fw.append(rp.frame("cut", i, (640, 360)))
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    rp.world.close()
    return len(idx) / best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--film-seconds", type=float, default=8.0)
    a = ap.parse_args(argv)
    if a.frames < 1 or a.repeat < 1 or not a.film_seconds > 0:
        ap.error("--frames and --repeat must be >= 1, --film-seconds > 0")
    from director.story import load_story

    load_before = os.getloadavg()[0]
    story = load_story(MUSEUM)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        speed, wall = sim_speed(story, tmp, a.repeat)
        stub = stub_speed(story, a.repeat)
        print(f"sim_speed  {speed:7.1f}x real time  ({story.duration:g} s in {wall:.2f} s; "
              f"target >= 20)   peer hpts-only: {stub:.0f}x  ratio engine/hpts "
              f"{speed / stub:.3f}")
        fps = render_fps(tmp / "run0", a.frames, a.repeat)
        fps_bare = render_fps(tmp / "run0", a.frames, a.repeat, hide_actors=True)
        fps_stock = render_fps(tmp / "run0", a.frames, a.repeat, lean=False)
        print(f"render_fps {fps:7.1f} fps at 640x360 (target >= 25)   peers: without actors "
              f"{fps_bare:.1f} fps (ratio {fps / fps_bare:.2f}), pyrender's own renderer "
              f"{fps_stock:.1f} fps (speed-up {fps / fps_stock:.2f}x)")
        film = film_fps(tmp / "run0", a.film_seconds, a.repeat)
        film_sync = film_fps(tmp / "run0", a.film_seconds, a.repeat, threaded=False)
        print(f"film_fps   {film:7.1f} fps rendered + encoded to MP4   peer writer in the "
              f"render thread: {film_sync:.1f} fps  ratio {film / film_sync:.2f}")
    load_after = os.getloadavg()[0]
    print(f"load average (1 min) before {load_before:.1f}, after {load_after:.1f} "
          f"on {os.cpu_count()} cores")
    res = {"sim_speed": speed, "sim_wall_s": wall, "hpts_only_speed": stub,
           "render_fps": fps, "render_fps_no_actors": fps_bare,
           "render_fps_pyrender": fps_stock, "film_fps": film,
           "film_fps_sync_writer": film_sync, "frames": a.frames,
           "load_before": load_before, "load_after": load_after,
           "story": "stories/museum/story.yaml", "size": [640, 360]}
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
