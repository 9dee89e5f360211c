"""Regressions of the issue-14 audit of main: each hostile input runs through the
real ``hpts`` CLI (a subprocess) or the public function and must end with a clean
exit code, a message naming the place (``file:line:col``, the flag, the path), no
Python traceback, and within a CPU-time bound (the child's own CPU seconds, read
from ``wait4``; ``RLIMIT_CPU`` kills it should it loop)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_cli(args: list[str], cwd: Path, *, module: str = "hpts.cli", cpu: float = 10.0,
            fsize: int | None = None, stdout=subprocess.PIPE) -> tuple[int, str, str, float]:
    """``python -m MODULE ARGS`` (``python ARGS`` when ``module`` is empty) -> (exit
    code, stdout, stderr, CPU seconds used by the child and its children)."""

    def limits() -> None:
        hard = int(cpu) + 5
        resource.setrlimit(resource.RLIMIT_CPU, (hard, hard))
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    errf = cwd / ".stderr"
    with open(errf, "w") as err:
        cmd = [sys.executable, "-m", module, *args] if module else [sys.executable, *args]
        p = subprocess.Popen(cmd, cwd=cwd, env=env,
                             stdout=stdout, stderr=err, preexec_fn=limits, text=True)
        out = p.stdout.read() if p.stdout is not None else ""
        _pid, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
    used = usage.ru_utime + usage.ru_stime
    text = errf.read_text()
    assert "Traceback" not in text + out
    assert used < cpu, f"{used:.1f} s of CPU (bound {cpu} s)"
    return p.returncode, out, text, used


# F4 / F5: command-line values go through the resource budget ------------------

EVF = "machine M\n    events foo\n    var y = 0\n    initial state A\n" \
      "        -> B on foo do y = event[0] * 1.0\n    state B\n"
ARGF = "machine M(p: number = 1)\n    var y = 0\n    initial state A\n" \
       "        on enter: y = p * 1.0\n"


def test_an_event_after_the_run_or_at_an_infinite_time_is_a_usage_error(tmp_path: Path) -> None:
    (tmp_path / "evf.hpts").write_text(EVF)
    for when in ("1e308", "5", "1e400"):
        rc, _out, err, _ = run_cli(["run", "evf.hpts", "--machine", "M", "--duration", "1",
                                    "--event", f"foo(1)@{when}"], tmp_path)
        assert rc == 2 and "bad --event" in err and "foo" in err, (when, err)
    rc, out, _err, _ = run_cli(["run", "evf.hpts", "--machine", "M", "--duration", "1",
                                "--event", "foo(1)@1"], tmp_path)
    assert rc == 0 and "A -> B" in out  # the end of the run is inclusive


def test_a_runtime_refuses_an_event_time_it_cannot_place() -> None:
    import pytest

    from hpts.compiler import compile_source
    from hpts.runtime import Runtime
    from hpts.stubhost import StubHost

    rt = Runtime(compile_source(EVF, "evf.hpts"), StubHost(), dt=0.04)
    for at in (float("inf"), float("nan"), 1e308):
        with pytest.raises(ValueError, match="finite"):
            rt.post("foo", [1], at=at)


def test_numbers_wider_than_64_bits_and_deep_lists_on_the_command_line(tmp_path: Path) -> None:
    (tmp_path / "evf.hpts").write_text(EVF)
    (tmp_path / "argf.hpts").write_text(ARGF)
    wide = "9" * 400
    rc, _o, err, _ = run_cli(["run", "argf.hpts", "--machine", "M", "--duration", "1",
                              "--arg", f"p={wide}"], tmp_path)
    assert rc == 2 and "--arg p" in err and "64 bits" in err
    rc, _o, err, _ = run_cli(["run", "evf.hpts", "--machine", "M", "--duration", "1",
                              "--event", f"foo({wide})@0.5"], tmp_path)
    assert rc == 2 and "--event foo" in err and "64 bits" in err
    rc, _o, err, _ = run_cli(["run", "evf.hpts", "--machine", "M", "--duration", "1",
                              "--event", f"foo({'[' * 80}{']' * 80})@0.5"], tmp_path)
    assert rc == 2 and "--event foo" in err and "nested more than 64" in err
    rc, _o, err, _ = run_cli(["run", "evf.hpts", "--machine", "M", "--duration", "1",
                              "--event", f"foo([1, {wide}])@0.5"], tmp_path)
    assert rc == 2 and "64 bits" in err


def test_an_int_too_wide_for_a_float_is_a_runtime_error_at_its_place() -> None:
    import pytest

    from hpts.compiler import compile_source
    from hpts.expr import HptsRuntimeError
    from hpts.runtime import Runtime
    from hpts.stubhost import StubHost

    rt = Runtime(compile_source(EVF, "evf.hpts"), StubHost(), dt=0.04)
    rt.launch("M", {})
    rt.post("foo", [10**400])  # a host handing over a value outside the budget
    with pytest.raises(HptsRuntimeError, match="not a finite number") as e:
        rt.step()
    assert "evf.hpts:5:" in str(e.value)


# F9: a failed stdout ------------------------------------------------------------

FLIP = "machine M\n    initial state A\n        -> B after 0.04s\n    state B\n" \
       "        -> A after 0.04s\n"


def test_a_stdout_that_cannot_be_written_is_a_usage_error(tmp_path: Path) -> None:
    (tmp_path / "flip.hpts").write_text(FLIP)
    with open(tmp_path / "out.txt", "w") as out:
        rc, _o, err, _ = run_cli(["run", "flip.hpts", "--machine", "M", "--duration", "100"],
                                 tmp_path, fsize=4096, stdout=out)
    assert rc == 2, err
    assert err.strip().splitlines() == ["hpts: error: cannot write stdout: File too large"]


# F8: an error at the end of the file -------------------------------------------


def test_an_error_at_the_end_of_the_file_shows_the_last_line_and_a_caret(tmp_path: Path) -> None:
    for tail in ("\n", ""):
        (tmp_path / "x.hpts").write_text("machine M\n    initial state A\n        on enter:" + tail)
        rc, err, _e, _ = run_cli(["check", "x.hpts"], tmp_path)  # check reports on stdout
        lines = err.splitlines()
        assert rc == 1
        assert lines[0].startswith("x.hpts:3:18: expected actions after ':'"), err
        assert lines[1] == "            on enter:" and lines[2] == " " * 21 + "^"


def test_a_diagnostic_past_the_last_line_is_shown_on_the_last_line() -> None:
    from hpts.diagnostics import Diagnostic
    from hpts.model import Loc

    text = Diagnostic(Loc("a.hpts", 9, 1), "boom").format({"a.hpts": "machine M\n  x\n"})
    assert text == "a.hpts:9:1: boom\n      x\n       ^"


# F3: thousands of errors --------------------------------------------------------


def test_thousands_of_diagnostics_are_formatted_in_linear_time() -> None:
    import time

    from hpts.diagnostics import MAX_REPORTED, Diagnostic, format_all
    from hpts.model import Loc

    n = 20_000
    source = "".join(f"machine M{i}\n" for i in range(n))
    diags = [Diagnostic(Loc("e.hpts", i + 1, 9), "no states") for i in range(n)]
    t0 = time.process_time()
    text = format_all(diags, {"e.hpts": source})
    assert time.process_time() - t0 < 1.0  # was one splitlines of the file per diagnostic
    assert text.count("\n    machine M") == MAX_REPORTED == 100
    assert text.endswith(f"... and {n - 100} more ({n - 100} errors, 0 warnings) not shown")


def test_a_file_of_six_thousand_errors_is_checked_quickly_and_summed_up(tmp_path: Path) -> None:
    (tmp_path / "e.hpts").write_text("".join(f"machine M{i}\n" for i in range(6000)))
    rc, err, _e, _ = run_cli(["check", "e.hpts"], tmp_path, cpu=8)
    assert rc == 1 and err.startswith("e.hpts:1:9: machine 'M0' has no states")
    assert "... and 5900 more (5900 errors, 0 warnings) not shown" in err
    assert err.rstrip().endswith("6000 errors, 0 warnings")


# F2: ten thousand states, and imports that add up ---------------------------------


def test_ten_thousand_states_with_transitions_compile_in_bounded_time(tmp_path: Path) -> None:
    # each transition's target was found by a walk of the whole machine: quadratic
    body = "".join(f"    state S{i}\n        -> S{i + 1} when x > {i}\n" for i in range(1, 9998))
    (tmp_path / "s.hpts").write_text("machine M\n    var x = 0\n    initial state S0\n"
                                     "        -> S1\n" + body + "    state S9998\n")
    rc, out, err, _ = run_cli(["check", "s.hpts"], tmp_path, cpu=30)
    assert rc == 0 and out.startswith("ok: 1 machine in 1 file"), err


def test_imports_share_one_budget_of_states_and_characters(tmp_path: Path) -> None:
    part = "".join(f"    state S{i}\n" for i in range(1, 6000))
    for k in range(3):
        (tmp_path / f"st{k}.hpts").write_text(f"machine P{k}\n    initial state S0\n" + part)
    (tmp_path / "root.hpts").write_text(
        "".join(f'import "st{k}.hpts"\n' for k in range(3)) + "machine Z\n    initial state A\n")
    rc, err, _e, _ = run_cli(["check", "root.hpts"], tmp_path, cpu=15)
    assert rc == 1
    assert err.startswith("root.hpts:2:8: 'st1.hpts' takes the program to 12001 states, at "
                          "most 10000 across its files and imports (the resource budget)"), err
    assert "root.hpts:3:8: 'st2.hpts' takes the program to 12001 states" in err
    big = "# " + "x" * 9000 + "\n"
    (tmp_path / "c0.hpts").write_text("machine C\n    initial state A\n" + big * 70)
    (tmp_path / "c1.hpts").write_text(big * 70)
    (tmp_path / "croot.hpts").write_text('import "c0.hpts"\nimport "c1.hpts"\n'
                                         "machine Z\n    initial state A\n")
    rc, err, _e, _ = run_cli(["check", "croot.hpts"], tmp_path, cpu=15)
    assert rc == 1 and err.startswith("croot.hpts:2:8: 'c1.hpts' takes the program to "), err
    assert "at most 1000000 across its files and imports" in err


# F1: a megabyte of operators ------------------------------------------------------


def test_a_megabyte_of_operators_is_refused_before_parsing(tmp_path: Path) -> None:
    # each line is a 4 990-operator sum: the parser took 2.5 s a line before the
    # nesting check ran; the token count refuses the file from one scan
    (tmp_path / "p.hpts").write_text("machine M\n" + "".join(
        f"    var x{i} = " + "+".join(["1"] * 4990) + "\n" for i in range(100))
        + "    initial state A\n")
    rc, out, _e, used = run_cli(["check", "p.hpts"], tmp_path, cpu=5)
    assert rc == 1
    assert out.startswith("p.hpts:12:190: too many tokens: 998205 words, numbers and "
                          "operators, at most 100000 per file (the resource budget)"), out


def test_a_program_of_many_files_shares_one_token_budget(tmp_path: Path) -> None:
    line = "    var x{} = [" + ", ".join(["1"] * 1000) + "]\n"
    for k in range(3):  # 40 000 tokens each
        (tmp_path / f"t{k}.hpts").write_text(
            f"machine T{k}\n" + "".join(line.format(i) for i in range(20))
            + "    initial state A\n")
    (tmp_path / "root.hpts").write_text(
        "".join(f'import "t{k}.hpts"\n' for k in range(3)) + "machine Z\n    initial state A\n")
    rc, out, _e, _ = run_cli(["check", "root.hpts"], tmp_path, cpu=15)
    assert rc == 1
    assert out.startswith("root.hpts:3:8: 't2.hpts' takes the program to "), out
    assert "tokens, at most 100000 across its files and imports" in out.splitlines()[0]


# F7: a film cut short by a full disk ----------------------------------------------

FILM = """
import resource, sys
import numpy as np
limit = int(sys.argv[2])
if limit:
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # ffmpeg inherits it
from director.video import FrameWriter
rng = np.random.default_rng(0)
try:
    with FrameWriter(sys.argv[1], fps=25) as w:
        for i in range(40):
            w.append(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8))
except OSError as e:
    print(f"OSError: {e.filename}: {e.strerror}")
    sys.exit(2)
print("done")
"""


def test_a_film_the_disk_cuts_short_is_an_error_naming_it_and_leaves_no_file(
        tmp_path: Path) -> None:
    (tmp_path / "film.py").write_text(FILM)
    film = tmp_path / "film.mp4"
    rc, out, err, _ = run_cli([str(tmp_path / "film.py"), str(film), "20000"], tmp_path,
                              module="", cpu=30)
    assert rc == 2, out + err
    assert out.startswith(f"OSError: {film}: the MP4 encoder failed: ffmpeg stopped"), out
    assert sorted(p.name for p in tmp_path.glob("film*")) == ["film.py"]  # no .mp4, no .partial
    rc, out, err, _ = run_cli([str(tmp_path / "film.py"), str(film), "0"], tmp_path,
                              module="", cpu=30)
    assert rc == 0 and out.strip() == "done" and film.stat().st_size > 20000


def test_an_mp4_without_its_trailer_is_told_apart(tmp_path: Path) -> None:
    from director.video import mp4_problem

    boxes = (b"\x00\x00\x00\x10ftypisom\x00\x00\x02\x00" + b"\x00\x00\x00\x0cmdat" + b"abcd"
             + b"\x00\x00\x00\x10moov" + b"\x00" * 8)
    (tmp_path / "a.mp4").write_bytes(boxes)
    assert mp4_problem(tmp_path / "a.mp4") is None
    (tmp_path / "b.mp4").write_bytes(boxes[:-4])
    assert mp4_problem(tmp_path / "b.mp4") == "the 'moov' box at byte 28 runs past the end"
    (tmp_path / "c.mp4").write_bytes(boxes[:28])
    assert mp4_problem(tmp_path / "c.mp4") == "no 'moov' box (the encoder did not finish)"


# F6: a huge but finite story argument ----------------------------------------------


def test_a_huge_story_argument_is_refused_at_its_line_and_leaves_no_run(tmp_path: Path) -> None:
    import shutil

    story = tmp_path / "museum"
    shutil.copytree(ROOT / "stories" / "museum", story)
    text = (story / "story.yaml").read_text()
    old = "stops: [[-1.9, 3.0],"
    assert text.count(old) == 1
    line = text[:text.index(old)].count("\n") + 1
    (story / "story.yaml").write_text(text.replace(old, "stops: [[1.0e+300, 1.0e+300],"))
    rc, _o, err, _ = run_cli(["run", str(story / "story.yaml"), "--no-render", "--out",
                              str(tmp_path / "run")], tmp_path, module="director.cli", cpu=30)
    assert rc == 1, err
    assert f"story.yaml:{line}: behaviour 'visit'.args: 1e+300 at .stops[0][1] is beyond " \
           "the resource budget" in err
    assert not (tmp_path / "run").exists()


def test_a_nan_at_run_time_names_the_folder_tick_and_field_and_leaves_no_footer(
        tmp_path: Path) -> None:
    import numpy as np
    import pytest

    from director.recording import Recording, RecordingError, RecordingWriter, Tick

    folder = tmp_path / "run" / "recording"
    with pytest.raises(RecordingError) as e, RecordingWriter(folder, 0.04, chunk_ticks=1) as w:
        w.append(Tick(0, 0.0, poses={"cam": np.eye(4)}, tasks={"look#1": {"error": 0.5}}))
        w.append(Tick(1, 0.04, poses={"cam": np.eye(4)},
                      tasks={"look#1": {"error": [0.1, float("nan")]}}))
    assert str(e.value) == (f"{folder}: tick 1 metadata: cannot record NaN or infinity at "
                            '["tasks"]["look#1"]["error"][1]')
    rec = Recording.open(folder)
    assert not rec.complete and len(rec) == 1 and not (folder / "footer.json").exists()


# minor: a tiny dt, an --out that is a device ----------------------------------------


def test_a_tiny_dt_is_refused_with_a_short_tick_count(tmp_path: Path) -> None:
    from director.story import check_story

    (tmp_path / "story.yaml").write_text(
        "duration: 2.0\ndt: 1.0e-300\ncameras:\n  - {name: cam, position: [-3, 0, 1.5]}\n")
    _story, problems = check_story(tmp_path / "story.yaml")
    text = [str(p) for p in problems]
    assert any(t.endswith("story.yaml:2: dt: duration: 2e+300 ticks is too many (at most "
                          "10000000)") for t in text), text


def test_an_out_that_is_a_device_is_not_a_folder(tmp_path: Path) -> None:
    story = tmp_path / "s"
    story.mkdir()
    (story / "story.yaml").write_text(
        "duration: 1.0\ndt: 0.04\ncameras:\n  - {name: cam, position: [-3, 0, 1.5]}\n")
    rc, _o, err, _ = run_cli(["run", str(story / "story.yaml"), "--no-render", "--out",
                              "/dev/full"], tmp_path, module="director.cli", cpu=30)
    assert rc == 2
    assert err.strip() == "director: cannot create the folder /dev/full: it exists and is " \
                          "not a folder"


def test_the_refusal_of_a_changed_story_names_the_file_that_was_edited(tmp_path: Path) -> None:
    from director.replay import which_changed

    story, copy = tmp_path / "story.yaml", tmp_path / "run" / "story.yaml"
    copy.parent.mkdir()
    story.write_text("a\n")
    copy.write_text("a\n# edited\n")
    os.utime(story, (1000, 1000))
    os.utime(copy, (2000, 2000))  # the copy edited after the run
    assert which_changed(story, copy).startswith(
        f"{copy}, this run's copy of the story it played, was changed after the run (it "
        f"differs from {story})")
    os.utime(story, (3000, 3000))  # the story edited after the run
    assert which_changed(story, copy).startswith(f"{story} changed since this run")
