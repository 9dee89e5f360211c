"""Lighting criteria (thesis §2.6, eq 2.24–2.29) on real pyrender renders (EGL)."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import load_experiment

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools" / "experiments"))

import trimesh  # noqa: E402
from _render import TargetRenderer, bumpy_bust  # noqa: E402

from servo.se3 import exp_se3, look_at  # noqa: E402
from servo.secondary.lighting import (  # noqa: E402
    CameraLighting,
    LightLighting,
    View,
    criterion_cost,
    image_gradient,
)


@pytest.fixture
def sphere_renderer():
    # one renderer at a time: closing a pyrender EGL renderer ends the shared display
    r = TargetRenderer(trimesh.creation.icosphere(3, 0.5), size=(48, 48))
    yield r
    r.close()


def ramp_view(c=0.2, depth=2.0, only_centre=True):
    """Intensity I = 0.5 + c·X (X normalised), target = the centre pixel (or all)."""
    n, f = 9, 10.0
    u = np.arange(n)
    X = (u - 4) / f
    intensity = np.tile(0.5 + c * X, (n, 1))
    d = np.zeros((n, n))
    if only_centre:
        d[4, 4] = depth
    else:
        d[:] = depth
    return View(intensity, d, f, f, 4.0, 4.0)


def test_criteria_by_hand_on_a_synthetic_image():
    v = ramp_view(only_centre=False)
    assert criterion_cost(v, "luminance") == pytest.approx(-0.5)
    # I_X = c everywhere, I_Y = 0: contrast = −c² (2-pixel-eroded interior)
    assert criterion_cost(v, "contrast") == pytest.approx(-0.04)
    empty = View(v.intensity, np.zeros_like(v.depth), 10, 10, 4, 4)
    assert criterion_cost(empty, "luminance") == 0.0


def test_image_gradient_eq_2_24_by_hand():
    # one target pixel at the principal point, depth Z: L_X = (−1/Z, 0, 0, 0, −1, 0)
    # e2 = I_X L_X + I_Y L_Y = (−c/Z, 0, 0, 0, −c, 0): descending it (T = −λ e2) moves
    # the camera right (v_x > 0), so the pattern slides left and the brighter right part
    # of the ramp comes onto the target pixel
    g = image_gradient(ramp_view(c=0.2, depth=2.0), "luminance")
    np.testing.assert_allclose(g, [-0.1, 0, 0, 0, -0.2, 0], atol=1e-12)
    # a linear ramp has no second derivative: the contrast gradient (eq 2.27–2.28) vanishes
    assert np.allclose(image_gradient(ramp_view(only_centre=False), "contrast"), 0.0)


def test_render_conventions_light_and_camera(sphere_renderer):
    cMw = look_at([0.0, -3.0, 0.0], [0.0, 0.0, 0.0])  # world +x is the image's right
    v = sphere_renderer(cMw, look_at([3.0, 0.0, 0.0], [0.0, 0.0, 0.0]))  # light from +x
    assert 400 < v.mask.sum() < 2000  # the sphere is there, not the whole image
    h, w = v.intensity.shape
    right = v.intensity[:, w // 2 + 2:][v.mask[:, w // 2 + 2:]].mean()
    left = v.intensity[:, : w // 2 - 2][v.mask[:, : w // 2 - 2]].mean()
    assert right > left + 0.3
    assert v.depth[v.mask].min() == pytest.approx(2.5, abs=0.05)  # 3 m − radius 0.5
    front = sphere_renderer(cMw, look_at([0.0, -3.0, 0.0], [0, 0, 0]))
    back = sphere_renderer(cMw, look_at([0.0, 3.0, 0.0], [0, 0, 0]))
    assert criterion_cost(front, "luminance") < criterion_cost(back, "luminance") - 0.5


def test_finite_gradient_is_a_descent_direction_for_camera_and_light(sphere_renderer):
    lMw = look_at([0.0, 3.0, 2.0], [0.0, 0.0, 0.0])
    cMw = look_at([3.0, -0.5, 0.3], [0.0, 0.0, 0.0])
    cam_task = CameraLighting(sphere_renderer, lMw, "luminance")
    g = cam_task.gradient(cMw, 0.0)
    step = exp_se3(g / np.linalg.norm(g), 0.1) @ cMw  # the camera applies T = −g
    assert cam_task.cost(step, 0.0) < cam_task.cost(cMw, 0.0) - 0.01
    light_task = LightLighting(sphere_renderer, cMw, "luminance")
    gl = light_task.gradient(lMw, 0.0)
    step = exp_se3(gl / np.linalg.norm(gl), 0.1) @ lMw
    assert light_task.cost(step, 0.0) < light_task.cost(lMw, 0.0) - 0.01
    with pytest.raises(ValueError, match="criterion"):
        CameraLighting(sphere_renderer, lMw, "sharpness")


def test_sphere_camera_moves_between_light_and_object():
    exp = load_experiment("lighting")
    res, _ = exp.sphere_case(n_ticks=45, size=(40, 40))
    assert res["angle_to_light_start_deg"] > 90
    assert res["angle_to_light_deg"] < 25
    assert res["intensity_end"] > res["intensity_start"] + 0.4


def test_statue_luminance_vs_contrast_and_the_light_follows_the_camera():
    exp = load_experiment("lighting")
    lum, _ = exp.statue_case("luminance", n_ticks=35, size=(40, 40))
    con, _ = exp.statue_case("contrast", n_ticks=12, size=(40, 40))
    assert lum["light_camera_angle_deg"] < 15  # frontal light: bright, flat
    assert con["light_camera_angle_deg"] > 40  # grazing light: shaded
    assert lum["luminance"] > con["luminance"] + 0.1
    assert con["contrast"] > 3 * lum["contrast"]
    _, h = exp.statue_case("luminance", n_ticks=35, size=(40, 40), follow_ticks=20,
                           turn_deg=45.0)
    before = h["lum"][34]
    assert h["lum"][35:].min() > 0.9 * before  # the light keeps the statue lit
    assert h["ang"][-1] < 25  # and stays on the camera's side


def test_bust_mesh_is_a_closed_statue():
    m = bumpy_bust(seed=1)
    assert m.vertices.shape[0] > 1000
    ext = m.bounds[1] - m.bounds[0]
    assert 1.2 < ext[2] < 2.0 and ext[0] > ext[1]  # taller than wide, shoulders wider
    np.testing.assert_array_equal(bumpy_bust(seed=1).vertices, m.vertices)  # deterministic


def test_image_gradient_forms_light_the_sphere_and_the_statue():
    # eq 2.24 for the camera, eq 2.27–2.29 for the light: one render per iteration
    exp = load_experiment("lighting")
    sph, _ = exp.sphere_case(n_ticks=45, size=(40, 40), gradient="image")
    assert sph["angle_to_light_deg"] < 30
    lum, _ = exp.statue_case("luminance", n_ticks=40, size=(40, 40), gradient="image")
    con, _ = exp.statue_case("contrast", n_ticks=25, size=(40, 40), gradient="image")
    assert lum["light_camera_angle_deg"] < 25
    assert con["light_camera_angle_deg"] > 50
    assert con["contrast"] > 2 * lum["contrast"]
