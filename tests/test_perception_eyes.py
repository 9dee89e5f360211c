"""The characters' perception in real runs (director.perception.eyes): eye renders
with --no-render, maps at each actor's rate, the street walker distracted by the
rolling ball and resuming, seen events, determinism, own body out of the eye view,
visual memory, and clean errors for bad perception keys."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

ROOT = Path(__file__).resolve().parents[1]
STREET = ROOT / "stories" / "street" / "story.yaml"


def run(folder: Path, *extra: str, story: Path = STREET, duration: str = "9.2"):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYOPENGL_PLATFORM="egl")
    out = subprocess.run([sys.executable, "-m", "director.cli", "run", str(story), "--out",
                          str(folder), "--no-render", "--duration", duration, *extra],
                         capture_output=True, text=True, env=env, timeout=600)
    return out


@pytest.fixture(scope="module")
def street(tmp_path_factory):
    folder = tmp_path_factory.mktemp("street") / "run"
    out = run(folder)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = [json.loads(x) for x in (folder / "perception.jsonl").read_text().splitlines()]
    trace = [json.loads(x) for x in (folder / "trace.jsonl").read_text().splitlines()]
    return folder, lines[:-1], lines[-1]["stats"], trace


def test_no_render_still_renders_the_eyes_at_each_actors_rate(street):
    folder, maps, stats, _ = street
    assert not (folder / "film.mp4").exists()
    for actor in ("ana", "ben"):
        ts = [m["t"] for m in maps if m["actor"] == actor]
        # 5 Hz over 9.2 s (the first map arrives 2 ticks after the first capture)
        assert 44 <= len(ts) <= 47, len(ts)
        assert np.allclose(np.diff(ts), 0.2, atol=1e-6)
        assert stats[actor]["captures_per_s"] == 5.0
    # each map comes from the eye pose stored at capture, 2 ticks (80 ms) earlier
    assert all(abs(m["t"] - m["captured"] - 0.08) < 1e-6 for m in maps)


def test_the_walker_sees_the_rolling_ball_and_is_distracted_then_resumes(street):
    _, maps, _, trace = street
    ball = [m["t"] for m in maps if m["actor"] == "ana" and m["fixations"] and
            m["fixations"][0]["object"] == "ball"]
    assert ball and min(ball) > 5.0  # it starts rolling at 5 s, out of sight before
    # Ana's distraction machine takes her eyes after the ball moved...
    inst = {r["launch"]: r for r in trace if "launch" in r}
    dist = [n for n, r in inst.items() if r.get("machine_type") == "Distraction" and
            (r.get("parent") or "").startswith("StreetWalk")]
    assert dist
    looks = [r["t"] for r in trace if r.get("machine") == dist[0] and r.get("to") == "Look"]
    assert any(t > 5.0 for t in looks)
    # ...and the ground survey resumes after it
    surv = [n for n, r in inst.items() if r.get("machine_type") == "WalkSurveillance"]
    after = [r for r in trace if r.get("machine") == surv[0] and r.get("from") == "Pause"
             and r["t"] > min(t for t in looks if t > 5.0)]
    assert after, "the survey never resumed after the distraction"


def test_fixations_are_3d_points_on_the_named_objects(street):
    _, maps, _, _ = street
    import yaml

    story = yaml.safe_load(STREET.read_text())
    pos = {o["name"]: np.array(o.get("position", [0, 0, 0]), dtype=float)
           for o in story["scene"]["objects"]}
    lamp = [f for m in maps for f in m["fixations"] if f["object"] == "lamp_post"]
    assert lamp
    for f in lamp:  # on the post: within its radius (+ map resolution) of its axis
        p = np.array(f["point"])
        assert np.linalg.norm(p[:2] - pos["lamp_post"][:2]) < 0.35


def test_seen_events_name_the_gazed_object_with_its_tags(street):
    _, _, stats, trace = street
    seen = [r for r in trace if r.get("event") == "seen"]
    assert seen
    for r in seen:
        actor, obj, tags = r["args"]
        assert actor in ("ana", "ben") and isinstance(obj, str) and isinstance(tags, list)
    assert any("ground" in r["args"][2] for r in seen)
    assert sum(s["fixations"] for s in stats.values()) == len(seen)


def test_same_seed_same_perception(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for f in (a, b):
        assert run(f, duration="2.0").returncode == 0
    assert (a / "perception.jsonl").read_bytes() == (b / "perception.jsonl").read_bytes()
    assert (a / "trace.jsonl").read_bytes() == (b / "trace.jsonl").read_bytes()


def test_own_body_and_lids_never_in_the_eye_view():
    """The depth buffers of the eye views the maps were computed from (rendered by the
    perception worker, with the film's bodies in the world): nothing of the actor's own
    eyeballs, lids or head within 30 cm of its eye."""
    from director.engine import Engine
    from director.story import load_story

    e = Engine(load_story(STREET), duration=1.0, bodies=True)  # the film's bodies too
    depths = []
    try:
        for _k in range(8):
            e.bodies["ana"].pose(e.actors["ana"].q, e.actors["ana"].opening)
            before = e.perception.visions["ana"].last_depth
            e.step()
            z = e.perception.visions["ana"].last_depth
            if z is not None and z is not before:
                depths.append(z.copy())
    finally:
        e.perception.close()
    assert len(depths) == 2  # captures at ticks 0 and 5, maps 2 ticks later
    for z in depths:  # nothing (no eyeball, lid, head) within 30 cm of the eye
        seen = z[z > 0]
        assert seen.size > 0.2 * z.size and float(seen.min()) > 0.3


BAD = [  # (old, new, message, the text of the line reported)
    ("confidence: 0.2", "confidence: -0.2", "confidence: must be a number in [0, 1]",
     "confidence: -0.2"),
    ("eye_rate: 5, attentive: true", "eye_rate: 5, attentive: true, fov: 0",
     "fov: the eye's field of view must be in (0, 180)", "fov: 0"),
    ("distractibility: 0.9,", "distractibility: 0.9, interest: cookies,",
     "unknown tag 'cookies'", "- name: ben"),
    # the sign's info mapping (reported at its first line, its tags)
    ("reading_distance: 6.0}", "reading_distance: -1}", "reading_distance: must be a positive",
     "tags: [sign]"),
]


@pytest.mark.parametrize("old,new,msg,where", BAD)
def test_bad_perception_keys_are_story_line_errors(tmp_path, old, new, msg, where):
    text = STREET.read_text()
    assert old in text
    folder = tmp_path / "street"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "street.hpts").write_text(
        (STREET.parent / "behaviours" / "street.hpts").read_text())
    bad = folder / "story.yaml"
    bad.write_text(text.replace(old, new, 1))
    where, shift = where if isinstance(where, tuple) else (where, 0)
    line = shift + next(i for i, t in enumerate(bad.read_text().splitlines(), 1) if where in t)
    out = run(tmp_path / "out", story=bad, duration="0.2")
    assert out.returncode in (1, 2), out.stderr  # the CLI's code for a story's mistakes
    assert f"story.yaml:{line}:" in out.stderr and msg in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


def test_gaze_report_json(street):
    folder = street[0]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-m", "director.cli", "report", str(folder), "--gaze",
                          "--json"], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout.strip().splitlines()[-1])
    for name in ("ana", "ben"):
        r = rep["actors"][name]
        for k in ("saccades", "main_sequence_ms", "blinks_per_min", "max_head_roll_deg",
                  "refixation_rate"):
            assert k in r
        assert r["saccades"] > 0 and set(r["main_sequence_ms"]) == {"intercept", "slope"}
        assert r["refixation_rate"] is None or 0.0 <= r["refixation_rate"] <= 1.0
        # Donders/Listing: the head task keeps the world's vertical vertical
        assert r["max_head_roll_deg"] <= 3.0, r["max_head_roll_deg"]
    assert any(rep["actors"][n]["refixation_rate"] is not None for n in ("ana", "ben"))
    assert "gaze shifts" in out.stdout


GAZER = """version: 1
title: blinks
duration: 60.0
dt: 0.04
seed: 3
scene:
  objects:
    - {name: floor, type: plane, size: [10, 10], color: [0.5, 0.5, 0.5]}
    - {name: a, type: sphere, radius: 0.1, position: [2, 1, 1.5], color: [1, 0, 0]}
    - {name: b, type: sphere, radius: 0.1, position: [2, -1, 1.2], color: [0, 1, 0]}
  lights:
    - {name: sun, type: directional, position: [0, 0, 5], look_at: [1, 0, 0]}
cameras:
  - {name: cam, position: [-3, 0, 1.6], look_at: [0, 0, 1.4]}
actors:
  - {name: sara, position: [0, 0], heading: 0, blink_rate: 17}
behaviours:
  - {name: look, file: look.hpts, machine: Alternate, agent: sara}
resources:
  - {name: viewpoint, initial: cam}
  - {name: vision, per: actor}
"""

ALTERNATE = """machine Alternate(actor)
    var look = none
    initial state A
        on enter: look = look_at_object(actor, "a")
        -> B after 2s
    state B
        on enter: look = look_at_object(actor, "b")
        -> A after 2s
"""


def test_blink_rate_of_a_real_run_is_the_configured_one(tmp_path):
    story = tmp_path / "s" / "story.yaml"
    story.parent.mkdir()
    story.write_text(GAZER)
    (story.parent / "look.hpts").write_text(ALTERNATE)
    assert run(tmp_path / "run", story=story, duration="60").returncode == 0
    from director.gaze_report import analyse

    r = analyse(tmp_path / "run")["actors"]["sara"]
    assert abs(r["blinks_per_min"] - 17.0) <= 1.7
    assert r["saccades"] >= 25  # a shift every 2 s, both ways


def test_walking_surveillance_glances_at_the_ground_every_3_s_and_levels_on_the_horizon(street):
    """Thesis Fig 6.5 at confidence 0.2 (stories/street, Ana): a ground glance about
    every 3 s; on the ground the gaze pitches down, on the horizon the head holds the
    horizon line level in its image (a servo.features.Line) and the gaze is level."""
    from director.recording import Recording
    from servo.humanoid.model import load_humanoid

    folder, _, _, trace = street
    obs = [r["t"] for r in trace if r.get("machine", "").startswith("WalkSurveillance")
           and r.get("to") == "Observation"]
    hor = [r["t"] for r in trace if r.get("machine", "").startswith("WalkSurveillance")
           and r.get("to") == "Temporisation"]
    assert len(obs) >= 3
    gaps = np.diff(obs)[:2]  # before the ball (5 s) distracts her
    assert np.all((gaps > 2.5) & (gaps < 3.6)), gaps
    rec = Recording.open(folder / "recording")
    h = load_humanoid()
    q, t = rec.joints("ana"), np.asarray(rec.times)

    def pitch(k):
        return math.degrees(math.asin(float(h.eyes_pose(q[k])[:3, 2] @ h.up)))

    for t_obs, t_hor in zip(obs, hor):
        k = int(np.searchsorted(t, t_obs + 0.3))
        assert pitch(k) < -15.0  # looking down at the ground
        k = int(np.searchsorted(t, t_hor + 0.4))
        assert abs(pitch(k)) < 3.0  # level on the horizon
    tasks = [rec.meta_at(i)["tasks"] for i in range(len(t))]
    assert any("look_at_horizon" in json.dumps(x) for x in tasks)


def test_the_horizon_is_a_line_feature_of_the_head_task():
    """look_at_horizon: once the head has turned to it, the head's servo task is the
    point ahead and the horizon line through it (servo.features.Line), kept level:
    its image is the horizontal through the image centre."""
    from director.engine import Engine
    from director.story import load_story
    from servo.features import Line, Stack

    e = Engine(load_story(STREET), duration=1.6, bodies=False)
    a = e.actors["ana"]
    seen = []
    try:
        for _k in range(40):
            e.step()
            task = a.head_servo.task if a.head_servo is not None else None
            if task is not None and task.name == "look_at_horizon":
                f = task.feature_at(e.tick * e.dt)
                seen.append(f)
    finally:
        e.perception.close()
    assert seen, "the horizon task never ran"
    f = seen[-1]
    assert isinstance(f, Stack) and isinstance(f.features[1], Line)
    d = a.to_world(f.features[1].direction) - a.to_world(np.zeros(3))
    assert abs(d[2]) < 1e-9  # a horizontal world line
    s = f.value(np.linalg.inv(a.h.eyes_pose(a.head_q(a.q))))
    # the head sees it level through its centre (rho ~ 0, theta ~ pi/2)
    assert abs(s[2]) < 0.02 and abs(abs(s[3]) - np.pi / 2) < math.radians(2.0)


LATE_READS = r"""
import math, sys, time
import numpy as np
from director.engine import Engine
from director.perception import eyes as E
from director.story import load_story

e = Engine(load_story(sys.argv[1]), duration=1.0, bodies=False)
P = e.perception
try:
    w = P.worker
    assert P.worker_kind == "process", P.worker_kind
    v, eye = P.visions["ana"], e.actors["ana"].eyes_pose()
    msgs = []
    for k in range(E.SLOTS + 4):  # the eye turned 15 degrees more each time
        c, s = math.cos(math.radians(15 * k)), math.sin(math.radians(15 * k))
        pose = eye.copy()
        pose[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ eye[:3, :3]
        msgs.append({"actor": f"eye{k}", "params": v.params, "pose": pose,
                     "fov": v.params.fov_deg, "H": None, "discs": [], "zones": [],
                     "ior_cos": 1.0, "view": P.view_message(v, pose)})
    late = [w.submit(m) for m in msgs]  # all in flight before the first is read
    time.sleep(3.0)  # ... and read late: the worker is done with them all by then
    late = [w.result(j, wait=True) for j in late]
    for m, r in zip(msgs, late):
        now = w.result(w.submit(m), wait=True)  # read at once
        assert np.array_equal(now[2], r[2]) and np.array_equal(now[3], r[3])
        assert [(f.u, f.v) for f in now[1]] == [(f.u, f.v) for f in r[1]]
    assert len({r[3].tobytes() for r in late}) == len(late)  # every view its own
    # live, captures due faster than the worker maps them: skipped once it is SLOTS
    # maps behind, never waited for
    P.live = True
    n0, waits = P.captures, w.slot_waits
    for k in range(40):
        P.capture(v, 100 + k, 4.0 + 0.04 * k)
    assert P.skipped > 0 and P.captures - n0 + P.skipped == 40, (P.captures, P.skipped)
    assert w.next - w.received <= E.SLOTS and w.slot_waits == waits  # never waited
    print("ok")
finally:
    P.close()
"""


def test_maps_read_late_are_their_own_captures_and_live_never_waits():
    """A ``--live`` run whose simulation falls behind reads its maps late: more captures
    are then in flight than the worker process has result slots in its shared memory.
    Each map read (its depth buffer, its map, its fixations) is still its own
    capture's, the same as when read at once; and a live run whose captures come
    faster than the worker maps them skips them rather than waiting (in a fresh
    process: the worker is a process only where no GL context was made before)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYOPENGL_PLATFORM="egl")
    out = subprocess.run([sys.executable, "-c", LATE_READS, str(STREET)], capture_output=True,
                         text=True, env=env, timeout=600)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-2000:]


def test_maps_arrive_in_a_process_that_already_rendered():
    """A process that has made a GL context before (a film frame, another test) cannot
    fork a rendering worker (the GL driver's threads do not survive a fork: the worker
    would hang): the eye views are then rendered on the simulation thread and the
    maps still arrive, 2 ticks after each capture."""
    from director.engine import Engine
    from director.render import Renderer
    from director.story import load_story

    story = load_story(STREET)
    e0 = Engine(story, duration=0.2, bodies=False)
    r = Renderer(e0.world, 64, 64)  # a GL context in this process
    rgb, _ = r.render("cam_street", 64, 64)
    r.close()
    e0.perception.close()
    assert rgb.std() > 0
    e = Engine(story, duration=1.0, bodies=False)
    try:
        for _k in range(3):
            e.step()
        z = e.perception.visions["ana"].last_depth
        assert z is not None and (z > 0).mean() > 0.2
        assert len(e.perception.log) >= 1 and e.perception.log[0]["actor"] == "ana"
    finally:
        e.perception.close()
