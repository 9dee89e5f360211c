"""``director run`` / ``director replay`` as a user types them: films on disk, clean
errors with exit status 2, live events that replay exactly."""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import numpy as np
import pytest

from director.cli import main
from director.recording import Recording
from director.video import read_video

ROOT = Path(__file__).resolve().parents[1]
MUSEUM = ROOT / "stories" / "museum" / "story.yaml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "museum"
    assert main(["run", str(MUSEUM), "--out", str(out), "--duration", "1.2",
                 "--size", "160x90", "--fps", "10"]) == 0
    return out


def test_run_writes_the_run_folder_and_the_directors_cut(run_dir):
    for name in ("recording", "story.yaml", "trace.jsonl", "events.json", "film.mp4"):
        assert (run_dir / name).exists(), name
    frames = read_video(run_dir / "film.mp4")
    assert len(frames) == 12 and frames[0].shape == (90, 160, 3)
    # the painting camera's view: the warm floor / white wall room, not a black frame
    assert frames[-1].mean() > 60


def test_replay_views_contact_sheet_and_plots(run_dir, tmp_path, capsys):
    assert main(["replay", str(run_dir), "--view", "top", "--out", str(tmp_path / "t.gif"),
                 "--size", "96x96", "--fps", "5"]) == 0
    assert len(read_video(tmp_path / "t.gif")) == 6
    assert main(["replay", str(run_dir), "--view", "camera:cam_follow", "--overlay",
                 "--out", str(tmp_path / "f"), "--size", "160x90", "--fps", "5"]) == 0
    frames = read_video(tmp_path / "f")
    assert len(frames) == 6
    # overlay: green feature discs drawn on the pursued visitor
    g = frames[-1]
    assert ((g[..., 1] > 200) & (g[..., 0] < 80) & (g[..., 2] < 110)).sum() > 3
    assert main(["replay", str(run_dir), "--contact-sheet", "--plots"]) == 0
    assert (run_dir / "contact_sheet.png").stat().st_size > 5000
    assert len(list((run_dir / "plots").glob("*.png"))) == 4


@pytest.mark.parametrize("argv, needle", [
    (["replay", "/nonexistent/run"], "not a run folder"),
    (["replay", "RUN", "--view", "camera:nope"], "no camera 'nope'"),
    (["replay", "RUN", "--view", "side"], "unknown view 'side'"),
    (["replay", "RUN", "--view", "eyes:ghost"], "no actor 'ghost'"),
    (["replay", "RUN", "--size", "big"], "--size must be WIDTHxHEIGHT"),
    (["replay", "RUN", "--out", "RUN/film.avi"], ".mp4, .gif, or a folder"),
    (["run", "/nonexistent/story.yaml"], "cannot read the story"),
    (["run", "STORY", "--duration", "999"], "--duration must be in"),
    (["run", "STORY", "--fps", "0"], "--fps must be in"),
])
def test_user_mistakes_are_clean_messages_and_exit_2(run_dir, argv, needle, capsys):
    argv = [a.replace("RUN", str(run_dir)).replace("STORY", str(MUSEUM)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_a_bad_story_reports_its_line(tmp_path, capsys):
    bad = tmp_path / "museum"
    shutil.copytree(MUSEUM.parent, bad)
    text = (bad / "story.yaml").read_text().replace("fov: 55}", "fov: 55, zoom: 2}")
    (bad / "story.yaml").write_text(text)
    assert main(["run", str(bad / "story.yaml"), "--no-render"]) == 1  # the user's file
    err = capsys.readouterr().err
    line = next(i + 1 for i, s in enumerate(text.splitlines()) if "zoom" in s)
    assert f"story.yaml:{line}:" in err and "zoom" in err and "Traceback" not in err


def test_live_events_typed_on_stdin_are_recorded_and_replay_exactly(tmp_path, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO("nonsense\nvisitor_in_zone\n"))
    live = tmp_path / "live"
    # 2 s: the cut to the follow camera waits until the first shot is film.min_shot long
    assert main(["run", str(MUSEUM), "--out", str(live), "--duration", "2.0", "--live",
                 "--no-render"]) == 0
    ev = (live / "events.json").read_text()
    assert "visitor_in_zone" in ev and "nonsense" not in ev  # unknown names refused
    rec = Recording.open(live / "recording")
    assert "cam_follow" in rec.live_cameras()
    again = tmp_path / "again"
    assert main(["run", str(MUSEUM), "--out", str(again), "--duration", "2.0", "--events",
                 str(live / "events.json"), "--no-render"]) == 0
    rec2 = Recording.open(again / "recording")
    assert rec.meta_text == rec2.meta_text
    assert np.array_equal(rec.arrays()["poses"], rec2.arrays()["poses"])


@pytest.mark.bench  # wall clock: real-time pacing
def test_live_runs_at_real_time_from_the_first_tick_and_stamps_a_typed_event(
        tmp_path, monkeypatch, capsys):
    """A 2 s ``--live`` run lasts at least 2 s of wall time counted from its first
    tick (loading the story is not simulated time); an event typed 1 s after the
    first tick is stamped about 1 s, printed with the state changes it causes, and
    ``--events`` replays the run exactly."""
    import os
    import threading
    import time

    from director.engine import Engine, read_user_events

    first = []
    step = Engine.step

    def timed_step(self):
        if not first:
            first.append(time.perf_counter())
        return step(self)

    monkeypatch.setattr(Engine, "step", timed_step)
    r, w = os.pipe()
    stdin = os.fdopen(r, "r")
    monkeypatch.setattr("sys.stdin", stdin)

    def typist():  # a user typing the event 1 s into the run
        while not first:
            time.sleep(0.005)
        time.sleep(1.0)
        os.write(w, b"visitor_in_zone\n")

    threading.Thread(target=typist, daemon=True).start()
    live = tmp_path / "live"
    assert main(["run", str(MUSEUM), "--out", str(live), "--duration", "2.0", "--live",
                 "--no-render"]) == 0
    wall = time.perf_counter() - first[0]
    os.close(w)  # end of input: the reader thread ends
    time.sleep(0.05)
    stdin.close()
    assert wall >= 2.0 - 0.02
    [(t, name)] = read_user_events(live / "events.json")
    assert name == "visitor_in_zone" and 0.9 <= t <= 1.3
    err = capsys.readouterr().err
    assert "t =   1.0 s" in err and "t =   2.0 s" in err
    assert "event visitor_in_zone" in err and "Observe -> Pause" in err
    assert "director: live: 50 ticks at" in err  # the pacing's summary
    again = tmp_path / "again"
    assert main(["run", str(MUSEUM), "--out", str(again), "--duration", "2.0", "--events",
                 str(live / "events.json"), "--no-render"]) == 0
    a, b = Recording.open(live / "recording"), Recording.open(again / "recording")
    assert a.meta_text == b.meta_text
    assert np.array_equal(a.arrays()["poses"], b.arrays()["poses"])
