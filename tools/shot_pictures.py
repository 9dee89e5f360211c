"""Regenerate the pictures of the shot grammar in stories/README.md
(``stories/shots/pictures/*.png``) from real runs, rendered with the engine's
renderer (``PYOPENGL_PLATFORM=egl`` on a machine without a display).

    PYOPENGL_PLATFORM=egl .venv/bin/python tools/shot_pictures.py [--out DIR]

* ``shot()`` sizes and angles: the gallery film (``stories/shots/``) is run; each
  picture is its camera's view at the last tick its shot task was settled (done, image
  error below 0.015) while the film showed it (the frames ``tests/test_film_shots.py``
  measures): the seven sizes from ``cam_wide`` (``SIZE.png``), ``medium`` high and low
  and ``full`` low from ``cam_wide``, ``full`` high from ``cam_tele``
  (``medium_high.png`` ...), and the walking actor in ``medium`` from ``cam_walk_tele``
  and ``full`` from ``cam_walk`` (``walking_medium.png``, ``walking_full.png``);
* the dialogue story (``stories/dialogue/``): ``two_shot.png`` (``cam_two``'s opening
  two-shot, 2.5 s), ``over_shoulder.png`` (``cam_a``'s external reverse angle,
  ``over_shoulder(cam_a, jean, sara)``, 6 s), ``cut_to.png`` (a 3-frame strip of the
  cut view around the cut at 3.0 s: 2.92, 3.04, 3.6 s) and ``blend_to.png`` (the
  closing ``blend_to``, 39.0 -> 41.0 s: its start, middle and end);
* ``master.png``: the default coverage's master shot (``master()``: a full two-shot)
  taking the free viewpoint of the dialogue's room after a behaviour ends at 2 s
  (the run of ``tests/test_film_editing.py``'s dead-air test), at 6 s; in the same run
  ``over_shoulder_full.png``: ``over_shoulder(cam_a, jean, sara, "full")`` (the size a
  40 deg lens allows the pair), at 6 s.

Deterministic (the runs are); 320 x 180 each (a strip: 3 x 320 x 180 side by side,
with a 4-pixel gap).  Takes a few minutes (three engine runs, ~20 renders).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

SIZE = (320, 180)

MASTER_EDIT = '''machine Edit()
    resources viewpoint
    var a = none
    var o = none

    initial state One uses viewpoint
        on enter: a = shot("cam_two", "jean", "close"); cut_to("cam_two"); \
o = over_shoulder("cam_a", "jean", "sara", "full")
        -> End after 2.0

    final state End
'''


def settled(rec, precision: float = 0.015) -> dict[tuple, int]:
    """(camera, size, angle) -> the last tick its shot was done with an image error
    below ``precision`` while its camera was the live one (what the film shows; the
    state of the tick before: the recorded error is the last step's)."""
    best: dict[tuple, int] = {}
    for k in range(len(rec)):
        live = rec.meta_at(k)["live_camera"]
        now: dict[str, tuple] = {}
        for key, t in rec.meta_at(k)["tasks"].items():
            if t["primitive"] == "shot" and t["status"] in ("running", "done"):
                started = float(key.rsplit("@", 1)[1])
                if t["agent"] not in now or started > now[t["agent"]][0]:
                    now[t["agent"]] = (started, t)
        for cam, (_s, t) in now.items():
            if cam == live and t["status"] == "done" and t["error"] < precision:
                best[(cam, t["args"][1], t["args"][2])] = k - 1
    return best


def save(img, path: Path) -> None:
    from PIL import Image

    Image.fromarray(img).save(path)
    print(f"  {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")


def strip(rp, view: str, ticks: list[int], path: Path) -> None:
    import numpy as np

    gap = np.full((SIZE[1], 4, 3), 24, dtype=np.uint8)
    parts = []
    for k in ticks:
        parts += [rp.frame(view, k, SIZE), gap]
    save(np.concatenate(parts[:-1], axis=1), path)


def run(story: Path, out: Path, duration: float | None = None) -> Path:
    from director.engine import Engine
    from director.story import load_story

    Engine(load_story(story), duration=duration, bodies=False).run(out)
    return out


def main(argv: list[str] | None = None) -> int:
    from director.recording import Recording
    from director.replay import Replay

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "stories/shots/pictures"),
                    help="folder of the pictures (default: stories/shots/pictures)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmpd = Path(tmp)
        # ---------------------------------------------------------------- the gallery
        g = run(ROOT / "stories/shots/story.yaml", tmpd / "gallery")
        best = settled(Recording.open(g / "recording"))
        rp = Replay(g)
        wanted = {f"{s}.png": ("cam_wide", s, "eye") for s in (
            "extreme_close", "close", "medium_close", "medium", "medium_long", "full", "long")}
        for size, angle, cam in (("medium", "high", "cam_wide"), ("medium", "low", "cam_wide"),
                                 ("full", "high", "cam_tele"), ("full", "low", "cam_wide")):
            wanted[f"{size}_{angle}.png"] = (cam, size, angle)
        wanted["walking_medium.png"] = ("cam_walk_tele", "medium", "eye")
        wanted["walking_full.png"] = ("cam_walk", "full", "eye")
        for name, key in wanted.items():
            if key not in best:
                print(f"shot_pictures: no settled frame of {key}", file=sys.stderr)
                return 1
            save(rp.frame(f"camera:{key[0]}", best[key], SIZE), out / name)
        rp.world.close()
        # ---------------------------------------------------------------- the dialogue
        d = run(ROOT / "stories/dialogue/story.yaml", tmpd / "dialogue")
        rp = Replay(d)
        save(rp.frame("camera:cam_two", rp.index_at(2.5), SIZE), out / "two_shot.png")
        save(rp.frame("camera:cam_a", rp.index_at(6.0), SIZE), out / "over_shoulder.png")
        strip(rp, "cut", [rp.index_at(t) for t in (2.92, 3.04, 3.6)], out / "cut_to.png")
        strip(rp, "cut", [rp.index_at(t) for t in (39.0, 40.0, 41.0)], out / "blend_to.png")
        rp.world.close()
        # ---------------------------------------------------------------- the master
        folder = tmpd / "master_story"
        (folder / "behaviours").mkdir(parents=True)
        (folder / "behaviours" / "edit.hpts").write_text(MASTER_EDIT, encoding="utf-8")
        src = (ROOT / "stories/dialogue/story.yaml").read_text(encoding="utf-8")
        head = src[:src.index("\nbehaviours:\n")]
        (folder / "story.yaml").write_text(
            head + "\nbehaviours:\n  - {name: edit, file: behaviours/edit.hpts, "
            "machine: Edit}\nresources:\n  - {name: viewpoint, initial: cam_two}\n",
            encoding="utf-8")
        m = run(folder / "story.yaml", tmpd / "master", duration=7.0)
        rp = Replay(m)
        save(rp.frame("cut", rp.index_at(6.0), SIZE), out / "master.png")
        save(rp.frame("camera:cam_a", rp.index_at(6.0), SIZE), out / "over_shoulder_full.png")
        rp.world.close()
        shutil.rmtree(tmpd, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
