"""Gaze servo on the real Pinocchio humanoid (thesis §3.2, eq 3.4–3.8)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_tool

from servo.features import Point, Stack
from servo.humanoid.gaze import (
    GazeServo,
    look_at_point,
    look_at_rectangle,
    look_from_distance,
    look_with_axis,
)
from servo.humanoid.limits import PerAxisLimits, violation
from servo.humanoid.model import HumanoidError, load_humanoid
from servo.law import TaskStatus

DT = 0.01
UP = np.array([0.0, 1.0, 0.0])  # human.urdf: X forward, Y up, Z right


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def ahead(h, q, yaw_deg, el_deg, dist):
    """A world point at (yaw left, elevation up, distance) from the eyes at q."""
    p = h.eyes_pose(q)[:3, 3]
    y, e = np.deg2rad(yaw_deg), np.deg2rad(el_deg)
    return p + dist * np.array([np.cos(e) * np.cos(y), np.sin(e), -np.cos(e) * np.sin(y)])


def run(servo, q, steps, t0=0.0, disturb=None):
    status = info = None
    for k in range(steps):
        if disturb is not None:
            q = disturb(q, k)
        q, status, info = servo.step(q, DT, t0 + k * DT)
        assert np.all(np.isfinite(q))
        if status is not TaskStatus.RUNNING and disturb is None:
            break
    return q, status, info


def angle_to_target(h, q, target):
    """Angle (rad) between the optical axis and the direction of target (independent of
    the feature code: plain geometry of the eyes frame)."""
    M = h.eyes_pose(q)
    d = target - M[:3, 3]
    return float(np.arccos(np.clip(M[:3, 2] @ d / np.linalg.norm(d), -1, 1)))


def test_H_equals_finite_differences_of_the_image_point(human):
    rng = np.random.default_rng(0)
    chain = human.chain("10dof")
    for _ in range(3):
        q = human.q_neutral.copy()
        q[chain.q_index] = rng.uniform(0.6 * chain.lower, 0.6 * chain.upper)
        target = ahead(human, q, rng.uniform(-40, 40), rng.uniform(-20, 20), 1.5)
        feat = Point(target)
        M = human.eyes_pose(q)
        cMw = np.linalg.inv(M)
        H = feat.interaction(cMw) @ chain.jacobian(q)
        Hfd = np.zeros_like(H)
        eps = 1e-6
        for k in range(chain.n):
            qp, qm = q.copy(), q.copy()
            qp[chain.q_index[k]] += eps
            qm[chain.q_index[k]] -= eps
            sp = feat.value(np.linalg.inv(human.eyes_pose(qp)))
            sm = feat.value(np.linalg.inv(human.eyes_pose(qm)))
            Hfd[:, k] = (sp - sm) / (2 * eps)
        np.testing.assert_allclose(H, Hfd, atol=1e-6)


@pytest.mark.parametrize("chain", ["5dof", "10dof", "13dof"])
def test_look_at_point_converges_exponentially(human, chain):
    q0 = human.q_neutral
    target = ahead(human, q0, 35, 15, 1.5)
    servo = GazeServo(human, chain, look_at_point(target, precision=1e-4), gain=5.0)
    errs = []
    q = q0
    for k in range(300):
        q, st, info = servo.step(q, DT, k * DT)
        errs.append(info.error_norm)
        if st is TaskStatus.CONVERGED:
            break
    assert st is TaskStatus.CONVERGED
    assert angle_to_target(human, q, target) < 2e-4
    # first-order decrease: e(t+dt) ≈ (1 − λdt) e(t) early on
    assert errs[5] / errs[4] == pytest.approx(1 - 5.0 * DT, abs=0.01)
    other = np.setdiff1d(np.arange(human.model.nq), servo.chain.q_index)
    np.testing.assert_array_equal(q[other], q0[other])  # only the chain moved


@pytest.mark.parametrize(
    "urdf, head",
    [
        ("talos_data/robots/talos_reduced.urdf", "head_2_link"),
        ("romeo_description/urdf/romeo.urdf", "HeadRollLink"),
    ],
)
def test_other_humanoids_with_a_named_head_link_converge(urdf, head):
    robot = load_humanoid(urdf, head_link=head, eye_offset=(0.08, 0, 0.1))
    q0 = robot.q_neutral
    p = robot.eyes_pose(q0)[:3, 3]
    target = p + np.array([1.5, 0.6, -0.3])  # REP 103: forward, left, down
    for chain in ("5dof", "10dof"):
        servo = GazeServo(robot, chain, look_at_point(target), gain=5.0)
        q, st, _ = run(servo, q0, 400)
        assert st is TaskStatus.CONVERGED, chain
        assert angle_to_target(robot, q, target) < 2e-3


def test_target_behind_is_impossible_and_nothing_moves(human):
    q0 = human.q_neutral
    behind = human.eyes_pose(q0)[:3, 3] - np.array([1.0, 0.0, 0.0])
    servo = GazeServo(human, "10dof", look_at_point(behind))
    q, st, info = servo.step(q0, DT, 0.0)
    assert st is TaskStatus.IMPOSSIBLE and "behind" in info.reason
    np.testing.assert_array_equal(q, q0)
    assert np.all(np.isfinite(info.error))


def test_all_axes_at_their_limits_is_impossible(human):
    # Neck yaw (±90°) and the eyes (±28°): a point 150° to the left, in view at the
    # start (head turned 69°), is out of reach.
    chain = ["middle_cervical_Y", "eye_yaw", "eye_pitch"]
    q0 = human.q_neutral.copy()
    q0[human.q_index("middle_cervical_Y")] = 1.2
    target = ahead(human, human.q_neutral, 150, 0, 2.0)
    for limits in (None, PerAxisLimits()):
        servo = GazeServo(human, chain, look_at_point(target), gain=5.0, limits=limits)
        q, st, info = run(servo, q0, 1500)
        c = servo.chain
        assert st is TaskStatus.IMPOSSIBLE, limits
        assert "limit" in info.reason
        assert violation(c.get(q), c.lower, c.upper).max() == 0.0
        assert c.get(q)[0] > 1.2  # it did turn as far as it could first
        q2, st2, _ = servo.step(q, DT)  # stays impossible, does not move
        assert st2 is TaskStatus.IMPOSSIBLE and np.array_equal(q2, q)


def test_a_stalled_task_is_reported_impossible(human):
    # 5 DoF, point 150° left: the per-axis cut stops three axes and the two left chatter
    # at the boundary; the servo notices the lack of progress instead of running forever.
    q0 = human.q_neutral.copy()
    q0[human.q_index("middle_cervical_Y")] = 1.2
    target = ahead(human, human.q_neutral, 150, 0, 2.0)
    servo = GazeServo(human, "5dof", look_at_point(target), gain=5.0, limits=PerAxisLimits())
    q, st, info = run(servo, q0, 1500)
    assert st is TaskStatus.IMPOSSIBLE and "no progress" in info.reason
    c = servo.chain
    assert violation(c.get(q), c.lower, c.upper).max() == 0.0


def test_chain_switch_at_run_time(human):
    q0 = human.q_neutral
    target = ahead(human, q0, 60, 25, 1.2)
    servo = GazeServo(human, "5dof", look_at_point(target, precision=1e-4), gain=5.0)
    q, st, _ = run(servo, q0, 20)
    assert st is TaskStatus.RUNNING
    lumbar = human.q_index("middle_lumbar_Z")
    assert q[lumbar] == q0[lumbar]
    servo.set_chain("10dof")
    q, st, _ = run(servo, q, 400, t0=0.2)
    assert st is TaskStatus.CONVERGED
    assert q[lumbar] != q0[lumbar]  # the torso joined in
    with pytest.raises(HumanoidError, match="unknown chain"):
        servo.set_chain("4dof")


def test_resynchronised_from_the_body_when_another_motion_moves_a_shared_joint(human):
    """A gesture turns the neck (a joint of the chain) and sways the thorax (upstream):
    the servo reads the body every tick, fights the disturbance, then converges."""
    q0 = human.q_neutral
    target = ahead(human, q0, 20, 10, 1.5)
    servo = GazeServo(human, "5dof", look_at_point(target, precision=1e-4), gain=8.0)
    neck = human.q_index("middle_cervical_Y")
    thorax = human.q_index("middle_thoracic_Y")

    def gesture(q, k):
        q = q.copy()
        if k < 60:
            q[neck] -= 0.01
            q[thorax] = 0.3 * np.sin(0.1 * k)
        return q

    q, _, info_mid = run(servo, q0, 60, disturb=gesture)
    assert angle_to_target(human, q, target) < 0.2  # tracked, with some lag
    q, st, _ = run(servo, q, 300, t0=0.6)
    assert st is TaskStatus.CONVERGED
    assert angle_to_target(human, q, target) < 2e-4


def test_look_from_distance_reaches_the_distance(human):
    q0 = human.q_neutral
    centre = ahead(human, q0, 20, 0, 1.6)
    task = look_from_distance(centre, radius=0.15, distance=1.2, precision=1e-5)
    servo = GazeServo(human, "13dof", task, gain=4.0)
    q, st, _ = run(servo, q0, 800)
    assert st is TaskStatus.CONVERGED
    d = np.linalg.norm(centre - human.eyes_pose(q)[:3, 3])
    assert d == pytest.approx(1.2, abs=2e-3)
    assert angle_to_target(human, q, centre) < 2e-3


def test_look_with_axis_keeps_the_head_upright(human):
    q0 = human.q_neutral.copy()
    q0[human.q_index("middle_cervical_X")] = 0.35  # head rolled
    target = ahead(human, q0, 15, 5, 1.5)
    servo = GazeServo(human, "10dof", look_with_axis(target, UP, precision=1e-5), gain=5.0)
    x0 = human.eyes_pose(q0)[:3, 0]
    assert abs(x0 @ UP) > 0.3
    q, st, _ = run(servo, q0, 600)
    assert st is TaskStatus.CONVERGED
    M = human.eyes_pose(q)
    assert abs(M[:3, 0] @ UP) < 1e-3  # image x horizontal: no roll
    assert M[:3, 1] @ UP < -0.9  # image y points down
    assert angle_to_target(human, q, target) < 1e-3


def test_look_at_rectangle_faces_the_painting(human):
    q0 = human.q_neutral
    eye = human.eyes_pose(q0)[:3, 3]
    c = eye + np.array([1.5, 0.1, 0.2])
    w, hh = 0.4, 0.3  # seen from the viewer: +Z is right, +Y up
    corners = np.array(
        [
            c + [0, hh / 2, -w / 2],
            c + [0, hh / 2, w / 2],
            c + [0, -hh / 2, w / 2],
            c + [0, -hh / 2, -w / 2],
        ]
    )
    task = look_at_rectangle(corners, distance=1.4, precision=1e-5)
    servo = GazeServo(human, "13dof", task, gain=4.0)
    q, st, info = run(servo, q0, 1000)
    assert st is TaskStatus.CONVERGED and info.rank == 6
    M = human.eyes_pose(q)
    np.testing.assert_allclose(M[:3, 2], [1, 0, 0], atol=2e-3)  # facing the painting
    assert np.linalg.norm(c - M[:3, 3]) == pytest.approx(1.4, abs=2e-3)


def test_lean_point_path_equals_the_generic_feature_path(human):
    q = human.q_neutral.copy()
    q[human.q_index("middle_cervical_Z")] = 0.2
    target = ahead(human, q, 40, -10, 1.3)
    a = GazeServo(human, "10dof", look_at_point(target), gain=3.0)
    generic = look_at_point(target)
    f = Stack([Point(target)])
    generic.feature_at = lambda t: f
    b = GazeServo(human, "10dof", generic, gain=3.0)
    qa, sa, ia = a.step(q, DT)
    qb, sb, ib = b.step(q, DT)
    np.testing.assert_allclose(qa, qb, atol=1e-13)
    np.testing.assert_allclose(ia.error, ib.error, atol=1e-15)


class RestPosture:
    """A joint-space secondary term e2 = α (q − q_rest) (thesis §3.6) for the test."""

    name = "rest"

    def __init__(self, alpha):
        self.alpha = alpha

    def gradient(self, q, chain, t):
        return self.alpha * (q - 0.5 * (chain.lower + chain.upper).clip(-0.3, 0.3))


def test_secondary_terms_stay_in_the_null_space_of_the_visual_task(human):
    q = human.q_neutral.copy()
    q[human.q_index("middle_thoracic_Z")] = 0.3
    target = ahead(human, q, 30, 10, 1.5)
    plain = GazeServo(human, "10dof", look_at_point(target), gain=3.0)
    rest = GazeServo(human, "10dof", look_at_point(target), gain=3.0, secondary=[RestPosture(2.0)])
    _, _, ia = plain.step(q, DT)
    _, _, ib = rest.step(q, DT)
    chain = plain.chain
    H = Point(target).interaction(np.linalg.inv(human.eyes_pose(q))) @ chain.jacobian(q)
    d = ib.qdot - ia.qdot
    assert np.linalg.norm(d) > 1e-3  # the secondary term does move the body…
    np.testing.assert_allclose(H @ d, 0.0, atol=1e-10)  # …without touching the image


def test_tracking_compensation_removes_the_drag_error(human):
    q0 = human.q_neutral
    p0 = ahead(human, q0, 0, 0, 1.5)

    def moving(t):
        return p0 + np.array([0.0, 0.0, -0.3 * t])  # 0.3 m/s to the left

    lags = {}
    for alpha in (0.0, 1.0):
        servo = GazeServo(human, "10dof", look_at_point(moving), gain=5.0, compensation=alpha)
        q = q0
        for k in range(150):
            q, st, info = servo.step(q, DT, k * DT)
        lags[alpha] = info.error_norm
    assert lags[0.0] > 0.02  # drag error without compensation (thesis §2.2.4.2)
    assert lags[1.0] < 0.1 * lags[0.0]


def test_deterministic_bit_for_bit(human):
    target = ahead(human, human.q_neutral, 50, 10, 1.5)
    outs = []
    for _ in range(2):
        servo = GazeServo(human, "10dof", look_at_point(target), limits=PerAxisLimits())
        q, _, _ = run(servo, human.q_neutral, 50)
        outs.append(q)
    assert outs[0].tobytes() == outs[1].tobytes()


def test_never_nan_on_random_and_degenerate_inputs(human):
    rng = np.random.default_rng(7)
    chain = human.chain("13dof")
    for k in range(40):
        q = human.q_neutral.copy()
        q[chain.q_index] = rng.uniform(np.maximum(chain.lower, -3), np.minimum(chain.upper, 3))
        eye = human.eyes_pose(q)[:3, 3]
        target = eye + rng.normal(size=3) * (1e-9 if k % 10 == 0 else 1.0)
        servo = GazeServo(human, "13dof", look_at_point(target), limits=PerAxisLimits())
        q2, st, info = servo.step(q, DT)
        assert st in (TaskStatus.RUNNING, TaskStatus.CONVERGED, TaskStatus.IMPOSSIBLE)
        assert np.all(np.isfinite(q2)) and np.all(np.isfinite(info.qdot))


def test_bad_input_gives_clear_errors(human):
    servo = GazeServo(human, "5dof", look_at_point([1.0, 0.5, 0.0]))
    with pytest.raises(ValueError, match="dt"):
        servo.step(human.q_neutral, 0.0)
    with pytest.raises(HumanoidError, match="shape"):
        servo.step(np.zeros(5), DT)
    with pytest.raises(ValueError, match="3-vector"):
        look_at_point([1.0, 2.0])
    with pytest.raises(ValueError, match="radius"):
        look_from_distance([1, 0, 0], radius=-1, distance=1)
    with pytest.raises(ValueError, match="gain"):
        GazeServo(human, "5dof", look_at_point([1.0, 0.5, 0.0]), gain=-1)


@pytest.mark.bench
def test_gaze_bench_compares_the_same_task_with_pink():
    """The benchmark's pink task is the same image-point task: both converge in about
    the same number of steps to the same image error; ours never crosses a limit, the
    plain pseudo-inverse does on the 8-DoF chain (eyes locked)."""
    bench = load_tool("tools/bench/gaze_bench.py")
    res = bench.run(runs=1, steps=140)
    for label, r in res["chains"].items():
        assert r["steps"] is not None and r["pink_steps"] is not None, label
        assert abs(r["steps"] - r["pink_steps"]) <= 3, label
        assert r["max_violation_rad"] == 0.0, label
        assert r["pink_max_violation_rad"] < 1e-5, label
    assert res["chains"]["8dof"]["plain_pinv_violation_rad"] > 0.02
    for key in ("us_per_step", "pink_ratio", "steps", "max_violation_rad"):
        assert key in res
    # the fixed reference (a Pinocchio call) costs a fraction of a step
    assert 0 < res["ref_us_per_call"] < res["us_per_step"] <= res["us_per_step_best_run"] * 2
    assert res["ref_ratio"] == pytest.approx(res["us_per_step"] / res["ref_us_per_call"], 0.01)
    # the headline is the 10-DoF case, where the eyes share the turn: no overshoot there;
    # the overshoot the avoidance prevents is the 8-DoF case, reported beside it
    assert res["plain_pinv_violation_rad"] == res["chains"]["10dof"]["plain_pinv_violation_rad"]
    assert res["plain_pinv_violation_rad"] < 1e-3
    assert res["plain_pinv_violation_rad_8dof"] > 0.02
    assert res["overshoot_case"] == "8dof" and res["max_violation_rad_8dof"] == 0.0


class _ZeroTerm:
    """A secondary term that asks nothing (e2 = 0): the servo then takes its general
    path (secondary terms), which must agree with the lean look-at path."""

    name = "zero"

    def gradient(self, q, chain, t):
        return np.zeros(chain.n)


@pytest.mark.parametrize("limits", [None, "per_axis"])
def test_lean_look_at_path_equals_the_general_path(human, limits):
    """The bench case (neck at 1.40 rad, target at 110° yaw: the per-axis method cuts the
    neck on most ticks, then the hard-limit guard) run twice, tick by tick."""
    h = human
    q0 = h.q_neutral.copy()
    q0[h.q_index("middle_cervical_Y")] = 1.40
    p = h.eyes_pose(h.q_neutral)[:3, 3]
    y, e = np.deg2rad(110.0), np.deg2rad(10.0)
    target = p + 2.0 * np.array([np.cos(e) * np.cos(y), np.sin(e), -np.cos(e) * np.sin(y)])

    def make(secondary):
        lim = PerAxisLimits() if limits else None
        return GazeServo(h, "10dof", look_at_point(target), gain=5.0, limits=lim,
                         secondary=secondary, stall_time=None)  # fmt: skip

    lean, general = make(()), make([_ZeroTerm()])
    qa = qb = q0
    cuts = 0
    for k in range(150):
        qa, sa, ia = lean.step(qa, 0.01, 0.01 * k)
        qb, sb, ib = general.step(qb, 0.01, 0.01 * k)
        assert sa is sb and ia.reason == ib.reason and ia.rank == ib.rank
        assert list(ia.cut) == list(ib.cut) and list(ia.clamped) == list(ib.clamped)
        np.testing.assert_allclose(ia.qdot, ib.qdot, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(qa, qb, rtol=0, atol=1e-10)
        cuts += len(ia.cut)
    assert sa is TaskStatus.CONVERGED
    assert (cuts > 50) == (limits is not None)  # the per-axis cut was exercised
    c = lean.chain
    assert violation(c.get(qa), c.lower, c.upper).max() == 0.0


def test_lean_point_and_line_path_equals_the_general_path(human):
    """The humanoid head's task (a point + the vertical through it, the trunk upright in
    the null space: director.humanoid_agent) on its lean tick (H⁺ = B⁺A⁺, one 3×3
    Cholesky) and on the general one (the same features as a plain Stack: SVD), tick by
    tick, a target sweeping round and up and down the body."""
    from director.humanoid_agent import BodyRest, HumanoidAgent
    from servo.features import Line
    from servo.humanoid.gaze import GazeTask, PointLine
    from servo.humanoid.model import HUMAN_CHAINS

    h = human
    chain = h.chain(HUMAN_CHAINS["10dof"][:-2])
    q0 = h.q_neutral.copy()
    p0 = h.eyes_pose(q0)[:3, 3]

    def target(t):
        return p0 + np.array([1.5 * np.cos(0.8 * t), 0.3 * np.sin(t) - 0.2,
                              -1.0 + 0.5 * np.sin(0.5 * t)])

    def make(feature):
        task = GazeTask("head", feature, HumanoidAgent.VERTICAL, 1e-3, True)
        return GazeServo(h, chain, task, gain=6.0, secondary=[BodyRest(chain)],
                         stall_time=None)

    lean = make(lambda t: PointLine(target(t), h.up))
    general = make(lambda t: Stack([Point(target(t)), Line(target(t), h.up)]))
    qa = qb = q0
    for k in range(200):
        qa, sa, ia = lean.step(qa, 0.04, 0.04 * k)
        qb, sb, ib = general.step(qb, 0.04, 0.04 * k)
        assert sa is sb and ia.rank == ib.rank == 3
        np.testing.assert_allclose(ia.error, ib.error, rtol=0, atol=1e-11)
        np.testing.assert_allclose(ia.qdot, ib.qdot, rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(qa, qb, rtol=0, atol=1e-10)
    # both served: the lean tick mostly, the general one when a hard limit is reached
    assert 100 < lean.lean_ticks < 200 and general.lean_ticks == 0


def test_point_line_is_the_stack_of_its_point_and_line():
    from servo.features import Line
    from servo.humanoid.gaze import PointLine

    p, u = np.array([0.3, -0.1, 2.0]), np.array([0.2, 1.0, 0.1])
    f, g = PointLine(p, u), Stack([Point(p), Line(p, u)])
    M = np.eye(4)
    M[:3, 3] = [0.1, 0.2, -0.3]
    s1, L1 = f.value_and_interaction(M)
    s2, L2 = g.value_and_interaction(M)
    assert f.size == g.size == 4 and f.angular == g.angular == (3,)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(L1, L2)
    with pytest.raises(ValueError, match="non-zero"):
        PointLine(p, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        PointLine([np.nan, 0.0, 1.0], u)


def test_lean_look_at_tick_follows_run_time_changes_and_reports_arrays(human):
    """The look-at tick gathers its constants once (chain, limits, gain, Pinocchio data):
    changing any of them at run time takes effect on the next tick, as on a fresh servo;
    its info reports e1 and q̇ as arrays like every other tick, and they can be set."""
    q = human.q_neutral.copy()
    q[human.q_index("middle_cervical_Y")] = 0.3
    target = ahead(human, q, 50, 10, 1.5)

    def fresh(chain, gain, limits):
        return GazeServo(human, chain, look_at_point(target), gain=gain, limits=limits,
                         stall_time=None)  # fmt: skip

    servo = fresh("10dof", 3.0, None)
    q1, _, info = servo.step(q, DT)
    assert type(info.error) is np.ndarray and info.error.shape == (2,)
    assert type(info.qdot) is np.ndarray and info.qdot.shape == (10,)
    np.testing.assert_allclose(q1[servo.chain.q_index], q[servo.chain.q_index] + info.qdot * DT)
    info.qdot = np.zeros(10)  # what servo.humanoid.realism does
    cuts = []
    assert not info.qdot.any()
    for chain, gain, limits in [("5dof", 3.0, None), ("5dof", 6.0, None),
                                ("10dof", 6.0, PerAxisLimits(rho=0.2))]:  # fmt: skip
        servo.set_chain(chain)
        servo.gain = fresh(chain, gain, limits).gain
        servo.limits = limits
        qa, sa, ia = servo.step(q1, DT)
        qb, sb, ib = fresh(chain, gain, limits).step(q1, DT)
        assert sa is sb and list(ia.cut) == list(ib.cut)
        cuts.append(len(ia.cut))
        np.testing.assert_array_equal(qa, qb)
        np.testing.assert_array_equal(ia.qdot, ib.qdot)
    assert cuts == [0, 0, 1]  # wider critical zones (ρ = 0.2): the lean tick cuts one axis
