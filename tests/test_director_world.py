"""The world's conventions and geometry queries, checked against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from director.world import (
    Box,
    Camera,
    Cylinder,
    KochanekPath,
    Light,
    MeshShape,
    MotionSequence,
    Quad,
    SceneObject,
    Sphere,
    World,
    WorldError,
    facing_rotation,
    homogeneous,
    load_mesh,
    rotation_rpy,
    text_image,
)
from servo.scene import SceneQuery
from servo.se3 import look_at_pose


def at(x, y, z, rot=None):
    return homogeneous(rot, (x, y, z))


# ----------------------------------------------------------------- frames


def test_look_at_puts_the_target_at_the_image_centre_with_no_roll():
    eye, target = np.array([1.0, -2.0, 1.6]), np.array([3.0, 2.0, 1.0])
    pose, ok = look_at_pose(eye, target)
    assert ok
    r = pose[:3, :3]
    assert np.allclose(r.T @ r, np.eye(3)) and math.isclose(np.linalg.det(r), 1.0)
    assert abs(r[2, 0]) < 1e-12  # Annex A: the side axis stays parallel to the ground
    cam = Camera("c", pose, fov=60, width=640, height=360)
    uv, z = cam.project(np.array([target]))
    assert np.allclose(uv[0], [320, 180]) and math.isclose(z[0], np.linalg.norm(target - eye))
    # y down: a point above the target is higher in the image; x right: a point to
    # the viewer's right (front x up) is to the right of the centre
    front = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(front, [0, 0, 1])
    uv, _ = cam.project(np.array([target + [0, 0, 0.5], target + 0.5 * right]))
    assert uv[0, 1] < 180 and math.isclose(uv[0, 0], 320, abs_tol=1e-9)
    assert uv[1, 0] > 320 and math.isclose(uv[1, 1], 180, abs_tol=1e-9)


def test_look_at_straight_down_is_a_status_not_a_nan():
    pose, ok = look_at_pose([0, 0, 5], [0, 0, 0])
    assert not ok and np.all(np.isfinite(pose))
    assert np.allclose(pose[:3, 2], [0, 0, -1])
    pose, ok = look_at_pose([1, 1, 1], [1, 1, 1])
    assert not ok and np.all(np.isfinite(pose))


def test_pinhole_projection_matches_the_documented_formula():
    cam = Camera("c", np.eye(4), fov=90, width=200, height=100)
    f = 50 / math.tan(math.radians(45))  # (H/2) / tan(fov/2) = 50 px
    uv, z = cam.project(np.array([[1.0, -0.5, 2.0], [0, 0, -1.0]]))
    assert np.allclose(uv[0], [100 + f * 0.5, 50 - f * 0.25]) and z[0] == 2.0
    assert np.all(np.isinf(uv[1]))  # behind the camera: no NaN
    o, d = cam.pixel_ray(100 + f * 0.5, 50 - f * 0.25)
    assert np.allclose(d, np.array([1.0, -0.5, 2.0]) / np.linalg.norm([1.0, -0.5, 2.0]))


def test_camera_params_are_the_former_pinhole_bit_for_bit():
    """director.world.Camera's intrinsics are a servo.camera.CameraParameters: the focal
    length, projection and pixel rays its former formulas gave, to the bit."""
    rng = np.random.default_rng(4)
    for fov, w, h in ((60.0, 640, 360), (47.3, 641, 359), (1.5, 128, 128), (170.0, 320, 240)):
        cam = Camera("c", look_at_pose(rng.normal(size=3), rng.normal(size=3))[0], fov=fov,
                     width=w, height=h)
        f = (h / 2) / math.tan(math.radians(fov) / 2)  # the former focal_px
        p = cam.params
        assert (p.px, p.py, p.u0, p.v0, p.width, p.height) == (f, f, w / 2, h / 2, w, h)
        assert cam.focal_px == f
        assert np.array_equal(cam.intrinsics(), [[f, 0, w / 2], [0, f, h / 2], [0, 0, 1]])
        pts = rng.normal(size=(50, 3)) * 3
        pc = cam.to_camera(pts)
        z = pc[:, 2]
        s = np.where(z > 1e-9, z, 1.0)
        old = np.column_stack([w / 2 + f * pc[:, 0] / s, h / 2 + f * pc[:, 1] / s])
        old[~(z > 1e-9)] = np.inf
        uv, zz = cam.project(pts)
        assert uv.tobytes() == old.tobytes() and zz.tobytes() == z.tobytes()
        u, v = rng.uniform(0, w), rng.uniform(0, h)
        d_c = np.array([(u - w / 2) / f, (v - h / 2) / f, 1.0])
        d = cam.pose[:3, :3] @ d_c
        assert cam.pixel_ray(u, v)[1].tobytes() == (d / np.linalg.norm(d)).tobytes()
    cam.fov = 30.0  # changed: the intrinsics follow
    assert cam.focal_px == (cam.height / 2) / math.tan(math.radians(15.0))
    with pytest.raises(WorldError, match="camera c: CameraParameters: width"):
        Camera("c", width=0)


def test_rotations_and_facing():
    assert np.allclose(rotation_rpy(0, 0, 90) @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(rotation_rpy(90, 0, 0) @ [0, 1, 0], [0, 0, 1])
    r = facing_rotation([0, -1, 0])
    assert np.allclose(r[:, 2], [0, -1, 0]) and np.allclose(r[:, 1], [0, 0, 1])
    assert math.isclose(np.linalg.det(r), 1.0)
    # a picture facing the viewer at -y: its right (local x) is the viewer's right (+x)
    assert np.allclose(r[:, 0], [1, 0, 0])
    with pytest.raises(WorldError):
        facing_rotation([0, 0, 0])
    # any normal: a rotation, z the normal, y = world up made ⊥ z (no roll) -- the level
    # frame of se3.look_at_pose along the normal turned by π about it
    rng = np.random.default_rng(8)
    for nrm in rng.normal(size=(50, 3)):
        r = facing_rotation(nrm)
        z = nrm / np.linalg.norm(nrm)
        up = np.array([0.0, 0.0, 1.0]) - z * z[2]
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert math.isclose(np.linalg.det(r), 1.0)
        np.testing.assert_allclose(r[:, 2], z, atol=1e-15)
        np.testing.assert_allclose(r[:, 1], up / np.linalg.norm(up), atol=1e-14)
        cam = look_at_pose(np.zeros(3), nrm)[0][:3, :3]
        np.testing.assert_allclose(r, cam @ np.diag([-1.0, -1.0, 1.0]), atol=1e-14)
    # facing straight up or down (look_at_pose's degenerate view): the picture's up is +y
    for zz in (1.0, -1.0, 3.0):
        r = facing_rotation([0, 0, zz])
        np.testing.assert_array_equal(r[:, 1], [0.0, 1.0, 0.0])
        np.testing.assert_array_equal(r[:, 2], [0.0, 0.0, np.sign(zz)])
        assert math.isclose(np.linalg.det(r), 1.0)


# ----------------------------------------------------------------- queries


@pytest.fixture
def world():
    w = World()
    w.add(SceneObject("box", Box((1.0, 2.0, 1.0)), at(5, 0, 0)))
    w.add(SceneObject("ball", Sphere(0.5), at(0, 5, 0)))
    w.add(SceneObject("pillar", Cylinder(0.5, 2.0), at(0, -5, 0)))
    w.add(SceneObject("picture", Quad(2.0, 1.0), at(0, 0, 5, facing_rotation([0, 0, -1]))))
    return w


def test_the_world_is_a_servo_scene_query(world):
    assert isinstance(world, SceneQuery)
    names = {b.name: b for b in world.boxes()}
    assert np.allclose(names["box"].lo, [4.5, -1, -0.5]) and np.allclose(
        names["box"].hi, [5.5, 1, 0.5]
    )


def test_ray_casts_hit_the_first_object_at_the_right_distance(world):
    o = np.zeros(3)
    assert math.isclose(world.ray_cast(o, [1, 0, 0]).distance, 4.5)
    assert world.ray_cast(o, [1, 0, 0]).name == "box"
    hit = world.ray_cast(o, [0, 1, 0])
    assert hit.name == "ball" and math.isclose(hit.distance, 4.5)
    assert np.allclose(hit.normal, [0, -1, 0])
    assert math.isclose(world.ray_cast(o, [0, -1, 0]).distance, 4.5)  # cylinder side
    assert math.isclose(world.ray_cast([0, -5, 3], [0, 0, -1]).distance, 2.0)  # its cap
    assert math.isclose(world.ray_cast(o, [0, 0, 1]).distance, 5.0)  # the quad
    assert world.ray_cast(o, [0, 0, -1]) is None
    assert world.ray_cast(o, [1, 0, 0], max_dist=4.0) is None
    assert world.ray_cast(o, [1, 0, 0], ignore=("box",)) is None
    # a second box in front of the first: the first object hit is the nearer one
    world.add(SceneObject("near", Box((0.2, 0.2, 0.2)), at(2, 0, 0)))
    assert world.ray_cast(o, [2, 0, 0]).name == "near"
    assert math.isclose(world.ray_cast(o, [1, 0, 0]).distance, 1.9)
    # from inside a solid: distance 0, as servo's StaticScene
    assert world.ray_cast([5, 0, 0], [1, 0, 0]).distance == 0.0
    assert world.line_of_sight([0, 0, 0], [0, 0, 4.9])
    assert not world.line_of_sight([0, 0, 0], [0, 0, 5.1])


def test_a_rotated_box_is_hit_on_its_corner():
    w = World()
    w.add(SceneObject("b", Box((1.0, 1.0, 1.0)), at(5, 0, 0, rotation_rpy(0, 0, 45))))
    assert math.isclose(w.ray_cast([0, 0, 0], [1, 0, 0]).distance, 5 - math.sqrt(0.5))
    b = w.boxes()[0]
    assert np.allclose(b.hi - b.lo, [math.sqrt(2), math.sqrt(2), 1.0])


def test_closest_points_of_solids(world):
    c = world.closest_point([3, 0, 0])
    assert c.name == "box" and np.allclose(c.point, [4.5, 0, 0]) and math.isclose(c.distance, 1.5)
    c = world.closest_point([0, 3, 0])
    assert c.name == "ball" and np.allclose(c.point, [0, 4.5, 0])
    c = world.closest_point([0, -3, 2])
    assert c.name == "pillar" and np.allclose(c.point, [0, -4.5, 1.0])
    assert world.closest_point([5, 0, 0]).distance == 0.0  # inside the box
    near = world.closest_points([3, 0, 0], max_dist=2.0)
    assert [p.name for p in near] == ["box"]
    assert world.closest_point([3, 0, 0], ignore=("box",)).name != "box"


def test_a_mesh_file_is_loaded_decimated_and_queried(tmp_path):
    path = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=4, radius=1.0).export(path)  # 5120 faces
    mesh = load_mesh(path, face_budget=500)
    assert len(mesh.faces) <= 500
    w = World()
    w.add(SceneObject("m", MeshShape(mesh), at(0, 0, 3)))
    hit = w.ray_cast([0, 0, 0], [0, 0, 1])
    assert hit.name == "m" and abs(hit.distance - 2.0) < 0.05
    c = w.closest_point([0, 3, 3])
    assert abs(c.distance - 2.0) < 0.05
    with pytest.raises(WorldError, match="bad.stl"):
        (tmp_path / "bad.stl").write_text("not a mesh")
        load_mesh(tmp_path / "bad.stl")


# ----------------------------------------------------------------- motion


def test_kochanek_path_passes_its_keys_with_exact_velocities():
    pts = [[0, 0, 1], [2, 1, 1], [3, 3, 1], [1, 4, 2]]
    times = [1.0, 2.0, 4.0, 4.5]  # unequal spacing
    path = KochanekPath(pts, times, tension=0.2, bias=-0.1)
    for p, t in zip(pts, times):
        assert np.allclose(path.position(t), p)
    h = 1e-6
    for t in np.linspace(1.05, 4.45, 23):
        fd = (path.position(t + h) - path.position(t - h)) / (2 * h)
        assert np.allclose(path.velocity(t), fd, atol=1e-6)
    for t in times[1:-1]:  # continuity 0: velocity continuous across keys
        assert np.allclose(path.velocity(t - 1e-9), path.velocity(t + 1e-9), atol=1e-5)
    assert np.allclose(path.position(0.0), pts[0]) and not path.velocity(0.0).any()
    assert np.allclose(path.position(9.0), pts[-1]) and not path.velocity(9.0).any()


def test_a_looping_path_repeats():
    path = KochanekPath([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], [0, 1, 2, 3], loop=True)
    assert math.isclose(path.period, 4.0)
    for t in (0.3, 1.7, 3.9):
        assert np.allclose(path.position(t), path.position(t + 4.0))
        assert np.allclose(path.velocity(t), path.velocity(t + 8.0))
    assert np.linalg.norm(path.velocity(0.0)) > 0  # no rest at the seam


def test_objects_follow_their_motion_and_report_it():
    w = World()
    path = KochanekPath([[0, 0, 0], [1, 0, 0], [2, 1, 0]], [1.0, 2.0, 3.0])
    ball = w.add(
        SceneObject(
            "ball", Sphere(0.1), at(-1, -1, 0), path=MotionSequence([path], rest=(-1, -1, 0))
        )
    )
    w.set_time(0.5)
    assert np.allclose(ball.position, [-1, -1, 0]) and not w.twist("ball")[0].any()
    w.set_time(2.0)
    assert np.allclose(ball.position, [1, 0, 0])
    v, omega = w.twist("ball")
    assert np.allclose(v, path.velocity(2.0)) and not omega.any()
    # the ray cast sees the ball where it is now
    assert w.ray_cast([1, -3, 0], [0, 1, 0]).name == "ball"


def test_a_light_bound_to_a_camera_follows_it():
    w = World()
    cam = w.add_camera(Camera("cam", look_at_pose([0, 0, 1], [1, 0, 1])[0]))
    w.add_light(Light("lamp", "spot", bound_to="cam", offset=at(0, -0.2, 0)))
    cam.pose = look_at_pose([3, 3, 2], [0, 0, 0])[0]
    w.set_time(0.04)
    lamp = w.lights["lamp"].pose
    assert np.allclose(lamp[:3, 2], cam.pose[:3, 2])  # shines along the optical axis
    assert np.allclose(lamp[:3, 3], cam.pose[:3, 3] + cam.pose[:3, :3] @ [0, -0.2, 0])
    with pytest.raises(WorldError, match="no camera"):
        w.add_light(Light("l2", "spot", bound_to="nobody"))
    with pytest.raises(WorldError, match="already used"):
        w.add_camera(Camera("lamp"))
    with pytest.raises(WorldError, match="did you mean 'cam'"):
        w.visibility("cma", "lamp")


# ----------------------------------------------------------------- visibility


def scene_with_camera():
    w = World()
    w.add(SceneObject("picture", Quad(1.0, 1.0), at(0, 4, 1.5, facing_rotation([0, -1, 0]))))
    w.add_camera(Camera("cam", look_at_pose([0, 0, 1.5], [0, 4, 1.5])[0], fov=60))
    return w


def test_geometric_visibility_sees_occluders():
    w = scene_with_camera()
    v = w.visibility("cam", "picture")
    assert v.status == "visible" and v.fraction == 1.0 and v.in_view == v.samples
    blocker = w.add(SceneObject("blocker", Box((3.0, 0.2, 3.0)), at(0, 2, 1.5)))
    v = w.visibility("cam", "picture")
    assert v.status == "occluded" and v.fraction == 0.0 and v.occluders == ("blocker",)
    blocker.pose = at(-1.5, 2, 1.5)  # now spans x in [-3, 0]: hides the left half
    v = w.visibility("cam", "picture")
    assert v.status == "partly_occluded" and 0.25 < v.fraction < 0.75
    w.cameras["cam"].pose = look_at_pose([0, 0, 1.5], [0, -4, 1.5])[0]  # turn away
    assert w.visibility("cam", "picture").status == "out_of_view"


def test_a_sphere_does_not_hide_itself():
    w = World()
    w.add(SceneObject("ball", Sphere(0.5), at(0, 3, 1)))
    w.add_camera(Camera("cam", look_at_pose([0, 0, 1], [0, 3, 1])[0]))
    v = w.visibility("cam", "ball", samples=200)
    assert v.status == "visible" and v.fraction == 1.0
    assert 0.2 * v.samples < v.in_view < 0.6 * v.samples  # only the front half counts


def test_text_panels_are_rendered_text():
    short = text_image("Fin", font_px=40, color=(1, 1, 0), background=(0, 0, 0))
    long = text_image("The End of the story", font_px=40)
    assert long.shape[1] > 3 * short.shape[1] // 2
    yellow = (short[..., 0] > 200) & (short[..., 1] > 200) & (short[..., 2] < 60)
    assert 0.02 < yellow.mean() < 0.6
