"""The director's cut of a run folder at 640x360 (issue 10: the night grocery's at
>= 25 fps): its first ``--seconds`` rendered only, then rendered and encoded to MP4
(``director.video.FrameWriter``, threaded as ``director replay`` writes films), for
each ``--msaa``; frames per wall second and per CPU second (``time.process_time``:
every thread of the process, llvmpipe's rasterisers and the encoder included: what a
shared machine can compare) and the load average.

    PYTHONPATH=$PWD .venv/bin/python -m director.cli run stories/night_grocery/story.yaml \\
        --out /tmp/groc --no-render
    PYTHONPATH=$PWD .venv/bin/python tools/bench/grocery_cut.py /tmp/groc [--seconds 10]

Uses only ``Replay`` and ``FrameWriter`` (the API of 895d25d too): run it from two
checkouts in alternation, each on a run folder its own code recorded, to compare.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", type=Path, help="a run folder (director run STORY --out DIR)")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--msaa", type=int, nargs="+", default=[0, 4], choices=(0, 2, 4, 8))
    a = ap.parse_args(argv)
    from director.replay import Replay
    from director.video import FrameWriter

    with tempfile.TemporaryDirectory() as tmp:
        for msaa in a.msaa:
            rp = Replay(a.run, msaa=msaa)
            idx = rp.frame_indices(25.0, a.seconds)
            rp.frame("cut", idx[0], (640, 360))
            for what in ("render", "render+encode"):
                load = os.getloadavg()[0]
                t0, c0 = time.perf_counter(), time.process_time()
                if what == "render":
                    for i in idx:
                        rp.frame("cut", i, (640, 360))
                else:
                    with FrameWriter(Path(tmp) / f"film{msaa}.mp4", 25.0) as fw:
                        for i in idx:
                            fw.append(rp.frame("cut", i, (640, 360)))
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                print(f"msaa {msaa}  {what:14s} {len(idx) / wall:6.1f} fps wall  "
                      f"{len(idx) / cpu:6.1f} frames per CPU second  ({len(idx)} frames, "
                      f"load {load:.1f} on {os.cpu_count()} cores)", flush=True)
            rp.world.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
