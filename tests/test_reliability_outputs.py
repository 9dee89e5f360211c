"""Reliability of the director's command line and outputs (issue 14): its exit codes
(0 ok, 1 the user's files, 2 usage or input, 70 internal error with a traceback log),
only regular files read, events files and recordings checked at every edge, and
nothing half-written -- a killed render or a full disk leaves nothing that looks
complete."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import HANG_S

from director.cli import main
from director.recording import Recording

ROOT = Path(__file__).resolve().parents[1]
PILLAR = ROOT / "stories" / "pillar"
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYOPENGL_PLATFORM": "egl"}


def cli(*argv: str, timeout: float = 300, preexec=None, code: str | None = None
        ) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-c", code] if code else [sys.executable, "-m", "director"]
    return subprocess.run([*cmd, *argv], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT, env=ENV, preexec_fn=preexec)


def clean(p: subprocess.CompletedProcess, rc: int, needle: str) -> None:
    assert p.returncode == rc, (p.returncode, p.stderr[-2000:])
    assert "Traceback" not in p.stderr and needle in p.stderr, p.stderr[-2000:]


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("rel")
    story = base / "pillar"
    shutil.copytree(PILLAR, story)
    out = base / "run"
    assert main(["run", str(story / "story.yaml"), "--out", str(out), "--no-render",
                 "--duration", "0.6"]) == 0
    return story, out


# -- exit codes -------------------------------------------------------------------------

def test_exit_codes_0_1_2(run, tmp_path: Path, capsys) -> None:
    story, out = run
    assert main(["replay", str(out), "--view", "top", "--size", "64x36",
                 "--out", str(tmp_path / "top.gif")]) == 0
    bad = tmp_path / "bad"
    shutil.copytree(story, bad)
    (bad / "story.yaml").write_text((bad / "story.yaml").read_text()
                                    .replace("fov: 55}", "fov: 55, zoom: 1}", 1))
    assert main(["run", str(bad / "story.yaml"), "--no-render"]) == 1  # the user's file
    assert main(["run", str(story / "story.yaml"), "--fps", "-3"]) == 2  # usage
    assert main(["run", str(story / "story.yaml"), "--no-such-flag"]) == 2  # argparse
    assert main(["replay", str(tmp_path / "nowhere")]) == 2  # input
    err = capsys.readouterr().err
    assert "zoom" in err and "--fps must be in" in err and "Traceback" not in err


def test_an_internal_error_is_one_line_and_a_traceback_log_in_the_run_folder(run) -> None:
    """A bug (injected: the engine's step raises) exits 70 with one line pointing at the
    traceback, written to the run folder."""
    story, out = run
    code = ("import sys, director.engine as e\n"
            "def boom(self): raise ZeroDivisionError('injected fault')\n"
            "e.Engine.step = boom\n"
            "from director.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    p = cli("run", str(story / "story.yaml"), "--out", str(out.parent / "crash"),
            "--no-render", "--duration", "0.2", code=code)
    clean(p, 70, "internal error: ZeroDivisionError: injected fault, please report")
    log = Path(p.stderr.rsplit("(traceback: ", 1)[1].split(")")[0])
    assert log.parent == out.parent / "crash" and "Traceback" in log.read_text()
    assert "boom" in log.read_text()


# -- only regular files ------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["fifo", "device", "directory"])
def test_a_story_that_is_not_a_regular_file_is_refused_at_once(tmp_path: Path, kind) -> None:
    path = tmp_path / "story.yaml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        path = Path("/dev/zero")
    else:
        path.mkdir()
    p = cli("run", str(path), "--no-render", timeout=120)  # a blocked read: TimeoutExpired
    clean(p, 2, str(path))
    # a folder is a story folder (its story.yaml); one without a story.yaml says so
    assert ("no such file" if kind == "directory" else "not a regular file") in p.stderr


def test_an_events_fifo_is_refused_at_once(run, tmp_path: Path) -> None:
    story, _ = run
    fifo = tmp_path / "events.json"
    os.mkfifo(fifo)
    p = cli("run", str(story / "story.yaml"), "--no-render", "--events", str(fifo),
            timeout=120)
    clean(p, 2, "FIFO")


@pytest.mark.parametrize("content, needle", [
    ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ('[{"t": 0.1, "event": ""}]', "cannot be empty"),
    ('[{"t": 0.1, "event": "a\\nb"}]', "control characters"),
    ('[{"t": 0.1, "event": "a\\u0000b"}]', "control characters"),
    ('[{"t": 0.1, "event": "phone_ring"}]', "declares no interactive event 'phone_ring'"),
    ('[{"t": true, "event": "x"}]', "'t' must be a number"),
    ('{"t": 1}', "expected a JSON list"),
    ('[{"t": 1e999, "event": "x"}]', "event times must be finite"),
])
def test_bad_events_files_are_clean_input_errors(run, tmp_path: Path, capsys, content,
                                                 needle) -> None:
    story, _ = run
    ev = tmp_path / "events.json"
    ev.write_text(content)
    assert main(["run", str(story / "story.yaml"), "--no-render", "--events", str(ev)]) == 2
    err = capsys.readouterr().err
    assert needle in err and str(ev) in err and "Traceback" not in err


# -- recordings from anyone --------------------------------------------------------------

def _chunk(rec: Path) -> tuple[Path, dict]:
    path = rec / "chunk_000000.npz"
    with np.load(path) as z:
        return path, {n: z[n] for n in z.files}


def _texts(data: dict) -> list[str]:
    """A chunk's per-tick metadata texts (format 3: UTF-8 bytes, where each starts)."""
    raw, at = data["meta"].tobytes(), data["meta_at"].tolist()
    return [raw[a:b].decode() for a, b in zip(at, at[1:] + [len(raw)])]


def _set_texts(data: dict, texts: list[str]) -> None:
    enc = [t.encode() for t in texts]
    data["meta"] = np.frombuffer(b"".join(enc), dtype=np.uint8)
    data["meta_at"] = np.cumsum([0] + [len(b) for b in enc[:-1]]).astype(np.int64)


def _save(path: Path, data: dict) -> None:
    with open(path, "wb") as f:
        np.savez(f, **data)


@pytest.mark.parametrize("damage, needle", [
    ("meta_json", "damaged metadata"),
    ("meta_type", "damaged metadata ('tasks')"),
    ("nan_pose", "holds no tick"),
    ("forged_time", "holds no tick"),
])
def test_damaged_recordings_are_clean_errors(run, tmp_path: Path, capsys, damage,
                                             needle) -> None:
    _, out = run
    run2 = tmp_path / "run"
    shutil.copytree(out, run2)
    path, data = _chunk(run2 / "recording")
    n = len(data["tick"])
    if damage == "meta_json":
        _set_texts(data, ["{not json"] * n)
    elif damage == "meta_type":
        m = json.loads(_texts(data)[0])
        _set_texts(data, [json.dumps(m | {"tasks": {"x": 3}})] * n)
    elif damage == "nan_pose":
        data["poses"][-1, 0, 0, 3] = np.nan
    else:
        data["time"][-1] = 1e9
    _save(path, data)
    t0 = time.process_time()  # CPU time: not inflated by the load
    assert main(["replay", str(run2), "--view", "cut", "--size", "64x36",
                 "--out", str(tmp_path / "cut.gif")]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and time.process_time() - t0 < 60
    assert not (tmp_path / "cut.gif").exists()


def test_a_forged_time_ends_the_readable_part(run, tmp_path: Path) -> None:
    _, out = run
    rec = tmp_path / "rec"
    shutil.copytree(out / "recording", rec)
    path, data = _chunk(rec)
    data["time"][-1] = 1e9
    _save(path, data)
    r = Recording.open(rec)
    assert len(r) == 0 and any("times are not tick * dt" in w for w in r.warnings)


def test_replay_refuses_without_the_run_folders_story_copy(run, tmp_path: Path,
                                                           capsys) -> None:
    _, out = run
    run2 = tmp_path / "run"
    shutil.copytree(out, run2)
    (run2 / "story.yaml").unlink()
    assert main(["replay", str(run2), "--view", "top", "--out", str(tmp_path / "t.gif")]) == 2
    err = capsys.readouterr().err
    assert "copy of the story it played is missing" in err and "Traceback" not in err


def test_replay_fps_far_too_low_is_a_usage_error(run, tmp_path: Path, capsys) -> None:
    _, out = run
    assert main(["replay", str(out), "--view", "top", "--fps", "1e-300",
                 "--out", str(tmp_path / "t.gif")]) == 2
    assert "--fps must be in" in capsys.readouterr().err
    assert not (tmp_path / "t.gif").exists()


# -- nothing half-written ----------------------------------------------------------------

def test_a_killed_render_leaves_no_film(run, tmp_path: Path) -> None:
    """kill -9 while the film is being encoded: no ``film.mp4`` (the orphaned encoder may
    finish ``film.partial.mp4``, a name nothing takes for the film)."""
    _, out = run
    run2 = tmp_path / "run"
    shutil.copytree(out, run2)
    proc = subprocess.Popen([sys.executable, "-m", "director", "replay", str(run2),
                             "--view", "top", "--fps", "200", "--out", str(run2 / "film.mp4")],
                            cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    t0 = time.monotonic()
    while not (run2 / "film.partial.mp4").exists() and proc.poll() is None:
        assert time.monotonic() - t0 < HANG_S, "the replay never started its film"  # hang guard
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    time.sleep(1.0)  # the orphaned ffmpeg ends when its pipe closes
    assert not (run2 / "film.mp4").exists()


def _fsize_limit(nbytes: int):
    def f():
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return f


def test_a_full_disk_while_recording_names_the_path_and_leaves_no_partial(
        run, tmp_path: Path) -> None:
    """The file-size limit (RLIMIT_FSIZE) makes every write past 60 kB fail as a full
    disk would."""
    story, _ = run
    out = tmp_path / "run"
    p = cli("run", str(story / "story.yaml"), "--out", str(out), "--no-render",
            "--duration", "12", preexec=_fsize_limit(60_000))
    clean(p, 2, "cannot write")
    assert str(out / "recording") in p.stderr and "File too large" in p.stderr
    assert not list(out.rglob("*.partial"))
    assert not Recording.open(out / "recording").complete


def test_a_full_disk_while_encoding_leaves_no_film(tmp_path: Path) -> None:
    code = ("import sys, numpy as np\n"
            "from director.video import FrameWriter\n"
            "rng = np.random.default_rng(0)\n"
            "try:\n"
            "    with FrameWriter(sys.argv[1], 25) as w:\n"
            "        for _ in range(200):\n"
            "            w.append(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8))\n"
            "except Exception as exc:\n"
            "    print(type(exc).__name__, exc, file=sys.stderr)\n")
    film = tmp_path / "film.mp4"
    p = cli(str(film), code=code, preexec=_fsize_limit(100_000))
    assert p.returncode == 0 and "film.mp4" in p.stderr, p.stderr
    assert sorted(os.listdir(tmp_path)) == []
