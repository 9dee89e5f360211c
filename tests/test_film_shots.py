"""The shot grammar (``shot``, ``two_shot``): the 3 % rule measured on real renders of
the gallery story, and clean errors for bad requests."""

from __future__ import annotations

import os

import numpy as np
import pytest
from helpers import ROOT, face_and_gaze

from director import framing as F
from director import render as R
from director.engine import Engine, EngineError
from director.recording import Recording
from director.replay import Replay
from director.story import load_story

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


@pytest.fixture(scope="module")
def gallery(tmp_path_factory):
    out = tmp_path_factory.mktemp("shots")
    story = load_story(ROOT / "stories/shots/story.yaml")
    Engine(story, bodies=False).run(out)
    return out


def settled_frames(rec: Recording, precision: float = 0.015, live: bool = False):
    """(tick, camera, subject, size, angle) of the last state of every shot task at
    which it was converged (done, and its image error below ``precision`` at that
    very tick -- a walking subject's framing is checked while it walks).  A camera's
    task at a tick is its latest started one (on the tick of a switch the table also
    lists the one it replaced).  ``live``: only the frames where the camera is the
    live one (what the film shows)."""
    best: dict[tuple, int] = {}
    for k in range(len(rec)):
        now: dict[str, tuple] = {}
        shown = rec.meta_at(k)["live_camera"] if live else None
        for key, t in rec.meta_at(k)["tasks"].items():
            if t["primitive"] == "shot" and t["status"] in ("running", "done"):
                started = float(key.rsplit("@", 1)[1])
                if t["agent"] not in now or started > now[t["agent"]][0]:
                    now[t["agent"]] = (started, key, t)
        for cam, (_s, key, t) in now.items():
            if live and cam != shown:
                continue
            if t["status"] == "done" and t["error"] < precision:
                # tick k records the error of the task's last step, from t - dt to t:
                # measured on the state of tick k - 1 (a walker's lowest sole swaps
                # feet between two ticks: the state of tick k is not the one measured)
                best[(key, cam, *t["args"])] = k - 1
    return sorted((k, cam, *args) for (_key, cam, *args), k in best.items())


def part_rows(ids: np.ndarray, world, names) -> np.ndarray:
    oids = [world.objects[n].id for n in names]
    mask = np.isin(ids, oids)
    return np.nonzero(mask.any(axis=1))[0]


def eye_centre_row(ids: np.ndarray, oid: int) -> float | None:
    """The row of an eyeball's centre: the lower lid hides its lower half, so the
    centre is its top row plus its radius (half its width in columns)."""
    rows, cols = np.nonzero(ids == oid)
    if rows.size == 0:
        return None
    return rows.min() + 0.5 * (cols.max() - cols.min() + 1)


def marker_row(rp: Replay, cam: str, point: np.ndarray) -> float:
    """The row where a world point lands in the camera's real render: a small marker
    sphere put there and rendered alone in the item buffer (the collar's notch is
    often hidden by the chin, so it is drawn on its own)."""
    from director.world import SceneObject, Sphere

    w = rp.world
    if "__marker__" not in w.objects:
        w.add(SceneObject("__marker__", Sphere(0.004), color=(1, 0, 0), kind="marker"))
        R.renderer_of(w).sync()
    m = w.objects["__marker__"]
    m.pose = np.eye(4)
    m.pose[:3, 3] = point
    shown = [o for o in w.objects.values() if o.visible and o is not m]
    for o in shown:
        o.visible = False
    try:
        c = w.cameras[cam]
        ids = R.item_buffer(w, cam, c.width, c.height)
    finally:
        for o in shown:
            o.visible = True
    rows = np.nonzero((ids == m.id).any(axis=1))[0]
    return 0.5 * (rows.min() + rows.max() + 1) if rows.size else np.nan


def measure(rp: Replay, k: int, cam: str, subject: str, size: str) -> tuple[float, float]:
    """The rows (fractions of the frame height) of the size's two points in the real
    item-buffer render of ``cam`` at tick k."""
    rp.set_tick(k)
    c = rp.world.cameras[cam]
    ids = R.item_buffer(rp.world, cam, c.width, c.height)
    H = ids.shape[0]
    # the top of the head a viewer sees: the skull or the hair over it
    head = part_rows(ids, rp.world, [f"{subject}/middle_head_0"]
                     + ([f"{subject}/hair"] if f"{subject}/hair" in rp.world.objects else []))
    feet = part_rows(ids, rp.world, [f"{subject}/left_foot_0", f"{subject}/right_foot_0"])
    eyes = [eye_centre_row(ids, rp.world.objects[f"{subject}/eye_{s}"].id) for s in "lr"]
    eyes = [e for e in eyes if e is not None]
    s = F.SIZES[size]
    neck_row = np.nan
    if "neck" in (s.top, s.bottom):
        from director.humanoid_agent import H2W_R

        h = rp.humanoids[subject]
        an = F.anthropometry(h)
        body = rp.bodies[subject]

        class _Pose:  # the recorded configuration, in the world
            q = rp.rec.joints(subject)[k]
            ground = body.ground

            def head(self):
                return H2W_R @ h.eyes_pose(self.q)[:3, 3] + [0, 0, body.ground]

        cMw = np.linalg.inv(c.pose)
        neck_row = marker_row(rp, cam, an.points(_Pose(), cMw)["neck"])
    val = {"skull": head.min() if head.size else np.nan,
           "neck": neck_row,
           "soles": feet.max() + 1 if feet.size else np.nan,
           "eyes": float(np.mean(eyes)) if eyes else np.nan}
    return val[s.top] / H, val[s.bottom] / H


def test_every_size_lands_its_two_points_within_3_percent_on_renders(gallery):
    """The standing actor: every size, from both cameras (two distances), and the high
    and low angles, at the last settled state of each shot the film shows."""
    rec = Recording.open(gallery / "recording")
    frames = [f for f in settled_frames(rec, live=True) if f[2] == "ana"]
    rp = Replay(gallery)
    seen = set()
    worst = 0.0
    for k, cam, subject, size, angle in frames:
        top, bot = measure(rp, k, cam, subject, size)
        s = F.SIZES[size]
        err = max(abs(top - s.top_line), abs(bot - s.bottom_line))
        assert err <= 0.03, (cam, subject, size, angle, round(rec.times[k], 2), top, bot)
        worst = max(worst, err)
        seen.add((cam, subject, size, angle))
    rp.world.close()
    for cam in ("cam_wide", "cam_tele"):
        for size in F.SIZE_ORDER:
            assert (cam, "ana", size, "eye") in seen, (cam, size)
    for angle in ("high", "low"):
        assert ("cam_wide", "ana", "medium", angle) in seen
    print(f"worst line error {100 * worst:.2f} % of the frame height over {len(frames)} shots")


def live_walking_frames(rec: Recording, subject: str, every: int = 3):
    """(tick, camera, size, done_at) of the frames where a camera whose latest shot
    frames ``subject`` is the live one, that shot done (settled) and the subject
    walking (> 0.3 m/s) -- what the viewer sees of a walker, every ``every`` ticks --
    and the time each shot was first done while live."""
    speed = rec.signal(f"{subject}.speed")[:, 0]
    out, done_at = [], {}
    for k in range(1, len(rec)):
        m = rec.meta_at(k)
        cam = m["live_camera"]
        now = None
        for key, t in m["tasks"].items():
            if t["agent"] == cam and t["primitive"] == "shot" and t["status"] in (
                    "running", "done"):
                started = float(key.rsplit("@", 1)[1])
                if now is None or started > now[0]:
                    now = (started, key, t)
        if now is None or now[2]["args"][0] != subject or now[2]["status"] != "done":
            continue
        size = now[2]["args"][1]
        done_at.setdefault(now[1], (cam, size, float(rec.times[k]), speed[k]))
        if speed[k] > 0.3 and k % every == 0:
            out.append((k, cam, size))
    return out, done_at




def worst_line_errors(run, rec, frames, subject: str) -> dict[str, float]:
    """Per size, the worst line error (fraction of the frame height) of ``frames``
    ((tick, camera, size) of the run ``run``), measured on real item-buffer renders;
    every frame's within 3 %, or the assertion names it."""
    rp = Replay(run)
    worst: dict[str, float] = {}
    try:
        for k, cam, size in frames:
            top, bot = measure(rp, k, cam, subject, size)
            s = F.SIZES[size]
            err = max(abs(top - s.top_line), abs(bot - s.bottom_line))
            assert err <= 0.03, (cam, size, round(rec.times[k], 2), top, bot)
            worst[size] = max(worst.get(size, 0.0), err)
    finally:
        rp.world.close()
    return worst


def test_a_live_eased_shot_holds_a_walker_on_its_lines(gallery):
    """The walker of the gallery film, 0.7 m/s, filmed live (the viewer sees it) by
    eased cameras -- each size servoed on the live camera from the one before, or
    placed unseen and cut to: once done (settled) while he walks, every third frame
    has both points within 3 % of the frame height of their lines, from two distances
    (the camera follows the head's bob by its predicted fundamental on the gait's
    phase, director.shots.shot.ShotTask.bob_row)."""
    rec = Recording.open(gallery / "recording")
    frames, done_at = live_walking_frames(rec, "ben")
    worst = worst_line_errors(gallery, rec, frames, "ben")
    # every size, live while he walks, done while he walks (the extreme close-up's top
    # point, as the standing one's, is read at the frame's top row: the hair reaches it)
    assert set(worst) == set(F.SIZE_ORDER), worst
    assert {c for c, *_ in done_at.values()} == {"cam_walk", "cam_walk_tele"}
    assert all(v > 0.3 for *_, v in done_at.values()), done_at
    print("worst line error on the walker (% of the frame height): "
          + ", ".join(f"{k} {100 * v:.1f}" for k, v in worst.items()))


def test_the_gallery_reads_as_a_film(gallery):
    """What the viewer sees: every size in turn (the standing actor from two cameras,
    the angles, the walker), no frozen or subject-less stretch, the editing rules kept,
    the live camera within its acceleration bounds."""
    from director.report import analyse

    rep = analyse(gallery)
    shots = rep["shots"]
    ana = [(s["camera"], s["size"]) for s in shots if s["subject"] == "ana"]
    for size in F.SIZE_ORDER:
        assert ("cam_wide", size) in ana and ("cam_tele", size) in ana, size
    assert {s["camera"] for s in shots if s["subject"] == "ben"} == {"cam_walk",
                                                                      "cam_walk_tele"}
    assert rep["frozen_s"] == 0.0 and rep["dead_air_s"] == 0.0
    assert rep["line_of_action_violations"] == 0 and rep["jump_cuts"] == 0
    assert rep["short_shots"] == 0 and rep["shot_length_s"]["max"] <= 12.0
    assert rep["max_camera_accel"] <= 2.0 + 1e-6
    assert rep["max_camera_angular_accel_deg"] <= 180.0 + 1e-3


def test_angles_put_the_camera_above_or_below_the_eyes(gallery):
    rec = Recording.open(gallery / "recording")
    frames = settled_frames(rec)
    pos = rec.pose("cam_wide")[:, :3, 3]
    rp = Replay(gallery)
    heights = {}
    for k, cam, _subject, size, angle in frames:
        if cam == "cam_wide" and size == "medium":
            heights[angle] = pos[k, 2]
    rp.world.close()
    # seen from the middle of the framed points (skull and neck), 0.9 m away:
    # high = +25 deg (0.38 m up), low = -20 deg (0.31 m down), eye level about level
    mid = (F.REST["skull"] + F.REST["neck"]) / 2
    assert heights["high"] - mid > 0.25 and mid - heights["low"] > 0.25
    assert abs(heights["eye"] - mid) < 0.15


BAD = [
    # computed values: a literal size or angle is refused when the story loads
    # (tests/test_director_story.py); a computed one at the call
    ('shot(cam, "ana", "hu" + "ge")', "unknown shot size 'huge'"),
    # names computed at run time (a literal name is checked when the story loads:
    # tests/test_director_story.py, test_literal_names_in_behaviour_files_...)
    ('shot(cam, "flo" + "or", "close")', "shot subject must be an actor"),
    ('shot(cam, "ana", "close", "side" + "ways")', "unknown shot angle 'sideways'"),
    ('two_shot(cam, "ana", "ana")', "two_shot needs two different actors"),
    ('blend_to("cam_" + "nope", 1.0)', "unknown camera 'cam_nope'"),
    ('blend_to(cam, -1.0)', "blend_to duration must be a positive number"),
    ('cut_to(cam, 3)', "cut_to force must be true or false"),
    ('over_shoulder(cam, "ana", "ben", "hu" + "ge")', "unknown shot size 'huge'"),
]


@pytest.mark.parametrize("call,needle", BAD)
def test_bad_shot_requests_are_file_line_errors(tmp_path, call, needle):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "bad.hpts").write_text(
        "machine Bad(cam)\n    var s = none\n\n    initial state A\n"
        f"        on enter: s = {call}\n", encoding="utf-8")
    src = (ROOT / "stories/shots/story.yaml").read_text(encoding="utf-8")
    head = src[:src.index("behaviours:\n  - name: wide")]
    (folder / "story.yaml").write_text(
        head + "behaviours:\n  - {name: bad, file: behaviours/bad.hpts, machine: Bad, "
        "agent: cam_wide}\n", encoding="utf-8")
    story = load_story(folder / "story.yaml")
    eng = Engine(story, duration=0.2, bodies=False)
    with pytest.raises(EngineError) as exc:
        eng.run()
    msg = str(exc.value)
    assert "bad.hpts:5:" in msg and needle in msg


THIRDS_STORY = """version: 1
title: looking room
duration: 1.6
dt: 0.04
seed: 1
render: {width: 640, height: 360, fps: 25}
film: {coverage: false}
scene:
  objects:
    - {name: floor, type: plane, size: [12, 12], color: [0.4, 0.4, 0.4]}
  lights:
    - {name: key, type: directional, position: [3, -3, 5], look_at: [0, 0, 1], intensity: 3.0}
cameras:
  - {name: cam_l, position: [3, 2, 1.6], look_at: [0, 0, 1.5], fov: 40}
  - {name: cam_r, position: [3, -2, 1.6], look_at: [0, 0, 1.5], fov: 40}
actors:
  - {name: ana, position: [0, 0], heading: HEADING}
behaviours:
  - {name: frame, file: behaviours/thirds.hpts, machine: Thirds,
     args: {cam_l: cam_l, cam_r: cam_r, subject: ana}}
"""

THIRDS_HPTS = ("machine Thirds(cam_l, cam_r, subject)\n    var a = none\n    var b = none\n\n"
               "    initial state Frame\n        on enter: "
               'a = shot(cam_l, subject, "medium_close", "eye", "left", "auto"); '
               'b = shot(cam_r, subject, "medium_close", "eye", "right", "auto")\n')


@pytest.mark.parametrize("heading", [0, 150])
def test_thirds_auto_leaves_looking_room_on_either_side(tmp_path, heading):
    """``shot(..., thirds="auto")`` seen from the subject's left and from her right: the
    face (the rendered eyeballs) lands on the third opposite the way she looks, within
    2 % of the width -- the right third from one side, the left from the other."""
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    (folder / "behaviours" / "thirds.hpts").write_text(THIRDS_HPTS, encoding="utf-8")
    (folder / "story.yaml").write_text(THIRDS_STORY.replace("HEADING", str(heading)),
                                       encoding="utf-8")
    out = tmp_path / "run"
    Engine(load_story(folder / "story.yaml"), bodies=False).run(out)
    rp = Replay(out)
    try:
        k = len(rp.rec) - 1
        sides = []
        for cam in ("cam_l", "cam_r"):
            u, look = face_and_gaze(rp, "ana", cam, k)
            assert abs(look) > 0.01, (cam, look)
            third = 1 / 3 if look > 0 else 2 / 3
            assert abs(u - third) <= 0.02, (cam, u, look)
            sides.append(third)
        assert sides[0] != sides[1]  # the two sides of her face: the two thirds
    finally:
        rp.world.close()
