"""The Itti--Koch saliency map of an eye's render (director.perception.saliency):
a colour singleton is fixated first, fixations never repeat within the inhibition
radius, inhibition zones carry over successive maps and decay, fixations land on
the rendered object in 3D."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from helpers import load_tool

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from director.perception import saliency as S  # noqa: E402

bench = load_tool("tools/bench/saliency_bench.py")


@pytest.fixture(scope="module")
def singleton():
    w, cam, red = bench.singleton_world(red_at=6)  # bottom-left: off-centre
    rgb, depth, items = bench.render_eye(w, cam)
    return w, cam, red, rgb, depth, items


def test_render_shows_nine_balls_of_equal_luminance(singleton):
    w, cam, red, rgb, depth, items = singleton
    ids = {w.objects[f"ball{k}"].id for k in range(9)}
    assert ids <= set(np.unique(items).tolist())
    red_px = rgb[items == red].astype(float)
    green_px = rgb[items == w.objects["ball8"].id].astype(float)  # its mirror image
    assert red_px[:, 0].mean() > 1.5 * red_px[:, 1].mean()
    # same intensity (r+g+b)/3 within 5 %: only colour tells the red ball apart
    assert abs(red_px.mean() - green_px.mean()) < 0.05 * green_px.mean()


def test_colour_singleton_is_fixated_first(singleton):
    w, cam, red, rgb, depth, items = singleton
    p = S.SaliencyParams(n_fixations=5)
    res = S.saliency(rgb, depth, p)
    fix = S.find_fixations(res.full, p, depth, items, eye_pose=w.cameras[cam].pose)
    assert fix[0].item == red
    ball = w.objects["ball6"].position
    # back-projected with the depth buffer: on the ball's surface, seen from the eye
    assert np.linalg.norm(fix[0].point_world - ball) < 0.15 + 0.08
    # and the colour channel is what made it: without colour it is not first
    p_nocol = S.SaliencyParams(n_fixations=5, weights=(1.0, 0.0, 1.0, 1.0))
    r2 = S.saliency(rgb, depth, p_nocol)
    assert S.find_fixations(r2.full, p_nocol, depth, items)[0].item != red



@pytest.mark.bench  # a benchmark (renders, times OpenCV); the singleton test above is its check
def test_bench_json(capsys):
    assert bench.main(["--runs", "3", "--layouts", "2", "--json"]) == 0
    import json

    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for k in ("ms_per_map", "opencv_ms_per_map", "singleton_rank", "opencv_singleton_rank"):
        assert k in res
    assert res["singleton_rank"] == 1
    assert res["ms_per_map"] > 0 and res["opencv_ms_per_map"] > 0


def test_inhibition_of_return_within_a_map():
    # five equal white discs on black: every one is fixated once, none twice
    n = 128
    yy, xx = np.mgrid[:n, :n]
    img = np.zeros((n, n, 3))
    centres = [(30, 30), (98, 30), (64, 64), (30, 98), (98, 98)]
    for cx, cy in centres:
        img[(xx - cx) ** 2 + (yy - cy) ** 2 < 25] = 1.0
    p = S.SaliencyParams(n_fixations=5, centre_sigma_deg=math.inf, ior_radius_deg=10.0,
                         min_ratio=0.0)
    fix = S.find_fixations(S.saliency(img, None, p).full, p)
    assert len(fix) == 5
    rays = S.pixel_rays(n, p.fov_deg)
    dirs = [rays[int(f.v), int(f.u)] for f in fix]
    for i in range(5):
        for j in range(i):
            assert math.degrees(math.acos(min(1.0, float(dirs[i] @ dirs[j])))) > 10.0
    hit = {min(range(5), key=lambda k: (f.u - centres[k][0]) ** 2 + (f.v - centres[k][1]) ** 2)
           for f in fix}
    assert hit == set(range(5))


def test_inhibition_zones_carry_over_and_decay(singleton):
    w, cam, red, rgb, depth, items = singleton
    pose = w.cameras[cam].pose
    p = S.SaliencyParams(n_fixations=3)
    res = S.saliency(rgb, depth, p)
    first = S.find_fixations(res.full, p, depth, items, eye_pose=pose)[0]
    ior = S.InhibitionOfReturn(radius_deg=8.0, tau_s=2.0)
    ior.add(first.point_world, t=0.0)
    rays_w = S.pixel_rays(128, p.fov_deg) @ pose[:3, :3].T
    f_now = ior.factor(rays_w, pose[:3, 3], t=0.1)
    again = S.find_fixations(res.full, p, depth, items, eye_pose=pose, inhibit=f_now)
    assert again[0].item != red  # the next map looks elsewhere
    # 10 s later the zone has decayed: the singleton wins again
    f_late = ior.factor(rays_w, pose[:3, 3], t=10.0)
    assert S.find_fixations(res.full, p, depth, items, inhibit=f_late)[0].item == red
    assert ior.zones == []


def test_motion_channel_finds_what_moved():
    n = 128
    rng = np.random.default_rng(3)
    bg = rng.random((n, n, 3)) * 0.2 + 0.4
    a = bg.copy()
    b = bg.copy()
    a[90:100, 20:30] = 0.5
    b[90:100, 24:34] = 0.5  # a patch barely different from the clutter moved 4 px
    p = S.SaliencyParams(centre_sigma_deg=math.inf, weights=(0.0, 0.0, 0.0, 1.0))
    prev = S.saliency(a, None, p).intensity
    res = S.saliency(b, None, p, prev_intensity=prev)
    f = S.find_fixations(res.full, p)[0]
    assert 18 <= f.u <= 38 and 85 <= f.v <= 105


def test_depth_weighting_prefers_the_near_twin():
    n = 128
    yy, xx = np.mgrid[:n, :n]
    img = np.zeros((n, n, 3))
    z = np.zeros((n, n))
    for cx, d in ((40, 1.0), (88, 4.0)):
        m = (xx - cx) ** 2 + (yy - 64) ** 2 < 36
        img[m] = 0.9
        z[m] = d
    near = S.SaliencyParams(depth_weight=1.0, centre_sigma_deg=math.inf)
    f = S.find_fixations(S.saliency(img, z, near).full, near, z)[0]
    assert abs(f.u - 40) < 6 and abs(f.depth - 1.0) < 1e-6


def test_narrow_centre_gaussian_keeps_the_gaze_central():
    n = 128
    yy, xx = np.mgrid[:n, :n]
    img = np.zeros((n, n, 3))
    img[(xx - 20) ** 2 + (yy - 64) ** 2 < 40] = 1.0  # bright, far off-centre
    img[(xx - 70) ** 2 + (yy - 64) ** 2 < 40] = 0.6  # dimmer, near the centre
    wide = S.SaliencyParams(centre_sigma_deg=math.inf)
    drunk = S.SaliencyParams(centre_sigma_deg=8.0)
    assert abs(S.find_fixations(S.saliency(img, None, wide).full, wide)[0].u - 20) < 6
    assert abs(S.find_fixations(S.saliency(img, None, drunk).full, drunk)[0].u - 70) < 6


@pytest.mark.parametrize("kw", [dict(fov_deg=0), dict(depth_weight=-0.1), dict(n_fixations=0),
                                dict(ior_radius_deg=0.0), dict(centre_sigma_deg=-1.0)])
def test_bad_parameters_are_clean_errors(kw):
    with pytest.raises(ValueError, match="saliency"):
        S.SaliencyParams(**kw)


def test_flat_image_has_no_fixation_and_no_nan():
    img = np.full((128, 128, 3), 0.5)
    res = S.saliency(img, np.zeros((128, 128)))
    assert np.all(np.isfinite(res.full)) and float(res.full.max()) == 0.0
    assert S.find_fixations(res.full) == []


def test_back_projection_inverts_projection():
    pt = np.array([0.3, -0.2, 2.5])
    uv, z = S.project(pt, 128, 120.0)
    assert np.allclose(S.back_project(uv[0, 0], uv[0, 1], z[0], 128, 120.0), pt)


def test_eye_intrinsics_are_a_camera_parameters_with_the_former_formulas():
    """The eye image's focal length, projection, back-projection and K are
    servo.camera.CameraParameters' (eye_params), with the bits of the formulas they
    replaced (f = (W/2) / tan(fov/2), u = W/2 + f X / Z, X = (u − W/2) Z / f)."""
    rng = np.random.default_rng(9)
    for n, fov in ((128, 120.0), (32, 90.0), (257, 33.3)):
        f = (n / 2.0) / math.tan(math.radians(fov) / 2.0)
        p = S.eye_params(n, fov)
        assert (p.px, p.py, p.u0, p.v0, p.width, p.height) == (f, f, n / 2, n / 2, n, n)
        assert S.focal_px(n, fov) == f
        P = rng.normal(size=(40, 3)) * 2
        z = P[:, 2]
        s = np.where(z > 1e-9, z, 1.0)
        old = np.column_stack([n / 2.0 + f * P[:, 0] / s, n / 2.0 + f * P[:, 1] / s])
        old[~(z > 1e-9)] = np.inf
        uv, zz = S.project(P, n, fov)
        assert uv.tobytes() == old.tobytes() and zz.tobytes() == z.tobytes()
        u, v, d = 10.25, 20.5, 3.0
        assert S.back_project(u, v, d, n, fov).tobytes() == np.array(
            [(u - n / 2.0) * d / f, (v - n / 2.0) * d / f, d]).tobytes()
        K = np.array([[f, 0, n / 2.0], [0, f, n / 2.0], [0, 0, 1.0]])
        R = np.eye(3)
        assert S.rotation_homography(R, n, fov).tobytes() == (K @ R @ np.linalg.inv(K)).tobytes()


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("rate", [17.0, 26.0])
def test_blinks_per_minute_within_ten_percent_of_the_configured_rate(seed, rate):
    from servo.humanoid.eyelids import Eyelids

    lids = Eyelids(np.random.default_rng(seed), rate_per_min=rate)
    prev = 0
    for minute in range(4):
        for _ in range(1500):  # 60 s at the engine's 25 Hz
            lids.step(0.04)
        n = lids.blinks - prev
        prev = lids.blinks
        assert abs(n - rate) <= 0.1 * rate, (minute, n)


def test_gaze_evoked_blinks_keep_the_rate():
    from servo.humanoid.eyelids import Eyelids

    lids = Eyelids(np.random.default_rng(5), rate_per_min=17.0)
    at_shift = 0
    for k in range(1500 * 2):
        if k % 50 == 25:  # a large gaze shift every 2 s
            at_shift += lids.blink()
        lids.step(0.04)
    assert abs(lids.blinks / 2.0 - 17.0) <= 1.7
    assert at_shift > 0.5 * lids.blinks  # most blinks come with a gaze shift


def test_overlay_draws_the_map_and_the_fixations_where_they_are():
    from director.perception import overlay as O
    from director.world import Camera
    from servo.se3 import look_at_pose

    pose, _ = look_at_pose((0.0, 0.0, 1.6), (3.0, 0.0, 1.6))
    cam = Camera("eyes", pose, fov=70, width=320, height=180)
    small = np.zeros((32, 32))
    small[12:20, 12:20] = 255  # salient in the middle of the capture's view
    ball = [3.0, 0.0, 1.6]  # straight ahead
    entry = {"t": 1.0, "eye_pose": pose.tolist(), "fov": 120.0,
             "map32": small.astype(int).ravel().tolist(), "ior_radius_deg": 8.0,
             "fixations": [{"u": 64, "v": 64, "value": 0.2, "object": "ball", "point": ball}],
             "zones": [[3.0, 1.5, 1.6]]}
    grey = np.full((180, 320, 3), 100, dtype=np.uint8)
    out = O.draw(grey, cam, entry, "eyes:x")
    assert out[90, 120, 0] > 150 and out[90, 120, 1] < 100  # the veil: red in the middle
    assert tuple(out[5, 5]) == (100, 100, 100)  # nothing where the map is 0
    assert tuple(out[90, 160]) == (255, 230, 40)  # the fixation disc, straight ahead
    assert O.latest([entry], 0.5) is None and O.latest([entry], 1.5) is entry
