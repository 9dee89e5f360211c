"""The conversational agent: face boxes (stream or Haar detector) drive the avatar's gaze."""

from __future__ import annotations

import io
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

from director.engine import Engine
from director.face_input import (
    FaceBox,
    FaceCamera,
    FaceInputError,
    FaceTrack,
    StdinBoxes,
    detect_faces,
    read_boxes,
    write_face_video,
)
from director.story import load_story

ROOT = Path(__file__).resolve().parents[1]
STORY = ROOT / "stories" / "conversation" / "story.yaml"


def test_stream_lines_are_checked_with_file_and_line(tmp_path):
    f = tmp_path / "faces.jsonl"
    f.write_text('{"t": 0.0, "x": 1, "y": 2, "w": 96, "h": 96}\n\n# comment\n'
                 '{"t": 0.1, "x": 1, "y": 2, "w": -3, "h": 96}\n')
    with pytest.raises(FaceInputError,
                       match="faces.jsonl:4: the box's \"w\" and \"h\" must be > 0"):
        read_boxes(f)
    f.write_text('{"t": 0.5, "x": 1, "y": 2, "w": 9, "h": 9}\n'
                 '{"t": 0.2, "x": 1, "y": 2, "w": 9, "h": 9}\n')
    with pytest.raises(FaceInputError, match="faces.jsonl:2: time 0.2 s goes back"):
        read_boxes(f)
    f.write_text('{"t": "soon"}\n')
    with pytest.raises(FaceInputError, match="faces.jsonl:1: \"t\" must be a finite number"):
        read_boxes(f)


def test_distance_from_the_box_size_and_direction_from_its_centre():
    cam = FaceCamera(640, 480, 60.0)
    f = 240 / math.tan(math.radians(30))
    near = cam.to_camera(FaceBox(0, 272 - 96, 240 - 96, 192, 192))
    far = cam.to_camera(FaceBox(0, 320 - 24, 240 - 24, 48, 48))
    assert near[2] == pytest.approx(f * 0.15 / 192) and far[2] == pytest.approx(4 * near[2])
    assert near[0] == pytest.approx(-48 * near[2] / f)  # centre at u = 272: left of centre
    left = cam.to_camera(FaceBox(0, 10, 200, 80, 80))
    assert left[0] < 0 and abs(left[1]) < 0.1
    # the intrinsics are a servo.camera.CameraParameters, the former focal to the bit
    assert cam.focal == 0.5 * 480 / math.tan(math.radians(60.0) / 2.0) == cam.params.py
    assert (cam.params.u0, cam.params.v0) == (320, 240)


def test_the_track_reacts_on_the_first_tick_and_stays_smooth_at_25fps_from_10hz():
    cam = FaceCamera(640, 480, 60.0)
    boxes = [FaceBox(0.1 * k, 100 + (400 if k % 10 >= 5 else 0), 200, 96, 96) for k in range(40)]
    track = FaceTrack(cam, boxes)
    dt, pts = 0.04, []
    for k in range(int(4.0 / dt)):
        pts.append(track.point(k * dt))
    pts = np.array(pts)
    # the jump of the boxes (400 px at 0.5 s) shows in the target on the first tick
    # at or after the box's time, and is spread over the detection period
    k5 = int(math.ceil(0.5 / dt))
    assert pts[k5, 0] > pts[k5 - 1, 0] + 1e-6
    assert track.reacted_at is not None
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    jump = np.linalg.norm(cam.to_camera(boxes[5]) - cam.to_camera(boxes[4]))
    assert steps.max() <= 0.5 * jump  # never the whole jump in one tick
    assert np.all(np.isfinite(pts))


def test_stdin_boxes_arrive_as_they_are_typed():
    src = StdinBoxes(io.StringIO('{"t": 0.0, "x": 300, "y": 200, "w": 90, "h": 90}\n'
                                 'garbage\n{"t": 0.3, "x": 10, "y": 200, "w": 90, "h": 90}\n'))
    for _ in range(100):
        if len(src.boxes) == 2:
            break
        time.sleep(0.01)
    assert [b.t for b in src.until(0.1)] == [0.0]
    assert len(src.until(1.0)) == 2 and "not JSON" in src.errors[0]


def test_haar_finds_the_drawn_faces_of_a_small_video(tmp_path):
    centres = [(100 + 6 * k, 130) for k in range(20)]
    video = write_face_video(tmp_path / "faces.avi", centres, size=(320, 240), face=90)
    boxes = detect_faces(str(video))
    assert len(boxes) >= 15
    for b in boxes:
        k = int(round(b.t * 25))
        cx, cy = b.centre
        assert abs(cx - centres[k][0]) < 15 and abs(cy - centres[k][1]) < 25
        assert 60 < b.w < 160


def _gaze_vs_face(folder_events, boxes, duration):
    """Angle (deg) between the avatar's gaze and the direction to the face, per tick."""
    story = load_story(STORY)
    eng = Engine(story, duration=duration, bodies=False,
                 params={"faces": str(folder_events), "shy": 0.0})
    cam = eng.world.cameras["cam_user"]
    fc = FaceCamera(cam.width, cam.height, cam.fov, pose=cam.pose.copy())
    ana = eng.actors["ana"]
    out = []
    for _ in range(eng.n_ticks):
        rec = eng.step()
        t = rec.time
        cur = [b for b in boxes if b.t <= t]
        if not cur or t - cur[-1].t > 0.5:
            out.append((t, None))
            continue
        face = fc.to_world(cur[-1])
        e = ana.eyes_pose()
        d = face - e[:3, 3]
        cosang = float(e[:3, 2] @ d / np.linalg.norm(d))
        out.append((t, math.degrees(math.acos(min(1.0, max(-1.0, cosang))))))
    return out


def test_the_avatar_looks_at_the_face_wherever_it_moves(tmp_path):
    # the face holds left of the image for 3 s, then jumps right for 3 s (10 Hz boxes)
    boxes = [FaceBox(round(0.1 * k, 2), (120 if k < 30 else 440) - 48, 200, 96, 96)
             for k in range(60)]
    f = tmp_path / "faces.jsonl"
    f.write_text("".join(json.dumps(b.__dict__) + "\n" for b in boxes))
    err = _gaze_vs_face(f, boxes, 6.0)
    settled_left = [a for t, a in err if 2.0 <= t < 3.0]
    settled_right = [a for t, a in err if 5.0 <= t < 6.0]
    assert max(settled_left) < 4.0 and max(settled_right) < 4.0
    # right after the jump the error is large, and it shrinks within a second
    just = [a for t, a in err if 3.0 <= t < 3.2]
    assert max(just) > 8.0
