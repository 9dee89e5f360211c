"""Exit codes of the ``hpts`` command (contract 3): 0 ok, 1 errors in the user's
files, 2 usage or input errors, 70 internal error with one line and a traceback
log file; and the cached parser tables."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hpts.cli as cli
from hpts.cli import main

ROOT = Path(__file__).resolve().parents[1]
OK = "machine M\n    initial state A\n        -> B after 1s\n    final state B\n"


def test_exit_0_1_2(tmp_path: Path, capsys) -> None:
    good = tmp_path / "good.hpts"
    good.write_text(OK)
    bad = tmp_path / "bad.hpts"
    bad.write_text("machine M\n    initial state A\n        -> Nowhere\n")
    assert main(["check", str(good)]) == 0
    assert main(["check", str(bad)]) == 1
    assert "bad.hpts:3:12:" in capsys.readouterr().out
    assert main(["check", str(tmp_path / "missing.hpts")]) == 2
    assert main(["run", str(good)]) == 2  # --machine and --duration missing
    assert "error" in capsys.readouterr().err


def test_internal_error_is_one_line_exit_70_and_a_traceback_file(tmp_path, monkeypatch,
                                                                 capsys) -> None:
    def broken(ns):
        raise ZeroDivisionError("a bug of ours")

    monkeypatch.setattr(cli, "cmd_check", broken)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    good = tmp_path / "good.hpts"
    good.write_text(OK)
    assert main(["check", str(good)]) == 70
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    m = re.fullmatch(r"internal error: ZeroDivisionError: a bug of ours, please report "
                     r"\(traceback: (.+)\)", err[0])
    assert m, err
    log = Path(m.group(1))
    assert log.parent == tmp_path
    text = log.read_text()
    assert "Traceback (most recent call last)" in text and "in broken" in text


def test_python_dash_m_hpts_cli_runs_main(tmp_path: Path) -> None:
    good = tmp_path / "good.hpts"
    good.write_text(OK)
    out = subprocess.run([sys.executable, "-m", "hpts.cli", "check", str(good)], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "ok: 1 machine" in out.stdout


def test_parser_tables_are_cached_per_user(tmp_path: Path) -> None:
    """Lark's tables (used for a file the fast parser refuses: here a syntax
    error) are analysed once, then read from the per-user cache."""
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin",
           "PYTHONPATH": str(ROOT)}
    bad = tmp_path / "bad.hpts"
    bad.write_text(OK + "    state B\n        -> A when\n")
    for _ in range(2):
        out = subprocess.run([sys.executable, "-m", "hpts", "check", str(bad)], env=env,
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 1, out.stderr
        assert "expected an expression after 'when'" in out.stderr + out.stdout
    cached = list((tmp_path / "cache" / "hpts").glob("grammar-*.lark-cache"))
    assert len(cached) == 1 and cached[0].stat().st_size > 1000


@pytest.mark.bench
def test_check_of_a_small_file_starts_fast(tmp_path: Path) -> None:
    """`hpts check` of a 20-line file in < 0.2 s of CPU (fast parser, no Lark, lazy
    tool imports, compiled bytecode); CPU time, not wall clock, on a shared machine."""
    text = OK * 1 + "".join(f"machine N{k}\n    initial state A\n        -> A after 1s\n"
                            for k in range(5))
    f = tmp_path / "small.hpts"
    f.write_text(text)
    import os
    import resource

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(tmp_path / "pyc")  # compiled once, like an install
    env["PYTHONPATH"] = str(ROOT)
    best = 9.0
    for _ in range(4):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, "-m", "hpts", "check", str(f)], cwd=ROOT, check=True,
                       capture_output=True, timeout=60, env=env)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    time.sleep(0)
    assert best < 0.2, best  # 0.21-0.23 s before the fast parser, 0.16-0.17 s after (load 10)


def test_check_of_a_valid_file_imports_only_the_compiler(tmp_path: Path) -> None:
    """`hpts check` of a valid file reads it with the fast parser: Lark, the tool
    commands (fmt, lsp, import-scxml), the runtime and pydantic are never imported
    (start-up time); a file with a syntax error brings Lark in for its message."""
    good = tmp_path / "good.hpts"
    good.write_text(OK)
    bad = tmp_path / "bad.hpts"
    bad.write_text(OK + "    state C\n        -> A when\n")
    probe = ("import sys\nfrom hpts.cli import main\nrc = main(['check', sys.argv[1]])\n"
             "heavy = ('lark', 'pydantic', 'hpts.lsp', 'hpts.fmt', 'hpts.scxml', 'hpts.runtime',"
             " 'hpts.lalr', 'pygls', 'jsonschema')\n"
             "print(rc, sorted(m for m in sys.modules if m.startswith(heavy)))\n")
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", probe, str(good)], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.stdout.strip().splitlines()[-1] == "0 []", out.stdout + out.stderr
    out = subprocess.run([sys.executable, "-c", probe, str(bad)], env=env,
                         capture_output=True, text=True, timeout=60)
    last = out.stdout.strip().splitlines()[-1]
    assert last.startswith("1 [") and "'hpts.lalr'" in last and "'lark'" in last, last
