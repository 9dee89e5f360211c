"""Bad command lines of the experiments are user mistakes: argparse's exit code 2 and a
one-line message, never a traceback (each case run as a real subprocess)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from helpers import ROOT


@pytest.fixture(scope="module")
def a_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("cli") / "not_a_folder.png"
    p.write_bytes(b"an existing file")
    return p


CASES = [
    ("joint_limits_body", ["--duration", "0"], "--duration"),
    ("joint_limits_body", ["--duration", "-1"], "--duration"),
    ("joint_limits_body", ["--duration", "nan"], "--duration"),
    ("joint_limits_gains", ["--duration", "0"], "--duration"),
    ("joint_limits_gains", ["--duration", "-5"], "--duration"),
    ("eye_head", ["--out", "{file}"], "not a folder"),
    ("joint_limits_gains", ["--out", "{file}/sub"], "cannot create"),
]


@pytest.mark.parametrize(
    "name,args,message", CASES, ids=[f"{c[0]} {' '.join(c[1])}" for c in CASES]
)
def test_bad_input_exits_2_with_a_message_and_no_traceback(name, args, message, a_file, tmp_path):
    args = [a.replace("{file}", str(a_file)) for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "out")]
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools/experiments" / f"{name}.py"), *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert message in proc.stderr
    assert a_file.read_bytes() == b"an existing file"  # the file was left alone
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
