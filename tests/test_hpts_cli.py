"""The ``hpts`` command line: check, graph, run -- clean messages, exit codes,
readable timeline, JSON-lines trace."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hpts.cli import main, parse_event, parse_value

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data" / "runtime"
COMPETE = str(DATA / "compete.hpts")
BROKEN = str(DATA / "broken.hpts")


def test_check_ok_and_errors_with_caret(capsys) -> None:
    assert main(["check", COMPETE]) == 0
    assert "ok: 3 machines" in capsys.readouterr().out
    assert main(["check", BROKEN]) == 1
    out = capsys.readouterr().out
    assert "broken.hpts:7:12:" in out  # file:line:col of the unknown state
    lines = out.splitlines()
    i = next(k for k, line in enumerate(lines) if "broken.hpts:7:12:" in line)
    assert lines[i + 2].strip() == "^"
    source, caret = lines[i + 1], lines[i + 2]
    assert source[caret.index("^"):].startswith("Nowhere")  # the caret under the unknown state


def test_graph_dot_and_mermaid_to_files(tmp_path: Path) -> None:
    dot = tmp_path / "deep" / "g.dot"
    assert main(["graph", COMPETE, "--machine", "Room", "--format", "dot", "-o", str(dot)]) == 0
    text = dot.read_text()
    assert text.startswith("digraph") and "Shoot" in text and "Pause" in text
    mmd = tmp_path / "g.mmd"
    assert main(["graph", COMPETE, "--format", "mermaid", "-o", str(mmd)]) == 0
    assert "Dialogue" in mmd.read_text()


def test_run_prints_timeline_and_writes_trace(tmp_path: Path, capsys) -> None:
    trace = tmp_path / "new" / "folder" / "trace.jsonl"
    code = main(["run", COMPETE, "--machine", "Director", "--duration", "20", "--task-time", "3",
                 "--event", "dialogue_start@5", "--event", "dialogue_end@15",
                 "--trace", str(trace)])
    assert code == 0
    out = capsys.readouterr().out
    assert "Room#2: Shoot -> Pause  (preempted: viewpoint taken by Dialogue#3 (2.0 > 1.0))" in out
    assert "[viewpoint] held by Dialogue#3" in out
    recs = [json.loads(line) for line in trace.read_text().splitlines()]
    changes = [r for r in recs if "to" in r]
    assert all(set(r) >= {"t", "machine", "from", "to", "why"} for r in changes)
    res = [(r["t"], r["holder"]) for r in recs if r.get("resource") == "viewpoint"]
    assert res[0] == (0.04, "Room#2") and (5.0, "Dialogue#3") in res


def test_run_twice_same_seed_same_bytes(tmp_path: Path) -> None:
    outs = []
    for k in range(2):
        t = tmp_path / f"t{k}.jsonl"
        assert main(["run", COMPETE, "--machine", "Director", "--duration", "8", "-q",
                     "--event", "dialogue_start@2", "--seed", "3", "--trace", str(t)]) == 0
        outs.append(t.read_bytes())
    assert outs[0] == outs[1] and len(outs[0]) > 200


def test_run_explain_prints_decisions(capsys) -> None:
    assert main(["run", COMPETE, "--machine", "Director", "--duration", "5.2", "-q",
                 "--event", "dialogue_start@5", "--explain"]) == 0
    out = capsys.readouterr().out
    assert "resource decision (exact search)" in out
    assert "* Shoot -> Pause (forced): weight -1" in out
    assert "Dialogue#3 (priority 2) -> Wait -> Talk" in out


def test_run_args_and_task_rules(tmp_path: Path, capsys) -> None:
    src = tmp_path / "a.hpts"
    src.write_text(
        "machine A(n: number, names: list, flag: bool = false, who: string = \"x\")\n"
        "    var t = none\n"
        "    initial state S\n"
        "        on enter: t = look(names[0])\n"
        "        -> Done when t.impossible and n == 3 and flag and who == \"bob\"\n"
        "    final state Done\n")
    code = main(["run", str(src), "--machine", "A", "--arg", "n=3", "--arg", 'names=["p"]',
                 "--arg", "flag=true", "--arg", "who=bob", "--task", "look=impossible@1s",
                 "--duration", "2"])
    assert code == 0
    assert "A#1: S -> Done" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["run", COMPETE, "--machine", "Nope", "--duration", "1"], "no machine 'Nope'"),
    (["run", COMPETE, "--machine", "Room", "--duration", "1", "--event", "go"],
     "bad --event 'go'"),
    (["run", COMPETE, "--machine", "Room", "--duration", "1", "--event", "go@soon"],
     "is not a time"),
    (["run", "missing.hpts", "--machine", "Room", "--duration", "1"], "no such file"),
    (["run", COMPETE, "--machine", "Room", "--duration", "1", "--arg", "oops"], "bad --arg"),
    (["run", COMPETE, "--machine", "Room", "--duration", "1", "--arg", "zzz=1"],
     "has no parameter 'zzz'"),
    (["run", COMPETE, "--machine", "Room", "--duration", "1", "--task", "look=maybe"],
     "not a duration"),
    (["run", COMPETE, "--machine", "Room", "--duration", "-1"], "must be a number >= 0"),
    (["graph", COMPETE, "--machine", "Nope"], "no machine 'Nope'"),
    (["graph", COMPETE, "--format", "dot", "-o", "/proc/no/such/g.dot"], "cannot write"),
    (["graph", COMPETE, "--format", "dot", "-o", "/"], "cannot write"),
    (["run", COMPETE, "--machine", "Dialogue", "--duration", "1", "--arg", "level=loud"],
     "level is a number, got \"loud\""),
    (["check", "missing.hpts"], "no such file"),
    (["frobnicate"], "invalid choice"),
])
def test_user_mistakes_exit_2_with_a_message(argv, message, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_runtime_error_exits_1_without_traceback(tmp_path: Path, capsys) -> None:
    src = tmp_path / "z.hpts"
    src.write_text("machine Z(d: number = 0)\n    initial state S\n"
                   "        -> T when 1 / d > 0\n    state T\n")
    assert main(["run", str(src), "--machine", "Z", "--duration", "1"]) == 1
    err = capsys.readouterr().err
    assert "z.hpts:3:" in err and "division by zero" in err and "Traceback" not in err


def test_parse_helpers() -> None:
    assert parse_value("3") == 3 and parse_value("2.5") == 2.5
    assert parse_value("true") is True and parse_value("[1, \"a\"]") == [1, "a"]
    assert parse_value("hello world") == "hello world"
    assert parse_event("task_done(\"look_at\", 2)@4.5") == ("task_done", ["look_at", 2], 4.5)


def test_python_dash_m_hpts_help_mentions_the_stub_host() -> None:
    out = subprocess.run([sys.executable, "-m", "hpts", "run", "--help"], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    assert "STUB HOST" in out.stdout and "--task-time" in out.stdout


def test_trace_does_not_depend_on_python_hash_seed(tmp_path: Path) -> None:
    outs = []
    for seed in ("1", "2"):
        t = tmp_path / f"h{seed}.jsonl"
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-m", "hpts", "run", COMPETE, "--machine", "Director",
                        "--duration", "18", "--event", "dialogue_start@5", "--event",
                        "dialogue_end@15", "-q", "--trace", str(t)], cwd=ROOT, env=env,
                       check=True, timeout=120)
        outs.append(t.read_bytes())
    assert outs[0] == outs[1]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
@pytest.mark.parametrize("duration, task_time", [("1", "2"), ("60", "0.1")],
                         ids=["fails-at-close", "fails-during-the-run"])
def test_a_trace_that_cannot_be_written_is_a_clean_error(duration, task_time, capsys) -> None:
    # /dev/full refuses every write: a short run fails when the file is closed, a long
    # one (the room alone cycles its shots every 0.1 s: ~60 kB of trace) when the write
    # buffer is first flushed, in the middle of a tick
    code = main(["run", COMPETE, "--machine", "Director", "--duration", duration,
                 "--task-time", task_time, "-q", "--trace", "/dev/full"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "hpts: error: cannot write the trace /dev/full: No space left on device" in err
    assert "Traceback" not in err


PING = "machine P\n    initial state A\n        -> B on ping\n    state B\n"


@pytest.mark.parametrize("dt, ticks, at", [("0.04", 14, 0.52), ("0.05", 11, 0.5),
                                           ("0.1", 6, 0.5)])
def test_duration_is_inclusive_and_an_event_at_the_end_is_delivered(
        dt, ticks, at, tmp_path: Path, capsys) -> None:
    # --duration 0.5 runs every tick up to the first one at or after 0.5 s: an event
    # stamped @0.5 (delivered at the first tick at or after 0.5 s) is seen
    src = tmp_path / "p.hpts"
    src.write_text(PING)
    trace = tmp_path / "t.jsonl"
    assert main(["run", str(src), "--machine", "P", "--duration", "0.5", "--dt", dt,
                 "--event", "ping@0.5", "--trace", str(trace)]) == 0
    out = capsys.readouterr().out
    recs = [json.loads(line) for line in trace.read_text().splitlines()]
    (moved,) = [r for r in recs if r.get("to") == "B"]
    assert moved["t"] == pytest.approx(at)
    assert out.rstrip().endswith(f"{at:.2f}s  end ({ticks} ticks of {float(dt):g} s)")


def test_timeline_shows_an_event_with_a_map_sent_to_a_child(tmp_path: Path, capsys) -> None:
    """`emit call({...}) to h`: the timeline prints the event, its map argument
    and its receiver (an event sent to a machine has a "to", like a transition)."""
    from hpts.trace import timeline_line

    f = tmp_path / "phone.hpts"
    f.write_text(
        "events call\n"
        "machine Callee\n    initial state Idle\n"
        "        -> Mum on call when event[0].from == \"mum\"\n    state Mum\n"
        "machine Phone\n    var h = none\n    initial state Ring\n"
        "        on enter: h = start Callee()\n"
        "        -> Done after 0.08s do emit call({from: \"mum\", n: [1, 2.5]}) to h\n"
        "    final state Done\n")
    assert main(["run", str(f), "-m", "Phone", "-d", "0.3"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert '    0.12s  event call({"from": "mum", "n": [1, 2.5]}) to Callee#2' in out
    assert "    0.12s  Callee#2: Idle -> Mum  (on call when event[0].from == \"mum\")" in out
    line = timeline_line({"t": 1.0, "event": "go", "args": [{"a": {"b": 1}}, "x"]})
    assert line == '    1.00s  event go({"a": {"b": 1}}, "x")'
