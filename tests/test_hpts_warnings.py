"""Warnings an author should see: durations that are not a whole number of
ticks, an empty file, an --event nobody listens to."""

from __future__ import annotations

from pathlib import Path

from hpts.cli import main
from hpts.compiler import compile_source
from hpts.runtime import Runtime


def test_durations_not_a_multiple_of_the_tick_warn() -> None:
    text = ("machine M\n    var d = 0.05\n    initial state A every 100ms\n"
            "        -> B after 0.08s\n    state B\n        -> A after d\n")
    rt = Runtime(compile_source(text, "w.hpts"), dt=0.04)
    assert rt.warnings == [
        "w.hpts:3:27: warning: period 0.1 s is not a multiple of the tick (0.04 s): it runs "
        "as 0.12 s",
    ]
    rt.launch("M")
    for _ in range(6):
        rt.step()
    assert any(w.startswith("w.hpts:6:") and "after delay 0.05 s" in w and "0.08 s" in w
               for w in rt.warnings), rt.warnings
    assert Runtime(compile_source(text, "w.hpts"), dt=0.02).warnings == []


def test_empty_file_warns(tmp_path: Path, capsys) -> None:
    f = tmp_path / "empty.hpts"
    f.write_text("# nothing yet\n")
    assert main(["check", str(f)]) == 0
    out = capsys.readouterr().out
    assert f"{f}:1:1: warning: this file defines no machine" in out


def test_event_nobody_listens_to_warns(tmp_path: Path, capsys) -> None:
    f = tmp_path / "m.hpts"
    f.write_text("machine M\n    initial state A\n        -> B on speak_start\n    state B\n")
    assert main(["run", str(f), "-m", "M", "-d", "1", "--event", "speek_start@0.5",
                 "--event", "speak_start@0.6", "--event", "task_done@0.2"]) == 0
    err = capsys.readouterr().err
    assert ("hpts: warning: --event speek_start@0.5: no machine listens to 'speek_start' "
            "(did you mean 'speak_start'?)") in err
    assert "'speak_start'" not in err.replace("did you mean 'speak_start'", "")
    assert "task_done" not in err


def test_hpts_run_prints_rounding_warnings(tmp_path: Path, capsys) -> None:
    f = tmp_path / "r.hpts"
    f.write_text("machine M\n    initial state A\n        -> A after 0.1s\n")
    assert main(["run", str(f), "-m", "M", "-d", "0.5", "-q"]) == 0
    assert "after delay 0.1 s is not a multiple of the tick (0.04 s): it runs as 0.12 s" in \
        capsys.readouterr().err


def test_several_syntax_errors_per_file(tmp_path: Path, capsys) -> None:
    f = tmp_path / "three.hpts"
    f.write_text(
        "machine M\n"
        "    initial state A\n"
        "        -> B when\n"            # 3: expression missing
        "    state B\n"
        "        on enter: x = = 1\n"    # 5: '=' twice
        "        -> A\n"
        "    state C uses\n"             # 7: resource name missing
        "        -> A\n"
        "machine N\n"
        "    initial state Z\n"
        "        -> Z after 1s prefer\n"  # 11: expression missing
    )
    assert main(["check", str(f)]) == 1
    out = capsys.readouterr().out
    lines = [ln.split(":")[1] for ln in out.splitlines() if ln.startswith(str(f) + ":")]
    assert lines == ["3", "5", "7", "11"], out
    assert "4 errors" in out
