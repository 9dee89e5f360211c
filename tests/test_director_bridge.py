"""The hpts <-> servo bridge on the real stack: behaviour files drive real servo tasks
on a real world; task handles follow the servo statuses; names are checked."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from director.agents import level
from director.engine import Engine, EngineError
from director.story import load_story
from hpts.compiler import compile_files

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "tests" / "data" / "stories" / "sample"

GALLERY = """\
version: 1
duration: {duration}
dt: 0.04
seed: 1
render: {{width: 160, height: 90, fps: 25}}
scene:
  objects:
    - {{name: floor, type: plane, size: [10, 10]}}
    - {{name: red, type: painting, image: red.png, width: 1.2, position: [0, 3, 1.5],
        facing: [0, -1, 0]}}
    - {{name: blue, type: painting, image: blue.png, width: 1.0, position: [3, 0, 1.5],
        facing: [-1, 0, 0]}}
    - {{name: screen, type: box, size: [0.2, 1.6, 2.5], position: [2.0, 0, 1.25]}}
    - {{name: zone, type: box, size: [1, 1, 0.1], position: [0, 0, 0.05], hidden: true,
        info: {{on_enter: entered, on_exit: left}}}}
  lights:
    - {{name: sun, type: directional, position: [0, -2, 4], look_at: [0, 2, 0]}}
cameras:
  - {{name: cam, position: [0.5, -1, 1.6], look_at: [0, 3, 1.5], fov: 60}}
  - {{name: cam2, position: [-1, -1, 1.6], look_at: [0, 3, 1.5], fov: 60}}
actors:
  - {{name: walker, position: [-2, 0], heading: 0}}
behaviours:
{behaviours}
"""


def gallery(tmp_path: Path, hpts: str, behaviours: str, duration: float = 8.0) -> Path:
    for name in ("red.png", "blue.png"):
        shutil.copy(SAMPLE / "paintings" / name, tmp_path / name)
    (tmp_path / "b.hpts").write_text(hpts)
    path = tmp_path / "story.yaml"
    path.write_text(GALLERY.format(duration=duration, behaviours=behaviours))
    return path


OBSERVE = """\
machine Observe(camera, paintings: list, distance: number = 2.0)
    resources viewpoint
    var i = 0
    var shot = none
    var log = []

    initial state Start
        -> Shoot

    state Shoot uses viewpoint
        on enter: shot = look_at_painting(camera, paintings[i], distance, 0.5)
        -> Shoot when (shot.done or shot.impossible) and i < len(paintings) - 1 do:
            log = log + [shot.status]
            i = i + 1
        -> End when shot.done or shot.impossible do log = log + [shot.status]

    adaptation state Pause
        -> resume when free(viewpoint)

    final state End
"""


def test_every_library_behaviour_compiles_against_the_engine_primitives(tmp_path):
    """The names the behaviour library calls (look_at_painting, travelling, pursuit,
    look_from, over_shoulder, show, look_at_point, look_at_horizon, look_at_object,
    saliency_map, look_at_fixation) are all host primitives of the engine."""
    story = load_story(gallery(tmp_path, OBSERVE, "  []"))
    engine = Engine(story, bodies=False)
    prims = set(engine.bridge.primitives)
    for f in sorted((ROOT / "stories" / "behaviours").glob("*.hpts")):
        compile_files([f], primitives=prims)  # raises CompileError on an unknown call


def test_a_painting_shot_converges_to_the_front_view_and_its_handle_reads_done(tmp_path):
    path = gallery(tmp_path, OBSERVE, """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [red], distance: 2.0}}
""")
    engine = Engine(load_story(path), bodies=False)
    statuses = []
    for _ in range(engine.n_ticks):
        rec = engine.step()
        statuses += [t["status"] for t in rec.tasks.values() if t["primitive"] ==
                     "look_at_painting"]
    assert statuses[0] == "running" and statuses[-1] == "done"
    # first 'done' comes after a run of 'running': the handle followed the servo
    assert statuses.index("done") > 10
    inst = engine.rt.instances[0]
    assert inst.handle.state == "End" and inst.vars["log"] == ["done"]
    pose = engine.world.cameras["cam"].pose
    # the desired pose: 2 m in front of the painting's centre, facing it, level
    assert np.allclose(pose[:3, 3], [0.0, 1.0, 1.5], atol=0.02)
    assert np.allclose(pose[:3, 2], [0.0, 1.0, 0.0], atol=0.01)
    assert abs(pose[2, 0]) < 1e-3  # side axis parallel to the ground (Annex A)


def test_a_blocked_shot_is_impossible_at_once_and_fig_4_4_skips_it(tmp_path):
    # the screen stands 1 m in front of the blue painting: from 2 m it is hidden
    path = gallery(tmp_path, OBSERVE, """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [blue, red]}}
""")
    engine = Engine(load_story(path), bodies=False)
    blue = []
    for _ in range(engine.n_ticks):
        rec = engine.step()
        blue += [t for t in rec.tasks.values() if t["args"][:1] == ["blue"]]
    inst = engine.rt.instances[0]
    assert inst.vars["log"] == ["impossible", "done"]
    assert len(blue) <= 2  # skipped at once, no servoing toward a hidden painting
    assert "blocked by screen" in blue[0]["reason"]


def test_an_unknown_name_in_a_behaviour_is_a_clean_error_at_its_location(tmp_path):
    path = gallery(tmp_path, OBSERVE, """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [redd]}}
""")
    engine = Engine(load_story(path), bodies=False)
    with pytest.raises(EngineError) as err:
        for _ in range(5):
            engine.step()
    msg = str(err.value)
    assert "b.hpts:11:" in msg  # the call site in the behaviour file
    assert "unknown painting 'redd'" in msg and "did you mean 'red'" in msg


def test_an_unknown_primitive_is_a_compile_error_with_a_suggestion(tmp_path):
    bad = OBSERVE.replace("look_at_painting(", "look_at_paintin(")
    path = gallery(tmp_path, bad, """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [red]}}
""")
    with pytest.raises(EngineError) as err:
        Engine(load_story(path), bodies=False)
    assert "look_at_paintin" in str(err.value) and "look_at_painting" in str(err.value)


WALK = """\
machine Walk(actor)
    var w = none
    var seen = []
    initial state Go
        on enter: w = walk_to(actor, [2.0, 0.0])
        -> Arrived when w.done
        -> Go on entered do seen = seen + [event]
    state Arrived
        -> Arrived on left do seen = seen + [event]
"""


def test_zones_post_enter_and_exit_events_with_actor_and_zone(tmp_path):
    path = gallery(tmp_path, WALK, """\
  - {name: w, file: b.hpts, machine: Walk, agent: walker}
""", duration=8.0)
    engine = Engine(load_story(path), bodies=False)
    times = {}
    for _ in range(engine.n_ticks):
        rec = engine.step()
        for ev in rec.events:
            times.setdefault(ev["name"], rec.time)
    walker = engine.actors["walker"]
    assert np.linalg.norm(walker.feet[:2] - [2.0, 0.0]) < 0.3
    assert engine.rt.instances[0].handle.state == "Arrived"
    # the zone spans x in [-0.5, 0.5]: entered before it was left
    assert 0 < times["entered"] < times["left"]
    seen = engine.rt.instances[0].vars["seen"]
    assert seen[0] == ["walker", "zone"]


SHOW = """\
machine Two(camera, other)
    resources viewpoint
    var a = none
    initial state A uses viewpoint
        on enter: a = look_at(camera, [0, 3, 1.5])
        -> B after 1s
    state B uses viewpoint
        on enter: show(other)
        -> A after 1s
"""


def test_the_live_camera_is_the_one_the_viewpoint_holder_drives_or_shows(tmp_path):
    path = gallery(tmp_path, SHOW, """\
  - {name: t, file: b.hpts, machine: Two, agent: cam, args: {other: cam2}}
""", duration=3.0)
    engine = Engine(load_story(path), bodies=False)
    lives = [engine.step().live_camera for _ in range(engine.n_ticks)]
    assert lives[10] == "cam" and lives[35] == "cam2"
    # shown by B: stays cam2 while the machine shows it
    assert set(lives[26:50]) == {"cam2"}


def test_level_removes_the_roll_and_keeps_the_optical_axis():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.normal(size=3)
        from servo.se3 import exp_so3

        m = np.eye(4)
        m[:3, :3] = exp_so3(a)
        out = level(m)
        assert np.allclose(out[:3, 2], m[:3, 2])
        assert abs(out[2, 0]) < 1e-12  # x axis horizontal
        assert np.allclose(out[:3, :3].T @ out[:3, :3], np.eye(3), atol=1e-12)
        assert math.isclose(np.linalg.det(out[:3, :3]), 1.0, abs_tol=1e-12)


ROOM = """\
version: 1
duration: 20.0
dt: 0.04
seed: 2
render: {width: 160, height: 90, fps: 25}
scene:
  objects:
    - {name: floor, type: plane, size: [14, 14]}
  lights:
    - {name: sun, type: directional, position: [0, -2, 4], look_at: [0, 2, 0]}
cameras:
  - {name: cam_room, position: [-4, -4, 2.0], look_at: [0, 0, 1], fov: 50}
  - {name: cam_a, position: [3, -3, 1.6], look_at: [0, 0, 1.5], fov: 40}
  - {name: cam_b, position: [-3, 3, 1.6], look_at: [0, 0, 1.5], fov: 40}
actors:
  - {name: jean, position: [-3, 0], heading: 0}
  - {name: sara, position: [1.2, 0], heading: 180}
behaviours:
  - {name: director, file: "@behaviours/director.hpts", machine: Director}
  - {name: walk, file: walk.hpts, machine: Walk, agent: jean}
timeline:
  - {at: 12.0, event: dialogue_start}
  - {at: 16.0, event: dialogue_end}
"""


def test_fig_5_11_director_in_the_engine_travelling_pursuit_dialogue_and_resume(tmp_path):
    """The library's Fig 5.11 director on real agents: the room camera's travelling,
    pursuit and wide shots; at dialogue_start the dialogue takes the viewpoint with
    over-the-shoulder cameras; at dialogue_end the room camera resumes."""
    (tmp_path / "walk.hpts").write_text(
        "machine Walk(actor)\n    var w = none\n    initial state Go\n"
        "        on enter: w = walk_to(actor, [0.0, 0.0])\n")
    (tmp_path / "story.yaml").write_text(ROOM)
    engine = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    lives, prims = [], []
    for _ in range(engine.n_ticks):
        rec = engine.step()
        lives.append(rec.live_camera)
        prims.append({t["primitive"] for t in rec.tasks.values() if t["agent"] == "cam_room"})
    t = np.arange(len(lives)) * 0.04
    assert set(lives[: int(12.0 / 0.04)]) == {"cam_room"}
    talk = set(lives[int(12.5 / 0.04): int(16.0 / 0.04)])
    assert talk and talk <= {"cam_a", "cam_b"} and "cam_a" in talk
    assert lives[-1] == "cam_room"
    seen = set().union(*prims)
    assert {"travelling", "pursuit", "look_from"} <= seen
    # the over-the-shoulder camera looks at sara past jean: sara centred-ish, level
    pose = engine.world.cameras["cam_a"].pose
    assert abs(pose[2, 0]) < 1e-6
    head = engine.actors["sara"].head()
    uv, z = engine.world.cameras["cam_a"].project(head[None])
    assert z[0] > 0 and abs(uv[0, 0] - 80) < 25 and abs(uv[0, 1] - 45) < 25
    assert t[-1] > 19


RAILS = """\
machine Moves(camera)
    var m = none
    initial state Rails
        on enter: m = rails(camera, [[0, -2, 1.6], [1, -1.5, 1.8], [2, -1, 1.6]], 2.0, "red")
        -> Pan when m.done
    state Pan
        on enter: m = pan(camera, ["blue", "red"], 0.3)
        -> Done when m.done
    final state Done
"""


def test_rails_end_on_their_last_key_and_pan_ends_on_its_last_target(tmp_path):
    path = gallery(tmp_path, RAILS, """\
  - {name: m, file: b.hpts, machine: Moves, agent: cam}
""", duration=8.0)
    engine = Engine(load_story(path), bodies=False)
    at_rail_end = None
    for _ in range(engine.n_ticks):
        rec = engine.step()
        if at_rail_end is None and engine.rt.instances[0].handle.state == "Pan":
            at_rail_end = (rec.time, engine.world.cameras["cam"].pose.copy())
    t_end, pose = at_rail_end
    assert abs(t_end - 2.04) < 0.09  # 2 s of rails, then the next tick
    assert np.allclose(pose[:3, 3], [2, -1, 1.6], atol=1e-6)
    assert engine.rt.instances[0].handle.state == "Done"
    cam = engine.world.cameras["cam"]
    uv, _ = cam.project(engine.world.objects["red"].corners().mean(axis=0)[None])
    assert np.allclose(uv[0], [80, 45], atol=1.5)  # red centred, last of the pan
    assert abs(cam.pose[2, 0]) < 1e-9


LOOK_FROM = """\
machine Visit(actor)
    var w = none
    initial state Go
        on enter: w = look_from(actor, "red", 1.5)
        -> There when w.done
    state There
"""


def test_an_actor_looks_from_a_distance_walks_there_and_gazes_at_the_target(tmp_path):
    path = gallery(tmp_path, LOOK_FROM, """\
  - {name: v, file: b.hpts, machine: Visit, agent: walker}
""", duration=9.0)
    engine = Engine(load_story(path), bodies=False)
    for _ in range(engine.n_ticks):
        engine.step()
    assert engine.rt.instances[0].handle.state == "There"
    a = engine.actors["walker"]
    red = engine.world.objects["red"].aabb().center
    assert abs(np.linalg.norm(a.feet[:2] - red[:2]) - 1.5) < 0.3
    e = a.eyes_pose()
    d = red - e[:3, 3]
    ang = math.degrees(math.acos(float(e[:3, 2] @ d / np.linalg.norm(d))))
    assert ang < 2.0  # the painting's centre is on the eyes' optical axis


LATE = """\
machine Late(camera)
    var shot = none
    initial state Wait
        -> Shoot after 1s
    state Shoot
        on enter: shot = look_at_painting(camera, "nowhere", 2.0)
"""


def test_a_run_stopped_by_a_behaviour_error_keeps_its_recording_unfinished(tmp_path):
    from director.recording import Recording

    path = gallery(tmp_path, LATE, """\
  - {name: l, file: b.hpts, machine: Late, agent: cam}
""", duration=4.0)
    with pytest.raises(EngineError, match=r"at t=1.00 s: .*b.hpts:6:.*unknown painting"):
        Engine(load_story(path), bodies=False).run(tmp_path / "run")
    rec = Recording.open(tmp_path / "run" / "recording")
    assert not rec.complete and len(rec) == 25  # every tick before the error


ATTENTION = """\
version: 1
duration: 7.0
dt: 0.04
seed: 4
scene:
  objects:
    - {name: floor, type: plane, size: [10, 10]}
    - {name: vase, type: sphere, radius: 0.2, position: [3, 0.8, 1.2]}
    - {name: lamp, type: box, size: [0.3, 0.3, 0.3], position: [3, -1.0, 1.8]}
    - {name: phone, type: box, size: [0.15, 0.08, 0.03], position: [0.6, 1.2, 0.8]}
actors:
  - {name: sara, position: [0, 0], heading: 0}
behaviours:
  - {name: attention, file: "@behaviours/saliency.hpts", machine: Attention}
timeline:
  - {at: 4.0, event: phone_ring}
"""


def test_fig_6_13_saliency_fixations_then_the_phone_takes_the_eyes(tmp_path):
    (tmp_path / "story.yaml").write_text(ATTENTION)
    engine = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    fixated, phone_at = set(), None
    for _ in range(engine.n_ticks):
        rec = engine.step()
        for t in rec.tasks.values():
            if t["primitive"] == "look_at_fixation" and t["status"] == "done":
                fixated.add(rec.time)
            if t["primitive"] == "look_at_object" and phone_at is None:
                phone_at = rec.time
    assert fixated and min(fixated) < 4.0  # the saliency fixations ran first
    assert phone_at is not None and 4.0 <= phone_at <= 4.2
    sara = engine.actors["sara"]
    holder = rec.resources.get("vision")
    assert holder is None or holder.startswith(("LookAtPhone", "SaliencyGaze"))
    # by the end the eyes went to the phone during the Look state (1 s .. 3 s)
    e = sara.eyes_pose()
    d = engine.world.objects["phone"].position - e[:3, 3]
    ang = math.degrees(math.acos(float(e[:3, 2] @ d / np.linalg.norm(d))))
    assert ang < 5.0
