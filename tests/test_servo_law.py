"""Control laws: gains, exponential decrease, saturation, tracking with α, the priority
cascade of secondary tasks, statuses and degenerate inputs (never NaN)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_experiment

from servo.features import Point, Points, Sphere, object_twist_in_camera
from servo.law import (
    AdaptiveGain,
    ConstantGain,
    Servo,
    TaskStatus,
    VisualTask,
    Weighted,
    pinv,
    saturate,
)
from servo.se3 import exp_se3, from_translation_thetau, inv, look_at
from servo.secondary.distance import DistanceTask

SQUARE = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])


class HeightTask:
    """h = ½ (camera height − h0)²; the camera position is c_w = −cRwᵀ ctw, moving the
    camera by v (camera frame) moves it by cRwᵀ v, so e2 = (z_c − h0) (cRw e_z, 0)."""

    name = "height"

    def __init__(self, h0):
        self.h0 = h0

    def _height(self, cMw):
        return float((-cMw[:3, :3].T @ cMw[:3, 3])[2])

    def cost(self, cMw, t):
        return 0.5 * (self._height(cMw) - self.h0) ** 2

    def gradient(self, cMw, t):
        return (self._height(cMw) - self.h0) * np.r_[cMw[:3, :3] @ [0, 0, 1.0], 0, 0, 0]

    def time_derivative(self, cMw, t):
        return np.zeros(6)


def test_adaptive_gain_shape():
    g = AdaptiveGain(4.0, 0.4, 30.0)
    assert g(0.0) == pytest.approx(4.0)
    assert g(1e3) == pytest.approx(0.4)
    h = 1e-7
    assert (g(h) - g(0.0)) / h == pytest.approx(-30.0, rel=1e-5)  # λ'(0) = −λ'0
    assert ConstantGain(0.5)(123.0) == 0.5
    with pytest.raises(ValueError):
        ConstantGain(-1.0)


def test_one_point_error_decreases_exponentially():
    """ė = −λ e when L L⁺ = I (one point, 2 rows): after 1 s at λ = 1, e ≈ e0 / e."""
    target = np.array([0.3, -0.2, 2.0])
    task = VisualTask(Point(target), desired=np.zeros(2), gain=1.0)
    servo = Servo(task)
    cMo = np.eye(4)
    e0 = task.error(task.features.value(cMo))
    dt = 1e-3
    for _ in range(1000):
        r = servo.compute(cMo)
        cMo = exp_se3(-r.twist, dt) @ cMo
    e1 = task.error(task.features.value(cMo))
    np.testing.assert_allclose(e1, e0 * np.exp(-1.0), rtol=2e-3)


def test_saturation_scales_the_whole_twist():
    T = np.array([0.5, -0.1, 0.05, 0.2, 1.4, -0.3])
    S = saturate(T, 0.2, 0.7)
    assert np.max(np.abs(S[:3])) <= 0.2 + 1e-15 and np.max(np.abs(S[3:])) <= 0.7 + 1e-15
    np.testing.assert_allclose(S / np.linalg.norm(S), T / np.linalg.norm(T))
    assert np.max(np.abs(S[:3])) == pytest.approx(0.2)  # the binding limit is reached
    np.testing.assert_array_equal(saturate(T * 0.01, 0.2, 0.7), T * 0.01)


def test_the_fused_steps_float_saturation_is_saturate_bit_for_bit():
    from servo.law import saturate_list

    rng = np.random.default_rng(12)
    limits = [(0.2, 0.7), (None, 0.7), (0.2, None), (1.6, 1.0)]
    twists = [rng.standard_normal(6) * rng.uniform(0.01, 5.0) for _ in range(400)]
    twists += [np.array([0.0, -0.0, 0.0, 0.0, 0.0, 0.0]), np.array([0.2, 0, 0, 0.7, 0, 0]),
               np.array([np.inf, 0, 0, 0, 0, 0]), np.array([np.nan, 1.0, 0, 0, 0, 0])]
    for T in twists:
        for vm, wm in limits:
            with np.errstate(invalid="ignore"):  # (inf / inf: the NaN twist's case)
                ref = saturate(T.copy(), vm, wm)
                got = np.array(saturate_list(T.tolist(), vm, wm))
            assert got.tobytes() == np.asarray(ref, dtype=float).tobytes(), (T, vm, wm)


def test_pinv_matches_numpy_and_reports_rank():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(8, 6))
    Ap, r = pinv(A)
    np.testing.assert_allclose(Ap, np.linalg.pinv(A), atol=1e-12)
    assert r == 6
    B = np.vstack([A[:2]] * 4)
    assert pinv(B)[1] == 2
    Z, r0 = pinv(np.zeros((3, 6)))
    assert r0 == 0 and np.all(Z == 0)
    assert pinv(np.full((2, 6), np.nan))[1] == 0


def _track(alpha, steps=150, dt=0.04):
    """A point target moving at 0.3 m/s sideways, camera 2 m away starting centred."""
    u = np.array([0.3, 0.0, 0.0])
    wMc = inv(look_at([0, -2.0, 1.0], [0, 0, 1.0]))
    p = np.array([0.0, 0.0, 1.0])
    task = VisualTask(Point([0, 0, 0]), desired=np.zeros(2), gain=1.0)
    servo = Servo(task, alpha=alpha)
    errs = []
    for _ in range(steps):
        wMo = np.eye(4)
        wMo[:3, 3] = p
        cMw = inv(wMc)
        cMo = cMw @ wMo
        r = servo.compute(cMo, v_obj=object_twist_in_camera(cMw, u, point=p))
        errs.append(r.error_norm)
        wMc = wMc @ exp_se3(r.twist, dt)
        p = p + u * dt
    return np.array(errs)


def test_tracking_alpha_sets_the_lag():
    e0, e9, e1 = _track(0.0), _track(0.9), _track(1.0)
    assert e0[-1] > 0.05  # α = 0 drags behind: v/(λ z) ≈ 0.15
    assert e1.max() < 1e-3  # α = 1: exact compensation, the target stays centred
    assert 0.05 < e9[-1] / e0[-1] < 0.15  # α = 0.9: 90 % compensated


def _redundant_setup():
    target = np.array([0.2, 0.1, 1.0])
    cMw = look_at([1.0, -2.5, 1.6], [0.0, 0.0, 1.0])
    task = VisualTask(Point(target), desired=np.zeros(2), gain=0.7)
    dist = DistanceTask(target, 1.5)
    height = HeightTask(1.0)
    return task, dist, height, cMw


def test_secondary_tasks_do_not_disturb_the_primary_task():
    task, dist, height, cMw = _redundant_setup()
    L = task.features.interaction(cMw)
    bare = Servo(task).compute(cMw, cMw=cMw)
    both = Servo(task, [Weighted(dist, 1.0), Weighted(height, 2.0)]).compute(cMw, cMw=cMw)
    assert np.linalg.norm(both.twist - bare.twist) > 1e-2  # the secondary tasks act…
    assert np.max(np.abs(L @ (both.twist - bare.twist))) < 1e-9  # …but not on ṡ
    # lower priority does not disturb higher: height moves orthogonally to distance's gradient
    g_dist = dist.gradient(cMw, 0.0)
    only_dist = Servo(task, [dist]).compute(cMw, cMw=cMw)
    assert abs(g_dist @ (both.twist - only_dist.twist)) < 1e-9
    assert abs(g_dist @ both.secondary["height"]) < 1e-9
    # summed (the thesis): the two secondary tasks interfere
    summed = Servo(task, [(dist, 1.0), (height, 2.0)], cascade=False).compute(cMw, cMw=cMw)
    assert abs(g_dist @ summed.secondary["height"]) > 1e-3


def test_cascade_reaches_both_secondary_goals_while_the_primary_converges():
    task, dist, height, cMw = _redundant_setup()
    servo = Servo(task, [dist, height])
    dt = 0.04
    for _ in range(400):
        r = servo.compute(cMw, cMw=cMw)
        cMw = exp_se3(-r.twist, dt) @ cMw
    assert r.status is TaskStatus.CONVERGED
    assert task.features.depth(cMw) == pytest.approx(1.5, abs=1e-3)
    assert height._height(cMw) == pytest.approx(1.0, abs=1e-3)


class BrokenTask:
    """A secondary task whose gradient blew up (NaN / inf)."""

    name = "broken"

    def cost(self, cMw, t):
        return float("nan")

    def gradient(self, cMw, t):
        return np.array([np.nan, np.inf, 0, 0, 0, 0])

    def time_derivative(self, cMw, t):
        return np.full(6, np.nan)


def test_a_broken_secondary_task_cannot_poison_the_twist():
    task, dist, _, cMw = _redundant_setup()
    r = Servo(task, [BrokenTask(), dist]).compute(cMw, cMw=cMw)
    assert np.all(np.isfinite(r.twist)) and r.status is TaskStatus.RUNNING
    np.testing.assert_allclose(r.twist, Servo(task, [dist]).compute(cMw, cMw=cMw).twist)


def test_status_converged_and_running():
    cdMo = from_translation_thetau([0, 0, 0.75], [0, 0, 0])
    task = VisualTask(Points(SQUARE), cdMo)
    assert Servo(task).compute(cdMo).status is TaskStatus.CONVERGED
    start = from_translation_thetau([0.15, -0.1, 1], np.radians([10, -10, 50]))
    r = Servo(task).compute(start)
    assert r.status is TaskStatus.RUNNING and r.reason == ""
    assert np.all(np.isfinite(r.twist)) and np.linalg.norm(r.twist) > 0


def test_status_impossible_behind_the_camera_gives_zero_twist():
    task = VisualTask(Points(SQUARE), from_translation_thetau([0, 0, 0.75], [0, 0, 0]))
    behind = from_translation_thetau([0, 0, -1.0], [0, 0, 0])
    r = Servo(task).compute(behind)
    assert r.status is TaskStatus.IMPOSSIBLE and "behind" in r.reason
    np.testing.assert_array_equal(r.twist, 0.0)
    assert np.all(np.isfinite(r.value)) and np.all(np.isfinite(r.error))


def test_status_impossible_out_of_image_beyond_margin():
    task = VisualTask(Point([0, 0, 0]), desired=np.zeros(2), margin=0.2)
    inside = from_translation_thetau([0.5, 0, 1.0], [0, 0, 0])  # x = 0.5 < 0.577 + 0.2
    outside = from_translation_thetau([1.5, 0, 1.0], [0, 0, 0])  # x = 1.5
    assert Servo(task).compute(inside).status is TaskStatus.RUNNING
    r = Servo(task).compute(outside)
    assert r.status is TaskStatus.IMPOSSIBLE and "outside the image" in r.reason
    assert (
        Servo(VisualTask(Point([0, 0, 0]), np.zeros(2), margin=None)).compute(outside).status
        is TaskStatus.RUNNING
    )


def test_status_impossible_on_blocking_rank_loss():
    """Two coincident 3D points asked to appear at two different image places: L has rank 2
    instead of 4 and the error lies in the lost directions."""
    cdMo = from_translation_thetau([0, 0, 1.0], [0, 0, 0])
    distinct = Points([[-0.1, 0, 0], [0.1, 0, 0]])
    s_star, L_star = distinct.value_and_interaction(cdMo)
    task = VisualTask(Points([[0.0, 0, 0]] * 2), s_star, desired_interaction=L_star)
    r = Servo(task).compute(cdMo)
    assert r.status is TaskStatus.IMPOSSIBLE and "rank" in r.reason
    assert np.all(np.isfinite(r.twist))


def test_degenerate_inputs_never_nan():
    eye = np.eye(4)
    cases = [
        VisualTask(Point([0.1, 0.1, 0.0]), np.zeros(2)),  # point at depth 0
        VisualTask(Sphere([0, 0, 2.0], 0.0), np.array([0.1, 0, 0, 0, 0])),  # zero radius
        VisualTask(Points([[0.05, 0.0, 1.0]] * 4), np.zeros(8)),  # coincident points
        VisualTask(
            Points(SQUARE),
            from_translation_thetau([0, 0, 0.75], [0, 0, 0]),
            interaction="mean",
            gain=AdaptiveGain(),
        ),
    ]
    for task in cases:
        for pose in (eye, from_translation_thetau([0, 0, 1e-12], [0, 0, 0])):
            r = Servo(task, v_max=0.2, w_max=0.7).compute(pose)
            assert np.all(np.isfinite(r.twist)) and np.all(np.isfinite(r.error))
            assert isinstance(r.status, TaskStatus)
    r = Servo(cases[0]).compute(eye)
    assert r.status is TaskStatus.IMPOSSIBLE


def test_bad_configuration_gives_clear_errors():
    with pytest.raises(ValueError, match="needs L"):
        VisualTask(Points(SQUARE), np.zeros(8), interaction="desired")
    with pytest.raises(ValueError, match="4x4 pose cdMo or a vector of 8"):
        VisualTask(Points(SQUARE), np.zeros(3))
    with pytest.raises(ValueError, match="interaction must be"):
        VisualTask(Points(SQUARE), np.zeros(8), interaction="average")
    task = VisualTask(Points(SQUARE), np.zeros(8))
    with pytest.raises(ValueError, match="alpha"):
        Servo(task, alpha=1.5)
    with pytest.raises(ValueError, match="not a secondary task"):
        Servo(task, [42])
    with pytest.raises(ValueError, match="4x4"):
        Servo(task).compute(np.eye(3))


# --------------------------------------------------------------------------- experiments
def test_monet_centres_the_painting_fronto_parallel(tmp_path):
    mod = load_experiment("monet")
    res = mod.run()
    m = res["metrics"]
    assert m["status"] == "converged"
    assert m["final_error"] < 1e-3
    # a = 0.25 for a 0.8 m wide painting: seen from 0.4 / 0.25 = 1.6 m, facing the wall
    assert m["final_distance_m"] == pytest.approx(1.6, abs=5e-3)
    assert m["final_axis_angle_deg"] < 0.5
    png = mod.plot(res["history"], tmp_path)
    assert png.stat().st_size > 20_000


def test_tracking_experiment_orders_the_three_alphas():
    m = load_experiment("tracking").run(steps=120)["metrics"]
    e0, e9, e1 = m["alpha_0"], m["alpha_0.9"], m["alpha_1"]
    assert e0["peak_error"] > 0.1 and e0["final_error"] > 0.05  # drag, never vanishes
    assert 0.05 < e9["peak_error"] / e0["peak_error"] < 0.15
    assert e1["peak_error"] < 2e-3


def test_sphere_pursuit_keeps_distance_and_size_when_compensated():
    m = load_experiment("sphere_pursuit").run()["metrics"]
    full, none = m["alpha_1"], m["alpha_0"]
    assert full["max_distance_deviation_m"] < 0.02
    assert full["max_relative_size_change"] < 0.01
    assert full["final_centre_error"] < 1e-3
    assert none["max_distance_deviation_m"] > 0.1  # the lag also lets the distance drift
    assert full["impossible_ticks"] == none["impossible_ticks"] == 0


@pytest.mark.parametrize("mode", ["current", "mean", "desired"])
def test_compute_on_the_poses_rows_is_compute_on_its_array(mode):
    """Servo.compute(cMo.tolist()) gives compute(cMo)'s result bit for bit (the fused
    step on the rows, the general path on their array), points behind the camera too."""
    from servo.se3 import inv_rows

    rng = np.random.default_rng(31)
    pts = Points([[-0.2, -0.15, 0.0], [0.2, -0.15, 0.05], [0.2, 0.15, 0.0], [-0.2, 0.15, 0.0]])
    cdMo = look_at((0.1, -0.2, -2.0), (0.0, 0.0, 0.0))
    for k in range(300):
        cMo = look_at(rng.normal(size=3) * 0.4 + (0.0, 0.0, -2.5), rng.normal(size=3) * 0.05)
        if k % 25 == 0:
            cMo = look_at((0.0, 0.0, -2.5), (0.0, 0.0, -5.0))  # the points behind the camera
        wMc = inv(cMo)
        cMo = inv(wMc)  # (the camera's pose and the inverse the step reads)
        servo = Servo(VisualTask(pts, cdMo, interaction=mode, gain=1.5), v_max=1.0, w_max=0.8)
        rows = servo.compute(inv_rows(wMc), 0.0)
        full = servo.compute(cMo, 0.0)
        assert type(rows) is type(full)
        assert rows.twist.tobytes() == full.twist.tobytes()
        assert rows.status is full.status and rows.reason == full.reason
        assert rows.value.tobytes() == full.value.tobytes()
        assert rows.error.tobytes() == full.error.tobytes()
