"""Real pyrender renders (EGL, offscreen) of the sample story, checked for content."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from director.render import (
    item_buffer,
    item_visibility,
    item_visibility_of,
    render,
    render_from,
    renderer_of,
)
from director.scene_build import build_world
from director.story import load_story
from director.video import VideoError, read_video, write_video
from director.world import (
    Box,
    Camera,
    Quad,
    SceneObject,
    World,
    facing_rotation,
    homogeneous,
    inverse_pose,
)
from servo.se3 import look_at_pose

SAMPLE = Path(__file__).parent / "data" / "stories" / "sample" / "story.yaml"


@pytest.fixture(scope="module")
def world():
    w = build_world(load_story(SAMPLE))
    yield w
    w.close()


def red_mask(rgb):
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 150) & (g < 90) & (b < 90)


def expected_rect(fov_deg, w, h, half_w, half_h, dist):
    """Pixel box of a fronto-parallel rectangle centred on the optical axis (pinhole)."""
    f = (h / 2) / math.tan(math.radians(fov_deg) / 2)
    return (
        w / 2 - f * half_w / dist,
        w / 2 + f * half_w / dist,
        h / 2 - f * half_h / dist,
        h / 2 + f * half_h / dist,
    )


def test_the_red_painting_fills_the_expected_region(world):
    # cam_front at (0, 0, 1.5) looks at the red painting 3 m away: 1.2 m wide,
    # 0.9 m high (its image is 4:3), fov 60 degrees
    rgb, depth = render(world, "cam_front", 320, 180)
    assert rgb.shape == (180, 320, 3) and rgb.dtype == np.uint8
    u0, u1, v0, v1 = expected_rect(60, 320, 180, 0.6, 0.45, 3.0)
    red = red_mask(rgb)
    inside = red[int(v0) + 2 : int(v1) - 1, int(u0) + 2 : int(u1) - 1]
    assert inside.all()
    ring = np.ones_like(red)
    ring[int(v0) - 2 : int(v1) + 3, int(u0) - 2 : int(u1) + 3] = False
    assert not (red & ring).any()  # no red anywhere else
    assert abs(red.sum() - (u1 - u0) * (v1 - v0)) < 2 * ((u1 - u0) + (v1 - v0))
    assert math.isclose(depth[90, 160], 3.0, rel_tol=1e-3)  # Z along the optical axis


def test_resizing_keeps_one_renderer(world):
    r = renderer_of(world)
    small, _ = render(world, "cam_front", 160, 90)
    big, _ = render(world, "cam_front", 640, 360)
    assert renderer_of(world) is r and small.shape == (90, 160, 3) and big.shape == (360, 640, 3)
    # the same painting, four times wider and higher
    assert 15.0 < red_mask(big).sum() / red_mask(small).sum() < 17.0


def test_a_picture_is_upright_and_not_mirrored():
    img = np.zeros((40, 40, 3), np.uint8)
    img[:20, :20] = (255, 0, 0)  # top-left quarter red, the rest blue
    img[img[..., 0] == 0] = (0, 0, 255)
    w = World(ambient=(1.0, 1.0, 1.0))
    w.add(
        SceneObject(
            "pic", Quad(1.0, 1.0, img), homogeneous(facing_rotation([0, -1, 0]), (0, 2, 1.5))
        )
    )
    w.add_camera(Camera("cam", look_at_pose([0, 0, 1.5], [0, 2, 1.5])[0], fov=60, width=200,
                        height=200))
    rgb, _ = render(w, "cam")
    red = red_mask(rgb)
    ys, xs = np.nonzero(red)
    assert red.sum() > 500
    assert xs.max() <= 100 and ys.max() <= 100  # the red quarter is at the image's top-left
    w.close()


def test_item_buffer_ids_match_ray_cast_visibility(world):
    for cam_name in ("cam_front", "cam_side"):
        cam = world.cameras[cam_name]
        w, h = 160, 90
        ids = item_buffer(world, cam_name, w, h)
        # exact ids: no blended edge colours decoding to objects that are not there
        assert set(np.unique(ids)) <= {0} | {o.id for o in world.objects.values()}
        probe = Camera("probe", cam.pose, fov=cam.fov, width=w, height=h)
        agree = total = 0
        seen = set()
        for v in range(2, h, 4):
            for u in range(2, w, 4):
                o, d = probe.pixel_ray(u + 0.5, v + 0.5)
                hit = world.ray_cast(o, d)
                want = world.objects[hit.name].id if hit else 0
                agree += int(ids[v, u] == want)
                total += 1
                seen.add(hit.name if hit else None)
        assert agree / total > 0.98, (cam_name, agree, total)
        assert len(seen) >= 3  # background, floor and at least a painting or the pillar
    counts = item_visibility(world, "cam_side")
    assert {"blue_painting", "pillar", "floor"} <= set(counts)
    assert "red_painting" not in counts  # behind cam_side


def test_item_buffer_visibility_agrees_with_rays():
    w = World()
    w.add(
        SceneObject(
            "picture", Quad(1.0, 1.0), homogeneous(facing_rotation([0, -1, 0]), (0, 4, 1.5))
        )
    )
    w.add_camera(Camera("cam", look_at_pose([0, 0, 1.5], [0, 4, 1.5])[0], fov=60, width=160,
                        height=90))
    try:
        assert item_visibility_of(w, "cam", "picture").status == "visible"
        # a wall at y = 2 spanning x in [-3, 0] hides the left half of the picture
        w.add(SceneObject("wall", Box((3.0, 0.2, 3.0)), homogeneous(None, (-1.5, 2, 1.5))))
        by_ids = item_visibility_of(w, "cam", "picture")
        by_rays = w.visibility("cam", "picture", samples=400)
        assert by_ids.status == by_rays.status == "partly_occluded"
        assert abs(by_ids.fraction - 0.5) < 0.05 and abs(by_rays.fraction - 0.5) < 0.1
        assert w.objects["wall"].visible  # restored after the second render
        # servo's render callback takes cMw, the world in the camera frame
        # (the picture spans u in [70, 90], its right half unhidden)
        rgb, depth = render_from(w,
            inverse_pose(w.cameras["cam"].pose), fov=60, width=160, height=90
        )
        assert rgb.shape == (90, 160, 3) and math.isclose(depth[45, 85], 4.0, rel_tol=1e-3)
    finally:
        w.close()


def test_poses_are_updated_per_frame(world):
    ball = world.objects["ball"]
    # a camera looking at where the timeline move puts the ball at t = 2 s
    probe = Camera("probe", look_at_pose([0, -1.5, 2.0], [0, 1.5, 0.2])[0], fov=60, width=160,
                   height=90)
    world.set_time(0.0)  # the ball rests at (-1, 1, 0.2): left of the image centre
    before = item_buffer(world, probe) == ball.id
    world.set_time(2.0)
    after = item_buffer(world, probe) == ball.id
    assert before.sum() > 20 and after.sum() > 20
    rows, cols = np.nonzero(after)
    assert abs(cols.mean() - 80) < 2 and abs(rows.mean() - 45) < 2
    assert np.nonzero(before)[1].mean() < 60
    ball.visible = False
    assert not (item_buffer(world, probe) == ball.id).any()
    ball.visible = True
    world.set_time(0.0)


def test_the_top_view_maps_world_to_pixels(world):
    world.set_time(2.0)
    top = renderer_of(world).top_view(200, 200)
    u, v = top.world_to_pixel(world.objects["ball"].position)[0]
    patch = top.image[int(v) - 1 : int(v) + 2, int(u) - 1 : int(u) + 2].astype(int)
    assert (patch[..., 1] > patch[..., 0] + 60).all()  # the green ball seen from above
    world.set_time(0.0)


def test_rendering_is_deterministic(world):
    a, _ = render(world, "cam_side", 160, 90)
    render(world, "cam_front", 320, 180)
    b, _ = render(world, "cam_side", 160, 90)
    assert np.array_equal(a, b)


# ----------------------------------------------------------------- video


def test_films_are_written_and_read_back(world, tmp_path):
    frames = []  # a cut every frame: cam_front on even frames, cam_side on odd ones
    for k in range(8):
        world.set_time(1.0 + 0.25 * k)
        frames.append(render(world, "cam_front" if k % 2 == 0 else "cam_side", 160, 90)[0])
    world.set_time(0.0)
    for name in ("film.mp4", "film.gif", "frames"):
        n = write_video(tmp_path / name, frames, fps=25)
        back = read_video(tmp_path / name)
        assert n == len(back) == 8
        # the red painting is still red in the encoded film
        assert red_mask(back[4][:90, :160]).sum() > 0.8 * red_mask(frames[4]).sum()
    png = read_video(tmp_path / "frames")
    assert all(np.array_equal(a, b) for a, b in zip(png, frames))  # PNG is lossless
    with pytest.raises(VideoError, match="size"):
        write_video(tmp_path / "bad.mp4", [frames[0], frames[0][:50]])
    with pytest.raises(VideoError, match="mp4"):
        write_video(tmp_path / "film.avi", frames)


# ------------------------------------------------- the lean renderer (issue 5 §7)


def lean_and_pyrender(world, camera, w, h):
    """(colour, depth) of the lean pass, then of pyrender's own pass, same frame."""
    r = renderer_of(world)
    assert r.lean
    return r.render(camera, w, h), r.render_reference(camera, w, h)


def assert_same_image(a, b):
    d = np.abs(a.astype(int) - b.astype(int)).max(axis=-1)
    assert d.max() <= 2 and (d > 0).mean() < 1e-3, (d.max(), (d > 0).mean())


def test_the_lean_pass_draws_what_pyrender_draws(world):
    # the sample story: a directional light, a spot bound to cam_front, textures
    for cam in ("cam_front", "cam_side"):
        (rgb, z), (rgb_ref, z_ref) = lean_and_pyrender(world, cam, 320, 180)
        assert_same_image(rgb, rgb_ref)
        assert np.array_equal(z, z_ref)
        assert rgb.std() > 10  # a real picture, not a blank frame
    # the lean pass ran pyrender's mesh.frag with constant light-loop bounds and its
    # BRDF evaluated without pow and with one division (render._FAST_BRDF)
    assert (1, 1, 0) in renderer_of(world).light_count_programs()
    progs = renderer_of(world).lean_pass.primitive_programs
    assert progs and all(p.fast_brdf for p in progs)


def test_light_counts_changing_between_frames_keep_the_lean_pass_exact():
    from director.world import Light

    w = World(ambient=(0.2, 0.2, 0.2))
    w.add(SceneObject("wall", Box((6.0, 0.2, 3.0)), homogeneous(None, (0, 3, 1.5)),
                      color=(0.8, 0.8, 0.8, 1.0)))
    w.add(SceneObject("block", Box((0.5, 0.5, 0.5)), homogeneous(None, (0.5, 2, 1.2)),
                      color=(0.2, 0.4, 0.9, 1.0)))
    w.add_camera(Camera("cam", look_at_pose([0, -1, 1.5], [0, 3, 1.5])[0], fov=60))
    w.add_light(Light("sun", "directional", look_at_pose([0, -2, 4], [0, 2, 0])[0]))
    try:
        frames = []
        for extra in (0, 2, 5):  # 5 point lights: more than pyrender's shader takes (4)
            while sum(li.kind == "point" for li in w.lights.values()) < extra:
                n = sum(li.kind == "point" for li in w.lights.values())
                w.add_light(Light(f"lamp{n}", "point", homogeneous(None, (n - 2.0, 1.0, 2.8)),
                                  intensity=2.0))
            (rgb, _), (rgb_ref, _) = lean_and_pyrender(w, "cam", 160, 90)
            assert_same_image(rgb, rgb_ref)
            frames.append(rgb.astype(int).sum())
        assert frames[0] < frames[1] < frames[2]  # every lamp added lights the wall more
    finally:
        w.close()


def test_film_frames_skip_the_depth_and_match_full_renders(world):
    rgb, z = renderer_of(world).render("cam_side", 160, 90)
    only, none = renderer_of(world).render("cam_side", 160, 90, depth=False)
    assert none is None and z.shape == (90, 160) and np.array_equal(rgb, only)
    only[0, 0] = 7  # frames are fresh arrays: a later frame does not overwrite them
    assert not np.array_equal(renderer_of(world).render("cam_side", 160, 90, depth=False)[0],
                              only)


def test_multisampling_only_changes_the_edges():
    from director.render import Renderer, set_renderer

    story = load_story(SAMPLE)
    sharp, soft = build_world(story), build_world(story)
    try:
        with pytest.raises(ValueError, match="msaa"):
            Renderer(soft, msaa=3)
        set_renderer(soft, Renderer(soft, msaa=4))
        a, za = render(sharp, "cam_front", 320, 180)
        b, zb = render(soft, "cam_front", 320, 180)
        u0, u1, v0, v1 = expected_rect(60, 320, 180, 0.6, 0.45, 3.0)
        d = np.abs(a.astype(int) - b).max(axis=-1) > 8
        edge = np.zeros_like(d)
        for v in (v0, v1):
            edge[int(v) - 1 : int(v) + 2, int(u0) - 1 : int(u1) + 2] = True
        for u in (u0, u1):
            edge[int(v0) - 1 : int(v1) + 2, int(u) - 1 : int(u) + 2] = True
        assert d[edge].sum() > 10  # the painting's border is blended with 4 samples...
        assert d[~edge].mean() < 0.01  # ... and the rest of the frame is the same
        # the blended border lies between the painting's red and the wall's colour
        assert 0.9 < red_mask(b).sum() / red_mask(a).sum() < 1.1
    finally:
        sharp.close()
        soft.close()


def test_the_threaded_mp4_writer_writes_the_same_file(world, tmp_path):
    from director.video import FrameWriter

    frames = []
    for k in range(6):
        world.set_time(0.4 * k)
        frames.append(render(world, "cam_front", 160, 90)[0])
    world.set_time(0.0)
    for threaded in (True, False):
        with FrameWriter(tmp_path / f"t{threaded}.mp4", 25, threaded=threaded) as fw:
            for f in frames:
                fw.append(f)
    assert (tmp_path / "tTrue.mp4").read_bytes() == (tmp_path / "tFalse.mp4").read_bytes()
    assert len(read_video(tmp_path / "tTrue.mp4")) == 6


def test_objects_outside_the_view_are_culled_and_what_is_seen_is_unchanged():
    from director.world import Light

    w = World(ambient=(0.3, 0.3, 0.3))
    w.add(SceneObject("front", Box((0.6, 0.6, 0.6)), homogeneous(None, (0, 4, 1.5)),
                      color=(0.9, 0.1, 0.1, 1.0)))
    w.add(SceneObject("behind", Box((0.6, 0.6, 0.6)), homogeneous(None, (0, -4, 1.5)),
                      color=(0.1, 0.9, 0.1, 1.0)))
    w.add(SceneObject("aside", Box((0.4, 0.4, 0.4)), homogeneous(None, (9, 2, 1.5)),
                      color=(0.1, 0.1, 0.9, 1.0)))
    # a long wall whose centre is far outside the field of view, one end inside it
    w.add(SceneObject("straddle", Box((8.0, 0.2, 0.4)), homogeneous(None, (5.2, 5, 1.0)),
                      color=(0.9, 0.9, 0.2, 1.0)))
    w.add_camera(Camera("cam", look_at_pose([0, -1, 1.5], [0, 4, 1.5])[0], fov=60))
    w.add_light(Light("sun", "directional", look_at_pose([0, -2, 4], [0, 2, 0])[0]))
    try:
        (rgb, _), (rgb_ref, _) = lean_and_pyrender(w, "cam", 320, 180)
        r = renderer_of(w)
        drawn = r.lean_pass.drawn
        assert "front" in drawn and "straddle" in drawn
        assert "behind" not in drawn and "aside" not in drawn
        assert_same_image(rgb, rgb_ref)  # pyrender draws everything: same picture
        r_, g_, b_ = (rgb[..., i].astype(int) for i in range(3))
        yellow = (r_ > 100) & (g_ > 100) & (b_ < 0.6 * g_)
        assert yellow[:, 240:].any()  # the straddling wall's end is on screen
    finally:
        w.close()


# ------------------------------------------------- lights and their rooms (issue 10)


def two_rooms(lamp_b: bool = True, rooms: bool = True, door: bool = False):
    """Room A (y < 0) and room B (y > 0) side by side, a wall between them at y = 0
    (with a doorway when ``door``), a lamp in each, a camera in A looking at A's
    floor and the wall; room C far beyond B, straight ahead of the camera (its
    lamp's room does not touch A)."""
    from director.world import Light

    w = World(ambient=(0.15, 0.15, 0.15))
    w.add(SceneObject("floor_a", Box((6.0, 6.0, 0.1)), homogeneous(None, (0, -3, -0.05)),
                      color=(0.8, 0.8, 0.8, 1.0)))
    w.add(SceneObject("floor_b", Box((6.0, 6.0, 0.1)), homogeneous(None, (0, 3, -0.05)),
                      color=(0.8, 0.8, 0.8, 1.0)))
    if door:  # a 1.2 m doorway in the middle of the wall
        for x in (-1.8, 1.8):
            w.add(SceneObject(f"wall{x}", Box((2.4, 0.2, 3.0)), homogeneous(None, (x, 0, 1.5)),
                              color=(0.7, 0.7, 0.6, 1.0)))
    else:
        w.add(SceneObject("wall", Box((6.0, 0.2, 3.0)), homogeneous(None, (0, 0, 1.5)),
                          color=(0.7, 0.7, 0.6, 1.0)))
    w.add_camera(Camera("cam", look_at_pose([0, -5.5, 1.6], [0, 0, 0.6])[0], fov=70))
    room = (lambda lo, hi: (lo, hi)) if rooms else (lambda lo, hi: None)
    w.add_light(Light("lamp_a", "point", homogeneous(None, (1.0, -3, 2.8)), intensity=6.0,
                      room=room((-3, -6, -0.2), (3, 0, 3))))
    if lamp_b:  # close to the wall: pyrender lets it light A's floor through it
        w.add_light(Light("lamp_b", "point", homogeneous(None, (-1.0, 0.8, 2.0)), intensity=8.0,
                          room=room((-3, 0, -0.2), (3, 6, 3))))
    w.add_light(Light("lamp_c", "point", homogeneous(None, (0, 20, 2.8)), intensity=6.0,
                      room=room((-3, 17, -0.2), (3, 23, 3))))
    return w


def test_a_lamp_in_another_room_does_not_light_this_one():
    lit, alone = two_rooms(), two_rooms(lamp_b=False)
    leaky = two_rooms(rooms=False)  # the same lamps without rooms: pyrender's lighting
    try:
        (rgb, _), _ = lean_and_pyrender(lit, "cam", 320, 180)
        used = renderer_of(lit).lean_pass.lights_used
        # C's room is in view but two walls away: dropped; B's touches A: kept, masked
        assert used == ["lamp_a", "lamp_b"]
        # room A as if B's lamp did not exist (pyrender's own pass, no B)...
        _, (rgb_alone, _) = lean_and_pyrender(alone, "cam", 320, 180)
        d = np.abs(rgb.astype(int) - rgb_alone.astype(int))
        assert d.max() <= 1  # B's masked term adds zero: rounding (another program) only
        # ... where pyrender, without rooms, lights A's floor with B's lamp too
        _, (rgb_leak, _) = lean_and_pyrender(leaky, "cam", 320, 180)
        floor = np.s_[150:, :]
        assert rgb_leak[floor].astype(int).sum() > 1.02 * rgb[floor].astype(int).sum()
        assert rgb[floor].mean() > 60  # room A is lit by its own lamp, not dark
    finally:
        for w in (lit, alone, leaky):
            w.close()


def test_a_room_seen_through_a_doorway_keeps_its_lamp_and_only_lights_itself():
    lit, alone = two_rooms(door=True), two_rooms(door=True, lamp_b=False)
    try:
        (rgb, _), _ = lean_and_pyrender(lit, "cam", 320, 180)
        assert renderer_of(lit).lean_pass.lights_used == ["lamp_a", "lamp_b"]
        # the lean pass ran mesh.frag with its lights masked to their rooms
        progs = renderer_of(lit).lean_pass.primitive_programs
        assert all(p.has_rooms for p in progs)
        _, (rgb_alone, _) = lean_and_pyrender(alone, "cam", 320, 180)
        d = np.abs(rgb.astype(int) - rgb_alone.astype(int)).max(axis=-1)
        ids = renderer_of(lit).item_buffer("cam", 320, 180)
        in_b = ids == lit.objects["floor_b"].id
        assert in_b.sum() > 200  # B's floor is seen through the doorway...
        assert (d[in_b] > 3).mean() > 0.9  # ... lit by B's lamp
        in_a = ids == lit.objects["floor_a"].id
        assert in_a.sum() > 5000 and (d[in_a] > 2).mean() < 1e-3  # A's floor is not
    finally:
        lit.close()
        alone.close()
