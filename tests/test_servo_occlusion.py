"""Scene queries, occlusion prediction (thesis §2.5.2.3, Algorithm 1), image-based
avoidance (eq 2.21–2.23) and the experiments pillar, museum and corridor."""

import numpy as np
import pytest
from helpers import load_experiment

from servo.scene import AABB, Ball, SceneQuery, StaticScene
from servo.se3 import look_at
from servo.secondary import Trajectory, to_camera
from servo.secondary.occlusion import (
    ImageOcclusion,
    OcclusionPredictor,
    box_image_closest,
    risk_from_ticks,
    time_to_occlusion,
    view_volume,
)


# ------------------------------------------------------------------ scene
def test_box_and_ball_queries_by_hand():
    box = AABB([0, 0, 0], [1, 2, 3], "b")
    np.testing.assert_allclose(box.closest_point([2, 1, -1]), [1, 1, 0])
    assert box.distance([2, 1, -1]) == pytest.approx(np.sqrt(2))
    assert box.ray([-1, 1, 1], [2, 0, 0]) == pytest.approx(1.0)
    assert box.ray([-1, 1, 1], [-1, 0, 0]) is None
    assert box.ray([-1, 1, 1], [1, 0, 0], max_dist=0.5) is None
    assert box.ray([0.5, 1, 1], [0, 0, 1]) == 0.0  # from inside
    assert box.segment_intersects([-1, 1, 1], [2, 1, 1])
    assert not box.segment_intersects([-1, 3, 1], [2, 3, 1])
    ball = Ball([0, 0, 0], 1.0, "s")
    assert ball.ray([-3, 0, 0], [1, 0, 0]) == pytest.approx(2.0)
    assert ball.ray([-3, 2, 0], [1, 0, 0]) is None
    np.testing.assert_allclose(ball.closest_point([0, 3, 0]), [0, 1, 0])
    with pytest.raises(ValueError, match="below"):
        AABB([0, 0, 0], [-1, 1, 1])


def test_static_scene_implements_the_query_protocol():
    scene = StaticScene([AABB([2, -1, -1], [3, 1, 1], "wall"), Ball([6, 0, 0], 0.5, "ball")])
    assert isinstance(scene, SceneQuery)
    hit = scene.ray_cast([0, 0, 0], [1, 0, 0])
    assert hit.name == "wall" and hit.distance == pytest.approx(2.0)
    hit = scene.ray_cast([0, 0, 0], [1, 0, 0], ignore=("wall",))
    assert hit.name == "ball" and hit.distance == pytest.approx(5.5)
    assert scene.closest_point([2.5, 3, 0]).name == "wall"
    assert {c.name for c in scene.closest_points([4.5, 0, 0], max_dist=1.6)} == {"wall", "ball"}
    assert not scene.line_of_sight([0, 0, 0], [10, 0, 0])
    scene.move("wall", [2.5, 5.0, 0.0])
    assert scene.line_of_sight([0, 0, 0], [5, 0, 0])
    with pytest.raises(KeyError, match="no object"):
        scene.move("nothing", [0, 0, 0])
    with pytest.raises(ValueError, match="duplicate"):
        StaticScene([AABB([0, 0, 0], [1, 1, 1], "a"), AABB([2, 2, 2], [3, 3, 3], "a")])


# ------------------------------------------------------------------ prediction
@pytest.mark.parametrize("first", [1, 2, 3, 17, 31, 32, 33, 63, 64])
def test_dichotomy_finds_the_first_occluding_tick(first):
    calls = []

    def intersects(n):
        calls.append(n)
        return n >= first

    assert time_to_occlusion(intersects, 64) == first
    assert len(calls) <= 1 + 6  # Algorithm 1: one test at the horizon, then log2(64)


def test_dichotomy_without_occlusion_and_bad_horizon():
    assert time_to_occlusion(lambda n: False, 32) is None
    with pytest.raises(ValueError, match="power of two"):
        time_to_occlusion(lambda n: True, 48)
    assert risk_from_ticks(None, 64) == 0.0
    assert risk_from_ticks(0, 64) == 1.0
    assert risk_from_ticks(48, 64) == pytest.approx(0.25)


def test_target_motion_prediction_counts_the_ticks_before_the_wall():
    # target at x = 0 walking +x at 1 m/s toward a wall at x = 2 (dt = 0.1 s)
    scene = StaticScene([AABB([2.0, -5.0, 0.0], [2.2, 5.0, 3.0], "wall")])
    target = Trajectory(lambda t: np.array([t, 0.0, 1.0]), lambda t: np.array([1.0, 0, 0]))
    pred = OcclusionPredictor(scene, target, target_radius=0.0, dt=0.1, horizon=64)
    cMw = look_at([-3.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    assert pred.target_motion_ticks(cMw, 0.0) == 20  # 2 m at 0.1 m per tick
    assert pred.risk(cMw, 0.0) == pytest.approx(1 - 20 / 64)
    assert pred.ticks_to_occlusion_raycast(cMw, 0.0) == 20  # the ray reaches the wall's face
    assert pred.ticks_to_occlusion_raycast(cMw, 0.0, step=8) == 24
    assert pred.camera_motion_occludes(cMw, 0.0, camera_goal=[2.5, 0.0, 1.0])
    assert not pred.camera_motion_occludes(cMw, 0.0, camera_goal=[-3.0, 1.0, 1.0])


def test_moving_occluder_time_from_its_ray():
    # a 0.4 m box 3 m to the side of the camera–target line, coming at 1 m/s
    scene = StaticScene([AABB.from_center([2.0, 3.0, 1.0], 0.2, "cart")])
    pred = OcclusionPredictor(scene, [4.0, 0.0, 1.0], target_radius=0.2, dt=0.1, horizon=64,
                              moving={"cart": lambda t: np.array([0.0, -1.0, 0.0])})
    cMw = look_at([0.0, 0.0, 1.0], [4.0, 0.0, 1.0])
    # its near face (y = 2.8) reaches the view volume (y ≤ 0.2, target radius) after 2.6 m
    assert pred.moving_occluder_time(cMw, 0.0, "cart") == pytest.approx(2.6)
    pred.moving["cart"] = lambda t: np.array([0.0, 1.0, 0.0])  # going away
    assert pred.moving_occluder_time(cMw, 0.0, "cart") is None
    vol = view_volume([0, 0, 1], [[4, 0, 1]], 0.2)
    np.testing.assert_allclose(vol.lo, [-0.2, -0.2, 0.8])


# ------------------------------------------------------------------ image cost
def test_box_image_closest_point_matches_a_dense_sampling():
    rng = np.random.default_rng(0)
    box = AABB([0.5, -0.4, 0.0], [1.0, 0.3, 2.5], "pillar")
    # dense samples of the box's surface, projected
    g = np.linspace(0, 1, 41)
    a, b = np.meshgrid(g, g)
    faces = []
    for k in range(3):
        for side in (0, 1):
            pts = np.zeros((a.size, 3))
            i, j = [m for m in range(3) if m != k]
            pts[:, k] = box.lo[k] if side == 0 else box.hi[k]
            pts[:, i] = box.lo[i] + a.ravel() * (box.hi[i] - box.lo[i])
            pts[:, j] = box.lo[j] + b.ravel() * (box.hi[j] - box.lo[j])
            faces.append(pts)
    surf = np.vstack(faces)
    for _ in range(4):
        cMw = look_at(rng.uniform([-4, -4, 0.5], [-2, 4, 2]), [3.0, rng.uniform(-1, 1), 1.0])
        p = rng.uniform(-0.3, 0.3, 2)
        pi, qi, inside = box_image_closest(cMw, box, p)
        c = to_camera(cMw, surf)
        img = c[:, :2] / c[:, 2:3]
        d_dense = np.min(np.linalg.norm(img - p, axis=1))
        if not inside:
            assert np.linalg.norm(pi - p) == pytest.approx(d_dense, abs=2e-3)
            np.testing.assert_allclose(qi[:2] / qi[2], pi, atol=1e-9)  # q_i projects on p_i


def test_image_cost_is_higher_when_the_occluder_nears_the_target_in_the_image():
    scene = StaticScene([AABB([1.8, 0.4, 0.0], [2.2, 0.8, 3.0], "pillar")])
    task = ImageOcclusion([4.0, 0.0, 1.0], scene, alpha=1.0, beta=20.0)
    far = look_at([0.0, -2.0, 1.0], [4.0, 0.0, 1.0])
    near = look_at([0.0, 1.5, 1.0], [4.0, 0.0, 1.0])
    assert task.cost(near, 0) > task.cost(far, 0)
    # hidden target: the escape term is maximal-ish and its gradient is not zero
    hidden = look_at([0.0, 1.2, 1.0], [4.0, 0.0, 1.0])
    assert not scene.line_of_sight([0, 1.2, 1.0], [4, 0, 1])
    assert task.cost(hidden, 0) > 0.5
    assert np.linalg.norm(task.gradient(hidden, 0)) > 0


# ------------------------------------------------------------------ experiments
def test_pillar_never_occludes_the_target_at_constant_distance(tmp_path):
    exp = load_experiment("pillar")
    res = exp.run(keep=True)
    runs = res.pop("_runs")
    assert res["visible_fraction"] == 1.0
    assert res["collisions"] == 0
    assert res["distance_max_dev"] < 0.1
    assert res["none_visible_fraction"] < 0.95  # without the secondary task it is hidden
    assert all(p.stat().st_size > 10_000 for p in exp.plot(runs, tmp_path))


def test_museum_full_strategy_sees_everything_and_hits_nothing(tmp_path):
    exp = load_experiment("museum")
    res = exp.run(keep=True)
    runs = res.pop("_runs")
    assert res["static_moving"]["visible_fraction"] == 1.0
    assert res["static_moving"]["collisions"] == 0
    assert res["static_moving"]["moving_collisions"] == 0
    assert res["none"]["visible_fraction"] < 0.9 and res["none"]["collisions"] > 0
    # static occluders only: no wall hit, but the moving object hides the target
    assert res["static"]["collisions"] == 0
    assert res["static"]["visible_fraction"] < 1.0
    assert all(p.stat().st_size > 10_000 for p in exp.plot(runs, tmp_path))


def test_corridor_distance_drops_below_2_5_m_at_the_bend_and_returns(tmp_path):
    exp = load_experiment("corridor")
    res = exp.run(keep=True)
    r = res.pop("_run")
    assert res["distance_start"] == pytest.approx(3.5, abs=0.1)
    assert res["distance_min_at_bend"] < 2.5
    assert res["distance_end"] == pytest.approx(3.5, abs=0.15)
    assert res["visible_fraction"] == 1.0 and res["collisions"] == 0
    # the distance task alone keeps 3.5 m: the corner hides the target, the camera hits it
    assert res["distance_only"]["visible_fraction"] < 0.9
    assert res["distance_only"]["collisions"] > 0
    assert all(p.stat().st_size > 10_000 for p in exp.plot(r, tmp_path, res["_baseline"]))
