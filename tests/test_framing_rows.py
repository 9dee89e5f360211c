"""The anthropometry's silhouette points (director.framing) are searched in the parts'
own frames (no vertex placed in the world but the extremes found): checked here against
the search written out on the world vertices (every part placed, the facing test
``n.v < n.c`` and the extreme of y / z in the camera frame), on random configurations
and cameras; and a point does not depend on which other points are asked with it."""

from __future__ import annotations

import math
import types

import numpy as np

from director import framing as F
from servo.se3 import look_at


def _random_pose(h, rng):
    q = np.array(h.q_neutral, dtype=float)
    lo, hi = h.model.lowerPositionLimit, h.model.upperPositionLimit
    j = slice(7, h.model.nq)  # the joints (the free flyer stays at the origin)
    span = np.where(np.isfinite(hi[j] - lo[j]), hi[j] - lo[j], 1.0)
    q[j] = np.clip(q[j] + rng.uniform(-0.15, 0.15, span.shape) * span, lo[j], hi[j])
    return types.SimpleNamespace(q=q, ground=float(rng.uniform(-0.2, 0.2)))


def _world_search(an, agent, cMw, name):
    """The silhouette point written out on the world vertices: the (ratio, vertex)
    extreme among those facing the camera in front of it."""
    parts, which = F.POINTS[name]
    placed = an.part_world(agent)
    V = np.concatenate([placed[p][0] for p in parts])
    N = np.concatenate([placed[p][1] for p in parts])
    c = -cMw[:3, :3].T @ cMw[:3, 3]
    best = None
    for v, nrm in zip(V, N):
        if not float(nrm @ v) < float(nrm @ c):
            continue
        pc = cMw[:3, :3] @ v + cMw[:3, 3]
        if pc[2] <= 1e-6:
            continue
        r = pc[1] / pc[2]
        if best is None or (r < best[0] if which == "top" else r > best[0]):
            best = (r, v)
    return best


def test_the_points_are_the_world_silhouette_extremes():
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    an = F.Anthropometry(h)
    rng = np.random.default_rng(12)
    for k in range(25):
        agent = _random_pose(h, rng)
        eye = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.2, 2.5)])
        cMw = look_at(eye, np.array([0.0, 0.0, rng.uniform(0.3, 1.6)]))
        got = an.points(agent, cMw, names=("skull", "soles"))
        for name in ("skull", "soles"):
            ratio, v = _world_search(an, agent, cMw, name)
            p = got[name]
            pc = cMw[:3, :3] @ p + cMw[:3, 3]
            # the same extreme (a vertex of equal ratio to the last bits may stand in)
            assert math.isclose(pc[1] / pc[2], ratio, rel_tol=1e-12, abs_tol=1e-12), (k, name)
            assert np.allclose(p, v, atol=1e-9) or math.isclose(
                pc[1] / pc[2], ratio, abs_tol=1e-15), (k, name)
        # without a camera: the highest skull vertex and the lowest sole in the world
        up = an.points(agent, None, names=("skull", "soles"))
        placed = an.part_world(agent)
        assert math.isclose(up["skull"][2], placed["middle_head_0"][0][:, 2].max(),
                            abs_tol=1e-12)
        soles = np.concatenate([placed["left_foot_0"][0], placed["right_foot_0"][0]])
        assert math.isclose(up["soles"][2], soles[:, 2].min(), abs_tol=1e-12)


def test_a_camera_with_nothing_in_front_takes_the_extreme_along_up_of_what_faces_it():
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    an = F.Anthropometry(h)
    agent = types.SimpleNamespace(q=np.array(h.q_neutral, dtype=float), ground=0.0)
    # a camera 5 m up looking further up: no vertex is in front of it
    cMw = look_at(np.array([0.3, -1.0, 5.0]), np.array([0.3, 0.0, 9.0]))
    got = an.points(agent, cMw, names=("skull", "soles"))
    placed = an.part_world(agent)
    c = -cMw[:3, :3].T @ cMw[:3, 3]
    for name, top in (("skull", True), ("soles", False)):
        parts = F.POINTS[name][0]
        V = np.concatenate([placed[p][0] for p in parts])
        N = np.concatenate([placed[p][1] for p in parts])
        facing = np.einsum("ij,ij->i", N, V) < N @ c
        assert facing.any() and not ((V @ cMw[2, :3] + cMw[2, 3]) > 1e-6).any()
        z = V[facing, 2]
        assert math.isclose(got[name][2], z.max() if top else z.min(), abs_tol=1e-12), name


def test_the_points_do_not_depend_on_which_placement_ran_first():
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    an, an2 = F.Anthropometry(h), F.Anthropometry(h)  # (each its own placements kept)
    rng = np.random.default_rng(3)
    names = ("skull", "soles")
    lo, hi = h.model.lowerPositionLimit, h.model.upperPositionLimit
    for k in range(40):
        q = np.array(h.q_neutral, dtype=float)
        j = slice(7, h.model.nq)  # the joints (the free flyer stays at the origin)
        span = np.where(np.isfinite(hi[j] - lo[j]), hi[j] - lo[j], 1.0)
        q[j] = np.clip(q[j] + rng.uniform(-0.15, 0.15, span.shape) * span, lo[j], hi[j])
        agent = types.SimpleNamespace(q=q, ground=0.0)
        eye = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.2, 2.5)])
        cMw = look_at(eye, np.array([0.0, 0.0, rng.uniform(0.3, 1.6)]))
        # a new configuration each time: each point from its own parts' product ...
        alone = {n: an.points(agent, cMw, names=(n,))[n] for n in names}
        up_alone = {n: an.points(agent, None, names=(n,))[n] for n in names}
        # ... or both from the product of every part
        both = an2.points(agent, cMw, names=names)
        up_both = an2.points(agent, None, names=names)
        for n in names:
            assert alone[n].tobytes() == both[n].tobytes(), (k, n)
            assert up_alone[n].tobytes() == up_both[n].tobytes(), (k, n)


def test_the_shots_float_points_are_the_anthropometric_points():
    """``points_f`` (the shots' hot path, which :meth:`points` wraps: float triples, the
    camera as its pose's rows) against what each point is, computed apart: the eyes'
    centre is the agent's ``head()`` bit for bit, the neck the collar's notch vertex
    placed with its whole part (``part_world``), the skull and soles the world search."""
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    an = F.Anthropometry(h)
    rng = np.random.default_rng(21)
    names = ("eyes", "neck", "skull", "soles")
    for k in range(20):
        agent = _random_pose(h, rng)
        eye_w = rng.normal(size=3)
        agent.head = lambda e=eye_w: e.copy()
        eye = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0.2, 2.5)])
        cMw = look_at(eye, np.array([0.0, 0.0, rng.uniform(0.3, 1.6)]))
        eyes, neck, skull, soles = an.points_f(agent, cMw.tolist(), names)
        assert np.array(eyes).tobytes() == eye_w.tobytes(), k
        notch = an.part_world(agent)[F.POINTS["neck"][0][0]][0][an.notch]
        assert np.allclose(neck, notch, atol=1e-12), k
        for name, p in (("skull", skull), ("soles", soles)):
            ratio, _v = _world_search(an, agent, cMw, name)
            pc = cMw[:3, :3] @ np.array(p) + cMw[:3, 3]
            assert math.isclose(pc[1] / pc[2], ratio, rel_tol=1e-12, abs_tol=1e-12), (k, name)
