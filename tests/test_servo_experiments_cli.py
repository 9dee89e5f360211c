"""Command-line contract of the camera experiments and of the servo benchmark (issue 3 §4–5):
each script run as a real subprocess with ``--json --out DIR --quick`` prints its metrics
as one JSON object on the last line, with the issue's keys, and writes its PNG figures
(real images with content)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import ROOT, load_tool

ALPHA_KEYS = {"peak_error", "final_error"}
LIGHT_KEYS = {"luminance", "contrast", "light_camera_angle_deg"}
SPHERE_LIGHT = {"angle_to_light_start_deg", "angle_to_light_deg", "intensity_start",
                "intensity_end"}

# experiment -> {key: None (a number) | set (a dict holding these keys) | dict (nested)}
CONTRACT = {
    "visp_tutorial": {"constant": {"current", "desired", "mean"},
                      "adaptive": {"current", "desired", "mean"}},
    "monet": dict.fromkeys(("status", "steps", "initial_error", "final_error",
                            "final_distance_m", "final_axis_angle_deg")),
    "tracking": {"alpha_0": ALPHA_KEYS, "alpha_0.9": ALPHA_KEYS, "alpha_1": ALPHA_KEYS},
    "sphere_pursuit": {a: {"peak_centre_error", "final_centre_error",
                           "max_distance_deviation_m", "max_relative_size_change"}
                       for a in ("alpha_0", "alpha_1")},
    "tower_spline": dict.fromkeys(("primary_error_max", "distance_to_point_max",
                                   "distance_to_point_mean", "end_error", "point_jump")),
    "distance": dict.fromkeys(("distance_start", "distance_final", "settling_time",
                               "image_error_max")),
    "pillar": dict.fromkeys(("visible_fraction", "collisions", "none_visible_fraction",
                             "distance_mean", "distance_max_dev")),
    "museum": {k: {"visible_fraction", "collisions"} for k in ("none", "static",
                                                               "static_moving")},
    "corridor": {**dict.fromkeys(("distance_start", "distance_min_at_bend", "distance_end",
                                  "visible_fraction", "collisions")),
                 "distance_only": {"visible_fraction", "collisions"}},
    "lighting": {"sphere": SPHERE_LIGHT,
                 "statue": {"luminance": LIGHT_KEYS, "contrast": LIGHT_KEYS},
                 "follow": {"luminance_before_move", "luminance_min_during_move",
                            "luminance_end", "light_camera_angle_end_deg"},
                 "image_gradient": {"sphere": SPHERE_LIGHT, "statue_luminance": LIGHT_KEYS,
                                    "statue_contrast": LIGHT_KEYS}},
}


def check(metrics, spec, where):
    """Every key of ``spec`` in ``metrics``; numbers finite (status strings aside)."""
    for key, sub in spec.items():
        assert key in metrics, f"{where}: missing key {key!r} in {sorted(metrics)}"
        v = metrics[key]
        if sub is None:
            if key == "status":
                assert v in ("converged", "running", "impossible"), v
            else:
                assert isinstance(v, int | float) and math.isfinite(v), f"{where}.{key} = {v!r}"
        elif isinstance(sub, set):
            check(v, dict.fromkeys(sub), f"{where}.{key}")
        else:
            check(v, sub, f"{where}.{key}")


def png_has_content(path):
    import imageio.v3 as iio

    img = np.asarray(iio.imread(path))
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100, img.shape
    # a figure: many distinct colours (axes, curves, text), not a blank canvas
    flat = img.reshape(-1, img.shape[2])[:, :3]
    assert len(np.unique(flat[:: max(1, len(flat) // 20000)], axis=0)) > 20


@pytest.mark.parametrize("name", sorted(CONTRACT))
def test_experiment_cli_prints_its_metrics_and_writes_its_figures(name, tmp_path):
    out = tmp_path / "figures"
    env = dict(os.environ, PYOPENGL_PLATFORM="egl")
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools/experiments" / f"{name}.py"),
         "--json", "--out", str(out), "--quick"],
        capture_output=True, text=True, timeout=120, env=env,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    last = proc.stdout.strip().splitlines()[-1]
    metrics = json.loads(last)
    check(metrics, CONTRACT[name], name)
    pngs = sorted(out.glob("*.png"))
    assert pngs, f"{name} wrote no figure in {out}"
    for p in pngs:
        assert str(p) in proc.stdout  # the figure line names what was written
        png_has_content(p)
    if name == "visp_tutorial":  # the reference counts, even in a quick run
        assert metrics["constant"] == {"current": 191, "desired": 211, "mean": 203}
        assert metrics["adaptive"] == {"current": 91, "desired": 101, "mean": 96}
    if name == "museum":
        for v in metrics.values():
            assert 0.0 <= v["visible_fraction"] <= 1.0 and v["collisions"] >= 0


def test_quick_is_listed_in_the_help():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools/experiments/tracking.py"), "--help"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0 and "--quick" in proc.stdout


@pytest.mark.bench
def test_servo_bench_reports_speed_and_the_same_trajectory_as_the_toolbox():
    """One short interleaved run against machinevision-toolbox's IBVS: the JSON keys of
    the issue, and the two laws (pixel vs normalised units) drive the camera to the same
    place at the same step."""
    bench = load_tool("tools/bench/servo_bench.py")
    res = bench.run(runs=1, steps=100)
    json.dumps(res)  # what --json prints
    assert res["us_per_step"] > 0 and res["corke_us_per_step"] > 0
    assert res["corke_ratio"] > 2.0  # the goal is ≥ 10× (machine load varies)
    assert res["ours_steps_to_0.5px"] is not None
    assert res["ours_steps_to_0.5px"] == res["corke_steps_to_0.5px"]
    assert res["final_camera_position_gap_m"] < 1e-4
    assert "visp_ratio" in res and res["visp_status"]  # null when ViSP is absent, and why
    if res["visp_ratio"] is not None:  # libvisp-dev and a C++ compiler are present
        assert res["visp_ratio"] > 0
        assert res["visp_steps_to_0.5px"] == res["ours_steps_to_0.5px"]
        assert res["visp_final_camera_position_gap_m"] < 1e-6
