"""Recording benchmark (issue 12): the cost of writing a tick, peers side by side.

The ticks of a story (``--story``, ``--seconds`` of it, played by the engine once) are
written again and again into recordings, in CPU time (``time.process_time``), best of
``--repeat``:

- ``writer_ms``: :class:`director.recording.RecordingWriter` as the engine uses it
  (format 2.0: a tick's metadata written as the parts that changed, the task table's
  numbers in arrays, the poses and channels copied as two blocks, ``Tick.packed``);
- peer ``whole_ms``: the same writer made to write every tick's metadata whole as
  compact sorted JSON, floats as text (what format 1.1 wrote per tick), and to copy
  the poses and channels one by one (no ``Tick.packed``).

It prints both, their ratio and the metadata characters per tick of each; with
``--json`` the last line is one JSON object.  The other half of the ``recording``
phase, the engine's snapshot of the tick (``Engine._record``: poses, channels, the
bridge's task table, machine states), is timed by
``tools/bench/engine_bench.py --sim-only --cpu-phases``.

    .venv/bin/python tools/bench/recording_bench.py [--story museum] [--seconds 12]
                                                    [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def _whole_writer(folder: Path, dt: float):
    """The peer: every tick's metadata whole (floats as text), channels one by one."""
    from director import recording as R

    class Whole(R._MetaDelta):
        def encode(self, meta, what, tasks=None):
            return R._dumps(meta, what), (1 << len(R._META_KEYS)) - 1, []

    w = R.RecordingWriter(folder, dt)
    w._meta = Whole()
    return w


def bench(story_name: str, seconds: float, repeat: int) -> dict:
    from director.engine import Engine
    from director.recording import RecordingWriter
    from director.story import load_story

    kw = ({"params": {"mistress": True}, "user_events": [(58.0, "phone_ring")]}
          if story_name == "night_grocery" else {})  # as engine_bench.SIM_STORIES
    eng = Engine(load_story(ROOT / "stories" / story_name / "story.yaml"),
                 duration=seconds, bodies=False, **kw)
    ticks = [eng.step() for _ in range(eng.n_ticks)]
    plain = [dataclasses.replace(t, packed=None) for t in ticks]
    out: dict = {"story": story_name, "ticks": len(ticks)}
    with tempfile.TemporaryDirectory() as tmp:
        for label, make, given in (
                ("writer_ms", lambda f: RecordingWriter(f, eng.dt), ticks),
                ("whole_ms", lambda f: _whole_writer(f, eng.dt), plain)):
            best = None
            for k in range(repeat):
                w = make(Path(tmp) / f"{label}{k}")
                c0 = time.process_time()
                for t in given:
                    w.append(t)
                w.close()
                cpu = time.process_time() - c0
                best = cpu if best is None else min(best, cpu)
            out[label] = 1000 * best / len(given)
            from director.recording import Recording

            rec = Recording.open(Path(tmp) / f"{label}0")
            out[label.replace("_ms", "_chars")] = sum(map(len, rec.meta_text)) / len(rec)
    out["ratio"] = out["whole_ms"] / out["writer_ms"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--story", default="museum")
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    r = bench(a.story, a.seconds, a.repeat)
    print(f"{r['story']}: {r['ticks']} ticks; writer {r['writer_ms']:.3f} ms/tick "
          f"({r['writer_chars']:.0f} meta chars/tick); peer, every tick whole "
          f"{r['whole_ms']:.3f} ms/tick ({r['whole_chars']:.0f} chars/tick); "
          f"ratio {r['ratio']:.2f}")
    if a.json:
        print(json.dumps(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
