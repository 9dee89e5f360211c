"""The fuzzing harness (``tools/fuzz/``, issue 14): a short campaign over every target
finds nothing, and the harness does catch what it is there to catch -- an exception,
a hang, a memory blow-up and a crash of the worker, each with its input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FUZZ = ROOT / "tools" / "fuzz" / "fuzz.py"


def fuzz(tmp_path: Path, *argv: str) -> tuple[subprocess.CompletedProcess, dict]:
    p = subprocess.run([sys.executable, str(FUZZ), "--json", "--findings",
                        str(tmp_path / "findings"), "--out", str(tmp_path / "state"), *argv],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    return p, json.loads(p.stdout.strip().splitlines()[-1])


def test_a_short_campaign_over_every_target_finds_nothing(tmp_path: Path) -> None:
    p, summary = fuzz(tmp_path, "--inputs", "16", "--batch", "16", "--seed", "0")
    assert p.returncode == 0 and summary["findings"] == [], p.stdout[-3000:]
    runs = {r["target"]: r for r in summary["results"]}
    assert sorted(runs) == ["events", "expr", "grammar", "recording", "story"]
    for r in runs.values():
        assert r["inputs"] == 16 and r["ok"] + r["clean"] == 16 and r["crashes"] == 0
    # hostile inputs: the readers refuse many of them, cleanly
    assert runs["recording"]["clean"] > 0 and runs["events"]["clean"] > 0


def test_the_harness_reports_exceptions_hangs_memory_and_crashes(tmp_path: Path) -> None:
    p, summary = fuzz(tmp_path, "--targets", "selftest", "--inputs", "6", "--batch", "6",
                      "--time-limit", "1", "--mem-mb", "256")
    assert p.returncode == 1
    kinds = {Path(f).name.split("-")[1] for f in summary["findings"]}
    assert kinds == {"exception", "hang", "memory", "crash"}
    found = {Path(f).name.split("-")[1]: Path(f) for f in summary["findings"]}
    for kind, x in [("crash", "crash"), ("hang", "hang"), ("memory", "memory"),
                    ("exception", "boom")]:
        report = found[kind].with_suffix(".txt").read_text()
        assert report.startswith(f"target: selftest\nkind: {kind}\n")
        assert f"replay: python tools/fuzz/fuzz.py --replay {found[kind]}.input" in report
        assert found[kind].with_suffix(".input").read_text() == x  # the input, to replay
    assert "ZeroDivisionError: selftest" in found["exception"].with_suffix(".txt").read_text()
