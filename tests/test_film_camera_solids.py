"""Every camera, live or not, keeps clear of the world's solids (walls, ceilings,
furniture), as it keeps clear of the actors: in the night grocery the unseen dialogue
cameras followed their over-the-shoulder servo through shelf_wall, shop_wall_n and
house_wall_w at 51-60 s (0.0 m from them; a cut to them, or ``--view grid``, would show
the inside of a wall).  Measured at every tick of the default run and of the mistress
path with the phone ringing at 58 s, from the recorded poses (``World.closest_points``,
the exact distance to each object's shape)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from director.agents import SOLID_CLEARANCE, keep_off_solids, solid_boxes
from director.engine import Engine
from director.story import load_story
from director.world import Quad

STORY = ROOT / "stories/night_grocery/story.yaml"
#: the issue's bound (m): no camera nearer a solid at any tick
BOUND = 0.15


def _nearest_solids(folder):
    """{(camera, object): (distance, time)} for every camera within BOUND of a solid, at
    every tick: the recorded poses against each solid's box (a lower bound of the
    distance, numpy over the ticks), then the exact distance to its shape where the
    box is nearer than BOUND."""
    from director.recording import Recording
    from director.scene_build import build_world
    from director.world import Quad, inverse_pose
    from servo.se3 import transform_points

    rec = Recording.open(folder / "recording")
    world = build_world(load_story(STORY))
    try:
        solids = [o for o in world.objects.values() if o.visible and o.kind != "actor"
                  and not isinstance(o.shape, Quad) and not (o.info or {}).get("graspable")]
        names = set(rec.pose_names)
        worst: dict = {}
        for o in solids:
            poses = rec.pose(o.name) if o.name in names else None
            for c in world.cameras:
                P = rec.pose(c)[:, :3, 3]
                if poses is None:
                    b = o.aabb()
                    lo, hi = np.broadcast_to(b.lo, P.shape), np.broadcast_to(b.hi, P.shape)
                else:
                    boxes = []
                    for M in poses:
                        o.pose = M
                        b = o.aabb()
                        boxes.append((b.lo, b.hi))
                    lo = np.array([x[0] for x in boxes])
                    hi = np.array([x[1] for x in boxes])
                d_box = np.linalg.norm(P - np.clip(P, lo, hi), axis=1)
                for k in np.nonzero(d_box < BOUND)[0]:
                    if poses is not None:
                        o.pose = poses[k]
                    q = o.shape.closest_local(transform_points(inverse_pose(o.pose),
                                                               P[k][None])[0])
                    d = float(np.linalg.norm(transform_points(o.pose, q[None])[0] - P[k]))
                    if d < BOUND - 1e-9 and ((c, o.name) not in worst
                                             or d < worst[(c, o.name)][0]):
                        worst[(c, o.name)] = (round(d, 3), round(float(rec.times[k]), 2))
        return worst
    finally:
        world.close()


@pytest.mark.parametrize("params, events", [
    ({}, []),
    ({"mistress": True}, [(58.0, "phone_ring")]),
], ids=["default", "mistress_phone"])
def test_no_grocery_camera_comes_near_a_solid(tmp_path, params, events):
    Engine(load_story(STORY), bodies=False, params=params, user_events=events).run(tmp_path)
    assert _nearest_solids(tmp_path) == {}


def test_a_step_into_a_wall_stops_on_its_face_and_slides():
    wall = (0.0, -2.0, 0.0, 0.2, 2.0, 3.0)  # x in [0, 0.2]
    old = np.eye(4)
    old[:3, 3] = (-0.5, 0.0, 1.6)
    new = old.copy()
    new[:3, 3] = (-0.1, 0.3, 1.6)  # 0.1 m past the margin, sliding in y
    out = keep_off_solids(old, new, [wall], SOLID_CLEARANCE)
    assert np.allclose(out[:3, 3], (-SOLID_CLEARANCE, 0.3, 1.6))
    # a jump (a placement) into the wall leaves across the face in front of the lens
    far = np.eye(4)
    far[:3, 3] = (5.0, 5.0, 1.6)
    inside = np.eye(4)
    inside[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # looking along +x
    inside[:3, 3] = (0.05, 0.0, 1.6)
    out = keep_off_solids(far, inside, [wall], SOLID_CLEARANCE)
    assert np.allclose(out[:3, 3], (0.2 + SOLID_CLEARANCE, 0.0, 1.6))
    # clear of it: the same pose
    assert keep_off_solids(old, old, [wall], SOLID_CLEARANCE) is old


def test_the_solids_are_the_visible_non_actor_volumes():
    from director.scene_build import build_world

    w = build_world(load_story(STORY))
    try:
        boxes = solid_boxes(w)
        names = [n for n, o in w.objects.items() if o.visible and o.kind != "actor"]
        # walls, ceilings, shelves, furniture; not the floors, text panels, markers,
        # zones or the glasses the actors carry
        assert len(boxes) == 43, (len(boxes), names)
        assert solid_boxes(w) is boxes  # once a tick
        # the next tick, nothing moved: the same boxes (and their grown ones kept)
        w.time += 0.04
        assert solid_boxes(w) is boxes
        # a solid moved: new boxes, that one's shifted, and the push sees it
        name = next(n for n, o in w.objects.items() if o.visible and o.kind == "box")
        i = list(boxes).index(tuple(w.objects[name].aabb().lo.tolist()
                                           + w.objects[name].aabb().hi.tolist()))
        w.objects[name].pose[0, 3] += 1.0
        w.time += 0.04
        moved = solid_boxes(w)
        assert moved is not boxes and len(moved) == len(boxes)
        assert moved[i][0] == pytest.approx(boxes[i][0] + 1.0)
        assert moved[i][3] == pytest.approx(boxes[i][3] + 1.0)
        assert [b for k, b in enumerate(moved) if k != i] == [
            b for k, b in enumerate(boxes) if k != i]
        lo0, lo1, lo2, hi0, hi1, hi2 = moved[i]
        inside = np.eye(4)
        inside[:3, 3] = (0.5 * (lo0 + hi0), 0.5 * (lo1 + hi1), 0.5 * (lo2 + hi2))
        assert keep_off_solids(inside, inside, moved, SOLID_CLEARANCE) is not inside
        # hidden, it is no solid; given a flat shape, neither; shown again, it is back
        w.objects[name].visible = False
        w.time += 0.04
        assert len(solid_boxes(w)) == len(boxes) - 1
        w.objects[name].visible = True
        shape = w.objects[name].shape
        w.objects[name].shape = Quad(1.0, 1.0)
        w.time += 0.04
        assert len(solid_boxes(w)) == len(boxes) - 1
        w.objects[name].shape = shape
        w.time += 0.04
        assert solid_boxes(w) == moved
    finally:
        w.close()
