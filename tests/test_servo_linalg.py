"""The one linear-algebra core (servo/linalg.py) and the camera law's fused step: the
scalar Cholesky solve, the pseudo-inverses and the cascade against numpy, and the fused
4-point step against the general path (same twist, status, reason, rank)."""

from __future__ import annotations

import numpy as np
import pytest

from servo.features import Points, Stack
from servo.law import AdaptiveGain, Servo, TaskStatus, VisualTask
from servo.linalg import (
    RCOND,
    cascade_step,
    cholesky_solve6,
    dls_solve,
    null_projector,
    pinv,
    pinv_dls,
    pinv_small,
)
from servo.se3 import exp_se3, from_translation_thetau

SQUARE = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]])


def _upper(G):
    return tuple(G[i, j] for i in range(6) for j in range(i, 6))


def test_cholesky_solve6_solves_and_reports_its_pivots():
    rng = np.random.default_rng(3)
    for _ in range(20):
        A = rng.normal(size=(8, 6))
        G, b = A.T @ A, rng.normal(size=6)
        *x, lo, hi = cholesky_solve6(_upper(G), tuple(b))
        np.testing.assert_allclose(x, np.linalg.solve(G, b), rtol=1e-9, atol=1e-12)
        d = np.diag(np.linalg.cholesky(G))
        assert lo == pytest.approx(d.min()) and hi == pytest.approx(d.max())
    assert cholesky_solve6(_upper(-np.eye(6)), (1.0,) * 6) is None  # not positive definite


def test_pinv_is_moore_penrose_with_one_threshold():
    rng = np.random.default_rng(4)
    for shape in ((2, 10), (8, 6), (3, 6), (5, 5)):
        A = rng.normal(size=shape)
        Ap, r = pinv(A)
        np.testing.assert_allclose(Ap, np.linalg.pinv(A), atol=1e-10)
        assert r == min(shape)
        Aps, rs = pinv_small(A)
        np.testing.assert_allclose(Aps, np.linalg.pinv(A), atol=1e-8)
    A = np.diag([1.0, 1.0, 0.5 * RCOND, 0.0, 0.0, 0.0])[:4]  # σ below RCOND·σmax: rank 2
    assert pinv(A)[1] == 2 and pinv_small(A)[1] == 2
    assert pinv(np.full((2, 3), np.nan))[1] == 0 and np.all(pinv(np.zeros((2, 3)))[0] == 0)


def test_pinv_closed_form_leaves_a_small_rcond_to_the_svd():
    """A 2-row matrix of rank 1 (σ ratio 1e-12) with rcond = 1e-10: rank 1, as numpy's
    SVD says.  The closed form's det = ac − b² is rounding noise there (a few eps·λ²):
    it used to take it for a second direction (a pseudo-inverse of ~1e5 entries)."""
    for k in range(200):
        th = 0.1 + 0.0137 * k
        c, s = np.cos(th), np.sin(th)
        R = np.array([[c, -s], [s, c]])
        A = R @ np.diag([1.0, 1e-12]) @ R.T  # symmetric PSD, as a clamp's P[K, K]
        Ap, r = pinv(A, 1e-10)
        assert r == 1
        np.testing.assert_allclose(Ap, np.linalg.pinv(A, rcond=1e-10), atol=1e-12)
    A = np.array([[1.0, 2.0, 0.5], [0.3, -1.0, 2.0]])  # well conditioned: the closed form
    np.testing.assert_allclose(pinv(A, 1e-10)[0], np.linalg.pinv(A), atol=1e-13)
    assert pinv(A, 1e-10)[0].tobytes() == pinv(A)[0].tobytes()


def test_damped_least_squares_is_the_formula_and_stays_bounded():
    """dls_solve / pinv_dls: Jᵀ (J Jᵀ + λ² I)⁻¹ (Nakamura & Hanafusa 1986) on random
    matrices, the minimiser of ‖Jx − e‖² + λ²‖x‖², and bounded (‖J^λ‖ ≤ 1/2λ) on a
    singular J where the pseudo-inverse is not."""
    rng = np.random.default_rng(7)
    for k, n in ((3, 7), (6, 6), (2, 5)):
        for lam in (1e-4, 0.04, 1.0):
            J = rng.normal(size=(k, n))
            e = rng.normal(size=k)
            ref = J.T @ np.linalg.inv(J @ J.T + lam * lam * np.eye(k))
            Jp = pinv_dls(J, lam)
            assert Jp.shape == (n, k)
            np.testing.assert_allclose(Jp, ref, rtol=1e-9, atol=1e-12)
            x = dls_solve(J, e, lam)
            np.testing.assert_allclose(x, ref @ e, rtol=1e-9, atol=1e-12)
            # the normal equations of the damped problem: (JᵀJ + λ²I) x = Jᵀ e
            np.testing.assert_allclose((J.T @ J + lam * lam * np.eye(n)) @ x, J.T @ e,
                                       rtol=1e-8, atol=1e-10)
            E = rng.normal(size=(k, 2))  # a matrix right-hand side
            np.testing.assert_allclose(dls_solve(J, E, lam), ref @ E, rtol=1e-9, atol=1e-12)
    J = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 1e-9]])  # nearly singular
    lam = 0.04
    assert np.linalg.norm(pinv_dls(J, lam), 2) <= 1.0 / (2 * lam) + 1e-9
    assert np.linalg.norm(pinv(J, rcond=1e-12)[0], 2) > 1e6


def test_cascade_step_removes_the_direction_and_ignores_inactive_terms():
    rng = np.random.default_rng(5)
    W = rng.normal(size=(2, 6))
    P = null_projector(pinv(W)[0], W)
    np.testing.assert_allclose(W @ P, 0, atol=1e-12)
    g = rng.normal(size=6)
    P1 = cascade_step(P, g)
    np.testing.assert_allclose(g @ P1, 0, atol=1e-12)  # the lower terms leave g's cost alone
    np.testing.assert_allclose(W @ P1, 0, atol=1e-12)
    assert cascade_step(P, 1e-9 * g) is P  # a (nearly) inactive term blocks nothing


def test_points_least_squares_is_the_normal_equations_solved_bit_for_bit():
    """The fused kernel of the camera law (Points.least_squares: sums and a Cholesky
    written for the points' G) gives exactly the floats of the reference route
    normal_equations + cholesky_solve6, and x solves LᵀL x = Lᵀe (numpy)."""
    rng = np.random.default_rng(11)
    checked = 0
    for n in (3, 4, 7):
        P = Points(rng.uniform(-0.3, 0.3, (n, 3)))
        for _ in range(150):
            cMo = from_translation_thetau(rng.uniform(-0.3, 0.3, 3) + [0, 0, 1.0],
                                          rng.uniform(-1, 1, 3))
            s_star = rng.uniform(-0.3, 0.3, 2 * n).tolist()
            rows = cMo.tolist()
            ls = P.least_squares(rows, s_star, (0.5, 0.4))
            g, b, e2, inside = P.normal_equations(rows, s_star, (0.5, 0.4))
            ref = cholesky_solve6(g, b)
            if ref is None:
                assert ls is None
                continue
            assert ls == (*ref, e2, inside)
            assert np.array(ls[:8]).tobytes() == np.array(ref).tobytes()  # signed zeros too
            L = P.interaction(cMo)
            e = P.value(cMo) - s_star
            np.testing.assert_allclose(L.T @ L @ np.array(ls[:6]), L.T @ e, atol=1e-9)
            checked += 1
    assert checked > 300
    # a centred square facing the camera: G's cross terms are exact zeros (signed zeros
    # are where a rewrite of the solve could differ)
    sq = Points(SQUARE)
    for z, s_star in ((0.5, [0.0] * 8), (1.0, [0.1, -0.1, 0.1, 0.1, -0.1, 0.1, -0.1, -0.1])):
        rows = from_translation_thetau([0, 0, z], [0, 0, 0]).tolist()
        ls = sq.least_squares(rows, s_star)
        g, b, e2, inside = sq.normal_equations(rows, s_star)
        ref = cholesky_solve6(g, b)
        assert np.array(ls[:8]).tobytes() == np.array(ref).tobytes()
    behind = from_translation_thetau([0, 0, -1.0], [0, 0, 0]).tolist()
    assert Points(SQUARE).least_squares(behind, [0.0] * 8) is None


def _both(task_kwargs, cMo, **servo_kwargs):
    """(fused result, general-path result): the same task on Points and on Stack([Points]),
    which takes the general path."""
    a = Servo(VisualTask(Points(SQUARE), **task_kwargs), **servo_kwargs).compute(cMo)
    b = Servo(VisualTask(Stack([Points(SQUARE)]), **task_kwargs), **servo_kwargs).compute(cMo)
    return a, b


@pytest.mark.parametrize("gain", [0.5, AdaptiveGain(4.0, 0.4, 30.0)])
def test_fused_step_equals_the_general_path(gain):
    rng = np.random.default_rng(6)
    desired = from_translation_thetau([0, 0, 0.5], [0, 0, 0])
    s_star = Points(SQUARE).value(desired)
    seen = set()
    for k in range(60):
        cMo = from_translation_thetau(
            rng.uniform(-0.3, 0.3, 3) + [0, 0, 0.6], rng.uniform(-0.6, 0.6, 3)
        )
        if k == 0:
            cMo = desired @ exp_se3(np.full(6, 1e-4))  # converged
        kw = dict(desired=s_star, gain=gain, margin=0.05)
        a, b = _both(kw, cMo, v_max=0.05 if k % 3 == 0 else None)
        assert (a.status, a.reason, a.rank) == (b.status, b.reason, b.rank)
        np.testing.assert_allclose(a.twist, b.twist, atol=1e-10)
        np.testing.assert_allclose(a.error, b.error, atol=1e-14)
        np.testing.assert_allclose(a.value, b.value, atol=1e-14)
        assert a.error_norm == pytest.approx(b.error_norm) and a.gain == pytest.approx(b.gain)
        seen.add(a.status)
    assert seen == {TaskStatus.RUNNING, TaskStatus.CONVERGED, TaskStatus.IMPOSSIBLE}


def test_fused_mean_step_equals_the_general_path():
    """W = ½(L + L*) (the director's cameras) takes the fused route too: same twist,
    status, reason and rank as the general path (Stack), at random poses; a non-finite
    or degenerate pose still goes to the general path."""
    rng = np.random.default_rng(8)
    desired = from_translation_thetau([0.02, -0.01, 0.5], [0.05, 0, 0.1])
    seen = set()
    for k in range(60):
        cMo = from_translation_thetau(
            rng.uniform(-0.3, 0.3, 3) + [0, 0, 0.6], rng.uniform(-0.6, 0.6, 3)
        )
        if k == 0:
            cMo = desired @ exp_se3(np.full(6, 1e-4))  # converged
        kw = dict(desired=desired, interaction="mean", gain=0.5, margin=0.05)
        a, b = _both(kw, cMo, v_max=0.05 if k % 3 == 0 else None)
        assert type(a).__name__ == "_FusedResult" or a.status is TaskStatus.IMPOSSIBLE
        assert (a.status, a.reason, a.rank) == (b.status, b.reason, b.rank)
        np.testing.assert_allclose(a.twist, b.twist, atol=1e-10)
        np.testing.assert_allclose(a.error, b.error, atol=1e-14)
        assert a.error_norm == pytest.approx(b.error_norm) and a.gain == pytest.approx(b.gain)
        seen.add(a.status)
    assert seen == {TaskStatus.RUNNING, TaskStatus.CONVERGED, TaskStatus.IMPOSSIBLE}
    behind = from_translation_thetau([0, 0, -1.0], [0, 0, 0])
    a, b = _both(dict(desired=desired, interaction="mean"), behind)
    assert a.status is TaskStatus.IMPOSSIBLE and a.reason == b.reason and "behind" in a.reason


def test_fused_step_falls_back_on_degenerate_poses():
    behind = from_translation_thetau([0, 0, -1.0], [0, 0, 0])
    a, b = _both(dict(desired=np.zeros(8)), behind)
    assert a.status is TaskStatus.IMPOSSIBLE and a.reason == b.reason and "behind" in a.reason
    assert np.all(a.twist == 0)
    # three of the four points coincide: L has rank 4 < 6, the general path decides
    P = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0], [0.1, 0, 0]], dtype=float)
    cMo = from_translation_thetau([0, 0, 1.0], [0, 0, 0])
    r = Servo(VisualTask(Points(P), np.full(8, 0.05), margin=None)).compute(cMo)
    assert r.rank == 4 and np.isfinite(r.twist).all()
    with pytest.raises(ValueError, match="finite 4x4"):
        Servo(VisualTask(Points(SQUARE), np.zeros(8))).compute(np.full((4, 4), np.nan))
