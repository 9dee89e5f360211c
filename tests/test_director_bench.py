"""``tools/bench/engine_bench.py`` (issue 5 §7): one short run prints both measures as
the JSON last line, measured on the real museum story and the real renderer."""

from __future__ import annotations

import math

import pytest
from helpers import run_tool_json


@pytest.mark.bench
def test_engine_bench_prints_sim_speed_and_render_fps() -> None:
    m = run_tool_json(
        "tools/bench/engine_bench.py", "--frames", "10", "--repeat", "1", "--film-seconds", "1",
        "--stories", "museum", timeout=300,
    )
    for key in ("sim_speed", "render_fps"):
        assert math.isfinite(m[key]) and m[key] > 0, (key, m)
    # well beyond real time per CPU second even on a loaded machine (the wall-clock
    # speed falls with the load; the targets, 20x and 50x, are checked by hand)
    assert m["museum_sim_speed_cpu"] > 2.0
    assert m["size"] == [640, 360]
    # the per-story keys (issue 12: the four stories' speeds; here the museum's)
    assert m["museum_sim_speed"] == m["sim_speed"] and m["museum_cpu_s_per_sim_s"] > 0
    assert set(m["museum_tick_ms"]) >= {"cameras", "actors", "recording", "perception"}


@pytest.mark.bench
def test_engine_bench_measures_the_night_groceries_cut() -> None:
    m = run_tool_json(
        "tools/bench/engine_bench.py", "--grocery-render", "--frames", "5", "--repeat", "1",
        "--film-seconds", "0.5", timeout=600,
    )
    keys = ("night_grocery_render_fps", "night_grocery_render_fps_cpu",
            "night_grocery_render_fps_msaa0", "night_grocery_render_fps_pyrender",
            "night_grocery_film_fps", "night_grocery_film_fps_msaa0")
    for key in keys:
        assert math.isfinite(m[key]) and m[key] > 0, (key, m)
    # the lean renderer beats pyrender's own per CPU second, even on a loaded machine
    assert m["night_grocery_render_fps_cpu"] > m["night_grocery_render_fps_pyrender_cpu"]
