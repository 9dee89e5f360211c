"""Eased live shots of a walker (issue 8: "within 3 % ... for a moving subject"; camera
motion eased by film.accel / film.angular_accel): the walker's gait measured (the head's
bob, which the camera follows by its predicted fundamental), and a brisk walker
(1.2 m/s) filmed live on real item-buffer renders, each size servoed on the live camera
from the one before."""

from __future__ import annotations

import math
import os
import shutil

import numpy as np
import pytest
from helpers import ROOT
from test_film_shots import live_walking_frames, worst_line_errors

from director import framing as F
from director.engine import Engine
from director.recording import Recording
from director.report import analyse
from director.story import load_story

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def _story(tmp_path, speed: float, behaviours: str, duration: float):
    """The gallery's set (its head: scene, film keys), its cameras and ben walking at
    ``speed`` from x = -8 along y = 4 (in front of the backdrop), with ``behaviours``."""
    folder = tmp_path / f"walk_{speed:g}"
    (folder / "behaviours").mkdir(parents=True)
    shutil.copy(ROOT / "stories/shots/behaviours/gallery.hpts", folder / "behaviours")
    src = (ROOT / "stories/shots/story.yaml").read_text(encoding="utf-8")
    head = src[:src.index("cameras:\n")].replace(
        "end_on: fin", "end_on: fin, max_shot: 60")
    head = head.replace("size: [50, 50]", "size: [90, 90]")
    head = head.replace("duration: 86.0", f"duration: {duration}")
    (folder / "story.yaml").write_text(
        head + "cameras:\n"
        "  - {name: cam_wide, position: [4, -1, 1.6], look_at: [0, 0, 1.2], fov: 50}\n"
        "  - {name: cam_walk, position: [-4, 7, 1.6], look_at: [-7, 4, 1.2], fov: 45}\n"
        "actors:\n  - {name: ana, position: [0, -3], heading: 0}\n"
        f"  - {{name: ben, position: [-8, 4], heading: 0, params: {{speed: {speed}}}}}\n"
        + behaviours + "resources:\n  - {name: viewpoint, initial: cam_walk}\n"
        "  - {name: vision, per: actor}\n", encoding="utf-8")
    return load_story(folder / "story.yaml")


STROLL = ("  - {name: stroll, file: behaviours/gallery.hpts, machine: Stroll, agent: ben,"
          " args: {a: [-8, 4], b: [40, 4]}}\n")


@pytest.mark.parametrize("speed,p2p,period,peak", [(0.7, 0.0282, 0.5, 5.0),
                                                    (1.2, 0.0477, 0.39, 12.5)])
def test_the_walkers_head_bobs_smoothly_at_the_step_frequency(tmp_path, speed, p2p,
                                                              period, peak):
    """The figures the walker's shots are built on (director.shots.shot, module
    docstring): the skull's height over steady walking (ticks 100-300) bobs ``p2p`` m
    peak to peak with a period of ``period`` s (the step's), close to a sinusoid
    (servo.humanoid.locomotion.Locomotion._smooth_crouch: the pelvis curve of a human
    walk): its fundamental leaves at most 4 mm at 0.7 m/s (8.5 mm at 1.2 m/s), its
    vertical acceleration stays below ``peak`` m/s^2 (measured 4.6 at 0.7 m/s; 12.2 at
    1.2 m/s, where the legs' reach still bends the curve at the bottom; the
    reach-driven crouch alone dropped 26 mm in two ticks at each heel strike at 0.7
    m/s, 16 m/s^2 down, more than gravity gives)."""
    eng = Engine(_story(tmp_path, speed, "behaviours:\n" + STROLL, 12.0), bodies=False)
    ben = eng.actors["ben"]
    an = F.anthropometry(ben.h)
    z, ph = [], []
    for _ in range(300):
        eng.step()
        z.append(float(an.points(ben, None, names=("skull",))["skull"][2]))
        ph.append(ben.loco.phase)
    z = np.array(z[100:])
    assert abs((z.max() - z.min()) - p2p) < 0.002, z.max() - z.min()
    f = np.fft.rfftfreq(len(z), eng.dt)[1:]
    spectrum = np.abs(np.fft.rfft(z - z.mean()))[1:]
    assert abs(1.0 / f[spectrum.argmax()] - period) < 0.05
    th = 4.0 * np.pi * np.array(ph[100:])  # two steps a cycle
    A = np.stack([np.ones_like(th), np.cos(th), np.sin(th)], axis=1)
    rest = z - A @ np.linalg.lstsq(A, z, rcond=None)[0]
    assert np.abs(rest).max() < (0.004 if speed < 1.0 else 0.0085), np.abs(rest).max()
    assert np.abs(np.diff(z, 2)).max() / eng.dt ** 2 < peak


def test_a_brisk_walker_is_held_live_and_eased(tmp_path):
    """ben at 1.2 m/s, filmed by the live camera only: from 3 s (he has reached his
    pace; the director's coverage holds the camera until then) medium, medium_long,
    full and long, each servoed on the live camera (eased) from the one before while
    he walks; once done, every third live frame has both
    points within 3 % of their lines (the camera follows the bob's predicted
    fundamental, director.shots.shot.ShotTask.bob_row), every
    size is done while he walks, the camera's acceleration stays within film.accel and
    film.angular_accel."""
    sizes = ["medium", "medium_long", "full", "long"]
    film = ("behaviours:\n  - name: wide\n    file: behaviours/gallery.hpts\n"
            "    machine: Film\n    start: 3.0\n    args:\n"
            f"      cams: [{', '.join(['cam_walk'] * len(sizes))}]\n"
            f"      subjects: [{', '.join(['ben'] * len(sizes))}]\n"
            f"      sizes: [{', '.join(sizes)}]\n"
            f"      angles: [{', '.join(['eye'] * len(sizes))}]\n"
            f"      sides: [{', '.join(['left'] * len(sizes))}]\n"
            "      hold: 2.5\n")
    out = tmp_path / "run"
    Engine(_story(tmp_path, 1.2, film + STROLL, 40.0), bodies=False).run(out)
    rec = Recording.open(out / "recording")
    frames, done_at = live_walking_frames(rec, "ben")
    worst = worst_line_errors(out, rec, frames, "ben")
    assert set(worst) == set(sizes), worst
    assert [size for _c, size, *_ in done_at.values()] == sizes
    assert all(v > 1.0 for *_, v in done_at.values())
    rep = analyse(out)
    assert rep["max_camera_accel"] <= 2.0 + 1e-6
    assert rep["max_camera_angular_accel_deg"] <= 180.0 + 1e-3
    assert not math.isnan(rep["max_camera_jerk"])
    print("brisk walker, worst line error (% of the frame height): "
          + ", ".join(f"{k} {100 * v:.1f}" for k, v in worst.items())
          + f"; peak accel {rep['max_camera_accel']:.2f} m/s^2, "
          f"{rep['max_camera_angular_accel_deg']:.0f} deg/s^2")
