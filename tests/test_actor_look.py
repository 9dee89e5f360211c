"""An actor's head as a viewer sees it, on real renders (item buffer): the eyeballs sit
in the face -- seen from the front, hidden by the head from behind (they used to float
20 mm in front of the face and showed beside the head in over-the-shoulder shots) --
and the hair covers the skull from behind (the first hair piece stayed inside the head
mesh: the actors looked bald from behind)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from director.actor_body import ActorBody  # noqa: E402
from director.render import item_buffer  # noqa: E402
from director.world import Camera, Light, World  # noqa: E402
from servo.humanoid.model import load_humanoid  # noqa: E402
from servo.se3 import inv, look_at  # noqa: E402


@pytest.fixture(scope="module")
def human():
    return load_humanoid()


def _head_views(human, style: str, height_scale: float = 1.0):
    w = World()
    w.add_light(Light("sun", "directional", pose=inv(look_at((3, -3, 5), (0, 0, 1)))))
    b = ActorBody(w, "a", human, 0.0, look={"hair_style": style})
    b.pose(human.q_neutral)
    sock = b.H2W @ b.placements.socket_pose()
    eye, fwd, right = sock[:3, 3], sock[:3, 2], sock[:3, 0]
    up = np.array([0.0, 0.0, 1.0])
    views = {
        "front": eye + 0.45 * fwd,
        "back": eye - 0.45 * fwd + 0.05 * up,
        # an over-the-shoulder camera's view of the near actor: behind, to one side
        "back_three_quarter": eye - 0.45 * fwd + 0.35 * right + 0.05 * up,
    }
    out = {}
    try:
        for k, p in views.items():
            cam = Camera(k, inv(look_at(p, eye - 0.03 * up)), fov=35, width=200, height=200)
            ids = item_buffer(w, cam)
            out[k] = {n: int((ids == o.id).sum()) for n, o in w.objects.items()}
    finally:
        w.close()  # one renderer (GL context) per scene, released
    return out


def _px(count: dict, part: str) -> int:
    return sum(v for n, v in count.items() if n.startswith(f"a/{part}"))


@pytest.mark.parametrize("style", ["short", "long"])
def test_eyes_in_the_face_and_hair_over_the_skull(human, style):
    v = _head_views(human, style)
    # seen from the front: both eyeballs show
    assert v["front"]["a/eye_l"] >= 20 and v["front"]["a/eye_r"] >= 20, v["front"]
    # from behind, even three-quarter: no eyeball pixel (the head hides them)
    for k in ("back", "back_three_quarter"):
        assert _px(v[k], "eye_") == 0, (k, v[k])
        # the hair covers most of the skull seen from behind
        hair, head = _px(v[k], "hair"), _px(v[k], "middle_head")
        assert hair >= 0.6 * (hair + head), (k, hair, head)


def test_bald_is_bald(human):
    v = _head_views(human, "bald")
    assert _px(v["back"], "hair") == 0 and _px(v["back"], "middle_head") > 1000
