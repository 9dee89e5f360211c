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


def settled_frames(rec: Recording, precision: float = 0.015):
    """(tick, camera, subject, size, angle) of the last state of every shot task at
    which it was converged (done, and its image error below ``precision`` at that
    very tick -- a walking subject's framing is checked while it walks).  A camera's
    task at a tick is its latest started one (on the tick of a switch the table also
    lists the one it replaced)."""
    best: dict[tuple, int] = {}
    for k in range(len(rec)):
        now: dict[str, tuple] = {}
        for key, t in rec.meta_at(k)["tasks"].items():
            if t["primitive"] == "shot" and t["status"] in ("running", "done"):
                started = float(key.rsplit("@", 1)[1])
                if t["agent"] not in now or started > now[t["agent"]][0]:
                    now[t["agent"]] = (started, key, t)
        for cam, (_s, key, t) in now.items():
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
    rec = Recording.open(gallery / "recording")
    frames = settled_frames(rec)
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
    # every size on the standing actor from both cameras (two distances), on the
    # walking actor, and the high and low angles
    for cam, subject in (("cam_wide", "ana"), ("cam_tele", "ana"), ("cam_walk", "ben")):
        for size in F.SIZE_ORDER:
            assert (cam, subject, size, "eye") in seen, (cam, size)
    for angle in ("high", "low"):
        assert ("cam_wide", "ana", "medium", angle) in seen
    # the walking actor was checked while walking (all sizes up to full)
    speed = rec.signal("ben.speed")[:, 0]
    walking = {size for k, cam, _s, size, _a in frames if cam == "cam_walk" and speed[k] > 0.3}
    assert set(F.SIZE_ORDER[:6]) <= walking, walking
    print(f"worst line error {100 * worst:.2f} % of the frame height over {len(frames)} shots")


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
    ('shot(cam, "ana", "huge")', "unknown shot size 'huge'"),
    ('shot(cam, "floor", "close")', "shot subject must be an actor"),
    ('shot(cam, "ana", "close", "sideways")', "unknown shot angle 'sideways'"),
    ('two_shot(cam, "ana", "ana")', "two_shot needs two different actors"),
    ('blend_to("cam_nope", 1.0)', "unknown camera 'cam_nope'"),
    ('blend_to(cam, -1.0)', "blend_to duration must be a positive number"),
    ('cut_to(cam, 3)', "cut_to force must be true or false"),
    ('over_shoulder(cam, "ana", "ben", "huge")', "unknown shot size 'huge'"),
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
