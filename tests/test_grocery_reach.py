"""The hand-frame reach task on the Pinocchio humanoid (servo/humanoid/reach.py)."""

from __future__ import annotations

import numpy as np
import pytest

from servo.humanoid.model import load_humanoid
from servo.humanoid.reach import ReachTask
from servo.law import TaskStatus


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def _run(task, q, target, steps=300, dt=0.04):
    for _ in range(steps):
        q, st, info = task.step(q, target, dt)
        if st is not TaskStatus.RUNNING:
            return q, st, info
    return q, st, info


@pytest.mark.parametrize("side", ["right", "left"])
def test_the_hand_reaches_a_point_in_front_within_the_joint_limits(human, side):
    task = ReachTask(human, side)
    q0 = human.q_neutral.copy()
    s = task.shoulder_position(q0)
    target = s + np.array([0.35, -0.25, 0.05 if side == "right" else -0.05])
    q, st, info = _run(task, q0, target)
    assert st is TaskStatus.CONVERGED
    assert np.linalg.norm(task.hand(q) - target) < task.precision
    assert np.all(q[task.qi] >= task.lo - 1e-12) and np.all(q[task.qi] <= task.hi + 1e-12)
    # only the arm moved
    others = np.setdiff1d(np.arange(len(q)), task.qi)
    np.testing.assert_array_equal(q[others], q0[others])


def test_a_point_beyond_the_stretched_arm_is_impossible_at_once(human):
    task = ReachTask(human, "right")
    q0 = human.q_neutral.copy()
    far = task.shoulder_position(q0) + np.array([1.0, 0.0, 0.0])
    q, st, info = task.step(q0, far, 0.04)
    assert st is TaskStatus.IMPOSSIBLE and "reach" in info.reason
    np.testing.assert_array_equal(q, q0)


def test_a_point_behind_the_back_the_limits_forbid_stalls_to_impossible(human):
    task = ReachTask(human, "right", stall_time=1.0)
    q0 = human.q_neutral.copy()
    s = task.shoulder_position(q0)
    # behind the back, across to the left shoulder blade: the arm cannot get there
    target = s + np.array([-0.25, -0.1, -0.4])
    q, st, info = _run(task, q0, target, steps=400)
    assert st is TaskStatus.IMPOSSIBLE
    assert np.all(q[task.qi] >= task.lo - 1e-12) and np.all(q[task.qi] <= task.hi + 1e-12)
    assert np.all(np.isfinite(q))


def test_joint_speeds_are_capped_and_rest_brings_the_arm_back(human):
    task = ReachTask(human, "right", max_speed=1.0)
    q0 = human.q_neutral.copy()
    target = task.shoulder_position(q0) + np.array([0.4, 0.0, 0.1])
    q1, _, _ = task.step(q0, target, 0.04)
    assert np.max(np.abs(q1 - q0)) <= 1.0 * 0.04 + 1e-12
    q, _, _ = _run(task, q0, target, steps=100)
    for _ in range(400):
        q, rest = task.rest_step(q, 0.04)
        if rest:
            break
    assert rest
    np.testing.assert_allclose(q[task.qi], q0[task.qi], atol=0.03)


def test_never_nan_on_a_degenerate_target(human):
    task = ReachTask(human, "right")
    q0 = human.q_neutral.copy()
    q, st, info = task.step(q0, np.array([np.nan, 0.0, 0.0]), 0.04)
    assert st is TaskStatus.IMPOSSIBLE and np.all(np.isfinite(q))


PUT_DOWN_STORY = """\
version: 1
duration: {duration}
dt: 0.04
seed: 1
scene:
  objects:
    - {{name: floor, type: plane, size: [10, 10]}}
    - {{name: table, type: box, size: [0.5, 0.6, 1.05], position: [0.48, 0, 0.525]}}
    - {{name: far_table, type: box, size: [0.5, 0.5, 0.8], position: [2.5, 2.0, 0.4]}}
    - {{name: cup, type: cylinder, radius: 0.035, height: 0.12, position: [0.3, -0.15, 1.11],
       info: {{graspable: true}}}}
    - {{name: here, type: box, size: [0.1, 0.1, 0.02], position: [0, 0, 0.01], hidden: true}}
cameras:
  - {{name: cam, position: [-3, 0, 1.6], look_at: [0, 0, 1.0]}}
actors:
  - {{name: a, position: [0, 0], heading: 0}}
behaviours:
  - {{file: b.hpts, machine: T}}
"""

PUT_DOWN_MACHINE = """\
machine T
    var hand = none
    initial state Take
        on enter: hand = pick("a", "cup")
        -> Away when hand.done or hand.impossible
    state Away
        on enter: place("a", "here", 180); hand = put_down("a", "{place}")
        -> Done when hand.done or hand.impossible
    final state Done
        on enter: emit put(hand.status)
"""


def _put_down(tmp_path, place):
    from director.engine import Engine
    from director.story import load_story

    (tmp_path / "story.yaml").write_text(PUT_DOWN_STORY.format(duration=8.0))
    (tmp_path / "b.hpts").write_text(PUT_DOWN_MACHINE.format(place=place))
    eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    status = None
    for _ in range(eng.n_ticks):
        for e in eng.step().events:
            if e["name"] == "put":
                status = e["args"][0]
    return eng, status


def test_a_put_down_behind_him_turns_him_to_the_table_first(tmp_path):
    # holding the cup, he is turned away from the table (heading 180): from there the
    # table top is just beyond his arm, so he turns his side to it, then puts it down
    eng, status = _put_down(tmp_path, "table")
    assert status == "done"
    cup, table = eng.world.objects["cup"].aabb(), eng.world.objects["table"].aabb()
    assert abs(cup.lo[2] - table.hi[2]) < 0.01  # resting on the top
    assert table.lo[0] <= cup.center[0] <= table.hi[0]
    assert table.lo[1] <= cup.center[1] <= table.hi[1]
    heading = eng.actors["a"].heading()
    assert abs((heading - np.pi + np.pi) % (2 * np.pi) - np.pi) > np.radians(30)  # he turned


def test_an_unreachable_put_down_never_leaves_the_cup_in_the_air(tmp_path):
    eng, status = _put_down(tmp_path, "far_table")
    assert status == "impossible"
    cup = eng.world.objects["cup"].aabb()
    tops = [0.0] + [float(b.hi[2]) for b in eng.world.boxes(ignore=("cup",))
                    if b.lo[0] <= cup.center[0] <= b.hi[0] and b.lo[1] <= cup.center[1] <= b.hi[1]]
    assert min(abs(cup.lo[2] - z) for z in tops) < 0.01  # it rests on what is under it


def test_a_hand_computed_at_run_time_is_checked_at_the_call(tmp_path):
    """A hand the story's load cannot see (made at run time) is checked by the primitive
    against its declared choices (director.primitives.HANDS): the call fails with the
    hands listed, at the behaviour file's line, not deep in the arm's code."""
    from director.engine import Engine, EngineError
    from director.story import load_story

    (tmp_path / "story.yaml").write_text(PUT_DOWN_STORY.format(duration=1.0))
    (tmp_path / "b.hpts").write_text(PUT_DOWN_MACHINE.format(place="table").replace(
        'hand = pick("a", "cup")', 'hand = pick("a", "cup", "le" + "fx")'))
    eng = Engine(load_story(tmp_path / "story.yaml"), bodies=False)
    with pytest.raises(EngineError, match=r"b\.hpts:4:\d+: .*unknown hand 'lefx' \(did you "
                                          r"mean 'left'\?\); hands: right, left"):
        for _ in range(eng.n_ticks):
            eng.step()
