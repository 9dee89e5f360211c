"""The first stories on the real stack (Pinocchio human, pyrender through EGL): the
museum (Fig 4.4, a visitor, a follow camera taking the viewpoint, resume) and the
pillar (pursuit with occlusion avoidance); replay renders every view."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from director.engine import Engine
from director.render import item_buffer
from director.replay import Replay
from director.story import load_story
from director.video import read_video

ROOT = Path(__file__).resolve().parents[1]
MUSEUM = ROOT / "stories" / "museum" / "story.yaml"
PILLAR = ROOT / "stories" / "pillar" / "story.yaml"
PAINTINGS = ["lilies", "sunflowers", "dancers", "pearl"]


@pytest.fixture(scope="module")
def museum(tmp_path_factory):
    folder = tmp_path_factory.mktemp("museum")
    Engine(load_story(MUSEUM)).run(folder)
    rp = Replay(folder)
    yield folder, rp
    rp.world.close()


def _shots(rp):
    """(start time, painting, statuses over time) of every painting shot of the two
    painting cameras."""
    shots = {}
    for i in range(len(rp.rec)):
        for key, t in rp.rec.meta_at(i)["tasks"].items():
            if t["agent"] in ("cam_room", "cam_room2") and t["primitive"] == "look_at_painting":
                shots.setdefault(key, (rp.rec.times[i], t["args"][0], []))[2].append(
                    t["status"])
    return sorted(shots.values(), key=lambda s: s[0])


def _live_painting(rec, i):
    cam = rec.live_cameras()[i]
    return next((t["args"][0] for t in rec.meta_at(i)["tasks"].values()
                 if t["agent"] == cam and t["primitive"] == "look_at_painting"), None)


def test_museum_fig_4_4_is_interrupted_by_the_follow_camera_and_resumes_the_same_painting(
        museum):
    """The museum's paintings filmed by two cameras taking turns (FilmPaintings, after
    Fig 4.4); the follow camera interrupts them when the visitor enters the zone; the
    cut waits until the live shot is film.min_shot long (issue 8); then the painting
    film resumes the very painting it had left."""
    _, rp = museum
    rec = rp.rec
    lives = rec.live_cameras()
    holders = [rec.meta_at(i)["resources"].get("viewpoint") for i in range(len(rec))]
    # the zone event, then the follow camera is live and holds the viewpoint
    zone_t = next(rec.times[i] for i in range(len(rec))
                  if any(e["name"] == "visitor_in_zone" for e in rec.meta_at(i)["events"]))
    i_zone = rec.index_at(zone_t)
    follow = [i for i, c in enumerate(lives) if c == "cam_follow"]
    wait = round(rp.story.film.min_shot / rec.dt)  # the cut waits at most min_shot
    assert follow and follow[0] - i_zone <= wait + 2
    held = [i for i in follow if (holders[i] or "").startswith("FollowVisitor")]
    assert held == follow[: len(held)] and len(follow) - len(held) <= 1  # then released
    # the painting film waited while the follow camera was live ...
    states = [rec.meta_at(i)["machines"]["FilmPaintings#1"] for i in follow]
    assert set(states) == {"Wait"}
    # ... for the follow behaviour's 8 s (less the delayed cut), then it is live again
    assert 8.0 - rp.story.film.min_shot - 0.05 < len(held) * rec.dt < 8.05
    assert lives[follow[-1] + 1] in ("cam_room", "cam_room2")
    # resumes the very painting it had left
    assert _live_painting(rec, follow[0] - 1) == _live_painting(rec, follow[-1] + 1)
    # every painting observed, in order, each shot done
    shots = _shots(rp)
    done = [s[1] for s in shots if s[2][-1] == "done"]
    assert [p for k, p in enumerate(done) if k == 0 or done[k - 1] != p] == PAINTINGS
    # after the last painting (pushed in on) the film ends on the visitor
    assert rec.meta_at(len(rec) - 1)["machines"]["FilmPaintings#1"] == "Visitor"


def test_museum_visitor_walks_to_each_stop_and_looks_at_its_painting(museum):
    _, rp = museum
    rec = rp.rec
    q = rec.joints("visitor")
    assert q.shape == (len(rec), 42) and np.all(np.isfinite(q))
    feet = np.column_stack([q[:, 0], -q[:, 2]])
    stops = [(-1.9, 3.0), (1.5, 3.0), (4.6, 0.5)]
    for s in stops:  # the visitor reached every stop (within the walk's 25 cm)
        assert np.min(np.linalg.norm(feet - s, axis=1)) < 0.3
    looks = {}
    for i in range(len(rec)):
        for t in rec.meta_at(i)["tasks"].values():
            if t["agent"] == "visitor" and t["primitive"] == "look_at_painting":
                looks.setdefault(t["args"][0], set()).add(t["status"])
    assert set(looks) == {"lilies", "sunflowers", "dancers"}
    assert all("done" in v for v in looks.values())
    lids = rec.eyelids("visitor")
    assert lids[:, 0].min() < 0.3 and lids[:, 0].max() == 1.0  # it blinked
    speed = rec.signal("visitor.speed")[:, 0]
    assert 0.5 < speed.max() < 1.3  # a walking pace


def test_museum_cut_shows_the_live_painting_where_the_servo_put_it(museum):
    """When a painting shot is done, the painting fills the image region given by
    the desired corner features (item buffer), with the painting's own colours."""
    _, rp = museum
    rec = rp.rec
    w, h = 320, 180
    for name in ("lilies", "dancers"):
        # a done shot of the painting while its camera (cam_room) is live
        i = next(i for i in range(len(rec)) for t in rec.meta_at(i)["tasks"].values()
                 if t["agent"] == "cam_room" and t["args"][:1] == [name]
                 and t["status"] == "done" and rec.live_cameras()[i] == "cam_room")
        task = next(t for t in rec.meta_at(i)["tasks"].values()
                    if t["agent"] == "cam_room" and t["args"][:1] == [name])
        rgb = rp.frame("cut", i, (w, h))
        ids = item_buffer(rp.world, "cam_room", w, h)
        mask = ids == rp.world.objects[name].id
        ys, xs = np.nonzero(mask)
        des = np.array(task["desired"]) * (w / 640)
        assert abs(xs.min() - des[:, 0].min()) <= 2 and abs(xs.max() + 1 - des[:, 0].max()) <= 2
        assert abs(ys.min() - des[:, 1].min()) <= 2 and abs(ys.max() + 1 - des[:, 1].max()) <= 2
        img = rp.world.objects[name].shape.image.reshape(-1, 3).mean(axis=0)
        seen = rgb[mask].reshape(-1, 3).mean(axis=0)
        assert np.argmax(seen) == np.argmax(img)  # its dominant colour is the painting's


def test_museum_cut_back_shows_a_settled_shot_of_the_painting_left(museum):
    """The painting camera is not live while the follow camera holds the viewpoint,
    but it keeps servoing the shot it was interrupted in (seed 5.2.2.2): the first
    frame after the cut back already shows that painting where its shot wants it
    (the item buffer's painting region on the desired corners, within 2 px at
    320x180), not a camera swinging past an empty wall."""
    _, rp = museum
    rec = rp.rec
    lives = rec.live_cameras()
    i = next(k for k in range(1, len(rec)) if lives[k - 1] == "cam_follow"
             and lives[k] in ("cam_room", "cam_room2"))
    cam = lives[i]
    shot = next(t for t in rec.meta_at(i - 1)["tasks"].values()
                if t["agent"] == cam and t["primitive"] == "look_at_painting")
    name = shot["args"][0]
    w, h = 320, 180
    rp.frame("cut", i, (w, h))
    ids = item_buffer(rp.world, cam, w, h)
    ys, xs = np.nonzero(ids == rp.world.objects[name].id)
    assert xs.size > 0.05 * w * h  # the painting fills a good part of the frame
    des = np.array(shot["desired"]) * (w / 640)
    assert abs(xs.min() - des[:, 0].min()) <= 2 and abs(xs.max() + 1 - des[:, 0].max()) <= 2
    assert abs(ys.min() - des[:, 1].min()) <= 2 and abs(ys.max() + 1 - des[:, 1].max()) <= 2
    # and the camera is still: no swing after the cut
    tw = rec.signal(f"{cam}.twist")[i:i + 5]
    assert np.abs(tw).max() < 0.05


def test_replay_renders_every_view(museum, tmp_path):
    folder, rp = museum
    size = (160, 90)
    views = {"cut": tmp_path / "cut.mp4", "camera:cam_follow": tmp_path / "follow.gif",
             "top": tmp_path / "top", "eyes:visitor": tmp_path / "eyes.mp4"}
    for view, out in views.items():
        n = rp.render(view, out, size, fps=2, end=30.0, overlay=view.startswith("camera"))
        frames = read_video(out)
        assert n == 60 and len(frames) == 60
        assert frames[0].shape == (90, 160, 3)
        assert np.std(frames[-1]) > 5  # not a blank frame
    top = read_video(views["top"])[-1]
    yellow = (top[..., 0] > 200) & (top[..., 1] > 180) & (top[..., 2] < 100)
    assert yellow.sum() > 20  # the live camera's trajectory / view volume
    sheet = rp.contact_sheet(tmp_path / "sheet.png")
    from PIL import Image

    assert Image.open(sheet).size == (4 * 320, 3 * 196)
    from director.plots import write_plots

    for p in write_plots(rp.rec, tmp_path / "plots"):
        assert p.stat().st_size > 10_000


def test_pillar_pursuit_avoids_the_occlusions_the_plain_pursuit_suffers():
    engine = Engine(load_story(PILLAR), duration=14.0)
    blocked = {"cam_main": 0, "cam_witness": 0}
    n = 0
    w = engine.world
    for k in range(engine.n_ticks):
        engine.step()
        if k > 50 and k % 3 == 0:  # after the cameras settled on the ball
            n += 1
            ball = w.objects["ball"].position
            for c in blocked:
                if not w.line_of_sight(w.cameras[c].pose[:3, 3], ball, ignore=("ball",)):
                    blocked[c] += 1
    assert blocked["cam_main"] == 0
    assert blocked["cam_witness"] / n > 0.05  # the pillar does get in the way
    # the ball stayed centred in the main camera (pursuit error small)
    assert engine.cameras["cam_main"].task.report.error < 0.05


def test_the_eyelids_are_seen_closing_in_a_blink(museum):
    from director.world import Camera
    from servo.se3 import look_at_pose

    _, rp = museum
    lids = rp.rec.eyelids("visitor")[:, 0]
    shut = int(np.argmin(lids))
    opened = next(i for i in range(shut, len(lids)) if lids[i] == 1.0)
    ids = {rp.world.objects[f"visitor/eye_{s}"].id for s in "lr"}
    seen = []
    for i in (opened, shut):
        rp.set_tick(i)
        e = rp.eyes_camera("visitor", i, 160, 120).pose
        pose, _ = look_at_pose(e[:3, 3] + 0.6 * e[:3, 2], e[:3, 3])  # in front of the face
        buf = item_buffer(rp.world, Camera("close", pose, fov=30, width=160, height=120))
        seen.append(int(np.isin(buf, list(ids)).sum()))
    assert lids[shut] < 0.1
    assert seen[0] > 30 and seen[1] < seen[0] / 4  # open eyes: two balls; shut: slits
