"""ViSP users: camera intrinsics (pixels ↔ normalised), Points.from_pixels, the ViSP- and
Corke-compatible configurations reproducing both libraries' examples, and the two
experiments that show them."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import load_tool, run_tool_json

from servo import compat
from servo.camera import CameraParameters
from servo.features import Points
from servo.law import AdaptiveGain
from servo.se3 import exp_se3, exp_se3_first_order, from_translation_thetau, move_camera

CAM = CameraParameters(px=800, py=600, u0=330, v0=250, width=640, height=480)


def test_pixel_normalised_conversions_are_visp_formulas_and_invert():
    uv = np.array([[330.0, 250.0], [730.0, 550.0], [0.0, 0.0]])
    xy = CAM.normalized(uv)
    np.testing.assert_allclose(xy, [[0, 0], [0.5, 0.5], [-330 / 800, -250 / 600]])
    np.testing.assert_allclose(CAM.pixels(xy), uv)
    np.testing.assert_allclose(CAM.features(uv), xy.reshape(-1))
    np.testing.assert_allclose(CAM.feature_pixels(CAM.features(uv)), uv)
    assert CAM.to_normalized_distance(0.5) == pytest.approx(0.5 / np.sqrt(800 * 600))
    assert CAM.to_pixel_distance(CAM.to_normalized_distance(3.0)) == pytest.approx(3.0)
    assert list(CAM.in_image([[10, 10], [700, 10], [-1, 5]])) == [True, False, False]
    x_max, y_max = CAM.image_half_extent()
    assert x_max == pytest.approx(330 / 800) and y_max == pytest.approx(250 / 600)


def test_camera_constructors_and_bad_values():
    c = CameraParameters.from_fov(640, 480, 60.0)
    assert c.px == c.py == pytest.approx(320 / np.tan(np.radians(30)))
    assert (c.u0, c.v0) == (320, 240)
    k = CameraParameters.from_focal(8e-3, 10e-6, 1000, 1000)  # Corke's CentralCamera.Default
    assert (k.px, k.py, k.u0, k.v0) == pytest.approx((800, 800, 500, 500))
    for bad in (dict(px=0), dict(py=float("nan")), dict(width=0), dict(height=2.5)):
        kw = dict(px=800, py=800, u0=320, v0=240, width=640, height=480) | bad
        with pytest.raises(ValueError, match="CameraParameters"):
            CameraParameters(**kw)
    with pytest.raises(ValueError, match="pairs"):
        CAM.normalized([1.0, 2.0, 3.0])


def test_vertical_fov_projection_and_back_projection():
    c = CameraParameters.from_vfov(640, 360, 60.0)
    assert c.px == c.py == 180 / np.tan(np.radians(30))
    assert (c.u0, c.v0, c.width, c.height) == (320, 180, 640, 360)
    with pytest.raises(ValueError, match="vfov"):
        CameraParameters.from_vfov(640, 360, 180.0)
    P = np.array([[0.3, -0.2, 2.0], [1.0, 1.0, -1.0], [0.0, 0.0, 1e-12]])
    uv, z = c.project(P)
    assert np.array_equal(z, P[:, 2])
    np.testing.assert_allclose(uv[0], [320 + c.px * 0.15, 180 - c.py * 0.1])
    assert np.all(np.isinf(uv[1:]))  # behind, or on the optical centre: inf, no NaN
    assert c.project(P[0])[0].shape == (2,)
    np.testing.assert_allclose(c.back_project(*uv[0], 2.0), P[0], atol=1e-12)
    # the same pixels as normalising first (ViSP's pixels of x = X/Z), to rounding
    np.testing.assert_allclose(uv[0], c.pixels(P[0, :2] / P[0, 2]), rtol=1e-15)
    np.testing.assert_allclose(c.K() @ P[0] / P[0, 2], [*uv[0], 1.0], rtol=1e-15)


def test_points_from_pixels_back_project_to_the_same_pixels():
    uv = np.array([[100.0, 80.0], [500.0, 120.0], [320.0, 400.0]])
    cMo = from_translation_thetau([0.1, -0.2, 1.5], [0.2, -0.1, 0.3])
    pts = Points.from_pixels(uv, [1.0, 2.0, 1.5], CAM, cMo)
    np.testing.assert_allclose(CAM.feature_pixels(pts.value(cMo)), uv, atol=1e-9)
    np.testing.assert_allclose(pts.camera_points(cMo)[:, 2], [1.0, 2.0, 1.5])
    with pytest.raises(ValueError, match="depths"):
        Points.from_pixels(uv, 0.0, CAM)


def test_first_order_update_is_corkes_delta():
    from spatialmath import SE3  # Corke's spatialmath (a peer of tools/bench)

    T = np.array([0.02, -0.01, 0.03, 0.05, -0.02, 0.04])
    np.testing.assert_allclose(exp_se3_first_order(T, 1.0), SE3.Delta(T).A, atol=1e-15)
    D = exp_se3_first_order(T, 1e-3)
    np.testing.assert_allclose(D, exp_se3(T, 1e-3), atol=1e-9)  # agrees to first order
    cMo = from_translation_thetau([0, 0, 1], [0, 0, 0])
    np.testing.assert_allclose(move_camera(cMo, T, 0.5), exp_se3(-T, 0.5) @ cMo)
    with pytest.raises(ValueError, match="update"):
        move_camera(cMo, T, 0.5, "euler")


def test_visp_convention_reproduces_the_tutorial_counts_in_a_few_lines():
    square = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])
    cdMo = from_translation_thetau([0, 0, 0.75], [0, 0, 0])
    cMo = from_translation_thetau([0.15, -0.1, 1.0], np.radians([10, -10, 50]))
    counts = {}
    for g, gain in (("constant", None), ("adaptive", AdaptiveGain(4.0, 0.4, 30.0))):
        for mode in ("current", "desired", "mean"):
            task = compat.visual_task(Points(square), cdMo, compat.VISP, None, mode, gain)
            run = compat.run(compat.servo(task, compat.VISP), cMo, compat.VISP)
            counts[g, mode] = run.iterations
    assert [counts["constant", m] for m in ("current", "desired", "mean")] == [191, 211, 203]
    assert [counts["adaptive", m] for m in ("current", "desired", "mean")] == [91, 101, 96]
    # the engine's defaults differ on purpose (a field-of-view margin): the convention says how
    assert compat.VISP.margin is None and compat.VISP.precision == 1e-2


def test_corke_convention_follows_the_toolbox_step_by_step():
    exp = load_tool("tools/experiments/corke_ibvs.py")
    bench = load_tool("tools/bench/servo_bench.py")
    ibvs, P, pd, wMc0 = bench.corke_setup()
    np.testing.assert_allclose(P.T, exp.P)
    np.testing.assert_allclose(pd.T, exp.DESIRED_PX)
    np.testing.assert_allclose(wMc0, exp.WMC0, atol=1e-15)
    _, pos_c, err_c = bench.corke_run(ibvs, 100)
    r = exp.ibvs()
    k = int(np.nonzero(err_c < 0.5)[0][0])
    assert r.iterations == k == 84
    # the toolbox applied the step-k twist too: same pose after the same k + 1 moves
    np.testing.assert_allclose(np.linalg.inv(r.cMo)[:3, 3], pos_c[k], atol=1e-9)
    errs = [exp.CAMERA.to_pixel_distance(float(np.linalg.norm(e))) for e in r.errors]
    np.testing.assert_allclose(errs, err_c[: k + 1], rtol=1e-9)


def test_conventions_refuse_a_pixel_rule_without_a_camera():
    with pytest.raises(ValueError, match="CameraParameters"):
        compat.visual_task(Points([[0, 0, 1.0]] * 4), np.zeros(8), compat.CORKE)
    with pytest.raises(ValueError, match="exactly one"):
        compat.Convention("x", gain=0.1)


def test_visp_camera_experiment(tmp_path):
    res = run_tool_json("tools/experiments/visp_camera.py", "--out", str(tmp_path))
    assert res["constant"] == {"current": 191, "desired": 211, "mean": 203}
    assert res["adaptive"] == {"current": 91, "desired": 101, "mean": 96}
    assert res["final_error_px"] < 8.0  # ‖e‖ < 1e-2 normalised = 8 px at px = 800
    import imageio.v3 as iio

    img = iio.imread(tmp_path / "visp_camera.png")
    assert img.shape[0] > 300 and img.std() > 10


def test_corke_ibvs_experiment(tmp_path):
    res = run_tool_json("tools/experiments/corke_ibvs.py", "--out", str(tmp_path))
    assert res["first_order"]["steps"] == 84
    assert res["first_order"]["final_error_px"] < 0.5
    np.testing.assert_allclose(res["first_order"]["final_camera_position"], [0, 0, 2], atol=1e-3)
    assert 0 < res["update_gap_m"] < 1e-3  # first-order vs exact update: close, not equal
    import imageio.v3 as iio

    img = iio.imread(tmp_path / "corke_ibvs.png")
    assert img.shape[0] > 300 and img.std() > 10
