"""Replay of a conversation run: the avatar's view and the face input side by side.

    python -m director.face_replay side-by-side RUN [--out FILE]
    python -m director.face_replay detect VIDEO|webcam:N      # Haar boxes as JSON lines

(Separate from :mod:`director.face_input`, which the engine imports: the replay
imports the engine.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from director.face_input import FaceCamera, FaceInputError, detect_faces, input_panel, read_boxes
from director.video import FrameWriter


def side_by_side(folder: str | Path, out: str | Path | None = None, fps: float | None = None,
                 size: tuple[int, int] = (480, 360)) -> Path:
    """The replay of a conversation run: the avatar's view (the director's cut) and
    the input (the user camera's image or video, the face box drawn) side by side,
    one frame per output frame (``DIR/side_by_side.mp4``).  The face source is the
    run's ``faces`` parameter (``params.json``), read again from the story folder."""
    from director.replay import Replay  # render-only: the renderer (pyrender) loaded here

    folder = Path(folder)
    rp = Replay(folder)
    params = json.loads((folder / "params.json").read_text(encoding="utf-8")) \
        if (folder / "params.json").is_file() else {}
    source = str(params.get("faces", ""))
    cam = rp.world.cameras.get("cam_user")
    fc = FaceCamera(cam.width, cam.height, cam.fov) if cam is not None else FaceCamera()
    video = None
    if source.endswith((".jsonl", ".json", ".txt")):
        p = Path(source)
        boxes = read_boxes(p if p.is_absolute() else rp.story.folder / p)
    elif source and source != "-" and not source.startswith("webcam:"):
        import cv2

        p = Path(source) if Path(source).is_absolute() else rp.story.folder / source
        boxes = detect_faces(str(p))
        video = cv2.VideoCapture(str(p))
    else:
        boxes = []
    fps = fps or rp.story.render.fps
    out = Path(out) if out else folder / "side_by_side.mp4"
    frame_img = None
    vfps = video.get(5) if video is not None else 0.0  # CAP_PROP_FPS
    shown = -1
    with FrameWriter(out, fps) as fw:
        for i in rp.frame_indices(fps):
            t = float(rp.rec.times[i])
            left = rp.frame("cut", i, size)
            cur = None
            for b in boxes:
                if b.t <= t + 1e-9:
                    cur = b
                else:
                    break
            if cur is not None and t - cur.t > 1.0:
                cur = None  # lost
            if video is not None:
                want = int(t * (vfps or fps))
                while shown < want:
                    ok, img = video.read()
                    if not ok:
                        break
                    frame_img, shown = img, shown + 1
            right = input_panel(fc, cur, size, frame_img)
            fw.append(np.concatenate([left, right], axis=1))
    rp.world.close()
    if video is not None:
        video.release()
    return out


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m director.face_replay",
                                 description="face input tools for the conversational agent")
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("side-by-side", help="replay a conversation run: avatar | input")
    s.add_argument("folder")
    s.add_argument("--out")
    d = sub.add_parser("detect", help="print the Haar face boxes of a video as JSON lines")
    d.add_argument("source", help="a video file or webcam:N")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "side-by-side":
            print(side_by_side(args.folder, args.out))
        else:
            for b in detect_faces(args.source):
                print(json.dumps({"t": round(b.t, 3), "x": b.x, "y": b.y, "w": b.w, "h": b.h}))
    except (FaceInputError, OSError, ValueError) as exc:
        print(f"director: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
