"""The engine loop: fixed dt, deterministic bit for bit, run folders, user events."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from director.engine import Engine, EngineError, read_user_events
from director.recording import Recording
from director.story import load_story

ROOT = Path(__file__).resolve().parents[1]
MUSEUM = ROOT / "stories" / "museum" / "story.yaml"


def _same(a: Path, b: Path) -> None:
    ra, rb = Recording.open(a / "recording"), Recording.open(b / "recording")
    assert len(ra) == len(rb) > 0 and ra.layout == rb.layout
    xa, xb = ra.arrays(), rb.arrays()
    assert xa.keys() == xb.keys()
    for k in xa:
        assert xa[k].dtype == xb[k].dtype
        assert xa[k].tobytes() == xb[k].tobytes(), k  # bit for bit
    assert ra.meta_text == rb.meta_text
    assert (a / "trace.jsonl").read_bytes() == (b / "trace.jsonl").read_bytes()


def test_same_story_and_seed_give_the_same_recording_bit_for_bit(tmp_path):
    story = load_story(MUSEUM)
    for name in ("a", "b"):
        Engine(story, duration=3.0, bodies=False).run(tmp_path / name)
    _same(tmp_path / "a", tmp_path / "b")
    rec = Recording.open(tmp_path / "a" / "recording")
    assert rec.complete and len(rec) == 75
    assert np.allclose(np.diff(rec.times), 0.04, atol=1e-12)  # fixed dt


def test_another_seed_changes_the_blinks_only_where_randomness_acts(tmp_path):
    story = load_story(MUSEUM)
    Engine(story, duration=15.0, bodies=False).run(tmp_path / "a")
    story.seed = 12
    Engine(story, duration=15.0, bodies=False).run(tmp_path / "b")
    ra, rb = Recording.open(tmp_path / "a" / "recording"), Recording.open(
        tmp_path / "b" / "recording")
    la, lb = ra.eyelids("visitor")[:, 0], rb.eyelids("visitor")[:, 0]
    assert la.min() < 0.3 and lb.min() < 0.3  # both blinked ...
    assert not np.array_equal(la, lb)  # ... at other times
    assert np.array_equal(ra.pose("cam_room"), rb.pose("cam_room"))  # servo: no dice


def test_the_recording_holds_every_channel_of_a_tick(tmp_path):
    Engine(load_story(MUSEUM), duration=2.0, bodies=False).run(tmp_path)
    rec = Recording.open(tmp_path / "recording")
    names = set(rec.pose_names)
    assert {"cam_room", "cam_follow", "lilies", "floor", "ceiling", "lamp_north"} <= names
    assert not any("/" in n for n in names)  # body parts are derived from the joints
    assert rec.joints("visitor").shape == (50, 42)
    lids = rec.eyelids("visitor")
    assert lids.shape == (50, 3) and np.all((lids[:, 0] >= 0) & (lids[:, 0] <= 1))
    assert rec.signal("cam_room.twist").shape == (50, 6)
    m = rec.meta_at(30)
    assert m["live_camera"] == "cam_room"
    assert m["resources"] == {"viewpoint": "FilmPaintings#1"}
    # (the director's default coverage waits, launched last: the viewpoint is held)
    assert m["machines"] == {"FilmPaintings#1": "Prepare", "Visit#2": "Walk",
                             "FollowVisitor#3": "Track", "DirectorCoverage#4": "Idle"}
    # the story's behaviour names beside the hpts instance names (format 1.1)
    assert m["behaviours"] == {"FilmPaintings#1": "observe", "Visit#2": "visit",
                               "FollowVisitor#3": "follow", "DirectorCoverage#4": "coverage"}
    assert rec.behaviours() == {"follow": ["FollowVisitor#3"],
                                "observe": ["FilmPaintings#1"], "visit": ["Visit#2"],
                                "coverage": ["DirectorCoverage#4"]}
    q = rec.signal("cam_follow.quality")  # shot quality: visible, size, error, predicted
    assert q.shape == (50, 4) and q[-1, 0] == 1.0 and 0.1 < q[-1, 1] < 1.0
    assert rec.machine_states("observe")[30] == "Prepare"
    shot = next(t for t in m["tasks"].values() if t["primitive"] == "look_at_painting"
                and t["agent"] == "cam_room")
    assert shot["status"] in ("running", "done") and shot["args"] == ["lilies", 2.6]
    assert len(shot["features"]) == len(shot["desired"]) == 4
    # the servo moved the follow camera with the walking visitor (after its placement
    # before the first frame)
    p = rec.pose("cam_follow")[:, :3, 3]
    assert np.linalg.norm(p[-1] - p[1]) > 0.5
    assert json.loads((tmp_path / "events.json").read_text()) == []
    assert (tmp_path / "story.yaml").read_text() == MUSEUM.read_text()
    trace = [json.loads(line) for line in (tmp_path / "trace.jsonl").read_text().splitlines()]
    assert any(r.get("resource") == "viewpoint" for r in trace)


def test_user_events_are_delivered_recorded_and_replay_exactly(tmp_path):
    story = load_story(MUSEUM)
    eng = Engine(story, duration=3.0, bodies=False)
    calls = iter([[]] * 25 + [["visitor_in_zone"]])  # typed during tick 25 (t = 1.0 s)
    eng.event_source = lambda: next(calls, [])
    eng.run(tmp_path / "live")
    events = read_user_events(tmp_path / "live" / "events.json")
    assert events == [(1.0, "visitor_in_zone")]
    rec = Recording.open(tmp_path / "live" / "recording")
    i = rec.index_at(1.0)
    assert [e["name"] for e in rec.meta_at(i)["events"]] == ["visitor_in_zone"]
    # the follow camera took over (the cut waits until the live shot is film.min_shot
    # long: the first shot started at 0 s)
    wait = round(story.film.min_shot / story.dt)
    assert "cam_follow" in rec.live_cameras()[i:wait + 3]
    Engine(story, duration=3.0, bodies=False, user_events=events).run(tmp_path / "again")
    _same(tmp_path / "live", tmp_path / "again")


def test_a_run_folder_is_reused_but_never_something_else(tmp_path):
    story = load_story(MUSEUM)
    Engine(story, duration=0.4, bodies=False).run(tmp_path)
    Engine(story, duration=0.8, bodies=False).run(tmp_path)  # a second run replaces it
    assert len(Recording.open(tmp_path / "recording")) == 20
    other = tmp_path / "x"
    (other / "recording").mkdir(parents=True)
    (other / "recording" / "notes.txt").write_text("mine")
    with pytest.raises(EngineError, match="not a recording"):
        Engine(story, duration=0.4, bodies=False).run(other)
    with pytest.raises(EngineError, match="not an events file"):
        bad = tmp_path / "ev.json"
        bad.write_text("{nope")
        read_user_events(bad)


def test_actor_frames_feet_on_the_floor_facing_its_heading(tmp_path):
    """H2W (director.humanoid_agent): a story's actor at (x, y) with heading h stands there,
    soles on z = 0, eyes looking along (cos h, sin h), eyes 1.5-1.8 m high."""
    import math

    from director.actor_body import ActorBody
    from director.engine import EngineWorld
    from director.humanoid_agent import HumanoidAgent
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    for x, y, hd in ((0.0, 0.0, 0.0), (2.0, -1.0, 90.0), (-3.0, 4.0, 225.0)):
        a = HumanoidAgent("a", h, (x, y), hd, np.random.default_rng(0))
        assert np.allclose(a.feet, [x, y, 0.0])
        e = a.eyes_pose()
        assert 1.5 < e[2, 3] < 1.8
        fwd = e[:3, 2]
        assert np.allclose(fwd, [math.cos(math.radians(hd)), math.sin(math.radians(hd)), 0],
                           atol=1e-6)
        w = EngineWorld()
        body = ActorBody(w, "a", h, a.ground)
        body.pose(a.q)
        lows = [np.min((o.pose[:3, :3] @ o.shape.mesh.vertices.T).T[:, 2] + o.pose[2, 3])
                for o in body.parts]
        assert abs(min(lows)) < 0.02  # the soles touch the floor
        assert w.boxes() == []  # body parts are not obstacles of the geometry queries


WALKER = """\
version: 1
duration: {duration}
dt: 0.04
seed: 5
scene:
  objects:
    - {{name: floor, type: plane, size: [20, 20]}}
cameras:
  - {{name: cam, position: [0, -4, 1.7], look_at: [0, 0, 1.0]}}
actors:
  - {{name: walker, position: [0, 0], heading: 0, params: {params}}}
behaviours:
  - {{file: "@behaviours/surveillance.hpts", machine: Surveillance, agent: walker{args}}}
"""


def _surveillance(tmp_path, name, params, args="", duration=6.0):
    """Temporisation lengths (s) of Surveillance(actor, confidence) and its confidence."""
    f = tmp_path / name / "story.yaml"
    f.parent.mkdir()
    f.write_text(WALKER.format(duration=duration, params=params, args=args))
    eng = Engine(load_story(f), bodies=False)
    eng.run(f.parent)
    inst = next(i for i in eng.rt.instances if i.name.startswith("Surveillance"))
    recs = [json.loads(x) for x in (f.parent / "trace.jsonl").read_text().splitlines()]
    ins = [r["t"] for r in recs if r.get("to") == "Temporisation"]
    outs = [r["t"] for r in recs if r.get("from") == "Temporisation"]
    return inst.handle.vars["confidence"], [b - a for a, b in zip(ins, outs)]


def test_an_actors_params_reach_the_behaviours_it_drives(tmp_path):
    """Story: actors[].params {confidence: 0.8} is Surveillance's `confidence` (thesis
    Fig 6.5: the pause after each glance is 0.2 + 4 confidence seconds, 3.4 s), unless
    the behaviour's args give it; a param the machine does not declare is ignored."""
    conf, pauses = _surveillance(tmp_path, "a", "{confidence: 0.8, shyness: 0.3}")
    assert conf == 0.8
    assert pauses and all(abs(p - 3.4) < 0.05 for p in pauses)
    conf, pauses = _surveillance(tmp_path, "b", "{}")
    assert conf == 0.5 and pauses and all(abs(p - 2.2) < 0.05 for p in pauses)  # default
    conf, _ = _surveillance(tmp_path, "c", "{confidence: 0.8}",
                            ", args: {confidence: 0.2}", duration=0.4)
    assert conf == 0.2  # args win


KILLED_RUN = """
import sys, time
sys.path.insert(0, {root!r})
from director.engine import Engine
from director.story import load_story

ticks = [0]

def typed():  # a user types visitor_in_zone at tick 30 (t = 1.2 s)
    ticks[0] += 1
    return ["visitor_in_zone"] if ticks[0] == 31 else []

def pace(t):  # after the first chunk (250 ticks, 10 s), crawl: the test kills us
    if t > 10.2:
        time.sleep(0.05)

Engine(load_story({story!r}), bodies=False, event_source=typed).run({folder!r}, pace=pace)
"""


def test_a_killed_run_keeps_its_trace_and_its_typed_events(tmp_path):
    """SIGKILL after the first recording chunk: the hpts trace holds the lines up to
    that chunk (state changes, the event) and events.json the typed event, stamped."""
    import os
    import signal
    import subprocess
    import sys
    import time

    folder = tmp_path / "run"
    script = KILLED_RUN.format(root=str(ROOT), story=str(MUSEUM), folder=str(folder))
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 120
        while not (folder / "recording" / "chunk_000000.npz").exists():
            assert proc.poll() is None, "the run died on its own"
            assert time.monotonic() < deadline, "the run is too slow"
            time.sleep(0.05)
        time.sleep(0.3)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    rec = Recording.open(folder / "recording")
    assert not rec.complete and len(rec) == 250
    lines = [json.loads(x) for x in (folder / "trace.jsonl").read_text().splitlines()]
    assert any(r.get("event") == "visitor_in_zone" and r["t"] == 1.2 for r in lines)
    assert any(r.get("to") == "Wait" for r in lines)  # the follow camera took over
    assert max(r["t"] for r in lines) >= 9.0  # up to the chunk, not just the start
    assert read_user_events(folder / "events.json") == [(1.2, "visitor_in_zone")]
