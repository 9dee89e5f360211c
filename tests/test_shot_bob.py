"""A walker's predicted bob (director.shots.shot.ShotTask.bob_row): the least-squares
fundamental of a point's rows on the gait's phase, framed half a tick ahead, its
velocity fed forward, its amplitude kept within the camera's acceleration bounds."""

from __future__ import annotations

import importlib
import math

import pytest

S = importlib.import_module("director.shots.shot")  # (the package's `shot` is the primitive)


def _task(bounds):
    task = object.__new__(S.ShotTask)  # only the fit's state: no actor needed
    task.ease_bounds = bounds
    return task


def _walk(amp: float, cycle: float = 1.0, dt: float = 0.04, span: float = 1.2):
    """Ticks over ``span`` s of a gait of ``cycle`` s (two bobs a cycle) and a row bobbing
    ``amp`` about 0.1, 0.4 rad off the phase."""
    n = int(round(span / dt)) + 1
    hist = [(k * dt,) for k in range(n)]
    thetas = [4.0 * math.pi * (k * dt / cycle) for k in range(n)]
    ys = [0.1 + amp * math.cos(th + 0.4) for th in thetas]
    return hist, thetas, ys


def test_a_bob_within_the_bounds_is_framed_whole_half_a_tick_ahead():
    hist, thetas, ys = _walk(0.01)
    dt = 0.04
    y, ydot = _task((1e3, 1e5)).bob_row(thetas, hist, ys, 0.4, dt)
    w = 4.0 * math.pi / 1.0
    th = thetas[-1] + w * dt * S.BOB_LEAD
    assert y == pytest.approx(0.1 + 0.01 * math.cos(th + 0.4), abs=1e-12)
    assert ydot == pytest.approx(-0.01 * w * math.sin(th + 0.4), abs=1e-10)


def test_a_bob_beyond_the_bounds_is_followed_as_far_as_they_allow():
    hist, thetas, ys = _walk(0.06)
    depth, dt = 0.4, 0.04
    y, ydot = _task((2.0, 180.0)).bob_row(thetas, hist, ys, depth, dt)
    w = 4.0 * math.pi
    cap = S.BOB_SHARE * (2.0 / depth + math.radians(180.0))
    assert 0.06 * w * w > cap  # (this bob asks more than the bounds give)
    g = cap / (0.06 * w * w)
    th = thetas[-1] + w * dt * S.BOB_LEAD
    assert ydot == pytest.approx(-g * 0.06 * w * math.sin(th + 0.4), abs=1e-9)
    # the scaled fit, moved to the middle of what it leaves (sampled: within 5 % of it)
    assert abs(y - 0.1 - g * 0.06 * math.cos(th + 0.4)) < 0.05 * (1.0 - g) * 0.06


def test_no_fit_over_less_than_one_step_or_without_a_phase():
    hist, thetas, ys = _walk(0.01, span=0.4)  # 0.8 of a step
    assert _task((2.0, 180.0)).bob_row(thetas, hist, ys, 0.4, 0.04) is None
    assert _task((2.0, 180.0)).bob_row(None, hist, ys, 0.4, 0.04) is None
