"""The anthropometry's placements (director.framing) read a point's vertices from the
product of its own parts or from the product of every part: the same bits, because a row
of these products does not depend on the product's row count (2 rows or more; one row
is numpy's matrix-vector path, other bits).  Checked here on random products of the
anthropometry's shapes, then on the points themselves."""

from __future__ import annotations

import types

import numpy as np

from director import framing as F
from servo.se3 import look_at


def test_a_row_of_a_product_has_the_same_bits_whatever_the_row_count():
    rng = np.random.default_rng(12)
    for n, k in ((2, 3), (5, 3), (177, 3), (354, 3), (358, 6), (716, 6), (1070, 9)):
        for _ in range(40):
            A = rng.standard_normal((n + 600, 3))
            B = rng.standard_normal((3, k))
            full = A @ B
            for s in (0, 7, 600):
                assert (A[s:s + n] @ B).tobytes() == full[s:s + n].tobytes(), (n, k, s)
            assert (A @ B[:, :3]).tobytes() == np.ascontiguousarray(full[:, :3]).tobytes()
            c = rng.standard_normal(3)
            assert (A[7:7 + n] @ c).tobytes() == (A @ c)[7:7 + n].tobytes()
            N = rng.standard_normal(A.shape)
            e = np.einsum("ij,ij->i", N, A)
            assert np.einsum("ij,ij->i", N[7:7 + n], A[7:7 + n]).tobytes() == e[7:7 + n].tobytes()


def test_a_cameras_centre_in_floats_is_numpys():
    rng = np.random.default_rng(5)
    for _ in range(3000):
        M = rng.standard_normal((4, 4))
        (r00, r01, r02, t0), (r10, r11, r12, t1), (r20, r21, r22, t2), _ = M.tolist()
        c = (-(r00 * t0 + r10 * t1 + r20 * t2), -(r01 * t0 + r11 * t1 + r21 * t2),
             -(r02 * t0 + r12 * t1 + r22 * t2))
        assert np.array(c).tobytes() == (-M[:3, :3].T @ M[:3, 3]).tobytes()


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
