"""What the benchmarks of this folder share: their command line and the last-line JSON.

A benchmark stays a script run alone (``python tools/bench/x.py``) and a module the
tests load by file path; it puts this folder on ``sys.path`` and imports from here
(importing this module puts the repository root on ``sys.path``).  The name differs from
``tools/experiments/_common.py`` on purpose: the tests load tools of both folders in one
process, where a second ``_common`` would be the first one again.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def parser(doc: str, **options: int | list[int]) -> argparse.ArgumentParser:
    """The benchmark's parser: described by the first paragraph of ``doc``, one integer
    option ``--NAME`` per keyword (its default; a list default takes one or more values),
    then ``--json``."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    for name, default in options.items():
        nargs = "+" if isinstance(default, list) else None
        ap.add_argument(f"--{name}", type=int, nargs=nargs, default=default)
    ap.add_argument("--json", action="store_true", help="print the results as JSON (last line)")
    return ap


def parse(ap: argparse.ArgumentParser, argv, positive=()) -> argparse.Namespace:
    """Parse ``argv``; exit with a usage error unless each option named in ``positive``
    is at least 1."""
    args = ap.parse_args(argv)
    if any(getattr(args, name) < 1 for name in positive):
        ap.error(" and ".join(f"--{name}" for name in positive) + " must be >= 1")
    return args


def report(res: dict, as_json: bool) -> None:
    """With ``as_json``, print ``res`` as one JSON object: the last line printed."""
    if as_json:
        print(json.dumps(res))
