"""One fuzzing worker: many inputs of one target, in-process, under a memory cap.

    python tools/fuzz/worker.py TARGET --count N --seed S --state DIR
                                [--mem-mb 512] [--time-limit 5]

Started by ``fuzz.py`` (never needed by hand).  After importing everything the
target needs, the worker caps its own address space at what it uses then plus
``--mem-mb`` (``resource.setrlimit(RLIMIT_AS)``), then lets hypothesis draw
``--count`` inputs (seeded: the same seed draws the same inputs).  For each input:

- ``DIR/current`` is rewritten with it first, after a line counting the inputs done
  (so a crash -- a segfault, the kernel killing the process -- leaves the input that
  caused it for the parent to report);
- it runs under ``--time-limit`` CPU seconds (``ITIMER_PROF``: a runaway computation
  raises) and 12 times as many wall-clock seconds, at least 60 (``ITIMER_REAL``: a
  blocked read raises) -- CPU time, so a machine busy with other work makes no false
  hangs;
- the outcome is ``ok``, ``clean`` (a user error of the target's kinds) or a
  **finding**: any other exception (``exception``), the time limit (``hang``),
  ``MemoryError`` or the resident size growing past the cap (``memory``); findings
  are appended to ``DIR/findings.jsonl`` at once, one per distinct signature (type +
  innermost project frame) with the smallest input seen.

At the end ``DIR/result.json`` holds the counts and the peak resident size.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import sys
import tempfile
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


class Hang(BaseException):
    """The per-input time limit (a BaseException: ``except Exception`` cannot eat it)."""


def _vm_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _signature(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    root = str(Path(__file__).resolve().parents[2])
    own = [f for f in frames if f.filename.startswith(root) and "/tools/fuzz/" not in
           f.filename and "/.venv/" not in f.filename]
    where = own[-1] if own else None
    loc = f"{os.path.relpath(where.filename, root)}:{where.lineno}" if where else "the harness"
    return f"{type(exc).__name__} at {loc}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("target")
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--state", required=True)
    ap.add_argument("--mem-mb", type=int, default=512)
    ap.add_argument("--time-limit", type=float, default=5.0)
    a = ap.parse_args(argv)
    state = Path(a.state)
    state.mkdir(parents=True, exist_ok=True)

    from hypothesis import HealthCheck, Phase, given, seed, settings
    from targets import TARGETS

    target = TARGETS[a.target]
    work = Path(tempfile.mkdtemp(prefix=f"fuzz-{a.target}-"))
    target.setup(work)
    # warm up the imports the target does lazily, so the cap is measured after them
    for x in getattr(target, "warm", None) or [_WARM[a.target]]:
        try:
            target.run(x)
        except BaseException:  # noqa: BLE001 - a warm-up input may well be refused
            pass
    cap = _vm_size() + a.mem_mb * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    counts = {"ok": 0, "clean": 0, "finding": 0}
    seen: dict[str, dict] = {}
    current = state / "current"
    cur_fd = os.open(current, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    findings = state / "findings.jsonl"

    def on_alarm(signum, frame):
        raise Hang()

    signal.signal(signal.SIGALRM, on_alarm)
    signal.signal(signal.SIGPROF, on_alarm)
    # CPU seconds for a runaway computation (a wall-clock limit would fire on a machine
    # busy with other work), and a wall-clock limit 12x longer for a blocked read
    wall = max(60.0, 12 * a.time_limit)

    def record(kind: str, sig: str, x, detail: str) -> None:
        counts["finding"] += 1
        size = len(json.dumps(x)) if not isinstance(x, str) else len(x)
        old = seen.get(sig)
        if old is not None and old["size"] <= size:
            old["count"] += 1
            return
        entry = {"target": a.target, "kind": kind, "signature": sig, "detail": detail[-3000:],
                 "input": x, "size": size, "count": 1 + (old["count"] if old else 0)}
        seen[sig] = entry
        with open(findings, "a", encoding="utf-8", errors="surrogatepass") as f:
            f.write(json.dumps(entry) + "\n")

    @settings(max_examples=a.count, database=None, deadline=None, derandomize=False,
              suppress_health_check=list(HealthCheck), phases=[Phase.generate])
    @seed(a.seed)
    @given(target.strategy)
    def feed(x):
        data = (f"{counts['ok'] + counts['clean'] + counts['finding']}\n"
                + json.dumps(x)).encode("utf-8", "surrogatepass")
        os.pwrite(cur_fd, data, 0)  # one open file for the run: opening is slow under load
        os.ftruncate(cur_fd, len(data))
        try:
            signal.setitimer(signal.ITIMER_PROF, a.time_limit)
            signal.setitimer(signal.ITIMER_REAL, wall)
            try:
                target.run(x)
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.setitimer(signal.ITIMER_PROF, 0)
            counts["ok"] += 1
        except Hang:
            record("hang", f"hang in {a.target}", x, traceback.format_exc())
        except MemoryError as exc:
            record("memory", _signature(exc), x, traceback.format_exc())
        except target.clean:
            counts["clean"] += 1
        except Exception as exc:  # noqa: BLE001 - exactly what a fuzzer looks for
            record("exception", _signature(exc), x, traceback.format_exc())
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        if rss - rss0 > a.mem_mb * 1024 * 1024:
            record("memory", f"resident size over the cap in {a.target}", x,
                   f"peak resident {rss / 2**20:.0f} MB")

    t0 = time.perf_counter()
    feed()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    (state / "result.json").write_text(json.dumps(
        counts | {"seconds": time.perf_counter() - t0, "peak_rss_mb": rss / 2**20,
                  "cap_mb": cap / 2**20}))
    os.close(cur_fd)
    current.unlink(missing_ok=True)
    return 0


_WARM = {
    "grammar": "machine M\n    initial state S\n",
    "expr": "machine M\n    initial state S\n",
    "story": "duration: 1\n",
    "recording": [["footer", {}]],
    "events": "[]",
    "selftest": "ok",
}

if __name__ == "__main__":
    sys.exit(main())
