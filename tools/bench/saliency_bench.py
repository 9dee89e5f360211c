"""Benchmark: ms per 128x128 saliency map (ours, Itti--Koch) vs OpenCV fine-grained saliency.

Scene (rendered for real with pyrender, headless EGL): a grey floor and a 3x3 grid
of balls 2.5 m in front of an eye at 1.6 m (120° field of view, 128x128, colour +
depth + item buffer), eight green and one red of **equal luminance** (material
colours with the same r+g+b), the red one off-centre -- a colour singleton
(Treisman's pop-out; Itti & Koch 2000).  ``--layouts`` more scenes put the red
ball at each other grid position.

* **ours** -- :func:`director.perception.saliency.saliency` (intensity, R-G / B-Y
  opponency, Gabor 4 scales x 8 orientations, motion from the previous image,
  centre--surround, N(.), depth weighting, centre Gaussian) then
  :func:`~director.perception.saliency.find_fixations` (successive maxima,
  inhibition of return);
* **opencv** -- ``cv2.saliency.StaticSaliencyFineGrained_create()`` (Montabone &
  Soto 2010) on the same image (BGR), its map ranked by the same fixation
  procedure (same inhibition radius, same item buffer).

``singleton_rank`` = the rank of the first fixation that lands on the red ball
(1 = first; 0 = never within ``n_fixations`` = 10).  Time per map is the process
CPU time (``time.process_time``, all threads) of the map alone (ours with the
motion channel on, from the previous frame), the median of interleaved runs: on a
shared machine wall-clock time mostly measures the neighbours.

    PYOPENGL_PLATFORM=egl .venv/bin/python tools/bench/saliency_bench.py [--runs 200] [--json]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _bench_common import parse, parser, report  # noqa: E402

from director.perception import saliency as S  # noqa: E402
from servo.se3 import look_at_pose  # noqa: E402

SIZE = 128
FOV = 120.0
RED = (0.75, 0.12, 0.12)
GREEN = (0.12, 0.75, 0.12)  # same r+g+b as RED: equal luminance for I = (r+g+b)/3
GRID = [(i, j) for j in (1, 0, -1) for i in (-1, 0, 1)]  # (lateral, vertical) steps


def singleton_world(red_at: int = 2, spacing: float = 0.45, radius: float = 0.15):
    """The singleton scene: (world, eye camera name, red ball's object id)."""
    from director import world as W

    w = W.World(background=(0.55, 0.55, 0.55), ambient=(0.35, 0.35, 0.35))
    w.add(W.SceneObject("floor", W.Quad(20.0, 20.0), W.homogeneous(None, (0, 0, 0)),
                        (0.45, 0.45, 0.45), kind="plane"))
    red_id = 0
    for k, (i, j) in enumerate(GRID):
        pos = (2.0, -i * spacing, 1.6 + j * spacing)
        o = w.add(W.SceneObject(f"ball{k}", W.Sphere(radius), W.homogeneous(None, pos),
                                RED if k == red_at else GREEN))
        if k == red_at:
            red_id = o.id
    w.add_light(W.Light("sun", "directional",
                        look_at_pose((0.0, 0.0, 3.0), (2.0, 0.0, 1.6))[0], intensity=3.0))
    pose, _ = look_at_pose((0.0, 0.0, 1.6), (2.0, 0.0, 1.6))
    w.add_camera(W.Camera("eye", pose, fov=FOV, width=SIZE, height=SIZE))
    return w, "eye", red_id


def render_eye(world, cam: str):
    """(rgb, depth, items) of the eye camera, 128x128."""
    from director.render import Renderer

    r = Renderer(world, SIZE, SIZE)
    try:
        rgb, depth = r.render(cam, SIZE, SIZE, depth=True)
        items = r.item_buffer(cam, SIZE, SIZE)
    finally:
        r.close()
    return rgb, depth, items


def rank_of(fix: list[S.Fixation], item: int) -> int:
    for k, f in enumerate(fix, 1):
        if f.item == item:
            return k
    return 0


def opencv_map(rgb: np.ndarray) -> np.ndarray:
    import cv2

    sal = cv2.saliency.StaticSaliencyFineGrained_create()
    ok, m = sal.computeSaliency(np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise RuntimeError("OpenCV's fine-grained saliency failed")
    m = m.astype(np.float32)
    return m / max(float(m.max()), 1e-9)


def main(argv=None) -> int:
    ap = parser(__doc__, runs=200, layouts=9)
    args = parse(ap, argv, positive=("runs", "layouts"))
    import cv2

    params = S.SaliencyParams(fov_deg=FOV, n_fixations=10)
    ranks, cv_ranks = [], []
    scenes = []
    for k in range(min(args.layouts, len(GRID))):
        red_at = (2 + k) % len(GRID)
        w, cam, red = singleton_world(red_at)
        rgb, depth, items = render_eye(w, cam)
        if not (items == red).any():
            raise RuntimeError("the red ball is not in the eye's view")
        res = S.saliency(rgb, depth, params)
        ranks.append(rank_of(S.find_fixations(res.full, params, depth, items), red))
        cv_ranks.append(rank_of(S.find_fixations(opencv_map(rgb), params, depth, items), red))
        scenes.append((rgb, depth))
    rgb, depth = scenes[0]
    prev = S.saliency(rgb, depth, params).intensity
    sal = cv2.saliency.StaticSaliencyFineGrained_create()
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    ours, theirs, fix_t = [], [], []
    for _ in range(args.runs):  # interleaved
        t0 = time.process_time()
        res = S.saliency(rgb, depth, params, prev_intensity=prev)
        t1 = time.process_time()
        sal.computeSaliency(bgr)
        t2 = time.process_time()
        S.find_fixations(res.full, params, depth)
        t3 = time.process_time()
        ours.append(t1 - t0)
        theirs.append(t2 - t1)
        fix_t.append(t3 - t2)
    ms = 1e3 * float(np.median(ours))
    cv_ms = 1e3 * float(np.median(theirs))
    res = {
        "ms_per_map": round(ms, 3),
        "opencv_ms_per_map": round(cv_ms, 3),
        "ratio_ours_over_opencv": round(ms / max(cv_ms, 1e-9), 3),
        "fixations_ms": round(1e3 * float(np.median(fix_t)), 3),
        "singleton_rank": ranks[0],
        "opencv_singleton_rank": cv_ranks[0],
        "singleton_ranks": ranks,
        "opencv_singleton_ranks": cv_ranks,
        "size": SIZE,
        "runs": args.runs,
    }
    print(f"ours   {ms:7.3f} ms per {SIZE}x{SIZE} map (CPU, median of {args.runs}), "
          f"singleton rank {ranks[0]} (all layouts {ranks})")
    print(f"opencv {cv_ms:7.3f} ms per map, singleton rank {cv_ranks[0]} "
          f"(all layouts {cv_ranks}); ours/opencv = {res['ratio_ours_over_opencv']}")
    report(res, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
