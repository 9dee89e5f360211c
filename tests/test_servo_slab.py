"""servo.scene.slab, the one ray/box slab test, and its users (AABB.ray, the world's
Box and mesh shapes, segments_miss_boxes) checked against sampling and each other."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from director.world import Box, MeshShape
from servo.scene import AABB, PARALLEL, segments_miss_boxes, slab

LO, HI = np.array([-0.5, -0.3, -0.15]), np.array([0.5, 0.3, 0.15])


def _inside(p, lo=LO, hi=HI, tol=1e-12) -> bool:
    return bool(np.all(p >= lo - tol) and np.all(p <= hi + tol))


def _rays(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for i in range(n):
        o = rng.normal(size=3) * rng.choice([0.3, 1.0, 3.0])
        d = rng.normal(size=3) * 0.4 - o
        if i % 4 == 0:
            d[rng.integers(3)] = 0.0  # parallel to a slab
        d = d / np.linalg.norm(d)
        yield o, d


def test_slab_interval_is_where_the_ray_is_inside_the_box():
    for o, d in _rays(3000, 1):
        hit = slab(o.tolist(), d.tolist(), LO.tolist(), HI.tolist())
        ts = np.linspace(-8.0, 8.0, 801)
        p = o + ts[:, None] * d
        inside = np.all((p >= LO - 1e-12) & (p <= HI + 1e-12), axis=1)
        if hit is None:
            assert not inside.any()
            continue
        t_in, face_in, t_out, face_out = hit
        assert t_in <= t_out
        assert inside[(ts > t_in + 1e-9) & (ts < t_out - 1e-9)].all()
        assert not inside[(ts < t_in - 1e-9) | (ts > t_out + 1e-9)].any()
        for t, face in ((t_in, face_in), (t_out, face_out)):
            axis, sign = face  # no t_near / t_far given: both bounds are faces
            p = o + t * d
            assert p[axis] == pytest.approx((HI if sign > 0 else LO)[axis], abs=1e-12)
            assert _inside(p, tol=1e-9)
        assert d[face_in[0]] * face_in[1] < 0 < d[face_out[0]] * face_out[1]  # in, then out


def test_slab_bounds_and_parallel_rays():
    # clipped to [t_near, t_far]: the bound reached has no face
    assert slab((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), LO, HI, 0.0, 0.2) == (0.0, None, 0.2, None)
    assert slab((-2.0, 0.0, 0.0), (1.0, 0.0, 0.0), LO, HI, 0.0, 1.0) is None  # too short
    # parallel to a slab: met only from inside it (|d_k| below PARALLEL counts as 0)
    assert slab((-2.0, 0.0, 0.0), (1.0, 0.0, PARALLEL / 2), LO, HI) == (1.5, (0, -1.0), 2.5,
                                                                        (0, 1.0))
    assert slab((-2.0, 0.0, 0.2), (1.0, 0.0, 0.0), LO, HI) is None


def test_aabb_ray_is_slab_from_zero_within_max_dist():
    box = AABB(LO, HI)
    for o, d in _rays(2000, 2):
        for max_dist in (np.inf, 1.0):
            hit = slab(o.tolist(), d.tolist(), LO.tolist(), HI.tolist(), 0.0, max_dist)
            t = box.ray(o, 3.0 * d, max_dist)  # ray() normalises d: t to rounding
            assert (t is None) == (hit is None)
            assert t is None or t == pytest.approx(hit[0], rel=1e-14, abs=1e-15)


def test_world_box_and_mesh_shapes_use_the_same_slab():
    size = tuple((HI - LO).tolist())
    shape = Box(size)
    mesh = MeshShape(trimesh.creation.box(extents=size))
    for o, d in _rays(2000, 3):
        hb, hm = shape.ray_local(o, d), mesh.ray_local(o, d)
        hit = slab(o.tolist(), d.tolist(), LO.tolist(), HI.tolist())
        if _inside(o, tol=0.0):
            assert hb.t == 0.0
            continue
        if hit is None or hit[2] <= 1e-9:
            assert hb is None and hm is None
            continue
        t_in, (axis, sign), _, _ = hit
        assert hb.t == t_in
        assert hb.normal[axis] == sign and np.count_nonzero(hb.normal) == 1
        # the box's triangle mesh: the same face, to the triangles' rounding
        assert hm is not None and hm.t == pytest.approx(t_in, abs=1e-12)
        np.testing.assert_allclose(hm.normal, hb.normal, atol=1e-12)


def test_segments_miss_boxes_is_slab_on_many_segments():
    rng = np.random.default_rng(4)
    origin = np.array([0.1, -2.0, 0.05])
    points = rng.normal(size=(300, 3))
    lo = np.array([LO, LO + [1.0, 0.5, 0.0]])
    hi = np.array([HI, HI + [1.0, 0.5, 0.0]])
    miss = segments_miss_boxes(origin, points, lo, hi, margin=0.0)
    for i, p in enumerate(points):
        d = p - origin
        n = float(np.linalg.norm(d))
        for j in range(2):
            hit = slab(origin.tolist(), (d / n).tolist(), lo[j].tolist(), hi[j].tolist(), 0.0, n)
            assert miss[i, j] == (hit is None)


def test_segment_crosses_box_is_where_samples_of_the_open_segment_fall_inside():
    """The occlusion predictor's line-of-sight test (servo.secondary.occlusion) is the
    slab on t in [1e-3, 1 - 1e-3]: a segment crossing the box has a sample inside it
    there, a segment missing it has none (segments parallel to a slab included)."""
    from servo.secondary.occlusion import segment_crosses_box

    box = tuple(LO.tolist() + HI.tolist())
    t = np.linspace(1e-3, 1.0 - 1e-3, 4001)
    hits = 0
    for i, (o, d) in enumerate(_rays(600, 5)):
        seg = d * (0.5 + 3.0 * (i % 7) / 6)  # lengths 0.5 .. 3.5 m
        crosses = segment_crosses_box(o.tolist(), seg.tolist(), box)
        inside = [_inside(o + s * seg, tol=-1e-9) for s in t]
        if any(inside):  # clearly inside somewhere: the test must say so
            assert crosses, (o, seg)
        if crosses:
            hits += 1
            assert any(_inside(o + s * seg, tol=1e-3) for s in t), (o, seg)
    assert 30 < hits < 570  # both answers were exercised
