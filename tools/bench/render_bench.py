"""Render speed of a story's scene: ``director.render.Renderer`` frames per second.

    .venv/bin/python tools/bench/render_bench.py STORY [--camera NAME] [--size WxH]
                                                 [--frames N] [--png FILE]

Best of 5 blocks (the machine is shared); the last line printed is JSON.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from director.render import render, renderer_of  # noqa: E402
from director.scene_build import build_world  # noqa: E402
from director.story import StoryError, load_story  # noqa: E402
from director.world import World  # noqa: E402


def benchmark(world: World, camera: str, width: int = 640, height: int = 360,
              frames: int = 100, dt: float = 0.04) -> dict:
    """Frames per second of :meth:`Renderer.render` of film frames (colour only;
    poses updated each frame by ``world.set_time``), the best of 5 blocks since the
    machine is shared; ``render_depth_ms``: the same with the depth read back."""
    r = renderer_of(world)
    r.render(camera, width, height)
    block = max(1, frames // 5)
    best = math.inf
    k = 0
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(block):
            world.set_time(k * dt)
            r.render(camera, width, height, depth=False)
            k += 1
        best = min(best, (time.perf_counter() - t0) / block)
    t0 = time.perf_counter()
    for _ in range(block):
        r.render(camera, width, height)
    with_depth = (time.perf_counter() - t0) / block
    t0 = time.perf_counter()
    for _ in range(block):
        r.item_buffer(camera, width, height)
    item = (time.perf_counter() - t0) / block
    return {"render_fps": 1.0 / best, "render_ms": 1000 * best,
            "render_depth_ms": 1000 * with_depth, "item_buffer_ms": 1000 * item,
            "width": width, "height": height, "objects": len(world.objects),
            "lights": len(world.lights)}


def main(argv: list[str] | None = None) -> int:
    """``tools/bench/render_bench.py STORY [--camera NAME] [--size WxH] [--frames N]``:
    render speed of a story's scene (best of 5 blocks); last line is JSON."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="render_bench.py", description=main.__doc__)
    ap.add_argument("story")
    ap.add_argument("--camera")
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--png", help="save the first frame there")
    a = ap.parse_args(argv)
    try:
        w, h = (int(x) for x in a.size.lower().split("x"))
        story = load_story(a.story)
    except ValueError:
        ap.error("--size must be WIDTHxHEIGHT")
    except StoryError as exc:
        print(exc, file=sys.stderr)
        return 1
    world = build_world(story)
    cam = a.camera or next(iter(world.cameras), None)
    if cam not in world.cameras:
        print(f"no camera {cam!r} in the story", file=sys.stderr)
        return 1
    if a.png:
        from PIL import Image

        Image.fromarray(render(world, cam, w, h)[0]).save(a.png)
    res = benchmark(world, cam, w, h, a.frames, story.dt)
    print(f"{res['render_ms']:.1f} ms/frame = {res['render_fps']:.1f} fps at {w}x{h}; "
          f"item buffer {res['item_buffer_ms']:.1f} ms")
    print(json.dumps(res))
    world.close()
    return 0



if __name__ == "__main__":
    sys.exit(main())
