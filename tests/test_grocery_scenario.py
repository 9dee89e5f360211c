"""The night grocery played for real: scenes, endings, the phone at any moment."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from director.engine import Engine
from director.scenario_report import report_fields, scenario_path
from director.story import load_story

ROOT = Path(__file__).resolve().parents[1]
STORY = ROOT / "stories" / "night_grocery" / "story.yaml"


@pytest.fixture(scope="module")
def story():
    return load_story(STORY)


def _play(story, folder=None, **kw):
    eng = Engine(story, bodies=False, **kw)
    if folder is not None:
        eng.run(folder)
        return eng, None
    ticks = [eng.step() for _ in range(eng.n_ticks)]
    return eng, ticks


def _events(ticks, name):
    return [(t.time, e["args"]) for t in ticks for e in t.events if e["name"] == name]


@pytest.fixture(scope="module")
def default_run(story, tmp_path_factory):
    folder = tmp_path_factory.mktemp("default")
    _play(story, folder)
    return folder


#: the mistress's ring: on the chat's last line ("A baby!"), the latest ring that still
#: calls Jean to the phone -- the story's longest path (before: 115 s cut it in Searches)
MISTRESS_RING = 74.0


def _demo_ring() -> float:
    """The ring time of `make demo` (the README's main command), read off the Makefile."""
    import re

    m = re.search(r"night_grocery --event phone_ring@([0-9.]+)", (ROOT / "Makefile").read_text())
    assert m, "make demo rings the phone at a fixed time"
    return float(m.group(1))


@pytest.fixture(scope="module")
def mistress_run(story, tmp_path_factory):
    folder = tmp_path_factory.mktemp("mistress")
    _play(story, folder, params={"mistress": True, "sara_pregnant": True},
          user_events=[(MISTRESS_RING, "phone_ring")])
    return folder


@pytest.fixture(scope="module")
def demo_run(story, tmp_path_factory):
    folder = tmp_path_factory.mktemp("demo")
    _play(story, folder, user_events=[(_demo_ring(), "phone_ring")])
    return folder


def test_the_default_story_plays_every_scene_to_its_ending(default_run):
    p = scenario_path(default_run)
    assert p["scenes"] == ["credits", "shop_walk", "shop_talk", "ellipsis", "home_chat",
                           "thanks"]
    assert p["ending"] == "family"  # Sara is pregnant by default, nobody called
    assert report_fields(default_run) == {"scenes": p["scenes"], "ending": "family"}
    srt = (default_run / "trace.jsonl").read_text()
    assert '"line"' in srt and "I'm expecting a baby." in srt


def test_the_mistress_calling_at_home_changes_the_ending(mistress_run, default_run):
    p = scenario_path(mistress_run)
    assert p["scenes"][:5] == ["credits", "shop_walk", "shop_talk", "ellipsis", "home_chat"]
    assert "home_phone" in p["scenes"] and "after_call" in p["scenes"]
    assert p["scenes"][-1] == "thanks"  # the story reached its end within the run
    assert p["ending"] == "doubt" != scenario_path(default_run)["ending"]
    text = (mistress_run / "trace.jsonl").read_text()
    assert "You said you'd leave her." in text and "Who was that, Jean?" in text


def test_jean_carries_the_cookies_to_the_counter(story, tmp_path):
    # he comes in by the door, walks from the shelf at 14 s and puts them down at the
    # till by 22.8 s
    eng, ticks = _play(story, duration=23.0)
    cookies = eng.world.objects["cookies"]
    start = np.array([-10.27, 0.4])
    end = cookies.pose[:2, 3]
    # moved from the shelf to the counter top, where Jean put them down
    assert np.linalg.norm(end - start) > 2.5
    c = eng.world.objects["counter_top"].aabb()
    assert c.lo[0] <= end[0] <= c.hi[0] and c.lo[1] <= end[1] <= c.hi[1]
    assert abs(cookies.aabb().lo[2] - c.hi[2]) < 0.03  # resting on it, not in the air
    # and Jean walked round the isle shelf, never through it
    shelf = eng.world.objects["shelf_isle"].aabb()
    h = eng.actors["jean"].h
    ix, iz = h.q_index("root_x"), h.q_index("root_z")
    for t in ticks:
        q = t.joints["jean"]
        x, y = q[ix], -q[iz]
        assert not (shelf.lo[0] < x < shelf.hi[0] and shelf.lo[1] < y < shelf.hi[1])


PHONE_CAMERA = {"credits": "cam_phone", "shop_walk": "cam_dlg_side",
                "shop_talk": "cam_dlg_side", "ellipsis": "cam_phone"}


@pytest.mark.parametrize("at", sorted(np.random.default_rng(2003).uniform(1.0, 38.0, 3)
                                      .round(2).tolist()) + [2.0])
def test_the_phone_preempts_the_current_shot_within_one_tick(story, at):
    eng = Engine(story, bodies=False, duration=min(story.duration, at + 3.0),
                 user_events=[(at, "phone_ring")])
    ticks = [eng.step() for _ in range(eng.n_ticks)]
    scenes = [(t, a[0]) for t, a in _events(ticks, "scene")]
    current = [s for t, s in scenes if t <= at][-1]
    k = next(i for i, t in enumerate(ticks) if t.time >= at - 1e-9)
    before, now = ticks[k - 1].live_camera, ticks[k].live_camera
    assert now == PHONE_CAMERA[current], (at, current, before, now)
    # the phone's behaviour holds the viewpoint from that tick on (the shot is its own
    # -- a cut, or the same camera turned to Sara when the ring comes during the side
    # two-shot of the till, which is also the shop's phone camera)
    holder = ticks[k].resources.get("viewpoint") or ""
    assert holder.startswith("PhoneCamera"), (at, holder)
    assert not (ticks[k - 1].resources.get("viewpoint") or "").startswith("PhoneCamera")
    assert before != now or before == "cam_dlg_side"
    # the scene adapts: Sara answers the shop phone, or the call is missed at home
    after = [s for t, s in scenes if t >= at - 1e-9]
    assert after and after[0] in ("shop_phone", "missed_call")
    assert math.isclose(ticks[k].time, math.ceil(at / story.dt - 1e-9) * story.dt)


def test_director_report_json_gives_the_scenes_and_the_ending(default_run, mistress_run):
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    outs = {}
    for name, run in (("default", default_run), ("mistress", mistress_run)):
        r = subprocess.run([sys.executable, "-m", "director.cli", "report", str(run), "--json"],
                           capture_output=True, text=True, env=env, timeout=600)
        assert r.returncode == 0, r.stderr
        outs[name] = json.loads(r.stdout.strip().splitlines()[-1])
    assert outs["default"]["scenes"][0] == "credits" and outs["default"]["ending"] == "family"
    assert outs["mistress"]["ending"] == "doubt"
    assert "shot_length_s" in outs["default"]  # the film report's figures are there too


def test_the_film_ends_five_seconds_into_the_thanks_panel(default_run, story):
    import json

    from director.recording import Recording

    ends = [json.loads(line)["t"] for line in (default_run / "trace.jsonl").open()
            if '"the_end"' in line]
    assert ends, "the scenario emits the_end on its thanks panel"
    last = Recording.open(default_run / "recording").times[-1]
    # film.end_on: the run stops end_hold (5 s) after it, not at the story's 115 s
    assert last + story.dt == pytest.approx(ends[0] + 5.0, abs=story.dt + 1e-9)
    assert last < story.duration - 10.0


# -------------------------------------------------------------- the film, as watched


def _replay(folder):
    import os

    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    from director.replay import Replay

    return Replay(folder)


def test_the_over_the_shoulder_shots_show_a_sliver_of_shoulder(default_run):
    """Arijon's over-the-shoulder shot: the near actor's back is a sliver at one edge
    (at most a quarter of the frame's pixels, within a third of its width from that
    edge) and the far actor's face is on the other third (rendered eyeballs, 3 % of the
    width).  Before: Jean's blue back filled 33-35 % of the frame, 63 % of its width.
    The width is measured above the bottom fifth of the frame: since the camera tilts to
    put the speaker's eyes on the upper third (tests/test_film_headroom.py), a seated
    near actor's knees enter the bottom corner (jean's thigh, rows 0.84-1.00, to 0.375
    of the width in the living room), the foreground a film keeps."""
    import sys

    sys.path.insert(0, str(ROOT / "tests"))
    from helpers import actor_coverage, face_and_gaze

    from director.report import analyse

    shots = [s for s in analyse(default_run)["shots"] if s.get("primitive") == "over_shoulder"]
    # at the till and, over the drink, in the living room
    assert {"cam_dlg_jean", "cam_dlg_sara"} <= {s["camera"] for s in shots}
    rp = _replay(default_run)
    try:
        for s in shots:
            far = s["subject"]
            near = "jean" if far == "sara" else "sara"
            k = rp.index_at(s["end"] - 0.1)
            area, span = actor_coverage(rp, near, s["camera"], k, above=0.8)
            assert 0.0 < area <= 0.25 and span <= 1 / 3, (s, area, span)
            u, _look = face_and_gaze(rp, far, s["camera"], k)
            assert min(abs(u - 1 / 3), abs(u - 2 / 3)) <= 0.03, (s, u)
    finally:
        rp.world.close()


def _scene_time(folder, state):
    import json

    for line in (folder / "trace.jsonl").open():
        r = json.loads(line)
        if r.get("machine", "").startswith("Scenario") and r.get("to") == state:
            return float(r["t"])
    raise AssertionError(f"the scenario never entered {state}")


def test_the_phone_shot_at_home_frames_jean_from_the_ring_on(mistress_run):
    """The phone rings at 74 s during the chat: the phone camera's shot is about the one
    who answers -- Jean is in its frame from the first tick (before: the first 2 s and
    more showed only the telephone)."""
    from director import render as R

    rp = _replay(mistress_run)
    try:
        k0 = rp.index_at(MISTRESS_RING)
        assert rp.rec.live_cameras()[k0] == "cam_phone"
        for k in range(k0, k0 + int(round(3.5 / rp.rec.dt)), 5):
            if rp.rec.live_cameras()[k] != "cam_phone":
                continue
            rp.set_tick(k)
            cam = rp.world.cameras["cam_phone"]
            ids = R.item_buffer(rp.world, "cam_phone", cam.width, cam.height)
            head = rp.world.objects["jean/middle_head_0"].id
            assert np.count_nonzero(ids == head) > 100, rp.rec.times[k]
    finally:
        rp.world.close()


def test_the_handset_goes_back_on_its_base_after_the_call(mistress_run, story):
    """Hung up, the handset lies on the telephone as it lay before the call (within
    1 cm, level): not on the floor, nor askew on the base's edge (before: 13 cm off,
    tilted, half over the edge)."""
    from director.recording import Recording

    rec = Recording.open(mistress_run / "recording")
    P = rec.pose("handset")
    t_back = _scene_time(mistress_run, "Back")
    k = rec.index_at(t_back + 1.0)
    rest = P[0]
    assert np.linalg.norm(P[k, :3, 3] - rest[:3, 3]) < 0.01, P[k, :3, 3]
    assert np.allclose(P[k, :3, :3], rest[:3, :3], atol=1e-6)
    # in between, it was at Jean's ear: the call really happened
    k_call = rec.index_at(_scene_time(mistress_run, "OnThePhone") + 2.0)
    assert P[k_call, 2, 3] > 1.4


def test_jean_and_sara_look_down_with_eyes_and_neck_not_folded_in_two(
        default_run, mistress_run, story):
    """Issue 10: at the shelf, the counter, the sofa and the telephone, the head pitches
    at most 41 deg down (but for a moment's glance at the hand) and the trunk bends at
    most 9 deg forward (the gaze's rest
    posture keeps it near upright: over the shop's search and the call, 5 deg at most on
    the median); the eyes take the rest of a look down.  Before: Jean's head 52-65 deg
    down, his trunk at its 12 deg limit.  And the gaze still reaches what the hand
    takes: the cookies are picked (test above) and the handset (the gaze error under
    2 deg while Jean takes it)."""
    from director.humanoid_agent import actor_humanoid
    from director.recording import Recording
    from servo.humanoid.posture import posture_series

    for run in (default_run, mistress_run):
        rec = Recording.open(run / "recording")
        t = np.asarray(rec.times)
        for name in ("jean", "sara"):
            h = actor_humanoid(next(a for a in story.actors if a.name == name))
            s = posture_series(h, rec.joints(name))
            # (a glance at the hand taking the glass off the sideboard, 64 deg below the
            # eyes, may take the neck to its 45 deg for a moment: at most 0.5 s above 41)
            hp = s["head_pitch"]
            assert hp.max() <= 55.0, (run, name, hp.max())
            assert np.sum(hp > 41.0) * story.dt <= 0.5, (run, name, t[hp > 41.0])
            assert s["trunk_flexion"].max() <= 9.0, (run, name, s["trunk_flexion"].max())
        h = actor_humanoid(next(a for a in story.actors if a.name == "jean"))
        s = posture_series(h, rec.joints("jean"))
        scenes = ["ShopWalk", "TakeCookies"] + (["TakeHandset", "OnThePhone"]
                                                if run == mistress_run else [])
        for scene in scenes:
            t0 = _scene_time(run, scene)
            w = (t >= t0) & (t < t0 + 3.0)
            assert np.median(s["trunk_flexion"][w]) <= 5.0, (scene, s["trunk_flexion"][w])
    rec = Recording.open(mistress_run / "recording")
    err = rec.signal("jean.gaze_error")
    t0, t1 = _scene_time(mistress_run, "TakeHandset"), _scene_time(mistress_run, "OnThePhone")
    window = err[rec.index_at(t0):rec.index_at(t1) + 1]
    assert np.nanmin(window) < math.tan(math.radians(2.0))


def test_jean_takes_his_glass_off_the_sideboard_and_holds_it_at_the_toast(default_run, story):
    """Issue 10 (audit, session 5): the glass on the sideboard was at the edge of the
    stretched arm once the trunk kept upright (the posture merge): the reach stalled
    8 cm short, gave up, and "To us." was said empty-handed.  Now Jean takes it: it
    leaves the sideboard and is in his right hand (within 12 cm of the hand frame) on
    the toast, he seated on the sofa."""
    import pinocchio as pin

    from director.humanoid_agent import SOLE_BELOW_FOOT_FRAME, actor_humanoid
    from director.recording import Recording
    from director.world import H2W_R
    from servo.humanoid.locomotion import Locomotion

    rec = Recording.open(default_run / "recording")
    P = rec.pose("glass_jean")
    start = P[0, :3, 3]
    side = next(o for o in story.scene.objects if o.name == "sideboard")
    assert abs(start[2] - 0.06 - (side.position[2] + side.size[2] / 2)) < 1e-6
    k = rec.index_at(_scene_time(default_run, "Toast") + 1.0)
    glass = P[k, :3, 3]
    assert np.linalg.norm(glass - start) > 0.5, glass  # off the sideboard
    h = actor_humanoid(next(a for a in story.actors if a.name == "jean"))
    q = np.asarray(rec.joints("jean")[k], dtype=float)
    data = h.model.createData()
    pin.forwardKinematics(h.model, data, q)
    pin.updateFramePlacements(h.model, data)
    # model frame -> world: HumanoidAgent.to_world (soles on z = 0)
    ground = -Locomotion(h).ground + SOLE_BELOW_FOOT_FRAME * h.scale
    hand = H2W_R @ data.oMf[h.model.getFrameId("right_hand")].translation + [0, 0, ground]
    assert np.linalg.norm(glass - hand) < 0.12, (glass, hand)


def test_make_demo_tells_the_readme_story_and_the_ring_is_seen_and_subtitled(demo_run, story):
    """Audit (session 5): `make demo` rang at 58 s, while Jean was still walking to the
    sofa: no chat, no news, ending quiet_evening, and the ring invisible (the hall camera
    on Jean before and after, no subtitle).  The demo's ring now comes after Sara's news:
    the chat, the phone rings (a cut, "[the phone rings]" in film.srt at its time), Jean
    answers his mother and tells her; ending good_news."""
    from director.recording import Recording
    from director.subtitles import Subtitles

    ring = _demo_ring()
    p = scenario_path(demo_run)
    assert p["scenes"] == ["credits", "shop_walk", "shop_talk", "ellipsis", "home_chat",
                           "home_phone", "after_call", "thanks"]
    assert p["ending"] == "good_news"
    subs = Subtitles.from_run(demo_run)
    said = [(c.start, c.text) for c in subs.cues if c.speaker != "sound"]
    news = next(t for t, text in said if "expecting a baby" in text)
    assert news < ring  # Sara told him before the phone rang
    assert any("grandmother" in text for t, text in said if t > ring)
    rings = [c for c in subs.cues if c.speaker == "sound"]
    assert len(rings) == 1 and abs(rings[0].start - ring) <= story.dt + 1e-9
    assert rings[0].label() == "[the phone rings]" and rings[0].end - rings[0].start >= 2.0
    assert "[the phone rings]" in subs.srt()
    # and seen: the film cuts to the hall camera on the ring's tick
    rec = Recording.open(demo_run / "recording")
    cams = rec.live_cameras()
    k = rec.index_at(ring)
    assert cams[k] == "cam_phone" != cams[k - 1]


def test_a_late_ring_with_the_mistress_still_reaches_the_thanks_and_the_end(mistress_run,
                                                                            story):
    """Audit (session 5): the mistress ringing on the chat's last line (73.5 s) ran the
    story past its 115 s: the film stopped in Searches, no thanks panel, no the_end."""
    import json

    from director.recording import Recording

    p = scenario_path(mistress_run)
    assert p["scenes"][-1] == "thanks" and p["ending"] == "doubt"
    ends = [json.loads(line)["t"] for line in (mistress_run / "trace.jsonl").open()
            if '"the_end"' in line]
    assert ends
    last = Recording.open(mistress_run / "recording").times[-1]
    assert last + story.dt == pytest.approx(ends[0] + 5.0, abs=story.dt + 1e-9)
    assert last < story.duration - 5.0  # room to spare


def test_sara_listening_to_the_call_is_seen(mistress_run):
    """Audit (session 5): the "Sara listens" shot of the home call was cam_living_a,
    low behind the sofa: 3 s of table top and red sofa, Sara a few pixels tall.  Now a
    medium shot of her (the framing servo places the camera): her head is a face on
    screen (item buffer of the live camera, from the recording) every 0.2 s of the shot."""
    import json

    from director import render as R

    spans, t0 = [], None
    for line in (mistress_run / "trace.jsonl").open():
        r = json.loads(line)
        if r.get("machine", "").startswith("PhoneCamera") and "to" in r:
            if r["to"] == "SaraListens":
                t0 = r["t"]
            elif t0 is not None:
                spans.append((t0, r["t"]))
                t0 = None
    assert spans, "the call lasts long enough for a shot of Sara listening"
    rp = _replay(mistress_run)
    try:
        head = rp.world.objects["sara/middle_head_0"].id
        n = 0
        for a, b in spans:
            for k in range(rp.index_at(a) + 1, rp.index_at(b), 5):
                cam = rp.rec.live_cameras()[k]
                assert cam == "cam_living_a", (rp.rec.times[k], cam)
                rp.set_tick(k)
                c = rp.world.cameras[cam]
                ids = R.item_buffer(rp.world, cam, c.width, c.height)
                px = np.count_nonzero(ids == head)
                assert px > 0.002 * ids.size, (rp.rec.times[k], px)
                n += 1
        assert n >= 5
    finally:
        rp.world.close()


def test_a_ring_once_the_ending_is_decided_is_heard_not_answered(story, default_run):
    """Audit (session 5): a ring after the chat cut to the phone for 3 s while nobody
    reacted, and on the thanks panel to the phone in the empty house.  Now: during the
    toast Jean lets it ring (a line), the camera stays; on the thanks panel (80 s) the
    film does not cut away from the panel."""
    toast = _scene_time(default_run, "Toast") + 1.0
    thanks = _scene_time(default_run, "Thanks")
    assert thanks < 80.0
    # (stepped to the film's end: thanks + end_hold; the run itself stops there)
    eng = Engine(story, bodies=False, duration=thanks + story.film.end_hold,
                 user_events=[(toast, "phone_ring"), (80.0, "phone_ring")])
    ticks = [eng.step() for _ in range(eng.n_ticks)]
    assert ticks[-1].time >= 82.0
    scenes = [a[0] for _, a in _events(ticks, "scene")]
    assert scenes[-1] == "thanks" and "home_phone" not in scenes
    cams = [(t.time, t.live_camera) for t in ticks]
    assert all(c != "cam_phone" for t, c in cams if t >= toast - 1e-9), cams
    assert all(c == "cam_titles" for t, c in cams if t >= thanks + 0.2)
    lines = [a[1] for t, a in _events(ticks, "line") if t > toast]
    assert any("Let it ring" in text for text in lines), lines
    rings = [t for t, a in _events(ticks, "sound")]
    assert len(rings) == 1 and rings[0] == pytest.approx(toast, abs=2 * story.dt)


def test_an_early_shop_call_is_not_talked_over(story):
    """Audit (session 5): a ring at 20 s (Jean still on his way to the till): Sara's
    phone line was cut after 2.8 s by Jean's "Good evening".  Jean now waits for her to
    hang up."""
    eng = Engine(story, bodies=False, duration=34.0, user_events=[(20.0, "phone_ring")])
    ticks = [eng.step() for _ in range(eng.n_ticks)]
    lines = _events(ticks, "line")
    phone = next((t, a) for t, a in lines if "Night grocery" in a[1])
    greet = next(t for t, a in lines if a[1].startswith("Good evening"))
    assert greet >= phone[0] + phone[1][4] - 1e-9, (phone, greet)
    assert not any(n == "line_end" for t in ticks for n in [e["name"] for e in t.events]
                   if phone[0] < t.time < greet)


def test_a_ring_that_cuts_the_chat_short_leaves_unsaid_what_was_not_said(story, tmp_path):
    """Audit (session 5): the Ink player ran a knot's ``~ told_baby = true`` as the knot
    started, so a ring at 66 s, before Sara had said it, had Jean tell his mother "you're
    going to be a grandmother" of a baby he had not heard of (ending good_news).  A
    knot's variables now change as its lines are said: the call comes before the news,
    Jean says nothing of a baby on the phone, Sara tells him after the call (family)."""
    from director.subtitles import Subtitles

    folder = tmp_path / "r66"
    _play(story, folder, user_events=[(66.0, "phone_ring")])
    p = scenario_path(folder)
    assert p["scenes"][-3:] == ["home_phone", "after_call", "thanks"]
    said = [(c.start, c.text) for c in Subtitles.from_run(folder).cues
            if c.speaker != "sound"]
    assert not any("grandmother" in text for _t, text in said)
    news = [t for t, text in said if "expecting a baby" in text]
    assert len(news) == 1 and news[0] > 66.0 + 10.0  # told after the call
    assert p["ending"] == "family"
