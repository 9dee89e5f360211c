"""A person's posture while looking (issue 10): the real Pinocchio model of a story
actor (Jean, 1.86 m) and its realistic gaze (saccade, head following, eyes solved in the
head).  Looking down at a shelf or a phone is the eyes' and the neck's work: the head
pitches at most HEAD_MIN_ELEVATION_DEG (40 deg) down, the trunk stays within a few
degrees of upright (HUMAN_GAZE_RANGES_DEG, BodyRest); a target beyond the eyes' reach
is an impossible gaze, not a body folded in two.  Before: the head pitched 52-65 deg,
the trunk 12 deg (its limit)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from director.humanoid_agent import HumanoidAgent, actor_humanoid
from servo.humanoid.posture import posture_series

DT = 0.04


class _Handle:
    """The task handle a behaviour holds (stand-in for the bridge's: cancel only)."""

    suspended = False

    def cancel(self):
        pass


@pytest.fixture(scope="module")
def jean():
    return actor_humanoid(SimpleNamespace(height=1.86))


def _posture(h, q):
    """(head pitch below the horizon with the eyes at 0, trunk flexion), deg."""
    s = posture_series(h, [q])
    return float(s["head_pitch"][0]), float(s["trunk_flexion"][0])


def _run(h, target, secs, *, walk=None, first=None, t_switch=0.0):
    """Look at ``target`` (a function (agent, t) -> world point) for ``secs``, after
    ``first`` until ``t_switch`` if given; walking to ``walk`` from the switch."""
    a = HumanoidAgent("jean", h, (0.0, 0.0), 0.0, np.random.default_rng(0))
    if first is not None:
        a.set_gaze(lambda t: np.asarray(first(a, t), float), 0.02, _Handle(), 0.0)
    rows, t, switched = [], 0.0, first is None
    if switched:
        a.set_gaze(lambda t: np.asarray(target(a, t), float), 0.02, _Handle(), 0.0)
    while t < secs - 1e-9:
        if not switched and t >= t_switch - 1e-9:
            a.set_gaze(lambda tt: np.asarray(target(a, tt), float), 0.02, _Handle(), t)
            if walk is not None:
                a.set_walk(lambda tt: np.asarray(walk, float), 0.25, False, _Handle())
            switched = True
        a.step(t, DT)
        t += DT
        if switched:
            rows.append((t, *_posture(h, a.q), a.gaze_report.status,
                         math.degrees(float(a.q[h.q_index("eye_pitch")]))))
    return a, rows


def _below(deg, dist):
    """A fixed point ``deg`` below Jean's eye level, ``dist`` m in front of him."""
    def target(a, t):
        return (dist, 0.0, 1.74 - dist * math.tan(math.radians(deg)))
    return target


@pytest.mark.parametrize("deg, dist", [(55.0, 0.6), (60.0, 0.4), (45.0, 1.5)])
def test_a_look_down_is_the_eyes_and_the_neck_not_the_trunk(jean, deg, dist):
    a, rows = _run(jean, _below(deg, dist), 2.5)
    pitch = max(r[1] for r in rows)
    trunk = max(r[2] for r in rows)
    assert rows[-1][3] == "done"  # the gaze is on the point
    assert pitch <= 41.0, pitch  # before: the head pitched as far as the target
    assert trunk <= 9.0, trunk  # on the way (the head's servo spreads the motion)
    assert rows[-1][2] <= 4.0, rows[-1][2]  # at rest: near upright (before: 8-12)
    assert rows[-1][4] <= -(deg - 41.0)  # the eyes lowered in the orbit take the rest


def test_a_target_beyond_the_eyes_reach_is_impossible_not_a_fold(jean):
    a, rows = _run(jean, _below(80.0, 0.4), 2.5)
    assert rows[-1][3] == "impossible"
    assert "beyond the eyes' reach" in a.gaze_report.reason
    assert max(r[1] for r in rows) <= 41.0
    assert max(r[2] for r in rows) <= 9.0


def test_turning_from_a_look_to_the_right_to_an_object_low_on_the_left(jean):
    """Issue 10's sofa: Jean listening to someone far to his right turns to an object
    low on his left (the body turning toward it, the head faster).  The head's path
    from one side to the other stays within its reach -- the great circle between the
    two dipped below the head's lowest elevation -- and the gaze gets there."""
    def right(a, t):
        return (0.3, -2.0, 1.6)

    def low_left(a, t):
        return (0.0, 1.2, 0.9)

    a, rows = _run(jean, low_left, 3.0, first=right, t_switch=0.8)
    # 40.6 measured; 42.8 with the head's path unclamped, 45 before this issue
    assert max(r[1] for r in rows) <= 41.5, max(r[1] for r in rows)
    assert max(r[2] for r in rows) <= 7.0, max(r[2] for r in rows)
    assert rows[-1][3] == "done"
