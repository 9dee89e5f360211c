"""Sweep speed-up: the same museum sweep on a LocalCluster of 1 and of 2 workers.

Runs ``director sweep stories/museum --runs N --duration S`` (no rendering) twice,
in fresh folders, with ``--workers 1`` then ``--workers 2``, and prints the wall
times and their ratio (``speedup`` = 1-worker time / 2-worker time; at most 2 on
this 2-core machine, less when the machine is shared).

    .venv/bin/python tools/bench/sweep_bench.py [--runs 4] [--duration 4] [--json]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from _bench_common import ROOT, parse, parser, report


def main(argv=None) -> dict:
    ap = parser(__doc__, runs=4, duration=4)
    args = parse(ap, argv, positive=("runs", "duration"))
    from director.sweep import parse_event, sweep

    out: dict = {"runs": args.runs, "duration_s": args.duration}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rows = sweep(ROOT / "stories/museum/story.yaml", Path(tmp) / "sw", [],
                         [parse_event("visitor_in_zone@uniform(0.5,2)")], runs=args.runs,
                         workers=workers, duration=float(args.duration), log=lambda m: None)
            out[f"wall_s_{workers}_worker"] = round(time.perf_counter() - t0, 2)
            assert all(r["status"] == "ok" for r in rows), rows
    out["speedup"] = round(out["wall_s_1_worker"] / out["wall_s_2_worker"], 2)
    print(f"sweep of {out['runs']} museum runs ({out['duration_s']} s each): "
          f"1 worker {out['wall_s_1_worker']} s, 2 workers {out['wall_s_2_worker']} s, "
          f"speed-up x{out['speedup']}")
    report(out, args.json)
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
