"""The two joint-limit methods of the thesis (§3.3, eq 3.9–3.15)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_tool

from servo.features import Point
from servo.humanoid.gaze import GazeServo, look_at_point
from servo.humanoid.limits import GradientLimits, PerAxisLimits, thresholds, violation
from servo.humanoid.model import load_humanoid
from servo.law import TaskStatus


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def test_thresholds_eq_3_9():
    lo, hi = thresholds([-1.0, 0.0], [1.0, 3.0], rho=0.1)
    np.testing.assert_allclose(lo, [-0.8, 0.3])
    np.testing.assert_allclose(hi, [0.8, 2.7])
    with pytest.raises(ValueError, match="rho"):
        GradientLimits(rho=0.6)
    with pytest.raises(ValueError, match="lower < upper"):
        thresholds([1.0], [1.0])


def test_gradient_cost_and_its_gradient():
    g = GradientLimits(rho=0.1, beta=10.0)
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    assert g.cost([0.5, -0.7, 0.0], lo, hi) == 0.0  # between thresholds: no cost
    q = np.array([0.9, -0.95, 0.1])
    # h = β Σ s²/Δq with s = (0.1, −0.15, 0), Δq = 2
    assert g.cost(q, lo, hi) == pytest.approx(10.0 * (0.01 + 0.0225) / 2.0)
    e2 = g.gradient(q, lo, hi)
    eps = 1e-7
    fd = [
        (g.cost(q + eps * d, lo, hi) - g.cost(q - eps * d, lo, hi)) / (2 * eps) for d in np.eye(3)
    ]
    np.testing.assert_allclose(e2, fd, rtol=1e-6)
    assert e2[0] > 0 and e2[1] < 0  # −e2 pushes back toward the middle


SIX = ["middle_thoracic_Y", "middle_cervical_Z", "middle_cervical_X", "middle_cervical_Y"]
SIX += ["eye_yaw", "eye_pitch"]


def random_task(h, rng, k=2, n=6):
    """W = H = L·J of an image point for a real chain of the humanoid (n = 6: thorax yaw,
    neck 3, eyes 2; n = 5: the 5-DoF chain) at a random posture; E a basis of Ker W."""
    chain = h.chain(SIX if n == 6 else "5dof")
    q = h.q_neutral.copy()
    q[chain.q_index] = rng.uniform(0.3 * chain.lower, 0.3 * chain.upper)
    M = h.eyes_pose(q)
    target = M[:3, 3] + 1.5 * M[:3, 2] + rng.normal(scale=0.3, size=3)
    W = Point(target).interaction(np.linalg.inv(M)) @ chain.jacobian(q)
    U, S, Vt = np.linalg.svd(W)
    E = Vt[k:].T
    Wp = np.linalg.pinv(W)
    return W, Wp, E


def test_per_axis_cuts_the_axis_exactly_without_touching_the_task(human):
    rng = np.random.default_rng(1)
    W, Wp, E = random_task(human, rng)
    lo, hi = -np.ones(6), np.ones(6)
    qdot = Wp @ rng.normal(size=2)
    q = np.zeros(6)
    k = int(np.argmax(np.abs(qdot)))
    q[k] = 0.95 * np.sign(qdot[k])  # in the critical zone, moving toward the limit
    m = PerAxisLimits(rho=0.1)
    res = m.apply(q, qdot, E, lo, hi)
    assert not res.impossible and list(res.in_difficulty) == [k]
    assert res.qdot[k] == 0.0
    np.testing.assert_allclose(W @ res.qdot, W @ qdot, atol=1e-12)  # eq 3.13: task kept
    # same motion from the null projector P = E Eᵀ (no basis)
    res2 = m.apply(q, qdot, None, lo, hi, null_projector=E @ E.T, n_r=E.shape[1])
    np.testing.assert_allclose(res2.qdot, res.qdot, atol=1e-12)


def test_per_axis_several_axes_and_impossible_when_p_exceeds_n_r(human):
    rng = np.random.default_rng(2)
    W, Wp, E = random_task(human, rng, k=2, n=5)  # n_r = 3
    lo, hi = -np.ones(5), np.ones(5)
    qdot = Wp @ rng.normal(size=2)
    q = 0.95 * np.sign(qdot)
    m = PerAxisLimits()
    q3 = q.copy()
    q3[3:] = 0.0  # three axes in difficulty = n_r: solvable, all three cut
    res = m.apply(q3, qdot, E, lo, hi)
    assert not res.impossible and sorted(res.in_difficulty) == [0, 1, 2]
    np.testing.assert_allclose(res.qdot[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(W @ res.qdot, W @ qdot, atol=1e-10)
    res = m.apply(q, qdot, E, lo, hi)  # five axes in difficulty > n_r = 3
    assert res.impossible and "impossible" in res.reason
    assert np.all(res.qdot == 0.0)


def test_axes_moving_away_from_their_limit_are_left_alone(human):
    rng = np.random.default_rng(3)
    W, Wp, E = random_task(human, rng)
    qdot = Wp @ rng.normal(size=2)
    q = -0.95 * np.sign(qdot)  # all in the zone but leaving it
    res = PerAxisLimits().apply(q, qdot, E, -np.ones(6), np.ones(6))
    assert res.in_difficulty.size == 0 and np.array_equal(res.qdot, qdot)


def reference_case(h):
    """The benchmark's case: neck yaw at 1.40 rad, target 2 m away at 110° yaw, 10° up."""
    q0 = h.q_neutral.copy()
    q0[h.q_index("middle_cervical_Y")] = 1.40
    p = h.eyes_pose(h.q_neutral)[:3, 3]
    y, e = np.deg2rad(110), np.deg2rad(10)
    return q0, p + 2.0 * np.array([np.cos(e) * np.cos(y), np.sin(e), -np.cos(e) * np.sin(y)])


def test_plain_pinv_overshoots_and_both_methods_do_not(human):
    q0, target = reference_case(human)
    chain = list(human.chain("10dof").joint_names[:8])  # eyes locked: the neck must turn
    worst = {}
    for name, limits in [
        ("none", None),
        ("gradient", GradientLimits(beta=10.0)),
        ("per_axis", PerAxisLimits()),
    ]:
        servo = GazeServo(
            human, chain, look_at_point(target), gain=5.0, limits=limits, hard_limits=False
        )
        c, q, w = servo.chain, q0, 0.0
        for k in range(300):
            q, st, _ = servo.step(q, 0.01, k * 0.01)
            w = max(w, violation(c.get(q), c.lower, c.upper).max())
            if st is not TaskStatus.RUNNING:
                break
        worst[name] = w
        assert st is TaskStatus.CONVERGED, name
    assert worst["none"] > 0.02  # the neck turns past its ±90°
    assert worst["gradient"] == 0.0 and worst["per_axis"] == 0.0


def test_joint_limits_gains_experiment_small_run(tmp_path):
    mod = load_tool("tools/experiments/joint_limits_gains.py")
    out = mod.run(out=tmp_path, duration=3.0)
    m = out["max_normalised_excursion"]
    assert set(m) == {"beta_0.1", "beta_1", "beta_10", "per_axis"}
    # β too weak lets the axes go further into the critical zone than β = 10 (Fig 3.9)
    assert m["beta_0.1"] > m["beta_10"]
    assert m["per_axis"] <= 1.0 and m["beta_10"] <= 1.0
    # every run tracks the whole sweep: the four are compared over the same duration
    assert out["stopped_at_s"] == dict.fromkeys(m) and out["all_tracked_whole_way"]
    assert out["max_image_error"]["per_axis"] < 1e-3
    assert (tmp_path / "joint_limits_gains.png").stat().st_size > 10_000


def test_joint_limits_body_experiment_small_run(tmp_path):
    mod = load_tool("tools/experiments/joint_limits_body.py")
    out = mod.run(out=tmp_path, duration=4.0)
    v = out["max_violation_rad"]
    assert v["none"] > 0.05  # without limits the eyes and neck turn past their range
    assert v["gradient"] == 0.0 and v["per_axis"] == 0.0
    # each method keeps the limits by itself: no guard needed (the gradient by the
    # thesis's stop rule; the bare secondary task crosses)
    assert out["max_violation_rad_method_alone"] == {
        "none": v["none"],
        "gradient": 0.0,
        "per_axis": 0.0,
    }
    assert out["guard_ticks"]["gradient"] == 0 and out["guard_ticks"]["per_axis"] == 0
    assert out["max_violation_rad_bare_gradient"] > 0.05
    entry = out["zone_entry_s"]["per_axis"]
    assert entry["eyes"] < entry["neck"] and entry["eyes"] < entry["pelvis"]  # eyes first
    for m in ("gradient", "per_axis"):  # everything stopped: impossible, reported
        assert out["stopped_at_s"][m] is not None
        assert "impossible" in out["stop_reason"][m]
        assert out["final_deg"][m]["pelvis"][0] < -30  # the body leans back
    assert (tmp_path / "joint_limits_body.png").stat().st_size > 10_000


def test_per_axis_basis_and_projector_forms_take_one_rank_decision():
    """``E F⁺ S`` (rcond 1e-5 on F) and ``P[:, K] P[K, K]⁺ S`` (1e-10 on the Gram P[K, K]):
    the same cut on two axes; and the same verdict when the task nearly needs axis 0
    (E[0, :] ~ 1e-6, F's σ ratio ~ 1.6e-6): a cut there would be a motion ~1e6× the
    velocity, both refuse it (the least-squares solve this replaced,
    ``lstsq(rcond=None)``, took it: q̇ ~ 1.6e6 against the projector form's refusal)."""
    rng = np.random.default_rng(7)
    n = 6
    for W in (rng.normal(size=(2, n)), np.vstack([np.eye(n)[0] + 1e-6 * rng.normal(size=n),
                                                  rng.normal(size=n)])):
        U, S, Vt = np.linalg.svd(W)
        E = Vt[2:].T
        qdot = np.linalg.pinv(W) @ rng.normal(size=2)
        q = np.zeros(n)
        K = np.argsort(-np.abs(qdot))[:2]
        if 0 not in K:
            K[1] = 0
        q[K] = 0.95 * np.sign(qdot[K])
        m = PerAxisLimits()
        res = m.apply(q, qdot, E, -np.ones(n), np.ones(n))
        res2 = m.apply(q, qdot, None, -np.ones(n), np.ones(n), null_projector=E @ E.T, n_r=4)
        assert res.impossible == res2.impossible
        assert sorted(res.in_difficulty) == sorted(res2.in_difficulty)
        np.testing.assert_allclose(res2.qdot, res.qdot, atol=1e-10)
        if not res.impossible:
            np.testing.assert_allclose(res.qdot[K], 0.0, atol=1e-12)
            np.testing.assert_allclose(W @ res.qdot, W @ qdot, atol=1e-10)
    assert res.impossible  # the second task: axis 0 cannot be cut
