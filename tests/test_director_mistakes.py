"""User mistakes around runs and recordings give a clean message (exit 2; 1 for the story's
own), never a traceback,
and replay refuses to rebuild a world its story no longer describes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from director.cli import main
from director.recording import Recording, RecordingError

ROOT = Path(__file__).resolve().parents[1]
PILLAR = ROOT / "stories" / "pillar"


def run_cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "director", *argv], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> tuple[Path, Path]:
    """A copy of the pillar story and a short run of it (no render)."""
    base = tmp_path_factory.mktemp("mistakes")
    story = base / "pillar"
    shutil.copytree(PILLAR, story)
    out = base / "run"
    assert main(["run", str(story / "story.yaml"), "--out", str(out), "--no-render",
                 "--duration", "1"]) == 0
    return story, out


def test_run_out_onto_a_file_is_a_clean_error(tmp_path: Path) -> None:
    f = tmp_path / "afile"
    f.write_text("x")
    p = run_cli("run", str(PILLAR / "story.yaml"), "--out", str(f / "sub"), "--no-render",
                "--duration", "0.5")
    assert p.returncode == 2 and "Traceback" not in p.stderr and "cannot write" in p.stderr


def test_duration_shorter_than_one_tick_is_refused(capsys) -> None:
    assert main(["run", str(PILLAR / "story.yaml"), "--no-render", "--duration", "0.001"]) == 2
    assert "--duration must be in" in capsys.readouterr().err


def test_a_story_with_control_characters_is_a_clean_story_error(tmp_path: Path) -> None:
    bad = tmp_path / "story.yaml"
    bad.write_bytes(b"\x00\x01\xff")
    p = run_cli("run", str(bad), "--no-render")
    assert p.returncode == 1 and "Traceback" not in p.stderr and "story.yaml:1:" in p.stderr


def test_events_far_in_the_future_are_refused(tmp_path: Path, capsys) -> None:
    ev = tmp_path / "events.json"
    ev.write_text(json.dumps([{"t": 1e308, "event": "x"}]))
    assert main(["run", str(PILLAR / "story.yaml"), "--no-render", "--events", str(ev)]) == 2
    assert "event times must be" in capsys.readouterr().err


def test_damaged_headers_and_stray_chunks(run_folder, tmp_path: Path) -> None:
    _, out = run_folder
    rec = tmp_path / "rec"
    shutil.copytree(out / "recording", rec)
    (rec / "chunk_copy.npz").write_bytes(b"junk")  # a stray file is not a chunk
    assert len(Recording.open(rec)) > 0
    header = json.loads((rec / "header.json").read_text())
    (rec / "header.json").write_text("[]")
    with pytest.raises(RecordingError, match="not a"):
        Recording.open(rec)
    (rec / "header.json").write_text(json.dumps(header | {"dt": "x"}))
    with pytest.raises(RecordingError, match="dt must be"):
        Recording.open(rec)


def test_replay_refuses_a_story_changed_since_the_run(run_folder, capsys) -> None:
    story, out = run_folder
    assert main(["replay", str(out), "--view", "top", "--out", str(out / "top.gif"),
                 "--size", "64x36"]) == 0
    (story / "story.yaml").write_text((story / "story.yaml").read_text() + "\n# edited\n")
    assert main(["replay", str(out), "--view", "top", "--out", str(out / "top2.gif")]) == 2
    assert "changed since this run" in capsys.readouterr().err


def test_a_missing_machine_parameter_is_reported_before_the_previous_run_is_touched(
        run_folder, tmp_path: Path, capsys) -> None:
    story, out = run_folder
    bad = tmp_path / "bad"
    shutil.copytree(story, bad)
    beh = bad / "behaviours" / "needs.hpts"
    beh.write_text("machine Needs(camera, kind)\n    initial state S\n")
    text = (bad / "story.yaml").read_text()
    assert "behaviours:" in text
    text = text.replace("behaviours:\n", "behaviours:\n  - name: needy\n"
                        "    file: behaviours/needs.hpts\n    machine: Needs\n"
                        "    agent: " + _first_camera(text) + "\n", 1)
    (bad / "story.yaml").write_text(text)
    before = sorted(p.name for p in out.iterdir())
    assert main(["run", str(bad / "story.yaml"), "--out", str(out), "--no-render"]) == 1
    err = capsys.readouterr().err
    assert "needs kind" in err and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == before  # the previous run is intact
    assert len(Recording.open(out / "recording")) > 0


def _first_camera(story_text: str) -> str:
    import yaml

    return yaml.safe_load(story_text)["cameras"][0]["name"]
