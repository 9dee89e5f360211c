"""The hpts <-> servo bridge on the real stack: behaviour files drive real servo tasks
on a real world; task handles follow the servo statuses; names are checked."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from director.engine import Engine, EngineError
from director.story import load_story
from hpts.compiler import compile_files
from servo.se3_float import level_pose as level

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
    """A name written in the behaviour file itself is found when the story loads, at
    its place in the behaviour file (the story's args are checked at load time too:
    tests/test_director_story.py); a name computed at run time fails at its call;
    both list the real paintings -- not the floor, a plane."""
    from director.story import StoryError

    path = gallery(tmp_path, OBSERVE.replace("paintings[i]", '"redd"'), """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [red]}}
""")
    with pytest.raises(StoryError) as bad:
        load_story(path)
    msg = str(bad.value)
    assert "b.hpts:11:" in msg and "unknown painting 'redd'" in msg
    assert "did you mean 'red'" in msg and "paintings: red, blue" in msg
    (tmp_path / "run").mkdir()
    path = gallery(tmp_path / "run", OBSERVE.replace("paintings[i]", '"re" + "dd"'), """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [red]}}
""")
    engine = Engine(load_story(path), bodies=False)
    with pytest.raises(EngineError) as err:
        for _ in range(5):
            engine.step()
    msg = str(err.value)
    assert "b.hpts:11:" in msg  # the call site in the behaviour file
    assert "unknown painting 'redd'" in msg and "did you mean 'red'" in msg
    assert "paintings: red, blue" in msg and "floor" not in msg


def test_an_unknown_name_in_the_story_args_is_found_when_the_story_loads(tmp_path):
    from director.story import StoryError

    path = gallery(tmp_path, OBSERVE, """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [redd]}}
""")
    with pytest.raises(StoryError, match=r"story.yaml:\d+: .*unknown painting 'redd' "
                                         r"\(did you mean 'red'\?\)"):
        load_story(path)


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
    # the show at 1 s cuts once the first shot is film.min_shot (1.5 s) long
    assert lives[10] == "cam" and lives[35] == "cam" and lives[40] == "cam2"
    # shown by B: stays cam2 while the machine shows it (from the delayed cut, and for
    # a shot of at least min_shot after it: A's request at 2 s waits until 3 s)
    assert set(lives[38:75]) == {"cam2"}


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
    # the over-the-shoulder camera looks at sara past jean: her eyes on a third and on
    # the upper third line (90 px high: row 30), no roll
    pose = engine.world.cameras["cam_a"].pose
    assert abs(pose[2, 0]) < 1e-6
    head = engine.actors["sara"].head()
    uv, z = engine.world.cameras["cam_a"].project(head[None])
    assert z[0] > 0 and min(abs(uv[0, 0] - 160 / 3), abs(uv[0, 0] - 320 / 3)) < 2.0
    assert abs(uv[0, 1] - 30) < 3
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
        on enter: shot = look_at_painting(camera, "now" + "here", 2.0)
"""  # a name computed at run time (a literal one is refused when the story loads)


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
  - {name: attention, file: "@behaviours/saliency.hpts", machine: Attention, agent: sara}
timeline:
  - {at: 4.0, event: phone_ring}
"""


def test_fig_6_13_saliency_fixations_then_the_phone_takes_the_eyes(tmp_path):
    (tmp_path / "story.yaml").write_text(ATTENTION)
    engine = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    fixated, phone_at, holders = set(), None, set()
    for _ in range(engine.n_ticks):
        rec = engine.step()
        holders.add(str(rec.resources.get("sara.vision")).split("#")[0])
        for t in rec.tasks.values():
            if t["primitive"] == "look_at_fixation" and t["status"] == "done":
                fixated.add(rec.time)
            if t["primitive"] == "look_at_object" and phone_at is None:
                phone_at = rec.time
    assert fixated and min(fixated) < 4.0  # the saliency fixations ran first
    assert phone_at is not None and 4.0 <= phone_at <= 4.2
    sara = engine.actors["sara"]
    # the children started by Attention inherit its binding: sara's own eyes
    assert "vision" not in rec.resources
    assert {"SaliencyGaze", "LookAtPhone"} <= holders
    # by the end the eyes went to the phone during the Look state (1 s .. 3 s)
    e = sara.eyes_pose()
    d = engine.world.objects["phone"].position - e[:3, 3]
    ang = math.degrees(math.acos(float(e[:3, 2] @ d / np.linalg.norm(d))))
    assert ang < 5.0


# ----------------------------------------------------------- two actors on one stage

STAGE = """\
version: 1
duration: {duration}
dt: 0.04
seed: 3
render: {{width: 320, height: 180, fps: 25}}
scene:
  objects:
    - {{name: floor, type: plane, size: [16, 16]}}
cameras:
  - {{name: cam_a, position: [-3, -3, 1.6], look_at: [0, 0, 1.5], fov: 40}}
  - {{name: cam_b, position: [3, -3, 1.6], look_at: [0, 0, 1.5], fov: 40}}
actors:
{actors}
behaviours:
{behaviours}
"""


def stage(tmp_path: Path, hpts: str, actors: str, behaviours: str, duration: float) -> Engine:
    (tmp_path / "b.hpts").write_text(hpts)
    (tmp_path / "story.yaml").write_text(STAGE.format(duration=duration, actors=actors,
                                                      behaviours=behaviours))
    return Engine(load_story(tmp_path / "story.yaml"), bodies=False)


def gaze_angle(actor, point) -> float:
    """Degrees between the actor's optical axis (eyes) and the direction to a point."""
    e = actor.eyes_pose()
    d = np.asarray(point, dtype=float) - e[:3, 3]
    return math.degrees(math.acos(float(np.clip(e[:3, 2] @ d / np.linalg.norm(d), -1, 1))))


GAZE = """\
machine Gaze(actor, point: list)
    resources vision
    var look = none
    initial state Idle
        -> Look
    state Look uses vision
        on enter: look = look_at_point(actor, point, 0.02)
        on exit: stop look
    adaptation state Pause
        -> resume when free(vision)
"""


def test_each_actor_gazes_with_its_own_vision_and_its_own_behaviours_compete(tmp_path):
    """Story resource ``{name: vision, per: actor}``: a behaviour driving sara that
    ``uses vision`` holds ``sara.vision``.  Sara and jean both look at once; a
    stronger behaviour of sara's takes her eyes (the weaker one waits in Pause) and
    leaves jean's alone."""
    a, b, c = [2.0, 1.0, 1.5], [-4.0, -1.0, 1.6], [2.0, -1.2, 1.0]
    engine = stage(tmp_path, GAZE, """\
  - {name: sara, position: [0, 0], heading: 0}
  - {name: jean, position: [-1, -2], heading: 180}
""", f"""\
  - {{name: sara_look, file: b.hpts, machine: Gaze, agent: sara, args: {{point: {a}}}}}
  - {{name: jean_look, file: b.hpts, machine: Gaze, agent: jean, args: {{point: {b}}}}}
  - {{name: sara_alarm, file: b.hpts, machine: Gaze, agent: sara, args: {{point: {c}}},
      priority: 2.0, start: 2.0}}
""", duration=4.0)
    sara, jean = engine.actors["sara"], engine.actors["jean"]
    before = None
    for _ in range(engine.n_ticks):
        rec = engine.step()
        if before is None and rec.time >= 1.96:
            before = dict(rec.resources), gaze_angle(sara, a), gaze_angle(jean, b)
    holders, sara_on_a, jean_on_b = before
    # both actors hold their own eyes at the same time, and both look where told
    assert holders["sara.vision"].startswith("Gaze") and holders["jean.vision"].startswith(
        "Gaze") and holders["sara.vision"] != holders["jean.vision"]
    assert "vision" not in holders
    assert sara_on_a < 3.0 and jean_on_b < 3.0
    # sara's stronger behaviour took her eyes; jean kept his
    gazes = [i for i in engine.rt.instances if i.handle.name.startswith("Gaze")]
    look, jlook, alarm = (i.handle for i in gazes)  # (not the director's coverage)
    assert rec.resources["sara.vision"] == alarm.name
    assert rec.resources["jean.vision"] == holders["jean.vision"] == jlook.name
    assert (look.state, jlook.state, alarm.state) == ("Pause", "Look", "Look")
    assert gaze_angle(sara, c) < 3.0 and gaze_angle(jean, b) < 3.0


PRIORITY = """\
machine Low(camera)
    resources viewpoint
    priority 0.5
    initial state Idle
        -> Live
    state Live uses viewpoint
        on enter: show(camera)

machine Mid(camera)
    resources viewpoint
    priority 0.8
    initial state Idle
        -> Live
    state Live uses viewpoint
        on enter: show(camera)
"""


@pytest.mark.parametrize("given, winner, live", [("", "Mid", "cam"),
                                                 (", priority: 1.0", "Low", "cam2")])
def test_a_story_priority_overrides_the_machines_own_even_when_it_is_1(tmp_path, given,
                                                                       winner, live):
    """Low's own priority is 0.5, Mid's 0.8: Mid wins the viewpoint -- unless the story
    gives Low ``priority: 1.0`` (which used to be mistaken for "not given")."""
    path = gallery(tmp_path, PRIORITY, f"""\
  - {{name: low, file: b.hpts, machine: Low, agent: cam2{given}}}
  - {{name: mid, file: b.hpts, machine: Mid, agent: cam}}
""", duration=1.0)
    engine = Engine(load_story(path), bodies=False)
    for _ in range(engine.n_ticks):
        rec = engine.step()
    assert rec.resources["viewpoint"].startswith(winner)
    assert rec.live_camera == live


FOLLOW = """\
machine Lead(actor)
    var w = none
    initial state Go
        on enter: w = walk_to(actor, [2.5, 0.0])
        -> Stop when w.done
    state Stop

machine Follow(actor, leader, distance: number)
    var f = none
    initial state Go
        on enter: f = follow(actor, leader, distance)
"""


def test_a_follower_walks_after_its_leader_and_stops_at_the_distance(tmp_path):
    engine = stage(tmp_path, FOLLOW, """\
  - {name: lea, position: [-3, 0], heading: 0}
  - {name: fred, position: [-5, 1], heading: 0}
""", """\
  - {name: lead, file: b.hpts, machine: Lead, agent: lea}
  - {name: follow, file: b.hpts, machine: Follow, agent: fred,
     args: {leader: lea, distance: 1.5}}
""", duration=12.0)
    lea, fred = engine.actors["lea"], engine.actors["fred"]
    gaps, statuses, stopped_at = [], set(), None
    for _ in range(engine.n_ticks):
        rec = engine.step()
        gaps.append(float(np.linalg.norm(fred.feet[:2] - lea.feet[:2])))
        statuses |= {t["status"] for t in rec.tasks.values() if t["primitive"] == "follow"}
        if stopped_at is None and engine.rt.instances[0].handle.state == "Stop":
            stopped_at = len(gaps)
    assert stopped_at is not None and np.linalg.norm(lea.feet[:2] - [2.5, 0]) < 0.3
    gaps = np.array(gaps)
    # he walked 5.5 m after her: he closed the 2.2 m gap he started with to the
    # 1.5 m asked while she was still walking (her pace fed forward), never nearer
    assert fred.feet[0] > 0.0 and gaps[0] > 2.2
    assert gaps.min() > 1.4 and gaps.max() <= gaps[0] + 0.05
    t5 = int(5.0 / 0.04)
    assert t5 < stopped_at and np.all(np.abs(gaps[t5:] - 1.5) < 0.1)
    # once she stands, so does he, 1.5 m from her
    assert abs(gaps[-1] - 1.5) < 0.05 and np.ptp(gaps[-25:]) < 0.01
    assert statuses == {"running"}  # a follow is never done


DIALOGUE = """\
machine Shots
    var a = none
    var b = none
    var w = none
    initial state Settle
        on enter:
            a = over_shoulder("cam_a", "jean", "sara")
            b = over_shoulder("cam_b", "sara", "jean")
        -> Move after 2s
    state Move
        on enter: w = walk_to("sara", [1.1, 0.7])
"""


def _thirds(cam, head, axis_foot):
    """(uv of the head, u of the body axis at the camera's height, and the body axis' lean
    in the image: du/dv between 0.6 m and 1.4 m) in pixels."""
    top = axis_foot + [0, 0, cam.pose[2, 3] - axis_foot[2]]
    uv, z = cam.project(np.array([head, top, axis_foot + [0, 0, 0.6],
                                  axis_foot + [0, 0, 1.4]]))
    assert np.all(z > 0)
    return uv[0], uv[1, 0], (uv[2, 0] - uv[3, 0]) / (uv[2, 1] - uv[3, 1])


def test_over_the_shoulder_puts_the_speaker_and_the_other_axis_on_the_thirds(tmp_path):
    """Fig 5.9 (Arijon's external reverse angles): cam_a, behind jean's shoulder, shows
    sara's head on one third and on the upper third line, jean's body axis just inside
    the other edge at the camera's height (his shoulder a sliver in the foreground,
    director.shots.over_shoulder.AXIS_MARGIN) and leaning toward the centre below it as
    a vertical does in a camera tilted down (toward the nadir's vanishing point, image
    (0, f cot(phi)) from the centre); cam_b the reverse, from the same side of the line
    of interest; both keep servoing (with the actors' motion compensated) while sara
    walks, so the framing holds."""
    from director.shots.over_shoulder import AXIS_MARGIN, eyes_on_third_tilt

    engine = stage(tmp_path, DIALOGUE, """\
  - {name: jean, position: [-0.6, 0], heading: 0}
  - {name: sara, position: [0.6, 0.1], heading: 180}
""", "  - {name: shots, file: b.hpts, machine: Shots}\n", duration=7.0)
    jean, sara = engine.actors["jean"], engine.actors["sara"]
    cams = engine.world.cameras
    w, h, f = cams["cam_a"].width, cams["cam_a"].height, cams["cam_a"].focal_px
    cot = 1.0 / math.tan(eyes_on_third_tilt(h, f))
    seen, worst = {}, 0.0
    for _ in range(engine.n_ticks):
        rec = engine.step()
        a = _thirds(cams["cam_a"], sara.head(), jean.feet)
        b = _thirds(cams["cam_b"], jean.head(), sara.feet)
        # cam_a: sara's head on the right third, jean's axis at the left edge;
        # cam_b: jean's head on the left third, sara's axis at the right edge; both
        # heads on the upper third line; each axis leaning toward the nadir's
        # vanishing point (du/dv = (u_c - u) / (v_nadir - v), v_nadir = h/2 + f cot)
        m = AXIS_MARGIN * w
        lean_a = (w / 2 - m) / (h / 2 + f * cot - h / 3)
        lean_b = (w / 2 - (w - m)) / (h / 2 + f * cot - h / 3)
        off = [a[0][0] - 2 * w / 3, a[1] - m, a[0][1] - h / 3, 100 * (a[2] - lean_a),
               b[0][0] - w / 3, b[1] - (w - m), b[0][1] - h / 3, 100 * (b[2] - lean_b)]
        worst = max(worst, max(abs(x) for x in off))
        if abs(rec.time - 1.0) < 1e-9:
            seen["off"] = off
            seen["status"] = {t["status"] for t in rec.tasks.values()
                              if t["primitive"] == "over_shoulder"}
    assert seen["status"] == {"done"}
    # settled: on the thirds to the pixel, the body axes vertical (0.6 m and 1.4 m
    # above the feet at one u); jean on the left of sara in both shots: the two
    # cameras did not cross the line of interest
    assert max(abs(x) for x in seen["off"]) < 1.0
    for name in ("cam_a", "cam_b"):
        assert abs(cams[name].pose[2, 0]) < 1e-9  # level: no roll
    # sara walked 0.9 m: the framing held within a few pixels all along (6 px: in
    # cam_b her axis is the near one, ~1 m from the lens, where her walk moves fastest)
    assert np.linalg.norm(sara.feet[:2] - [1.1, 0.7]) < 0.35
    assert worst < 6.0


def test_an_over_the_shoulder_shot_that_cannot_be_is_none_not_nan():
    from director.shots import over_shoulder_pose
    from director.shots.over_shoulder import eyes_on_third_tilt

    head = np.array([1.0, 0.0, 1.6])
    assert over_shoulder_pose([1.05, 0.0], head, 320, 250.0) is None  # same place
    assert over_shoulder_pose([-1.0, 0.0], head, 320, 20.0) is None  # fov ~166 degrees
    pose = over_shoulder_pose([-1.0, 0.0], head, 320, 250.0)
    assert pose is not None and np.all(np.isfinite(pose))
    # at the speaker's eye height, no roll, pitched down to put the eyes on the upper
    # third line (the default 16:9 frame: 180 px high)
    phi = eyes_on_third_tilt(180, 250.0)
    assert abs(pose[2, 3] - 1.6) < 1e-12 and abs(pose[2, 0]) < 1e-12
    assert abs(pose[2, 2] + math.sin(phi)) < 1e-12


MOVER = """\
machine Mover(camera, obj = "screen")
    var m = none
    var shot = none

    initial state Wait
        on enter: shot = pursuit(camera, obj, 3.0)
        -> Move after 3s

    state Move
        on enter: m = move_object(obj, [[2.0, 1.5, 1.25], [0.5, 2.5, 1.25]], 3.0)
        -> Arrived when m.done

    final state Arrived
"""


def test_a_behaviour_moves_an_object_with_exact_velocities_and_is_told_when_it_arrives(
        tmp_path):
    """move_object: a Kochanek path from where the object is, through a waypoint, to
    its goal in 3 s (from t = 3 s, once the pursuit has settled); the handle is done
    on arrival; the world's velocity of the object is the derivative of its motion
    (central differences of the recorded positions), so the pursuing camera,
    compensating it, keeps it centred (0.011 here; 0.28 without the compensation)."""
    path = gallery(tmp_path, MOVER, """\
  - {name: m, file: b.hpts, machine: Mover, agent: cam}
""", duration=7.0)
    engine = Engine(load_story(path), bodies=False)
    pos, vel, states, errors = [], [], [], []
    for _ in range(engine.n_ticks):
        pos.append(engine.world.objects["screen"].pose[:3, 3].copy())
        vel.append(engine.world.twist("screen")[0])
        rec = engine.step()
        states.append(rec.machines["Mover#1"])
        errors.append(float(rec.signals["cam.error"][0]))
    pos, vel, dt = np.array(pos), np.array(vel), engine.dt
    t = np.arange(len(pos)) * dt
    assert np.allclose(pos[t < 3.0], [2.0, 0.0, 1.25])  # still before the move
    assert np.min(np.linalg.norm(pos - [2.0, 1.5, 1.25], axis=1)) < 0.02  # via the waypoint
    assert np.allclose(pos[t >= 6.0], [0.5, 2.5, 1.25], atol=1e-9)  # at the goal, at rest
    arrived = t[states.index("Arrived")]
    assert abs(arrived - 6.0) <= 2 * dt + 1e-9  # done on arrival (read the next tick)
    fd = (pos[2:] - pos[:-2]) / (2 * dt)
    peak = np.abs(vel).max()
    assert peak > 0.5 and np.abs(fd - vel[1:-1]).max() < 0.03 * peak  # exact velocity
    moving = (t > 3.0) & (t < 6.0)
    assert max(np.array(errors)[moving]) < 0.03  # compensated pursuit keeps it centred


def test_move_object_refuses_an_actor_or_an_unknown_object(tmp_path):
    for who, needle in (("walker", "unknown object 'walker'.*an actor walks"),
                        ("scren", "unknown object 'scren' .did you mean 'screen'")):
        hpts = f"""\
machine Mover(camera)
    var m = none
    initial state Move
        on enter: m = move_object("{who[:2]}" + "{who[2:]}", [1, 1, 1], 1.0)
"""
        path = gallery(tmp_path, hpts, """\
  - {name: m, file: b.hpts, machine: Mover, agent: cam}
""", duration=1.0)
        with pytest.raises(EngineError, match=needle):
            Engine(load_story(path), bodies=False).run()


RAILS_AND_PURSUIT = """\
machine Travel(camera)
    var r = none
    initial state Go
        on enter: r = rails(camera, [[0.5, -1, 1.6], [2.5, -1, 1.6]], 3.0, [0, 3, 1.5])

machine Watch(camera, other)
    var p = none
    initial state Go
        on enter: p = pursuit(camera, other)
"""


def test_a_camera_used_as_a_target_moves_with_its_agents_real_velocity(tmp_path):
    """A camera on rails, pursued by another: the target velocity the bridge gives
    for the camera is its origin's real motion (not zero)."""
    path = gallery(tmp_path, RAILS_AND_PURSUIT, """\
  - {name: t, file: b.hpts, machine: Travel, agent: cam}
  - {name: w, file: b.hpts, machine: Watch, agent: cam2, args: {other: cam}}
""", duration=3.0)
    engine = Engine(load_story(path), bodies=False)
    _, vf = engine.bridge.target("cam")
    worst, peak = 0.0, 0.0
    for _ in range(60):
        before = engine.world.cameras["cam"].pose[:3, 3].copy()
        engine.step()
        after = engine.world.cameras["cam"].pose[:3, 3]
        real = (after - before) / engine.dt
        worst = max(worst, float(np.linalg.norm(vf(0.0) - real)))
        peak = max(peak, float(np.linalg.norm(real)))
    assert peak > 0.5 and worst < 1e-9


REPLACE_THEN_STOP = """\
machine Shots(camera)
    var a = none
    var b = none

    initial state First
        on enter: a = look_at_painting(camera, "red", 2.0)
        -> Second after 1s

    state Second
        on enter: b = look_at_painting(camera, "blue", 0.8)
        -> Hold after 1s

    state Hold
        on enter: stop b
"""


def test_a_new_shot_replaces_the_old_and_stop_holds_the_camera_still(tmp_path):
    """The library behaviours no longer stop their shot on exit: a new task on the
    same camera replaces the old one (its handle reads stopped, the camera serves
    the new one); ``stop h`` is still there and leaves the camera where it is."""
    path = gallery(tmp_path, REPLACE_THEN_STOP, """\
  - {name: s, file: b.hpts, machine: Shots, agent: cam}
""", duration=3.0)
    engine = Engine(load_story(path), bodies=False)
    poses = []
    for _ in range(engine.n_ticks):
        engine.step()
        poses.append(engine.world.cameras["cam"].pose.copy())
    v = engine.rt.instances[0].vars
    assert v["a"].status == "stopped" and v["b"].status == "stopped"
    cam = engine.cameras["cam"]
    assert cam.task is None and np.abs(cam.twist).max() == 0.0
    k = int(round(2.1 / engine.dt))
    assert np.array_equal(poses[k], poses[-1])  # held still after the stop
    assert not np.allclose(poses[int(round(1.0 / engine.dt))], poses[k])  # it moved


def test_the_task_table_keeps_an_unchanged_record_and_remakes_a_changed_one():
    """``Bridge.task_table`` hands the same record object while a task does not change
    and a new one when its points or status change -- a point moving from 0.0 to -0.0
    is a change (the recording is bit for bit); the table as the recording stores it
    (``task_pack``) keeps its skeleton while only numbers change."""
    engine = Engine(load_story(ROOT / "stories" / "museum" / "story.yaml"), duration=2.0,
                    bodies=False)
    for _ in range(10):
        engine.step()
    b = engine.bridge
    h, src, prim, agent, _m = next(it for it in b.tasks if it[2] == "look_at_painting")
    rep = src.report
    rep.features = [(0.0, 12.34567), (1.0, 2.0)]
    first = b.task_table()
    key = next(k for k in first if k.startswith(f"{agent}:{prim}"))
    assert first[key]["features"] == [[0.0, 12.346], [1.0, 2.0]]
    again = b.task_table()
    assert again[key] == first[key]  # a zero is never taken as unchanged: remade, equal
    rep.features = [(-0.0, 12.34567), (1.0, 2.0)]
    neg = b.task_table()[key]
    assert str(neg["features"][0][0]) == "-0.0"
    skeleton = b.task_pack[0]
    rep.features = [(5.0, 12.34567), (1.0, 2.0)]
    moved = b.task_table()[key]
    assert moved is not neg and moved["features"][0] == [5.0, 12.346]
    # the table as the recording stores it: the same skeleton (only numbers moved)
    assert b.task_pack[0] is skeleton and b.task_pack[0][key]["#"] == [2, len(moved["desired"])]
    assert 5.0 in b.task_pack[1] and 12.346 in b.task_pack[1]
    assert b.task_table()[key] is moved  # nothing changed since
    h.status = new = "impossible" if h.status == "done" else "done"
    assert b.task_table()[key] is not moved and b.task_table()[key]["status"] == new
    assert b.task_pack[0] is not skeleton and b.task_pack[0][key]["status"] == new


def test_the_task_tables_rounded_points_are_rounds_bit_for_bit():
    """A task's image points in the table are ``round(x, 3)`` of each coordinate, the
    same floats bit for bit (sign of zero included) on the halves of thousandths, the
    floats beside them, tiny, large and negative numbers -- the points of a shot's
    report ([u, v] float lists) are rounded without ``round``'s decimal conversion when
    it cannot change the result."""
    import random

    engine = Engine(load_story(ROOT / "stories" / "museum" / "story.yaml"), duration=1.0,
                    bodies=False)
    for _ in range(3):
        engine.step()
    b = engine.bridge
    _h, src, prim, agent, _m = next(it for it in b.tasks if it[2] == "look_at_painting")
    rnd = random.Random(12)
    xs = [0.0, -0.0, 0.0004, -0.0004, 0.0005, -0.0005, 0.0015, 2.5e-4, -2.5e-4, 1e-300,
          999999.9995, 1e6 + 0.0005, 1e12, -1e12, 123.4565, -123.4565]
    for _ in range(3000):
        k = rnd.randint(-2_000_000, 2_000_000)
        half = (k + 0.5) / 1000
        xs += [k / 1000, half, math.nextafter(half, -math.inf),
               math.nextafter(half, math.inf), rnd.uniform(-2000.0, 2000.0),
               rnd.uniform(-1.0, 1.0) * 10 ** rnd.uniform(-8, 8)]
    for i in range(0, len(xs) - 1, 2):
        src.report.features = [[xs[i], xs[i + 1]]]
        table = b.task_table()
        got = next(r for k, r in table.items() if k.startswith(f"{agent}:{prim}"))
        want = [[round(xs[i], 3), round(xs[i + 1], 3)]]
        assert [[x.hex() for x in p] for p in got["features"]] == [
            [x.hex() for x in p] for p in want], (xs[i], xs[i + 1])
