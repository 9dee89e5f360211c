"""Locomotion driven by the gaze (thesis §3.5) on the real human.urdf (Pinocchio FK)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import load_experiment

from servo.humanoid.locomotion import (
    CYCLES,
    DistanceKeeping,
    Locomotion,
    blend_cycles,
    foot_skate,
)
from servo.humanoid.model import load_humanoid

DT = 0.02


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def walk(h, v_world, seconds, then_stop=0.0, q=None):
    """Run the locomotion module; returns per-tick arrays measured by Pinocchio FK."""
    loco = Locomotion(h)
    q = h.q_neutral.copy() if q is None else q
    data = h.model.createData()
    fid = {s: h.model.getFrameId(f"{s}_foot") for s in ("right", "left")}
    prev = {"right": True, "left": True}
    out = {"skate": [], "root": [], "feet": [], "walking": [], "stance": [], "q": []}
    n_walk, n_stop = int(round(seconds / DT)), int(round(then_stop / DT))
    for k in range(n_walk + n_stop):
        v = np.asarray(v_world, dtype=float) if k < n_walk else np.zeros(3)
        q_new, info = loco.step(q, v, DT)
        both = {s: info.stance[s] and prev[s] for s in prev}
        out["skate"].append(foot_skate(h, q, q_new, DT, both, data))
        prev = dict(info.stance)
        q = q_new
        pin.framesForwardKinematics(h.model, data, q)
        out["feet"].append([data.oMf[fid[s]].translation.copy() for s in ("right", "left")])
        out["root"].append(q[:3].copy())
        out["walking"].append(info.walking)
        out["stance"].append((info.stance["right"], info.stance["left"]))
        out["q"].append(q.copy())
    return {k: np.array(v) for k, v in out.items()}, loco


# ----------------------------------------------------------------- eq 3.27–3.28
def test_blend_picks_adjacent_cycles_and_points_exactly_where_asked():
    b = blend_cycles((0.8, 0.0))
    assert CYCLES[b.i].name == "forward" and b.k == pytest.approx(1.0)
    b = blend_cycles((0.3, 0.3))  # diagonal forward-left
    names = {CYCLES[b.i].name, CYCLES[b.j].name}
    assert names == {"forward", "side_left"}
    dp = b.k * CYCLES[b.i].displacement + (1 - b.k) * CYCLES[b.j].displacement
    assert np.arctan2(dp[1], dp[0]) == pytest.approx(np.pi / 4)
    # eq 3.28 by hand: k Δp_i + (1-k) Δp_j over k Δt_i + (1-k) Δt_j
    dt = b.k * CYCLES[b.i].period_s + (1 - b.k) * CYCLES[b.j].period_s
    assert b.speed == pytest.approx(np.linalg.norm(dp) / dt)
    assert b.K == pytest.approx(np.hypot(0.3, 0.3) / b.speed)
    b = blend_cycles((0.0, -0.2))
    assert CYCLES[b.i].name == "side_right" or CYCLES[b.j].name == "side_right"


def test_time_warp_faster_request_quicker_cadence():
    slow, fast = blend_cycles((0.3, 0.0)), blend_cycles((1.1, 0.0))
    assert fast.period_s < slow.period_s
    assert slow.K < 1.0 < fast.K


# ----------------------------------------------------------------- the walk
@pytest.mark.parametrize(
    "v, name",
    [
        ((0.8, 0.0, 0.0), "forward"),
        ((0.0, 0.0, 0.3), "side-step right"),
        ((-0.4, 0.0, -0.2), "backward-left"),
    ],
)
def test_walk_goes_at_the_requested_velocity_without_foot_skate(human, v, name):
    r, _ = walk(human, v, 3.0)
    # after the low-pass settles, the pelvis moves at the requested velocity
    vel = (r["root"][-1] - r["root"][-51]) / (50 * DT)
    vel[1] = 0.0
    assert vel == pytest.approx(np.array(v), abs=0.01), name
    # stance feet do not slide: below 1 mm/s (visible sliding starts ~1 cm/s)
    assert np.max(r["skate"]) < 1e-3, name
    # both feet really step: each spends time in the air and lifts off the ground
    st = r["stance"]
    assert (~st[:, 0]).any() and (~st[:, 1]).any()
    heights = r["feet"][:, :, 1]
    assert np.max(heights - heights[0]) > 0.02
    # never both feet in the air (a walk, not a run)
    assert np.all(st[:, 0] | st[:, 1])
    # leg joints inside the URDF limits
    lo, hi = human.model.lowerPositionLimit, human.model.upperPositionLimit
    assert np.all(r["q"] >= lo - 1e-9) and np.all(r["q"] <= hi + 1e-9)


def test_side_steps_never_cross_the_feet(human):
    for v in ((0.0, 0.0, 0.35), (0.0, 0.0, -0.35)):
        r, _ = walk(human, v, 3.0)
        right_z, left_z = r["feet"][:, 0, 2], r["feet"][:, 1, 2]  # Z is right
        assert np.min(right_z - left_z) > 0.1


def test_small_requests_are_filtered_out(human):
    r, _ = walk(human, (0.03, 0.0, 0.02), 2.0)
    assert not r["walking"].any()
    assert np.allclose(r["root"][-1], 0.0)
    assert np.allclose(r["q"][-1], human.q_neutral)


def test_stopping_brings_the_feet_back_under_the_hips(human):
    r, loco = walk(human, (0.6, 0.0, 0.0), 2.0, then_stop=3.0)
    assert r["walking"][int(1.0 / DT)] and not r["walking"][-1]
    assert np.linalg.norm(r["root"][-1] - r["root"][-10]) < 1e-6  # stood still
    feet = r["feet"][-1]
    hip_gap = feet[0] - feet[1]
    assert abs(hip_gap[0]) < 0.03  # side by side, not one ahead
    assert np.max(r["skate"]) < 1e-3


def test_walk_is_deterministic(human):
    a, _ = walk(human, (0.5, 0.0, 0.2), 1.0)
    b, _ = walk(human, (0.5, 0.0, 0.2), 1.0)
    assert np.array_equal(a["q"], b["q"])


# ----------------------------------------------------------------- eq 3.25–3.26
def test_distance_keeping_gradient_is_the_cost_derivative(human):
    c13 = human.chain("13dof")
    task = DistanceKeeping(human, c13, target=(3.0, 0.5, 1.0), distance=1.5)
    q = human.q_neutral.copy()
    q[:3] = (0.2, 0.0, -0.3)
    g = task.e2(q)
    eps = 1e-6
    for k in range(3):
        dq = np.zeros_like(q)
        dq[k] = eps
        fd = (task.cost(q + dq) - task.cost(q - dq)) / (2 * eps)
        assert g[k] == pytest.approx(fd, abs=1e-7)
    assert np.all(g[3:] == 0.0)  # only the root translations (eq 3.26)
    assert g[1] == 0.0  # no vertical component: the ground plane
    # at the right distance the task is satisfied
    q[:3] = (3.0 - 1.5, 0.0, 1.0)
    assert task.cost(q) == pytest.approx(0.0) and np.allclose(task.e2(q), 0.0)
    # the JointTask form reads the chain's values
    assert task.gradient(c13.get(q), c13, 0.0) == pytest.approx(task.e2(q))


def test_distance_keeping_needs_the_root_joints(human):
    with pytest.raises(ValueError, match="13dof"):
        DistanceKeeping(human, human.chain("10dof"), (1, 0, 0), 1.0)
    with pytest.raises(ValueError, match="distance"):
        DistanceKeeping(human, human.chain("13dof"), (1, 0, 0), -1.0)


def test_gaze_drives_the_walk_forward_then_side_steps():
    mod = load_experiment("locomotion")
    res = mod.run(seconds=9.0, dt=0.03)
    assert res["start_distance_m"] > 3.5
    assert abs(res["final_distance_m"] - res["keep_distance_m"]) < 0.3
    assert res["forward_weight_early"] > 0.6  # walks toward the ball first
    assert res["side_weight_late"] > 0.7  # then side-steps along with it
    assert res["max_foot_skate_m_s"] < 1e-3
    assert res["max_image_error"] < 0.05  # the gaze holds the ball while walking


def test_bad_inputs_are_clear_errors(human):
    loco = Locomotion(human)
    q = human.q_neutral.copy()
    with pytest.raises(ValueError, match="v_request"):
        loco.step(q, (np.nan, 0, 0), DT)
    with pytest.raises(ValueError, match="dt"):
        loco.step(q, (0, 0, 0), 0.0)
    with pytest.raises(ValueError, match="q_full"):
        loco.step(q[:5], (0, 0, 0), DT)
    with pytest.raises(ValueError, match="duty"):
        Locomotion(human, duty=0.4)
    with pytest.raises(ValueError, match="non-zero"):
        blend_cycles((0.0, 0.0))


def test_erratic_requests_never_cross_the_feet_nor_slide_them(human):
    """The gaze may ask for any direction at any time: the walk stays clean."""
    loco = Locomotion(human)
    rng = np.random.default_rng(0)
    data = human.model.createData()
    rf, lf = (human.model.getFrameId(f"{s}_foot") for s in ("right", "left"))
    q = human.q_neutral.copy()
    prev = {"right": True, "left": True}
    worst_skate, min_gap, v = 0.0, np.inf, np.zeros(3)
    for k in range(500):
        if k % 25 == 0:  # a new direction and speed every half second
            a, s = rng.uniform(-np.pi, np.pi), rng.uniform(0.0, 1.3)
            v = np.array([s * np.cos(a), 0.0, s * np.sin(a)])
        q_new, info = loco.step(q, v, DT)
        both = {s: info.stance[s] and prev[s] for s in prev}
        worst_skate = max(worst_skate, foot_skate(human, q, q_new, DT, both, data))
        prev, q = dict(info.stance), q_new
        pin.framesForwardKinematics(human.model, data, q)
        min_gap = min(min_gap, data.oMf[rf].translation[2] - data.oMf[lf].translation[2])
    assert worst_skate < 1e-3
    assert min_gap > 0.1  # right foot stays to the right of the left one (Z is right)


def test_leg_ik_is_closed_form_and_exact_on_reachable_targets():
    """Foot poses of random leg configurations (within the limits, knee bent): the
    closed-form IK puts the foot frame back on them (position and orientation), from a
    different start, without iterating; a target out of reach falls back to the
    iterations (least squares: the foot as close as the leg allows)."""
    import pinocchio as pin

    from servo.humanoid.locomotion import LEG_JOINTS, Locomotion

    h = load_humanoid()
    loco = Locomotion(h)
    m, d = h.model, h.model.createData()
    rng = np.random.default_rng(12)
    for side in ("right", "left"):
        iq = [h.q_index(f"{side}_{j}") for j in LEG_JOINTS]
        fid = m.getFrameId(f"{side}_foot")
        for _ in range(25):
            q = h.q_neutral.copy()
            q[[h.q_index(n) for n in ("root_x", "root_z")]] = rng.uniform(-1, 1, 2)
            q[h.q_index("root_yaw")] = rng.uniform(-3, 3)
            lo, hi = m.lowerPositionLimit[iq], m.upperPositionLimit[iq]
            q[iq] = lo + (hi - lo) * rng.uniform(0.2, 0.8, 6)
            q[iq[3]] = rng.uniform(0.2, 1.5)  # knee bent
            pin.framesForwardKinematics(m, d, q)
            target = d.oMf[fid].copy()
            q2 = q.copy()
            q2[iq] = 0.5 * (lo + hi) * 0.3
            resid = loco.solve_leg(q2, side, target)
            pin.framesForwardKinematics(m, d, q2)
            got = d.oMf[fid]
            # closed form: exact to rounding (the iterations stop at 1e-9 on log6)
            assert resid < 1e-12
            np.testing.assert_allclose(got.translation, target.translation, atol=1e-12)
            np.testing.assert_allclose(got.rotation, target.rotation, atol=1e-12)
    far = pin.SE3(np.eye(3), h.eyes_pose(h.q_neutral)[:3, 3] + [0.0, -3.0, 0.0])
    q = h.q_neutral.copy()
    assert loco.solve_leg(q, "right", far) > 1.0  # out of reach: best effort, reported
    assert np.isfinite(q).all()


@pytest.mark.bench
def test_locomotion_bench_same_walk_both_ways():
    """tools/bench/locomotion_bench.py: the closed-form and the iterative legs walk the
    same walk (joints within 1e-6 rad), its JSON keys; the iterative option is refused
    when misspelt."""
    from helpers import load_tool

    from servo.humanoid.locomotion import Locomotion

    res = load_tool("tools/bench/locomotion_bench.py").run(runs=1, ticks=90)
    assert res["max_joint_gap_rad"] < 1e-6
    assert res["ik_residual_m"] < 1e-9 and res["iterative_ik_residual_m"] < 1e-6
    assert res["us_per_tick"] > 0 and res["iterative_ratio"] > 0
    with pytest.raises(ValueError, match="leg_ik"):
        Locomotion(load_humanoid(), leg_ik="numeric")


def test_closed_form_leg_ik_matches_pinocchio_fk_on_random_reachable_targets():
    """Many random reachable foot poses (joints uniform within their limits, the knee
    anywhere from straight to deeply bent, the body anywhere): the closed form puts the
    foot frame on them to < 1e-6 m and 1e-6 of rotation, checked by Pinocchio's own
    forward kinematics, never falling back to the iterations; targets up to 1 cm
    beyond the straight leg are solved in closed form too (knee straight, foot
    orientation exact, the distance to the target reported)."""
    import pinocchio as pin

    from servo.humanoid.locomotion import LEG_JOINTS, Locomotion

    h = load_humanoid()
    loco = Locomotion(h)
    m, d = h.model, h.model.createData()
    rng = np.random.default_rng(2026)
    worst_p = worst_r = 0.0
    n = 0
    for side in ("right", "left"):
        iq = [h.q_index(f"{side}_{j}") for j in LEG_JOINTS]
        fid = m.getFrameId(f"{side}_foot")
        lo, hi = m.lowerPositionLimit[iq], m.upperPositionLimit[iq]
        for k in range(300):
            q = h.q_neutral.copy()
            q[[h.q_index(s) for s in ("root_x", "root_y", "root_z")]] = rng.uniform(-2, 2, 3)
            q[h.q_index("root_yaw")] = rng.uniform(-3.1, 3.1)
            q[iq] = rng.uniform(lo, hi)
            if k % 5 == 0:
                q[iq[3]] = rng.uniform(0.0, 1e-3)  # (nearly) straight knee: standing
            pin.framesForwardKinematics(m, d, q)
            target = d.oMf[fid].copy()
            q2 = q.copy()
            q2[iq] = 0.0
            resid = loco.solve_leg(q2, side, target)
            pin.framesForwardKinematics(m, d, q2)
            got = d.oMf[fid]
            worst_p = max(worst_p, float(np.linalg.norm(got.translation - target.translation)))
            worst_r = max(worst_r, float(np.abs(got.rotation - target.rotation).max()))
            assert resid < 1e-9
            assert np.all(q2[iq] >= lo) and np.all(q2[iq] <= hi)
            n += 1
    assert n == 600 and worst_p < 1e-6 and worst_r < 1e-6
    assert loco.ik_fallbacks == 0
    # beyond the straight leg by up to 1 cm: along the hip-foot line, knee straight
    hip_fid = m.getJointId("right_hip_Z")
    for excess in (1e-12, 1e-4, 3e-3, 9e-3):
        q = h.q_neutral.copy()
        iq = [h.q_index(f"right_{j}") for j in LEG_JOINTS]
        q[iq] = [0.3, 0.1, -0.2, 0.0, 0.2, 0.1]
        pin.framesForwardKinematics(m, d, q)
        fid = m.getFrameId("right_foot")
        hip = d.oMi[hip_fid].translation.copy()
        foot = d.oMf[fid].copy()
        u = (foot.translation - hip) / np.linalg.norm(foot.translation - hip)
        target = pin.SE3(foot.rotation, foot.translation + excess * u)
        q2 = h.q_neutral.copy()
        resid = loco.solve_leg(q2, "right", target)
        pin.framesForwardKinematics(m, d, q2)
        got = d.oMf[fid]
        assert resid == pytest.approx(excess, abs=1e-9)
        assert np.linalg.norm(got.translation - target.translation) == pytest.approx(
            excess, abs=1e-9)
        np.testing.assert_allclose(got.rotation, target.rotation, atol=1e-9)
        assert q2[iq[3]] == pytest.approx(0.0, abs=1e-6)  # the knee straight
    assert loco.ik_fallbacks == 0


def test_standing_and_walking_legs_never_iterate(human):
    """A standing body (straight legs: its feet at the very edge of their reach), then
    walking forward, sideways and turning round, then standing again: every leg solve
    is closed form (no fallback to the iterations), the feet on their targets."""
    loco = Locomotion(human)
    q = human.q_neutral.copy()
    worst = 0.0
    for k in range(400):
        if k < 50 or k >= 330:
            v = np.zeros(3)
        elif k < 150:
            v = np.array([0.9, 0.0, 0.0])
        elif k < 230:
            v = np.array([0.0, 0.0, -0.3])  # to the left (Z is right)
        else:
            v = np.array([-0.4, 0.0, 0.3])
        q, info = loco.step(q, v, DT)
        worst = max(worst, info.ik_residual_m)
    assert loco.ik_fallbacks == 0
    assert worst < 1e-3


def test_legs_posed_elsewhere_are_left_alone(human):
    """``step(..., legs=False)`` (a seated pose holds the legs): the walk's state goes
    on (root, phase) but the legs' joints stay as given -- no IK on feet the pose has
    taken off the ground, no fallback to the iterations."""
    from servo.humanoid.locomotion import LEG_JOINTS

    loco = Locomotion(human)
    q = human.q_neutral.copy()
    legs = [human.q_index(f"{s}_{j}") for s in ("right", "left") for j in LEG_JOINTS]
    q[legs] = np.linspace(0.0, 0.5, len(legs))  # a pose the feet do not agree with
    q[human.q_index("root_y")] = 0.4  # the pelvis lifted off its feet
    for _ in range(10):
        q_new, info = loco.step(q, np.array([0.5, 0.0, 0.0]), DT, legs=False)
        np.testing.assert_array_equal(q_new[legs], q[legs])
        q = q_new
    assert loco.ik_fallbacks == 0 and info.ik_residual_m == 0.0
    assert q[human.q_index("root_x")] > 0.0  # the root still follows the request


def test_standing_still_reuses_the_last_legs_bit_for_bit(human):
    """A tick with the same root, legs and foot targets as the last one gives the same
    legs: the locomotion keeps them (no kinematics, no IK) -- the same q, bit for bit,
    as solving again; walking (new targets every tick) solves."""
    a, b = Locomotion(human), Locomotion(human)
    qa = qb = human.q_neutral.copy()
    v_walk, v_stop = np.array([0.8, 0.0, 0.0]), np.zeros(3)
    hits, walking_hits = 0, 0
    for k in range(150):
        v = v_walk if 20 <= k < 70 else v_stop
        b.forget_legs()  # b solves every tick
        qa, ia = a.step(qa, v, 0.04)
        qb, ib = b.step(qb, v, 0.04)
        hit = a.reused_legs
        assert not b.reused_legs
        hits += hit
        walking_hits += hit and 20 < k < 70
        assert qa.tobytes() == qb.tobytes() and ia.ik_residual_m == ib.ik_residual_m
    assert a.ik_fallbacks == b.ik_fallbacks
    assert hits > 30 and walking_hits == 0  # standing still reuses, walking solves


def test_root_model_poses_the_hips_parent_as_the_whole_body():
    """The locomotion poses the hips' parent (the root) by the forward kinematics of a
    model of its supporting joints only (pin.buildReducedModel, every other joint
    locked): the same placement, bit for bit, as the whole body's forward kinematics."""
    rng = np.random.default_rng(4)
    for scale in (1.0, 0.93):
        h = load_humanoid(scale=scale)
        m = h.model
        parent = m.parents[m.getJointId("right_hip_Z")]
        assert parent == m.parents[m.getJointId("left_hip_Z")]
        keep = [j for j in m.supports[parent] if j > 0]
        reduced = pin.buildReducedModel(m, [j for j in range(1, m.njoints) if j not in keep],
                                        pin.neutral(m))
        d, rd = m.createData(), reduced.createData()
        nq = reduced.nq
        for _ in range(5000):
            q = h.q_neutral + rng.normal(0.0, 1.0, m.nq)
            pin.forwardKinematics(m, d, q)
            pin.forwardKinematics(reduced, rd, q[:nq])
            assert (d.oMi[parent].homogeneous.tobytes()
                    == rd.oMi[len(keep)].homogeneous.tobytes())
