"""hpts front-end benchmark: compile throughput (lines per second) of a large
generated behaviour file, with the fast parser and with Lark's alone.

    .venv/bin/python tools/bench/parse_bench.py [--lines 8000] [--runs 3] [--json]

The file is the thesis example ``tests/data/hpts/observe_paintings.hpts``
(machine, parameters, resources, priority, variables, an adaptation state,
guards, actions, durations) repeated under new machine names up to ``--lines``
lines.  Each measure is the best of ``--runs`` compiles (``compile_source``:
parse, then every check of ``hpts check``), in CPU time of this process
(``time.process_time``; other processes on the machine do not count), after
one warm-up compile.

1. **fast**: what ``hpts check`` does -- :mod:`hpts.fastparse` reads the file.
2. **Lark**: the same compile with the fast parser refusing every file, so
   Lark's LALR parser (:mod:`hpts.lalr`, which reads only the files the fast
   parser refuses, and words every syntax error) reads it: the reference, and
   the whole front end before the fast parser existed.

Printed: lines/s of both and their ratio, and the target of issue 11 (the fast
parser at :data:`TARGET_LINES_PER_S` lines/s or more).  With ``--json`` the last
line is one JSON object: ``parse_lines_per_s`` (fast, the front end's
throughput), ``lark_lines_per_s``, ``ratio``, ``lines``, ``ms_per_compile``,
``lark_ms_per_compile``, ``target_lines_per_s`` and ``target_met``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bench_common import ROOT, parse, parser, report  # noqa: E402

from hpts import fastparse  # noqa: E402
from hpts.compiler import compile_source  # noqa: E402

EXAMPLE = ROOT / "tests" / "data" / "hpts" / "observe_paintings.hpts"
TARGET_LINES_PER_S = 20_000  # issue 11: parsing at 20 000 lines per second or more


def big_file(lines: int) -> tuple[str, int]:
    """The example repeated up to ``lines`` lines: (text, number of machines)."""
    src = EXAMPLE.read_text().replace('import "common.hpts"\n', "")
    parts: list[str] = []
    n = count = 0
    while n < lines:
        part = src.replace("ObservePaintings", f"Observe{count}")
        parts.append(part)
        n += part.count("\n")
        count += 1
    return "".join(parts), count


def best_compile(text: str, runs: int, machines: int) -> float:
    """Best CPU seconds of one compile of ``text`` over ``runs`` (after a warm-up)."""
    program = compile_source(text, "big.hpts")
    assert len(program.machines) == machines
    best = float("inf")
    for _ in range(runs):
        t0 = time.process_time()
        compile_source(text, "big.hpts")
        best = min(best, time.process_time() - t0)
    return best


def _refuse(text: str, builder: object) -> list:
    raise fastparse.Refused


def run(lines: int = 8000, runs: int = 3) -> dict:
    text, machines = big_file(lines)
    n = text.count("\n")
    fast = best_compile(text, runs, machines)
    keep = fastparse.parse
    fastparse.parse = _refuse  # every file to Lark
    try:
        slow = best_compile(text, max(1, runs - 1), machines)
    finally:
        fastparse.parse = keep
    return {"lines": n, "parse_lines_per_s": round(n / fast), "lark_lines_per_s": round(n / slow),
            "ratio": round(slow / fast, 2), "ms_per_compile": round(fast * 1e3, 2),
            "lark_ms_per_compile": round(slow * 1e3, 2),
            "target_lines_per_s": TARGET_LINES_PER_S,
            "target_met": n / fast >= TARGET_LINES_PER_S}


def main(argv: list[str] | None = None) -> int:
    ns = parse(parser(__doc__, lines=8000, runs=3), argv, positive=("lines", "runs"))
    res = run(ns.lines, ns.runs)
    print(f"compile of a {res['lines']}-line file (CPU time, best of {ns.runs}):")
    print(f"  fast parser  {res['ms_per_compile']:9.1f} ms  {res['parse_lines_per_s']:8d} lines/s")
    print(f"  Lark alone   {res['lark_ms_per_compile']:9.1f} ms  {res['lark_lines_per_s']:8d} "
          f"lines/s   (the fast parser is {res['ratio']:.1f}x faster)")
    print(f"  target       >= {TARGET_LINES_PER_S} lines/s (fast parser): "
          f"{'met' if res['target_met'] else 'NOT met'}")
    report(res, ns.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
