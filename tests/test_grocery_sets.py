"""The night grocery's sets, rendered (real pyrender, headless EGL): content checks."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from director.render import renderer_of  # noqa: E402
from director.scene_build import build_world  # noqa: E402
from director.story import load_story  # noqa: E402

STORY = Path(__file__).resolve().parents[1] / "stories" / "night_grocery" / "story.yaml"


@pytest.fixture(scope="module")
def world():
    w = build_world(load_story(STORY))
    yield w
    w.close()


def _render(world, cam, size=(320, 180)):
    rgb, _ = renderer_of(world).render(cam, *size, depth=False)
    return rgb.astype(int)


def test_the_goods_keep_their_colours(world):
    img = _render(world, "cam_shop_isle")
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = (r > 150) & (g < 110) & (b < 110)
    yellow = (r > 170) & (g > 140) & (b < 90)
    blue = (b > 150) & (r < 120)
    # per-vertex colours of products_isle.glb: many products of several colours
    assert red.mean() > 0.01 and yellow.mean() > 0.01 and blue.mean() > 0.005


def test_rooms_have_walls_and_ceilings_in_view(world):
    for cam in ("cam_shop_wide", "cam_living_wide", "cam_kitchen"):
        img = _render(world, cam)
        bg = np.array(world.background[:3]) * 255
        background = np.all(np.abs(img - bg) < 6, axis=2)
        assert background.mean() < 0.01, cam  # no hole to the void: walls and ceiling


def test_the_title_panels_are_readable(world):
    img = _render(world, "cam_titles")
    lum = img.mean(axis=2)
    centre = lum[40:140, 60:260]
    assert (centre > 180).mean() > 0.03 and (centre < 60).mean() > 0.4  # light text on dark


def test_lights_stay_within_the_renderers_fast_path():
    story = load_story(STORY)
    kinds = [li.type for li in story.lights]
    assert max(kinds.count(k) for k in set(kinds)) <= 4  # pyrender's shader: 4 per type


def test_each_room_is_lit_by_its_own_lights_only(world):
    # story key `room`: the shop's tubes light the shop, the house's lamps their rooms,
    # the panel light the title panels; the others are left out of the frame
    gl_renderer = renderer_of(world).lean_pass
    used = {}
    for cam in ("cam_titles", "cam_shop_wide", "cam_shop_isle", "cam_phone"):
        lum = _render(world, cam).mean(axis=2)
        used[cam] = gl_renderer.lights_used
        if cam != "cam_titles":  # light text on a dark panel: test_the_title_panels...
            assert lum.mean() > 120, cam  # the shop at night, the living room's lamp
    assert used["cam_titles"] == ["panel_light"]
    assert used["cam_shop_wide"] == used["cam_shop_isle"] == ["shop_tube_1", "shop_tube_2"]
    assert used["cam_phone"] == ["living_lamp"]
