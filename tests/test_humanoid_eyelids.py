"""Eyelids (thesis §6.2.1): opening level, random blinks at a human rate, guided mode."""

from __future__ import annotations

import numpy as np
import pytest

from servo.humanoid.eyelids import (
    CONVERSATION_BLINKS_PER_MIN,
    REST_BLINKS_PER_MIN,
    BlinkShape,
    Eyelids,
)

DT = 1.0 / 100.0
DT_LONG = 0.025  # long statistics runs: 40 Hz still samples every blink's shut phase


def run(lids: Eyelids, seconds: float, dt: float = DT) -> np.ndarray:
    return np.array([lids.step(dt) for _ in range(int(round(seconds / dt)))])


@pytest.mark.parametrize("rate", [REST_BLINKS_PER_MIN, CONVERSATION_BLINKS_PER_MIN])
def test_blink_rate_matches_the_requested_rate(rate):
    lids = Eyelids(np.random.default_rng(7), rate_per_min=rate)
    opening = run(lids, 30 * 60.0, DT_LONG)  # half an hour
    # count blinks from the signal itself: a blink = the opening crossing below 0.5
    onsets = np.flatnonzero((opening[1:] < 0.5) & (opening[:-1] >= 0.5))
    per_min = len(onsets) / 30.0
    # Poisson-ish: 30 min at 17/min → ±3σ ≈ ±1.3/min
    assert abs(per_min - rate) < 0.1 * rate, per_min
    assert lids.blinks == len(onsets)


def test_conversation_blinks_more_than_rest():
    rest = run(Eyelids(np.random.default_rng(1), REST_BLINKS_PER_MIN), 600.0, DT_LONG)
    talk = run(Eyelids(np.random.default_rng(1), CONVERSATION_BLINKS_PER_MIN), 600.0, DT_LONG)
    assert (talk < 0.5).sum() > 1.2 * (rest < 0.5).sum()


def test_a_blink_closes_faster_than_it_opens_and_fully_shuts():
    lids = Eyelids(np.random.default_rng(0), rate_per_min=0.0)
    lids.blink()
    dt = 0.001
    trace = np.array([lids.step(dt) for _ in range(600)])
    assert trace.min() == 0.0  # fully shut at the bottom
    bottom = np.flatnonzero(trace == 0.0)
    t_down = bottom[0] * dt  # from onset to shut
    t_up = (np.flatnonzero(trace[bottom[-1] :] >= 0.999)[0]) * dt
    assert t_down < t_up
    assert 0.05 < t_down < 0.12 and 0.12 < t_up < 0.3  # human ranges
    assert trace[-1] == 1.0  # open again, stays open without random blinks


def test_guided_sulky_half_closed_and_lids_lower():
    lids = Eyelids(np.random.default_rng(3))
    open_pose = lids.pose()
    lids.guide("sulky", blinking=False)
    trace = run(lids, 5.0)
    assert trace[-1] == pytest.approx(0.5)
    assert np.all(trace <= 1.0) and np.all(trace >= 0.5 - 1e-12)  # no blink while guided off
    # the change is a motion, not a jump
    assert np.max(np.abs(np.diff(trace))) <= lids.lid_speed * DT + 1e-12
    sulky = lids.pose()
    assert sulky.upper < open_pose.upper - np.radians(15)
    assert sulky.lower >= open_pose.lower
    assert sulky.upper > sulky.lower


def test_closed_lids_meet_and_upper_lid_follows_gaze_down():
    shut = Eyelids.pose_for(0.0)
    assert shut.upper == pytest.approx(shut.lower)
    ahead = Eyelids.pose_for(1.0, eye_pitch=0.0)
    down = Eyelids.pose_for(1.0, eye_pitch=np.radians(-20))
    assert down.upper < ahead.upper


def test_same_seed_same_lids_bit_for_bit():
    a = run(Eyelids(np.random.default_rng(42)), 60.0)
    b = run(Eyelids(np.random.default_rng(42)), 60.0)
    c = run(Eyelids(np.random.default_rng(43)), 60.0)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"rate_per_min": -1}, "rate"),
        ({"rate_per_min": float("nan")}, "rate"),
        ({"rate_per_min": 500}, "too fast"),
        ({"shape": None, "lid_speed": 0}, "lid_speed"),
    ],
)
def test_bad_settings_are_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Eyelids(np.random.default_rng(0), **kwargs)


def test_bad_inputs_are_clear_errors():
    with pytest.raises(TypeError, match="Generator"):
        Eyelids(0)  # type: ignore[arg-type]
    lids = Eyelids(np.random.default_rng(0))
    with pytest.raises(ValueError, match="preset"):
        lids.guide("grumpy")
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        lids.guide(1.5)
    with pytest.raises(ValueError, match="dt"):
        lids.step(0.0)
    with pytest.raises(ValueError, match="closes faster"):
        BlinkShape(close_s=0.3, open_s=0.1)
