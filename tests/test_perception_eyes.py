"""The characters' perception in real runs (director.perception.eyes): eye renders
with --no-render, maps at each actor's rate, the street walker distracted by the
rolling ball and resuming, seen events, determinism, own body out of the eye view,
visual memory, and clean errors for bad perception keys."""

from __future__ import annotations

import json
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
    from director import render as R
    from director.engine import Engine
    from director.story import load_story

    e = Engine(load_story(STREET), duration=1.0, bodies=True)  # the film's bodies too
    depths = []
    orig = R.Renderer.render

    def spy(self, cam, *a, **k):
        out = orig(self, cam, *a, **k)
        if getattr(cam, "name", "").startswith("__eyes_"):
            depths.append(out[1].copy())
        return out

    R.Renderer.render = spy
    try:
        for _k in range(8):
            e.bodies["ana"].pose(e.actors["ana"].q, e.actors["ana"].opening)
            e.step()
    finally:
        R.Renderer.render = orig
        e.perception.close()
    assert depths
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
