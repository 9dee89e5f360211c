"""The resource budget (LANGUAGE.md): every limit a clean ``file:line:col``
error naming it, checked before the thing is built; only regular files read."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from helpers import returns_without_blocking

from hpts.cli import main
from hpts.compiler import compile_source
from hpts.diagnostics import CompileError
from hpts.expr import HptsRuntimeError
from hpts.runtime import Runtime
from hpts.trace import TraceWriter


def compile_errors(text: str) -> list[str]:
    with pytest.raises(CompileError) as info:
        compile_source(text, "b.hpts")
    return info.value.messages()


def run_error(text: str, ticks: int = 5) -> str:
    rt = Runtime(compile_source(text, "b.hpts"), dt=0.1)
    rt.launch("M")
    with pytest.raises(HptsRuntimeError) as info:
        for _ in range(ticks):
            rt.step()
    return str(info.value)


def test_integer_overflow_is_an_error_not_a_bignum() -> None:
    text = "machine M\n    var x = 3\n    initial state A\n        during: x = x * x\n"
    t0 = time.process_time()
    msg = run_error(text, 20)
    assert msg.startswith("b.hpts:4:23: integer overflow") and "resource budget" in msg
    assert time.process_time() - t0 < 2


@pytest.mark.parametrize("literal, what", [
    ("1e999", "number too large"),
    ("99999999999999999999", "integer too large"),
    ("9" * 5000, "integer too large"),
])
def test_overflowing_literals_are_compile_errors(literal, what) -> None:
    msgs = compile_errors(f"machine M\n    var x = {literal}\n    initial state A\n")
    assert any(m.startswith("b.hpts:2:13:") and what in m for m in msgs), msgs


def test_sizes_are_checked_before_building() -> None:
    text = ('machine M\n    var s = "ab"\n    initial state A\n'
            "        during: s = s + s\n")
    t0 = time.process_time()
    msg = run_error(text, 30)
    assert msg.startswith("b.hpts:4:23: value too long") and "resource budget" in msg
    assert time.process_time() - t0 < 2
    items = ",\n".join("1" for _ in range(10_001))  # lines break freely inside [ ]
    msgs = compile_errors(f"machine M\n    var l = [{items}]\n    initial state A\n")
    assert any("a literal of 10001 items" in m for m in msgs)


def test_shared_and_deep_values_are_refused_when_stored() -> None:
    shared = ("machine M\n    var l = [1]\n    initial state A\n"
              "        during: l = [l, l]\n")
    msg = run_error(shared, 40)
    assert msg.startswith("b.hpts:4:17: l would hold a value of more than 100000 elements")
    deep = ("machine M\n    var l = []\n    initial state A\n"
            "        during: l = [l]\n")
    msg = run_error(deep, 100)
    assert "nested more than 64 levels deep" in msg


def test_runaway_self_start_is_stopped_naming_machine_and_line() -> None:
    text = ("machine M\n    var h = none\n    initial state A\n"
            "        on enter: h = start M()\n")
    rt = Runtime(compile_source(text, "b.hpts"), dt=0.1)
    rt.launch("M")
    t0 = time.process_time()
    with pytest.raises(HptsRuntimeError) as info:
        rt.step()
    assert str(info.value).startswith("b.hpts:4:19: M#")
    assert "more than 1000 machines started in one tick" in str(info.value)
    assert time.process_time() - t0 < 5


def test_event_storm_is_stopped() -> None:
    text = ("machine M\n    var k = 0\n    initial state A\n"
            "        -> A on e do emit e; emit e; emit e; emit e\n")
    rt = Runtime(compile_source(text, "b.hpts"), dt=0.1)
    for _ in range(3000):
        rt.launch("M")
    rt.post("e")
    with pytest.raises(HptsRuntimeError) as info:
        rt.step()
    assert "more than 10000 events in one tick" in str(info.value)


def test_a_long_line_and_many_states_compile_in_linear_time() -> None:
    line = "machine M\n    var x = " + " + ".join(["1"] * 200_000) + "\n    initial state A\n"
    t0 = time.process_time()
    msgs = compile_errors(line)
    assert time.process_time() - t0 < 2
    assert any("line too long" in m for m in msgs)


def test_no_infinity_in_the_json_trace(tmp_path: Path) -> None:
    out = tmp_path / "t.jsonl"
    w = TraceWriter(out)
    w({"t": 0.0, "event": "e", "args": [float("inf"), float("nan")]})
    w.close()
    text = out.read_text()
    assert "Infinity" not in text and "NaN" not in text
    assert json.loads(text)["args"] == ["inf", "nan"]


@pytest.mark.parametrize("argv, message", [
    (["--duration", "1e308"], "more than 10000000 ticks"),
    (["--duration", "1", "--dt", "1e-300"], "more than 10000000 ticks"),
    (["--duration", "1", "--seed", "-1"], "a seed is 0 <= SEED < 2**63"),
])
def test_run_limits_are_clean_usage_errors(tmp_path, capsys, argv, message) -> None:
    f = tmp_path / "m.hpts"
    f.write_text("machine M\n    initial state A\n")
    assert main(["run", str(f), "-m", "M", *argv]) == 2
    assert message in capsys.readouterr().err


def test_only_regular_files_are_read(tmp_path: Path, capsys) -> None:
    fifo = tmp_path / "pipe.hpts"
    os.mkfifo(fifo)
    # nothing blocks on the FIFO (opened, it would wait for a writer forever)
    assert returns_without_blocking(main, ["check", str(fifo)]) == 2
    assert f"{fifo}: not a regular file (a FIFO)" in capsys.readouterr().err
    assert main(["check", str(tmp_path)]) == 2
    assert "not a regular file (a folder)" in capsys.readouterr().err
    assert main(["check", "/dev/null"]) == 2
    assert "not a regular file (a device)" in capsys.readouterr().err
    assert main(["check", "a\x00b.hpts"]) == 2
    assert "NUL byte" in capsys.readouterr().err
    assert main(["check", "x" * 300 + ".hpts"]) == 2
    assert "longer than 255 characters" in capsys.readouterr().err
    root = tmp_path / "root.hpts"
    root.write_text('import "pipe.hpts"\nmachine M\n    initial state A\n')
    assert returns_without_blocking(main, ["check", str(root)]) == 1
    out = capsys.readouterr().out
    assert "root.hpts:1:" in out and "not a regular file (a FIFO)" in out
    nul = tmp_path / "nul.hpts"
    nul.write_text('import "a\\u0000b"\nmachine M\n    initial state A\n')
    assert main(["check", str(nul)]) == 1


def test_too_many_states_is_refused_before_parsing() -> None:
    body = "".join(f"    state S{k}\n" for k in range(50_000))
    t0 = time.process_time()
    msgs = compile_errors("machine M\n    initial state A\n" + body)
    assert time.process_time() - t0 < 3
    assert any("too many states: 50001, at most 10000" in m for m in msgs)
