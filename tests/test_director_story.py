"""Story scripts: the sample loads into the expected model and world; every kind of
mistake is reported as ``story.yaml:LINE: message``, all at once, never a traceback."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from director.scene_build import build_world
from director.story import StoryError, check_story, load_story

SAMPLE_DIR = Path(__file__).parent / "data" / "stories" / "sample"
SAMPLE = SAMPLE_DIR / "story.yaml"


def test_the_sample_story_loads():
    s = load_story(SAMPLE)
    assert s.title == "Sample gallery" and s.duration == 6.0 and s.dt == 0.04 and s.seed == 3
    assert s.ticks == 150
    assert [o.name for o in s.objects] == [
        "floor",
        "red_painting",
        "blue_painting",
        "pillar",
        "ball",
        "credits",
    ]
    red = s.objects[1]
    assert red.type == "painting" and red.image == SAMPLE_DIR.resolve() / "paintings/red.png"
    assert red.facing == (0, -1, 0) and red.info == {"title": "Red square"}
    assert [c.name for c in s.cameras] == ["cam_front", "cam_side"]
    assert s.actors[0].params == {"shyness": 0.3, "confidence": 0.8}
    assert s.actors[0].position == (-1, -1, 0.0) and s.actors[0].eyelids == "relaxed"
    b = s.behaviours[0]
    assert (b.name, b.machine, b.agent, b.priority) == (
        "observe",
        "ObservePaintings",
        "cam_front",
        1.0,
    )
    assert b.args == {"paintings": ["red_painting", "blue_painting"], "distance": 2.0}
    assert s.resource_names() == ["viewpoint", "visitor.vision"]
    assert [(e.at, e.event, e.move) for e in s.timeline] == [
        (1.0, None, "ball"),
        (2.5, "phone_ring", None),
    ]
    assert s.timeline[0].path.times == [1.0, 2.0, 3.0]  # relative to 'at', 2 s over 2 segments
    assert [(i.event, i.help) for i in s.interactive] == [("phone_ring", "the phone rings")]
    assert (s.render.width, s.render.height, s.render.fps) == (320, 180, 25.0)
    assert load_story(SAMPLE) == s  # same file, same model


def test_the_sample_world():
    w = build_world(load_story(SAMPLE))
    try:
        red = w.objects["red_painting"]
        assert math.isclose(red.shape.height, 0.9)  # 1.2 m wide, 4:3 image
        tl, tr, br, bl = red.corners()
        assert np.allclose(tl, [-0.6, 3, 1.95]) and np.allclose(br, [0.6, 3, 1.05])
        cam = w.cameras["cam_front"]
        uv, _ = cam.project(np.array([[0, 3, 1.5]]))  # it looks at the painting's centre
        assert np.allclose(uv[0], [cam.width / 2, cam.height / 2])
        assert (cam.width, cam.height, cam.fov) == (320, 180, 60.0)
        assert np.allclose(w.lights["lamp"].pose, cam.pose)  # bound to cam_front
        ball = w.objects["ball"]
        for t, p in ((0.5, [-1, 1, 0.2]), (2.0, [0, 1.5, 0.2]), (5.0, [1, 1, 0.2])):
            w.set_time(t)
            assert np.allclose(ball.position, p)
        w.set_time(2.0)
        assert w.twist("ball")[0][0] > 0
        credits = w.objects["credits"]
        assert credits.kind == "text" and credits.shape.image.shape[1] > 100
    finally:
        w.close()


# ----------------------------------------------------------------- mistakes


def story_copy(tmp_path: Path, text: str) -> Path:
    """The sample's folder (paintings, behaviours) with another story.yaml."""
    folder = tmp_path / "story"
    shutil.copytree(SAMPLE_DIR, folder)
    path = folder / "story.yaml"
    path.write_text(text)
    return path


def line_of(text: str, fragment: str) -> int:
    lines = text.splitlines()
    hits = [i + 1 for i, line in enumerate(lines) if fragment in line]
    assert len(hits) == 1, fragment
    return hits[0]


BAD = """\
version: 1
duration: 5
titel: typo
dt: fast
seed: 1.5
scene:
  objects:
    - {name: floor, type: plane, size: [4, 4]}
    - {name: ball, type: spehre, radius: 0.2}
    - {name: box, type: box, size: [1, 1], positon: [0, 0, 0]}
    - {name: pic, type: painting, image: paintings/green.png, width: 1}
    - {name: leak, type: painting, image: ../../../../etc/hostname, width: 1}
    - {name: abs, type: painting, image: /etc/hostname, width: 1}
    - {name: floor, type: sphere, radius: 1}
  lights:
    - {name: lamp, type: spot, bound_to: cam_fron}
cameras:
  - {name: cam_front, position: [0, 0, 1], look_at: [0, 1, 1], fov: yes}
behaviours:
  - {file: behaviours/observe.hpts, machine: ObservePaintings, agent: cam_fron}
  - {file: behaviours/missing.hpts, machine: M}
timeline:
  - {at: 1, move: bal, path: {points: [[0, 0, 0], [1, 0, 0]], duration: 1}}
  - {at: 99, event: late}
  - {at: 2}
"""


def test_every_mistake_is_reported_with_its_line(tmp_path):
    path = story_copy(tmp_path, BAD)
    story, problems = check_story(path)
    assert story is None
    got = [(p.line, p.message) for p in problems]
    assert all(str(p).startswith(f"{path}:{p.line}: ") for p in problems)

    def expect(fragment, *words):
        line = line_of(BAD, fragment)
        msgs = [m for n, m in got if n == line]
        assert any(all(w in m for w in words) for m in msgs), (fragment, words, got)

    expect("titel", "unknown key 'titel'", "did you mean 'title'")
    expect("dt: fast", "dt", "expected a number", "'fast'")
    expect("seed: 1.5", "seed", "whole number")
    expect("spehre", "unknown object type 'spehre'", "did you mean 'sphere'")
    expect("positon", "unknown key 'positon'", "did you mean 'position'")
    expect("size: [1, 1]", "size", "3 numbers")
    expect("green.png", "not found", "did you mean 'red.png'")
    expect("../../../../etc/hostname", "outside the story's folder")
    expect("image: /etc/hostname", "relative to the story's folder")
    expect(
        "{name: floor, type: sphere",
        "'floor'",
        "already used",
        f"line {line_of(BAD, 'floor, type: plane')}",
    )
    expect(
        "bound_to: cam_fron",
        "light 'lamp'.bound_to",
        "unknown camera 'cam_fron'",
        "did you mean 'cam_front'",
    )
    expect("fov: yes", "fov", "expected a number", "boolean")
    expect("agent: cam_fron", "unknown camera or actor 'cam_fron'", "did you mean 'cam_front'")
    expect("missing.hpts", "not found")
    expect("move: bal", "unknown object 'bal'", "did you mean 'ball'")
    expect("at: 99", "after the end of the story")
    expect("{at: 2}", "exactly one of 'event' or 'move'")
    assert [n for n, _ in got] == sorted(n for n, _ in got)  # in line order
    with pytest.raises(StoryError) as exc:
        load_story(path)
    assert str(exc.value).count("\n") == len(problems) - 1


def test_yaml_syntax_errors_give_a_line(tmp_path):
    text = "duration: 5\nscene:\n  objects: [\n    {name: a, type: box\n"
    _, problems = check_story(story_copy(tmp_path, text))
    assert len(problems) == 1 and "not valid YAML" in problems[0].message
    assert problems[0].line >= 3


def test_python_tags_are_refused_not_run(tmp_path):
    marker = tmp_path / "pwned"
    text = f"duration: 5\ntitle: !!python/object/apply:os.system ['touch {marker}']\n"
    _, problems = check_story(story_copy(tmp_path, text))
    assert not marker.exists()
    assert problems and problems[0].line == 2


def test_a_symlink_out_of_the_folder_is_refused(tmp_path):
    secret = tmp_path / "secret.png"
    shutil.copy(SAMPLE_DIR / "paintings" / "red.png", secret)
    text = (
        "duration: 5\nscene:\n  objects:\n    - {name: p, type: painting, "
        "image: paintings/link.png, width: 1}\n"
    )
    path = story_copy(tmp_path, text)
    (path.parent / "paintings" / "link.png").symlink_to(secret)
    _, problems = check_story(path)
    assert [p.line for p in problems] == [4] and "outside" in problems[0].message


def test_a_file_that_is_not_an_image_is_reported(tmp_path):
    text = (
        "duration: 5\nscene:\n  objects:\n    - {name: p, type: painting, "
        "image: paintings/fake.png, width: 1}\n"
    )
    path = story_copy(tmp_path, text)
    (path.parent / "paintings" / "fake.png").write_text("hello")
    _, problems = check_story(path)
    assert [p.line for p in problems] == [4] and "not a readable image" in problems[0].message


def test_the_behaviour_library_prefix(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "shared.hpts").write_text("machine M()\n    initial final state S\n")
    text = (
        "duration: 5\nbehaviours:\n  - {file: '@behaviours/shared.hpts', machine: M}\n"
        "  - {file: '@behaviours/../outside.hpts', machine: M}\n"
    )
    (tmp_path / "outside.hpts").write_text("")
    _, problems = check_story(story_copy(tmp_path, text), library=lib)
    assert [p.line for p in problems] == [4] and "outside the behaviour library" in problems[
        0
    ].message
    text = "duration: 5\nbehaviours:\n  - {file: '@behaviours/shared.hpts', machine: M}\n"
    s = load_story(story_copy(tmp_path / "b", text), library=lib)
    assert s.behaviours[0].file == (lib / "shared.hpts").resolve()


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("", "empty"),
        ("- a\n- b\n", "expected a mapping"),
        ("title: no duration\n", "missing key 'duration'"),
        ("duration: 5\nduration: 6\n", "duplicate key 'duration'"),
        ("duration: 5\nversion: 2\n", "format 1"),
        ("duration: .nan\n", "finite"),
        ("duration: 5\ndt: 0\n", "> 0"),
        (
            "duration: 5\ncameras:\n  - {name: c, position: [0, 0, 1], look_at: [0, 0, 1]}\n",
            "own position",
        ),
        (
            "duration: 5\nscene:\n  objects:\n    - {name: 'a b', type: sphere, radius: 1}\n",
            "not a valid name",
        ),
        ("duration: 5\nscene:\n  objects:\n    - {name: s, type: sphere}\n", "needs 'radius'"),
        (
            "duration: 5\nscene:\n  objects:\n    - {name: s, type: sphere, radius: 1, "
            "color: [2, 0, 0]}\n",
            "must be in [0.0, 1.0]",
        ),
        ("duration: 5\nactors:\n  - {name: a, model: robot}\n", "unknown model 'robot'"),
        ("duration: 5\nactors:\n  - {name: a, eyelids: grumpy}\n", "unknown preset"),
        ("duration: 5\nresources:\n  - {name: vision, per: everybody}\n", "'actor' or 'camera'"),
        (
            "duration: 5\nresources:\n  - {name: viewpoint, initial: cam9}\n",
            "unknown camera or actor 'cam9'",
        ),
        ("duration: 5\ninteractive: [ring, ring]\n", "already declared"),
        (
            "duration: 5\nscene:\n  lights:\n    - {name: l, type: point, room: [[0, 0, 0]]}\n",
            "two opposite corners",
        ),
        (
            "duration: 5\nscene:\n  lights:\n    - {name: l, type: point, "
            "room: [[0, 0, 0], [4, 4, 0]]}\n",
            "differ in x, y and z",
        ),
        ("duration: 5\na: &x [*x]\n", "unknown key 'a'"),
    ],
)
def test_small_mistakes(tmp_path, text, fragment):
    _, problems = check_story(story_copy(tmp_path, text))
    assert problems and any(fragment in p.message for p in problems), problems


def test_behaviour_files_are_compiled_and_their_machines_checked(tmp_path):
    text = (
        "duration: 5\nbehaviours:\n"
        "  - {file: behaviours/observe.hpts, machine: ObservePainting}\n"
        "  - {name: b2, file: behaviours/observe.hpts, machine: ObservePaintings,\n"
        "     args: {paintigns: [a]}}\n"
        "  - {name: b3, file: behaviours/broken.hpts, machine: M}\n"
    )
    path = story_copy(tmp_path, text)
    (path.parent / "behaviours" / "broken.hpts").write_text("machine M(\n")
    _, problems = check_story(path)
    got = {p.line: p.message for p in problems}
    assert set(got) == {3, 4, 6}, problems
    assert "no machine 'ObservePainting'" in got[3] and "did you mean 'ObservePaintings'" in got[3]
    assert "no parameter 'paintigns'" in got[4] and "did you mean 'paintings'" in got[4]
    assert "broken.hpts does not compile" in got[6]


def test_a_missing_story_file_is_a_problem_not_a_traceback(tmp_path):
    _, problems = check_story(tmp_path / "nope.yaml")
    assert len(problems) == 1 and "cannot read" in problems[0].message


def test_the_readme_example_is_a_valid_story(tmp_path):
    """stories/README.md's complete example loads once its assets exist."""
    import re

    import trimesh
    from PIL import Image

    readme = (Path(__file__).resolve().parents[1] / "stories" / "README.md").read_text()
    text = re.search(r"```yaml\n(.*?)```", readme, re.S).group(1)
    folder = tmp_path / "gallery"
    for sub in ("paintings", "meshes", "behaviours"):
        (folder / sub).mkdir(parents=True)
    Image.new("RGB", (40, 30), (200, 120, 40)).save(folder / "paintings" / "monet.png")
    trimesh.creation.box((50, 50, 180)).export(folder / "meshes" / "statue.glb")
    (folder / "behaviours" / "gaze.hpts").write_text(
        "machine LookAround()\n    initial final state Idle\n"
    )
    (folder / "story.yaml").write_text(text)
    story = load_story(folder / "story.yaml")
    assert [o.type for o in story.objects] == [
        "plane",
        "painting",
        "cylinder",
        "mesh",
        "sphere",
        "text",
    ]
    assert story.resource_names() == ["viewpoint", "visitor.vision"]
    assert [(b.agent, b.priority) for b in story.behaviours] == [("cam_room", 1.0),
                                                                 ("visitor", None)]
    w = build_world(story)
    try:
        statue = w.objects["statue"]
        assert np.allclose(statue.aabb().hi - statue.aabb().lo, [0.5, 0.5, 1.8])
        w.set_time(15.0 + 3.0)  # the timeline move took the statue to its last point
        assert np.allclose(statue.position, [-2, 0, 0])
        assert "\n" in story.objects[5].text
    finally:
        w.close()


def test_a_mesh_that_does_not_load_is_reported_at_its_line(tmp_path):
    text = ("duration: 5\nscene:\n  objects:\n"
            "    - {name: statue, type: mesh, file: statue.stl}\n")
    path = story_copy(tmp_path, text)
    (path.parent / "statue.stl").write_text("solid nothing\nendsolid\n")
    story = load_story(path)  # the file exists: loading it is the world's job
    with pytest.raises(StoryError) as exc:
        build_world(story)
    (problem,) = exc.value.problems
    assert problem.line == 4 and "statue" in problem.message


PRIORITIES = """\
duration: 5
cameras:
  - {name: cam, position: [0, 0, 1.6], look_at: [0, 3, 1.5]}
behaviours:
  - {name: own, file: behaviours/observe.hpts, machine: ObservePaintings, agent: cam}
  - {name: one, file: behaviours/observe.hpts, machine: ObservePaintings, agent: cam,
     priority: 1.0}
  - {name: two, file: behaviours/observe.hpts, machine: ObservePaintings, agent: cam,
     priority: 2}
"""


def test_a_priority_not_given_is_none_so_the_machine_keeps_its_own(tmp_path):
    s = load_story(story_copy(tmp_path, PRIORITIES))
    assert [(b.name, b.priority) for b in s.behaviours] == [("own", None), ("one", 1.0),
                                                            ("two", 2.0)]


PER_AGENT = """\
duration: 5
cameras:
  - {name: cam, position: [0, 0, 1.6], look_at: [0, 3, 1.5]}
actors:
  - {name: sara}
behaviours:
  - {name: nobody, file: behaviours/gaze.hpts, machine: Gaze}
  - {name: camera, file: behaviours/gaze.hpts, machine: Gaze, agent: cam}
  - {name: wrapper, file: "@behaviours/saliency.hpts", machine: Attention}
  - {name: fine, file: behaviours/gaze.hpts, machine: Gaze, agent: sara}
  - {name: shared, file: behaviours/gaze.hpts, machine: Shot}
resources:
  - viewpoint
  - {name: vision, per: actor}
"""

GAZE_FILE = """\
machine Gaze(actor)
    resources vision
    initial state Look uses vision

machine Shot
    resources viewpoint
    initial state Live uses viewpoint
"""


def test_a_behaviour_using_a_per_actor_resource_must_drive_an_actor(tmp_path):
    """The engine binds ``vision`` to the behaviour's actor (``sara.vision``): without
    an actor there is nobody's eyes to hold -- a mistake at the behaviour's line."""
    path = story_copy(tmp_path, PER_AGENT)
    (path.parent / "behaviours" / "gaze.hpts").write_text(GAZE_FILE)
    _, problems = check_story(path)
    got = {p.line: p.message for p in problems}
    assert sorted(got) == [line_of(PER_AGENT, "nobody"), line_of(PER_AGENT, "camera,"),
                           line_of(PER_AGENT, "wrapper")], problems
    assert ("behaviour 'nobody': machine Gaze uses 'vision', one per actor: give it the "
            "actor it drives (agent: ACTOR)") in got[line_of(PER_AGENT, "nobody")]
    assert "its agent 'cam' is a camera" in got[line_of(PER_AGENT, "camera,")]
    assert "through the machine SaliencyGaze it starts" in got[line_of(PER_AGENT, "wrapper")]


@pytest.mark.parametrize("name", ["museum", "pillar"])
def test_the_shipped_stories_load_with_their_behaviours_and_resources(name):
    """stories/museum and stories/pillar load without a single problem, with what
    their comments promise."""
    root = Path(__file__).resolve().parents[1] / "stories" / name
    story, problems = check_story(root / "story.yaml")
    assert problems == [] and story is not None
    agents = {b.name: b.agent for b in story.behaviours}
    if name == "museum":
        assert agents == {"observe": "cam_room", "visit": "visitor", "follow": "cam_follow"}
        assert story.resource_names() == ["viewpoint", "visitor.vision"]
        zone = next(o for o in story.objects if o.name == "east_zone")
        assert zone.hidden and zone.info == {"on_enter": "visitor_in_zone",
                                             "on_exit": "visitor_left_zone"}
        paintings = [o.name for o in story.objects if o.type == "painting"]
        assert paintings == ["lilies", "sunflowers", "dancers", "pearl"]
        assert all(o.image.is_file() for o in story.objects if o.type == "painting")
    else:
        assert agents == {"pursue": "cam_main", "witness": "cam_witness"}
        assert story.resource_names() == ["viewpoint"]
        ball = next(o for o in story.objects if o.name == "ball")
        assert ball.path is not None and ball.path.loop
    assert all(b.priority is None for b in story.behaviours)  # the machines' own


def test_unknown_names_in_behaviour_args_are_found_at_load_time(tmp_path):
    """A painting list naming 'red_paintng' (a typo) and 'floor' (a plane) fails when
    the story loads, at the args' line, with a "did you mean" and the list of the
    real paintings (not the floor) -- not seconds into the run at the behaviour
    file.  The kinds come from what the machine does with its parameters:
    ``look_at_painting(camera, paintings[i], ...)`` wants paintings."""
    text = SAMPLE.read_text().replace("[red_painting, blue_painting]", "[red_paintng, floor]")
    path = story_copy(tmp_path, text)
    _, problems = check_story(path)
    line = line_of(text, "red_paintng")
    msgs = [str(p) for p in problems]
    assert any(f"story.yaml:{line}: " in m and "unknown painting 'red_paintng'" in m
               and "did you mean 'red_painting'" in m for m in msgs), msgs
    floor = next(m for m in msgs if "'floor'" in m)
    assert "is a plane" in floor and "paintings: red_painting, blue_painting" in floor
    assert len(problems) == 2
    # a camera name given where the machine wants a camera
    text = SAMPLE.read_text().replace(
        "agent: cam_front\n", "agent: cam_front\n    args: {camera: cam_frnt, "
        "paintings: [red_painting], distance: 2.0}\n", 1).replace(
        "    args: {paintings: [red_painting, blue_painting], distance: 2.0}\n", "", 1)
    _, problems = check_story(story_copy(tmp_path / "b", text))
    assert any("unknown camera or actor 'cam_frnt'" in str(p)
               and "did you mean 'cam_front'" in str(p) for p in problems), problems
    assert load_story(SAMPLE)  # the sample's right names still load


def test_story_problems_are_the_hpts_diagnostic_type(tmp_path):
    """One diagnostic type for behaviour files and stories: a story's problem is an
    ``hpts.diagnostics.Diagnostic`` of the whole line (column 0), read as
    ``story.yaml:LINE: message``."""
    from hpts.diagnostics import Diagnostic

    _, problems = check_story(story_copy(tmp_path, "duration: 5\ntitel: x\n"))
    (p,) = problems
    assert isinstance(p, Diagnostic) and p.is_error and (p.line, p.col) == (2, 0)
    assert str(p) == p.headline() == f"{p.file}:2: story: unknown key 'titel' " \
        "(did you mean 'title'?)"


TOUR = """\
machine Tour(cam, paintings: list, guide, start_cam = "cam_side")
    var target = paintings[0]
    var who = none
    var shot = none
    initial state Look
        on enter: who = guide; shot = look_at_painting(cam, target)
        -> Follow after 1s
    state Follow
        on enter: shot = look_at(cam, who)
        -> Side after 1s
    state Side
        on enter: shot = look_at(start_cam, "credits")
"""


def tour_story(tmp_path: Path, args: str, hpts: str = TOUR) -> tuple[str, Path]:
    """The sample with a second behaviour, Tour, launched with ``args``."""
    text = SAMPLE.read_text().replace(
        "resources:\n", "  - name: tour\n    file: behaviours/tour.hpts\n"
        f"    machine: Tour\n    args: {args}\n\nresources:\n", 1)
    path = story_copy(tmp_path, text)
    (path.parent / "behaviours" / "tour.hpts").write_text(hpts)
    return text, path


def test_names_passed_through_machine_variables_are_checked_at_load_time(tmp_path):
    """Issue 12: a parameter that reaches a primitive through a variable (``var
    target = paintings[0]``, ``who = guide`` in an action) is checked as well: a
    misspelt painting and a misspelt actor are reported at the args' lines."""
    text, path = tour_story(
        tmp_path, "\n      cam: cam_front\n      paintings: [red_painting, blue_paintng]"
        "\n      guide: visitr")
    _, problems = check_story(path)
    msgs = sorted(str(p) for p in problems)
    assert len(msgs) == 2, msgs
    assert f"story.yaml:{line_of(text, 'blue_paintng')}: behaviour 'tour'.args.paintings: " \
        "unknown painting 'blue_paintng' (did you mean 'blue_painting'?)" in msgs[0] + msgs[1]
    guide = next(m for m in msgs if "visitr" in m)
    assert f"story.yaml:{line_of(text, 'guide: visitr')}: " in guide
    assert "behaviour 'tour'.args.guide: unknown target 'visitr'" in guide
    assert "did you mean 'visitor'" in guide
    # the right names load
    _, path = tour_story(tmp_path / "ok", "{cam: cam_front, paintings: [red_painting, "
                                          "blue_painting], guide: visitor}")
    assert load_story(path).behaviours[1].machine == "Tour"


def test_literal_names_in_behaviour_files_are_checked_at_load_time(tmp_path):
    """A name written in the behaviour file as a primitive's argument (or as a
    parameter's default the story does not override) must be declared too; it is
    reported at the behaviour's line of the story, with the file:line:col of the
    literal in the behaviour file."""
    ok = "{cam: cam_front, paintings: [red_painting], guide: visitor}"
    text, path = tour_story(tmp_path, ok, TOUR.replace('"credits"', '"credit"'))
    _, problems = check_story(path)
    (p,) = problems
    col = TOUR.splitlines()[11].index('"credits"') + 1
    assert str(p).startswith(f"{path}:{line_of(text, 'name: tour')}: behaviour 'tour': ")
    assert str(p).endswith(f"tour.hpts:12:{col}: unknown target 'credit' "
                           "(did you mean 'credits'?)")
    # a default the story does not give is used: checked; one it gives is not
    bad_default = TOUR.replace('"cam_side"', '"cam_sid"')
    _, path = tour_story(tmp_path / "b", ok, bad_default)
    (p,) = check_story(path)[1]
    assert "tour.hpts:1:" in str(p) and "unknown camera 'cam_sid'" in str(p)
    assert "did you mean 'cam_side'" in str(p)
    _, path = tour_story(tmp_path / "c", ok[:-1] + ", start_cam: cam_front}", bad_default)
    assert check_story(path)[1] == []
    # a declared name of another kind says what it is
    _, path = tour_story(tmp_path / "d", ok, TOUR.replace('"cam_side"', '"visitor"'))
    (p,) = check_story(path)[1]
    assert "unknown camera 'visitor' ('visitor' is an actor)" in str(p)


CUES = """\
machine Cues(cam)
    initial state A
        on enter: emit attend("visitor"); emit attend("bal")

machine Gaze(cam)
    var arg = none
    var cue = ""
    var shot = none
    initial state A
        -> B on attend do arg = event[0]; cue = "look"
        -> B on study do arg = event[0]; cue = "study"
    state B
        on enter: shot = look_at(cam, arg) if cue == "look" else look_at_painting(cam, arg)
"""


def test_names_sent_with_an_event_are_checked_as_any_receiver_uses_them(tmp_path):
    """``emit attend("bal")``: the receiver's ``arg = event[0]`` is looked at (a
    target) or studied (a painting) -- the variable holds the values of two events,
    so a name is wanted as one of the kinds at least: the actor 'visitor' passes (a
    target), the misspelt ball is reported, at the emit."""
    text = SAMPLE.read_text().replace(
        "resources:\n", "  - {name: cues, file: behaviours/cues.hpts, machine: Cues, "
        "args: {cam: cam_front}}\n\nresources:\n", 1)
    path = story_copy(tmp_path, text)
    (path.parent / "behaviours" / "cues.hpts").write_text(CUES)
    (p,) = check_story(path)[1]
    col = CUES.splitlines()[2].index('"bal"') + 1
    assert f"story.yaml:{line_of(text, 'name: cues')}: behaviour 'cues': " in str(p)
    assert str(p).endswith(f"cues.hpts:3:{col}: unknown target 'bal' (did you mean 'ball'?)")


def test_a_default_the_engine_fills_is_not_checked(tmp_path):
    """The agent is the machine's first parameter when ``args`` do not give it (an
    actor's ``params`` and the story's ``parameters`` fill theirs too): its default
    is not used, not checked; without an agent it is."""
    look = 'machine Look(cam = "cam_nope")\n    var s = none\n' \
           '    initial state A\n        on enter: s = look_at(cam, "ball")\n'
    for agent, problems in (("agent: cam_side, ", 0), ("", 1)):
        text = SAMPLE.read_text().replace(
            "resources:\n", f"  - {{name: look, file: behaviours/look.hpts, machine: Look, "
            f"{agent}args: {{}}}}\n\nresources:\n", 1)
        path = story_copy(tmp_path / str(problems), text)
        (path.parent / "behaviours" / "look.hpts").write_text(look)
        got = [str(p) for p in check_story(path)[1]]
        assert len(got) == problems, got
        assert all("look.hpts:1:" in m and "unknown camera 'cam_nope'" in m for m in got)


STORIES = Path(__file__).resolve().parents[1] / "stories"


def shipped_copy(tmp_path: Path, name: str, old: str, new: str) -> tuple[str, Path]:
    """A copy of ``stories/NAME`` with one replacement in its story.yaml."""
    folder = tmp_path / name
    shutil.copytree(STORIES / name, folder)
    path = folder / "story.yaml"
    text = path.read_text()
    assert old in text, old
    text = text.replace(old, new, 1)
    path.write_text(text)
    return text, path


def test_a_misspelt_actor_param_is_an_error(tmp_path):
    """An actor's ``params`` key read by nobody -- neither a perception key, nor
    ``speed``, nor a parameter of a machine launched on the actor (the engine
    fills those from the params) -- is a misspelling a run would ignore."""
    text, path = shipped_copy(tmp_path, "street", "eye_rate: 5, attentive: true}",
                              "eye_rate: 5, atentive: true, distractability: 0.9}")
    _, problems = check_story(path)
    msgs = sorted(str(p) for p in problems)
    line = line_of(text, "atentive")
    assert len(msgs) == 2, msgs
    assert f"story.yaml:{line}: actor 'ben'.params: unknown key 'atentive' (did you mean " \
        "'attentive'?)" in msgs[0]
    assert "unknown key 'distractability' (did you mean 'distractibility'?)" in msgs[1]
    # a key a machine launched on the actor takes is read: Distraction(actor,
    # distractibility, period) gets `period` from ben's params
    _, path = shipped_copy(tmp_path / "b", "street", "attentive: true}",
                           "attentive: true, period: 0.8}")
    assert check_story(path)[1] == []
    # but not a parameter of a machine launched on another actor
    _, path = shipped_copy(tmp_path / "c", "street", "attentive: true}",
                           "attentive: true, goal: 1}")
    (p,) = check_story(path)[1]
    assert "actor 'ben'.params: unknown key 'goal'" in str(p)


def test_an_enumerated_argument_is_checked_at_load_time(tmp_path):
    """A shot size is one of the declared choices (director.primitives.Choices):
    ``shot(camera, visitor, "fulll")`` in the museum's behaviour file, or a size
    list in stories/shots' args, fails at load -- not after the simulation."""
    folder = tmp_path / "museum"
    shutil.copytree(STORIES / "museum", folder)
    hpts = folder / "behaviours" / "museum.hpts"
    src = hpts.read_text()
    hpts.write_text(src.replace('shot(camera, visitor, "full")', 'shot(camera, visitor, "fulll")'))
    text = (folder / "story.yaml").read_text()
    (p,) = check_story(folder / "story.yaml")[1]
    row = next(i for i, s in enumerate(src.splitlines()) if 'visitor, "full")' in s)
    col = src.splitlines()[row].index('"full"') + 1
    assert str(p).startswith(f"{folder / 'story.yaml'}:{line_of(text, 'name: follow')}: "
                             "behaviour 'follow': ")
    assert str(p).endswith(f"museum.hpts:{row + 1}:{col}: unknown shot size 'fulll' (did you "
                           "mean 'full'?); shot sizes: extreme_close, close, medium_close, "
                           "medium, medium_long, full, long")
    # a story argument reaching a size (gallery.hpts: shot(.., sizes[i], angles[i], side))
    text, path = shipped_copy(tmp_path / "b", "shots", "sizes: [long, extreme_close,",
                              "sizes: [long, extrme_close,")
    (p,) = check_story(path)[1]
    assert f"story.yaml:{line_of(text, 'extrme_close')}: behaviour 'wide'.args.sizes: " \
        "unknown shot size 'extrme_close' (did you mean 'extreme_close'?); shot sizes: " in str(p)
    _, path = shipped_copy(tmp_path / "c", "shots", "angles: [eye, eye,", "angles: [eye, top,")
    (p,) = check_story(path)[1]
    assert "unknown shot angle 'top'; shot angles: eye, high, low" in str(p)
    # a hand: pick("jean", "handset", "left") in night_grocery's scenario
    folder = tmp_path / "ng"
    shutil.copytree(STORIES / "night_grocery", folder)
    hpts = folder / "behaviours" / "scenario.hpts"
    hpts.write_text(hpts.read_text().replace('"handset", "left")', '"handset", "lfet")'))
    (p,) = check_story(folder / "story.yaml")[1]
    assert "unknown hand 'lfet' (did you mean 'left'?); hands: right, left" in str(p)


LIGHTS = """\
machine Lamp(lamp, what = "ball", how = "contrast")
    var h = none
    initial state A
        on enter: h = light_target(lamp, what, how)
"""


def test_light_names_and_criteria_are_checked_at_load_time(tmp_path):
    """``light_target``'s light is a light of the story and its criterion one of
    the criteria; ``master``'s camera a camera, its "" (the live one) allowed."""
    def story(args: str, hpts: str = LIGHTS) -> Path:
        text = SAMPLE.read_text().replace(
            "resources:\n", "  - {name: lamp, file: behaviours/lamp.hpts, machine: Lamp, "
            f"args: {args}}}\n\nresources:\n", 1)
        path = story_copy(tmp_path / str(len(list(tmp_path.iterdir()))), text)
        (path.parent / "behaviours" / "lamp.hpts").write_text(hpts)
        return path

    assert check_story(story("{lamp: lamp}"))[1] == []
    (p,) = check_story(story("{lamp: lmap}"))[1]
    assert "behaviour 'lamp'.args.lamp: unknown light 'lmap' (did you mean 'lamp'?)" in str(p)
    (p,) = check_story(story("{lamp: cam_front}"))[1]
    assert "unknown light 'cam_front' ('cam_front' is a camera)" in str(p)
    (p,) = check_story(story("{lamp: lamp, how: brightness}"))[1]
    assert "args.how: unknown lighting criterion 'brightness'; lighting criteria: " \
        "intensity, luminance, contrast" in str(p)
    master = 'machine Lamp(lamp)\n    var h = none\n    initial state A\n' \
             '        on enter: h = master(""); h = master("cam_frnt")\n'
    (p,) = check_story(story("{lamp: lamp}", master))[1]
    assert "lamp.hpts:4:" in str(p) and "unknown camera 'cam_frnt'" in str(p)


def test_a_declared_object_refused_for_its_own_mistake_is_reported_once(tmp_path):
    """A painting whose image is missing is refused at its own line; the behaviour that
    names it among its paintings is not told that the painting is unknown (it is
    declared: one mistake, one message)."""
    text, path = shipped_copy(tmp_path, "museum", "image: assets/pearl.png",
                              "image: assets/pearll.png")
    (p,) = check_story(path)[1]
    assert f"story.yaml:{line_of(text, 'assets/pearll.png')}: object 'pearl'.image: file " \
        "'assets/pearll.png' not found (did you mean 'pearl.png'?)" in str(p)
    # an undeclared painting still is unknown
    text, path = shipped_copy(tmp_path / "b", "museum", "paintings: [lilies, sunflowers,",
                              "paintings: [lillies, sunflowers,")
    (p,) = check_story(path)[1]
    assert "unknown painting 'lillies' (did you mean 'lilies'?)" in str(p)
