"""A user's face as a gaze target: face boxes from a stream or a face detector.

Sources (thesis §7.1, the conversational agent; digest §2.4):

- a JSON-lines stream of face boxes, one object per line,
  ``{"t": 0.04, "x": 312, "y": 180, "w": 96, "h": 96}`` -- time (s), the box's
  top-left corner and size in pixels of the declared *user camera* -- from a file
  or from standard input (``-``), read as it comes;
- OpenCV's Haar face detector (the frontal-face cascade shipped in the opencv
  wheel, ``cv2.data.haarcascades``) on a video file or a webcam device
  (``webcam:0``), the largest face of every ``every``-th frame.

:class:`FaceCamera` turns a box into a 3-D point in the user camera's frame (x
right, y down, z forward, as every camera of the project): the distance from
the box's width, ``Z = f · face_width / w`` (pinhole, ``f`` the focal length in
pixels from the vertical field of view, ``face_width`` 0.15 m, an adult's face),
then ``X = (u − u0) Z / f``, ``Y = (v − v0) Z / f`` for the box centre (u, v).
The user camera's pose in the world (the webcam above the screen the avatar is
shown on) carries it to the world.

:class:`FaceTrack` is what the gaze servo looks at every tick: the point moves
from where it was toward each new detection over the detections' period
(re-registration, as the saliency map's targets: a linear blend, so a 10 Hz
stream gives a continuous target at 25 fps, no jump), as from the box's time: the
first tick at or after it already moves (the gaze reacts within one tick).  Without a box
for ``lost_after`` s the track reports the face as lost (the behaviour then
looks elsewhere).
"""

from __future__ import annotations

import json
import math
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from director.errors import DirectorError
from servo.camera import CameraParameters
from servo.se3 import transform_points

FACE_WIDTH = 0.15  # m, the width of an adult face the Haar box spans


class FaceInputError(DirectorError, ValueError):
    """A bad face stream or source (clean message: ``file:line: message``)."""


@dataclass(frozen=True)
class FaceBox:
    t: float
    x: float
    y: float
    w: float
    h: float

    @property
    def centre(self) -> tuple[float, float]:
        return self.x + self.w / 2.0, self.y + self.h / 2.0


def parse_box(text: str, where: str) -> FaceBox | None:
    """One line of the stream (blank lines and ``#`` comments: None)."""
    s = text.strip()
    if not s or s.startswith("#"):
        return None
    try:
        d = json.loads(s)
    except json.JSONDecodeError as exc:
        raise FaceInputError(f"{where}: not JSON ({exc.msg})") from None
    if not isinstance(d, dict):
        raise FaceInputError(f"{where}: expected an object {{\"t\", \"x\", \"y\", \"w\", \"h\"}}")
    vals = {}
    for k in ("t", "x", "y", "w", "h"):
        v = d.get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise FaceInputError(f"{where}: \"{k}\" must be a finite number, got {v!r}")
        vals[k] = float(v)
    if vals["w"] <= 0 or vals["h"] <= 0:
        raise FaceInputError(f"{where}: the box's \"w\" and \"h\" must be > 0")
    if vals["t"] < 0:
        raise FaceInputError(f"{where}: \"t\" must be >= 0")
    return FaceBox(**vals)


def read_boxes(path: str | Path) -> list[FaceBox]:
    """Every box of a JSON-lines file, in time order (times must not go back)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise FaceInputError(f"{path}: cannot read ({exc.strerror})") from None
    out: list[FaceBox] = []
    for i, line in enumerate(lines, 1):
        b = parse_box(line, f"{path.name}:{i}")
        if b is None:
            continue
        if out and b.t < out[-1].t:
            raise FaceInputError(f"{path.name}:{i}: time {b.t:g} s goes back "
                                 f"(previous {out[-1].t:g} s)")
        out.append(b)
    return out


class StdinBoxes:
    """Boxes read from standard input by a thread, as they arrive (live)."""

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stdin
        self.boxes: list[FaceBox] = []
        self.errors: list[str] = []
        self._lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for i, line in enumerate(self.stream, 1):
            try:
                b = parse_box(line, f"<stdin>:{i}")
            except FaceInputError as exc:
                with self._lock:
                    self.errors.append(str(exc))
                continue
            if b is not None:
                with self._lock:
                    self.boxes.append(b)

    def until(self, t: float) -> list[FaceBox]:
        with self._lock:
            return [b for b in self.boxes if b.t <= t + 1e-9]


def detect_faces(source: str, every: int = 1, max_frames: int = 100000,
                 scale: float = 1.1, neighbours: int = 3) -> list[FaceBox]:
    """Haar detections (largest face per frame) on a video file or ``webcam:N``; box
    times are the frames' times (frame index / fps)."""
    import cv2

    cascades = cv2.data.haarcascades  # type: ignore[attr-defined]  # not in cv2's stubs
    cascade = cv2.CascadeClassifier(cascades + "haarcascade_frontalface_default.xml")
    if cascade.empty():
        raise FaceInputError("OpenCV's frontal-face cascade is missing from the cv2 wheel")
    dev = source[len("webcam:"):] if source.startswith("webcam:") else None
    if dev is not None:
        if not dev.isdigit():
            raise FaceInputError(f"{source}: a webcam is webcam:N (N a device number)")
        cap = cv2.VideoCapture(int(dev))
    else:
        if not Path(source).is_file():
            raise FaceInputError(f"{source}: no such video file")
        cap = cv2.VideoCapture(str(source))
    if not cap.isOpened():
        raise FaceInputError(f"{source}: cannot open this video (or no such webcam)")
    fps = cap.get(cv2.CAP_PROP_FPS) or 25.0
    out: list[FaceBox] = []
    k = 0
    try:
        while k < max_frames:
            ok, frame = cap.read()
            if not ok:
                break
            if k % max(1, every) == 0:
                g = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
                faces = cascade.detectMultiScale(g, scale, neighbours)
                if len(faces):
                    x, y, w, h = max(faces, key=lambda f: f[2] * f[3])
                    out.append(FaceBox(k / fps, float(x), float(y), float(w), float(h)))
            k += 1
    finally:
        cap.release()
    return out


@dataclass
class FaceCamera:
    """The user camera: image size and vertical field of view, pose in the world."""

    width: int = 640
    height: int = 480
    fov: float = 60.0  # degrees, vertical
    pose: np.ndarray | None = None  # world <- camera (x right, y down, z forward)
    face_width: float = FACE_WIDTH

    @property
    def params(self) -> CameraParameters:
        """The intrinsics (:meth:`servo.camera.CameraParameters.from_vfov`, as
        :attr:`director.world.Camera.params`)."""
        return CameraParameters.from_vfov(self.width, self.height, self.fov)

    @property
    def focal(self) -> float:
        """``(height/2) / tan(fov/2)`` (pixels): :attr:`params`' py."""
        return self.params.py

    def to_camera(self, box: FaceBox) -> np.ndarray:
        """The face centre in the camera frame (pinhole; distance from the width)."""
        K = self.params
        z = K.py * self.face_width / box.w
        u, v = box.centre
        return K.back_project(u, v, z)

    def to_world(self, box: FaceBox) -> np.ndarray:
        p = self.to_camera(box)
        if self.pose is None:
            return p
        return transform_points(self.pose, p)


class FaceTrack:
    """The gaze target following the boxes (see the module docstring)."""

    def __init__(self, camera: FaceCamera, boxes=None, live: StdinBoxes | None = None,
                 lost_after: float = 1.0, default=None):
        self.camera = camera
        #: the point its user looks at while no face is seen (None: none)
        self.fallback: np.ndarray | None = None
        self.boxes = list(boxes or [])
        self.live = live
        self.lost_after = float(lost_after)
        self.k = 0  # boxes consumed
        self.start = None if default is None else np.asarray(default, float)
        self.goal = self.start
        self.t0 = 0.0
        self.period = 0.1
        self.last_t: float | None = None
        self.reacted_at: float | None = None

    def _pending(self, t: float) -> list[FaceBox]:
        if self.live is not None:
            arrived = self.live.until(t)
            return arrived[self.k:]
        out = []
        while self.k + len(out) < len(self.boxes) and self.boxes[self.k + len(out)].t <= t + 1e-9:
            out.append(self.boxes[self.k + len(out)])
        return out

    def point(self, t: float) -> np.ndarray | None:
        """The target at time t (None before the first box)."""
        new = self._pending(t)
        if new:
            b = new[-1]
            self.k += len(new)
            cur = self._blend(t)
            self.start = cur if cur is not None else self.camera.to_world(b)
            self.goal = self.camera.to_world(b)
            if self.last_t is not None:
                self.period = float(np.clip(b.t - self.last_t, 0.04, 0.5))
            self.last_t = b.t
            # the blend starts at the box's time (so this very tick moves), but never
            # more than half a period back (a late box is not a jump)
            self.t0 = max(min(b.t, t), t - 0.5 * self.period)
            self.reacted_at = t
        return self._blend(t)

    def _blend(self, t: float) -> np.ndarray | None:
        if self.goal is None:
            return None
        if self.start is None:
            return self.goal.copy()
        u = float(np.clip((t - self.t0) / self.period, 0.0, 1.0))
        return self.start + u * (self.goal - self.start)

    def lost(self, t: float) -> bool:
        return self.last_t is None or t - self.last_t > self.lost_after


def write_face_video(path: str | Path, centres, size=(320, 240), fps: float = 25.0,
                     face=90) -> Path:
    """A small test video of a drawn face (skin, hair, eye sockets, brows, mouth:
    what the Haar cascade looks for) at the given centres, one frame each."""
    import cv2

    path = Path(path)
    w, h = size
    fourcc = cv2.VideoWriter_fourcc(*"MJPG")  # type: ignore[attr-defined]  # not in the stubs
    vw = cv2.VideoWriter(str(path), fourcc, fps, (w, h))
    if not vw.isOpened():
        raise FaceInputError(f"{path}: cannot write a video")
    for cx, cy in centres:
        img = np.full((h, w, 3), 230, np.uint8)
        draw_face(img, int(cx), int(cy), face)
        vw.write(cv2.GaussianBlur(img, (5, 5), 0))
    vw.release()
    return path


def draw_face(img, cx: int, cy: int, s: int) -> None:
    """Draw a frontal face of width ``s`` px centred on (cx, cy) (BGR image)."""
    import cv2

    skin, hair = (170, 190, 225), (30, 30, 40)
    cv2.ellipse(img, (cx, cy), (int(0.5 * s), int(0.66 * s)), 0, 0, 360, skin, -1)
    cv2.ellipse(img, (cx, cy - int(0.5 * s)), (int(0.54 * s), int(0.32 * s)), 0, 180, 360,
                hair, -1)
    for dx in (-1, 1):
        ex, ey = cx + dx * int(0.21 * s), cy - int(0.12 * s)
        cv2.ellipse(img, (ex, ey), (int(0.14 * s), int(0.09 * s)), 0, 0, 360, (70, 80, 100), -1)
        cv2.ellipse(img, (ex, ey - int(0.13 * s)), (int(0.15 * s), int(0.04 * s)), 0, 180, 360,
                    hair, -1)
        cv2.ellipse(img, (ex, ey), (int(0.08 * s), int(0.04 * s)), 0, 0, 360, (200, 200, 200),
                    -1)
        cv2.circle(img, (ex, ey), max(1, int(0.035 * s)), (20, 20, 20), -1)
    cv2.ellipse(img, (cx, cy + int(0.16 * s)), (int(0.08 * s), int(0.04 * s)), 0, 0, 360,
                (110, 130, 170), -1)
    cv2.ellipse(img, (cx, cy + int(0.36 * s)), (int(0.2 * s), int(0.06 * s)), 0, 0, 360,
                (50, 50, 120), -1)


def input_panel(camera: FaceCamera, box: FaceBox | None, size: tuple[int, int],
                frame: np.ndarray | None = None) -> np.ndarray:
    """The input side of the replay: the video frame (or a grey image of the user
    camera) with the current face box drawn, scaled to ``size`` (RGB)."""
    from PIL import Image, ImageDraw

    if frame is None:
        img = Image.new("RGB", (camera.width, camera.height), (60, 60, 66))
    else:
        img = Image.fromarray(frame[:, :, ::-1])  # BGR -> RGB
    d = ImageDraw.Draw(img)
    if box is not None:
        d.rectangle((box.x, box.y, box.x + box.w, box.y + box.h), outline=(40, 230, 90), width=3)
        z = camera.to_camera(box)[2]
        d.text((box.x, max(0, box.y - 14)), f"{z:.2f} m", fill=(40, 230, 90))
    return np.asarray(img.resize(size))

