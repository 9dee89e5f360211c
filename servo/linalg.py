"""The servo's linear algebra, written once: pseudo-inverses, rank, the priority cascade.

Every control law of :mod:`servo` (the camera law :mod:`servo.law`, the gaze servo
:mod:`servo.humanoid.gaze`, the transitions and the secondary tasks) inverts its task
matrix and projects secondary terms through the functions below, with **one**
documented threshold:

``RCOND = 1e-6`` — a singular value ``σ_i ≤ RCOND · σ_max`` counts as zero (ViSP's
``vpMatrix::pseudoInverse`` default).  The same number decides, in the priority
cascade, that a secondary term takes a direction from the terms below it: only when
``‖P g‖ > RCOND · max(1, ‖g‖)`` — a term that is (nearly) inactive, or whose gradient
is already spent by the terms above, does not block the ones below.

* :func:`pinv` — Moore–Penrose pseudo-inverse by SVD and the numerical rank (thesis
  §2.2.3, eq 3.6's W⁺); a 2-row full-rank matrix (one image point) takes the closed
  form ``Wᵀ (W Wᵀ)⁻¹``.
* :func:`pinv_small` — the same result by one Cholesky factorisation of the Gram
  matrix when it is well conditioned (the camera law's fast path), else :func:`pinv`.
* :func:`pinv_damped` — ``σ / (σ² + μ²)`` (a task morph, thesis eq 3.20 made
  continuous), the damping relative to σ_max.
* :func:`dls_solve` / :func:`pinv_dls` — damped least squares with an absolute damping
  λ, ``Jᵀ (J Jᵀ + λ² I)⁻¹`` (Nakamura & Hanafusa 1986, Wampler 1986; Buss 2004 §5),
  by one Cholesky factorisation (the reach servo, the legs' inverse kinematics).
* :func:`rank`.
* :func:`cholesky_solve6` — ``(WᵀW) x = Wᵀe`` for a 6-column W in scalar code, its
  pivots giving the same rank test as :func:`pinv_small` (the camera law's fused path).
* :func:`cascade_step` / :func:`null_projector` — the null-space priority cascade
  ``P_0 = I − W⁺W``, ``P_i = P_{i−1} − (P_{i−1} g_i)(P_{i−1} g_i)ᵀ / ‖P_{i−1} g_i‖²``
  (thesis §2.3, eq 2.12–2.13; Baerlocher 98 for gradient tasks, named by the thesis).

Never NaN: a zero or non-finite matrix gives a zero pseudo-inverse and rank 0.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "RCOND",
    "CHOLESKY_PIVOT_RATIO",
    "pinv",
    "pinv_small",
    "pinv_damped",
    "dls_solve",
    "pinv_dls",
    "rank",
    "cholesky_solve6",
    "null_projector",
    "cascade_step",
]

#: singular values ≤ RCOND · σ_max are zero; cascade directions ≤ RCOND · ‖g‖ are dropped
RCOND = 1e-6
#: Cholesky fast path: used when every pivot r_ii of the Gram matrix is above this
#: fraction of the largest (σ_min/σ_max then safely above RCOND); else the SVD decides
CHOLESKY_PIVOT_RATIO = 1e-3


_LAPACK: tuple | None = None


def _lapack() -> tuple:
    """scipy's LAPACK Cholesky ``(dpotrf, dpotrs)``, imported on first use: importing
    ``scipy.linalg`` costs ≈ 0.3 s of CPU, which a command that never takes the
    general camera law (``director run --help``, a story without cameras) should not pay."""
    global _LAPACK
    if _LAPACK is None:
        from scipy.linalg.lapack import dpotrf, dpotrs

        _LAPACK = (dpotrf, dpotrs)
    return _LAPACK


def pinv(A: np.ndarray, rcond: float = RCOND) -> tuple[np.ndarray, int]:
    """``(A⁺, rank)``: Moore–Penrose pseudo-inverse by SVD, ``σ_i ≤ rcond·σ_max`` dropped.

    A full-rank matrix with 2 rows (the look-at task: one image point) takes the closed
    form ``Aᵀ (A Aᵀ)⁻¹`` — the same matrix, no LAPACK call; its rank test is exact
    (``λ_min(AAᵀ) = det/λ_max > rcond² λ_max`` ⇔ ``σ_min > rcond σ_max``) in exact
    arithmetic.  In floats ``det = ac − b²`` carries a rounding error of a few
    ``eps·λ_max²`` (eps = 2.2e-16), so the closed form is trusted only for
    ``σ_min > max(rcond, RCOND)·σ_max`` (``det > 1e-12 λ_max²`` at least, far above that
    error); a smaller ``rcond`` (a Gram matrix's, e.g. the gaze limit clamp's 1e-10)
    lets the SVD decide the matrices in between — the closed form would take rounding
    noise for a second direction there.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.size == 0:
        return np.zeros(A.shape[::-1]), 0
    k, n = A.shape
    if k == 2 and n >= 2:
        G = (A @ A.T).tolist()
        a, b, c = G[0][0], G[0][1], G[1][1]
        det = a * c - b * b
        half = 0.5 * (a + c)
        lmax = half + math.sqrt(max(0.0, half * half - det))
        c_r = rcond if rcond > RCOND else RCOND  # the closed form's floor: see above
        if lmax > 0 and math.isfinite(lmax) and det > (c_r * c_r) * lmax * lmax:
            i = 1.0 / det
            return A.T @ np.array(((c * i, -b * i), (-b * i, a * i))), 2
    if not np.isfinite(A).all():
        return np.zeros((n, k)), 0
    U, S, Vt = np.linalg.svd(A, full_matrices=False)
    if S.size == 0 or not S[0] > 0.0:
        return np.zeros((n, k)), 0
    r = int(np.count_nonzero(S > rcond * S[0]))
    return (Vt[:r].T / S[:r]) @ U[:, :r].T, r


def pinv_small(A: np.ndarray, rcond: float = RCOND) -> tuple[np.ndarray, int]:
    """Pseudo-inverse of a small, well-conditioned matrix by Cholesky, else :func:`pinv`.

    Full column rank (k ≥ n): ``A⁺ = (AᵀA)⁻¹ Aᵀ``; full row rank (k < n):
    ``A⁺ = Aᵀ (A Aᵀ)⁻¹`` — the Moore–Penrose inverse in both cases.  The Cholesky
    pivots r_ii of the Gram matrix bound its smallest eigenvalue (λ_min ≤ min r_ii²);
    when ``min r_ii ≤ CHOLESKY_PIVOT_RATIO · max r_ii`` or the factorisation fails, the
    SVD route decides the rank.  A few LAPACK calls instead of an SVD.
    """
    k, n = A.shape
    tall = k >= n
    G = A.T @ A if tall else A @ A.T
    _dpotrf, _dpotrs = _LAPACK or _lapack()
    c, info = _dpotrf(G)
    if info == 0:
        d = c.diagonal().tolist()
        if min(d) > CHOLESKY_PIVOT_RATIO * max(d):  # False for NaN; inf fails too
            if tall:
                return _dpotrs(c, A.T)[0], n
            return _dpotrs(c, A)[0].T, k
    return pinv(A, rcond)


def pinv_damped(A: np.ndarray, mu_rel: float, rcond: float = RCOND) -> tuple[np.ndarray, int]:
    """Damped ``(A⁺, rank)``: ``σ / (σ² + μ²)`` with ``μ = mu_rel · σ_max`` on the kept
    singular values (``σ > rcond·σ_max``, also the rank); ``mu_rel = 0`` is :func:`pinv`.
    Used by the gaze servo's task morph (thesis eq 3.20, see
    ``servo.humanoid.gaze.GazeServo.transition_to``)."""
    A = np.asarray(A, dtype=float)
    k, n = A.shape
    if not np.isfinite(A).all():
        return np.zeros((n, k)), 0
    U, S, Vt = np.linalg.svd(A, full_matrices=False)
    if S.size == 0 or not S[0] > 0.0:
        return np.zeros((n, k)), 0
    keep = S > rcond * S[0]
    r = int(np.count_nonzero(keep))
    mu = mu_rel * S[0]
    g = np.where(keep, S / (S * S + mu * mu), 0.0)
    return (Vt.T * g) @ U.T, r


def dls_solve(J: np.ndarray, e: np.ndarray, damping: float) -> np.ndarray:
    """Damped least squares: ``Jᵀ (J Jᵀ + λ² I)⁻¹ e`` for a k×n ``J``, λ = ``damping``
    (absolute, in J's units), ``e`` a k-vector or a k×m matrix.

    The minimiser of ``‖J x − e‖² + λ² ‖x‖²`` (Nakamura & Hanafusa 1986, "Inverse
    kinematic solutions with singularity robustness for robot manipulator control";
    Wampler 1986; Buss 2004, "Introduction to inverse kinematics with Jacobian
    transpose, pseudoinverse and damped least squares methods", §5): near a singularity
    the step stays bounded (``σ / (σ² + λ²) ≤ 1 / 2λ``) where :func:`pinv`'s would blow
    up.  For λ > 0, ``J Jᵀ + λ² I`` is symmetric positive definite: one LAPACK Cholesky
    factorisation (``dpotrf``) and its solve (``dpotrs``), no SVD.  Unlike
    :func:`pinv_damped` (damping relative to σ_max, a rank), λ is a fixed number and
    every direction is kept.  A non-finite ``J`` gives a non-finite result (the callers
    test their step)."""
    J = np.asarray(J, dtype=float)
    k = J.shape[0]
    G = J @ J.T
    G.flat[:: k + 1] += damping * damping
    _dpotrf, _dpotrs = _LAPACK or _lapack()
    c, _info = _dpotrf(G)
    return J.T @ _dpotrs(c, e)[0]


def pinv_dls(J: np.ndarray, damping: float) -> np.ndarray:
    """The damped pseudo-inverse ``J^λ = Jᵀ (J Jᵀ + λ² I)⁻¹`` (n×k) of :func:`dls_solve`
    (absolute damping λ), for callers that also need the null-space projector
    ``I − J^λ J`` (:func:`null_projector`: the reach servo).

    The inverse is numpy's LU solve (``np.linalg.solve(G, I)``), not the Cholesky of
    :func:`dls_solve`: the same matrix to rounding, but the reach servo's recordings
    (night_grocery) were made with these bits, and its stall test and joint clip carry a
    last-bit change up to 7e-3 in the recorded joints (the film report unchanged)."""
    J = np.asarray(J, dtype=float)
    k = J.shape[0]
    G = J @ J.T
    G.flat[:: k + 1] += damping * damping
    return J.T @ np.linalg.solve(G, np.eye(k))

def rank(A: np.ndarray, rcond: float = RCOND) -> int:
    """Numerical rank: singular values above ``rcond · σ_max`` (0 for an empty matrix)."""
    A = np.asarray(A, dtype=float)
    if A.size == 0 or not np.isfinite(A).all():
        return 0
    S = np.linalg.svd(A, compute_uv=False)
    return int(np.count_nonzero(S > rcond * S[0])) if S[0] > 0 else 0


def null_projector(Ap: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``P_0 = I − A⁺A``: the projector onto Ker A, where secondary terms move (eq 2.12)."""
    P = -(Ap @ A)
    P.flat[:: P.shape[0] + 1] += 1.0
    return P


def cascade_step(P: np.ndarray, g: np.ndarray, Pg: np.ndarray | None = None) -> np.ndarray:
    """One level of the priority cascade (thesis §2.3, Baerlocher 98):
    ``P' = P − (P g)(P g)ᵀ / ‖P g‖²`` — the term of gradient g moved in P; the terms
    below it move in P', orthogonal to g (first order: ``gᵀ P' = 0``) and still in the
    null space of everything above.  ``P`` is returned unchanged when
    ``‖P g‖ ≤ RCOND · max(1, ‖g‖)``: a (nearly) inactive term, or one whose gradient
    the terms above already took, does not block the terms below (the projector stays
    continuous as a term switches on).  ``Pg`` may be passed when already computed."""
    if Pg is None:
        Pg = P @ g
    npg = float(Pg @ Pg)
    if npg > (RCOND * RCOND) * max(1.0, float(g @ g)):
        return P - np.outer(Pg, Pg / npg)
    return P


def cholesky_solve6(g, b):
    """Solve ``G x = b`` for a symmetric 6×6 G (``g``: its 21 upper entries ``g_ij``,
    i ≤ j, row-major; ``b``: 6 numbers) by one
    Cholesky factorisation ``G = R Rᵀ``, in scalar code (no array is built: this runs
    once per camera servo step, thesis §2.2.3's ``W⁺ e1 = (WᵀW)⁻¹ Wᵀ e1``).

    Returns ``(x0, …, x5, min r_ii, max r_ii)`` — the pivots are the rank test of
    :func:`pinv_small` (``min > CHOLESKY_PIVOT_RATIO · max``: full rank, well
    conditioned) — or None when G is not numerically positive definite.
    """
    (
        g00, g01, g02, g03, g04, g05, g11, g12, g13, g14, g15,
        g22, g23, g24, g25, g33, g34, g35, g44, g45, g55,
    ) = g  # fmt: skip
    b0, b1, b2, b3, b4, b5 = b
    d = g00
    if not d > 0.0:
        return None
    l00 = math.sqrt(d)
    i0 = 1.0 / l00
    l10 = g01 * i0
    l20 = g02 * i0
    l30 = g03 * i0
    l40 = g04 * i0
    l50 = g05 * i0
    d = g11 - l10 * l10
    if not d > 0.0:
        return None
    l11 = math.sqrt(d)
    i1 = 1.0 / l11
    l21 = (g12 - l20 * l10) * i1
    l31 = (g13 - l30 * l10) * i1
    l41 = (g14 - l40 * l10) * i1
    l51 = (g15 - l50 * l10) * i1
    d = g22 - l20 * l20 - l21 * l21
    if not d > 0.0:
        return None
    l22 = math.sqrt(d)
    i2 = 1.0 / l22
    l32 = (g23 - l30 * l20 - l31 * l21) * i2
    l42 = (g24 - l40 * l20 - l41 * l21) * i2
    l52 = (g25 - l50 * l20 - l51 * l21) * i2
    d = g33 - l30 * l30 - l31 * l31 - l32 * l32
    if not d > 0.0:
        return None
    l33 = math.sqrt(d)
    i3 = 1.0 / l33
    l43 = (g34 - l40 * l30 - l41 * l31 - l42 * l32) * i3
    l53 = (g35 - l50 * l30 - l51 * l31 - l52 * l32) * i3
    d = g44 - l40 * l40 - l41 * l41 - l42 * l42 - l43 * l43
    if not d > 0.0:
        return None
    l44 = math.sqrt(d)
    i4 = 1.0 / l44
    l54 = (g45 - l50 * l40 - l51 * l41 - l52 * l42 - l53 * l43) * i4
    d = g55 - l50 * l50 - l51 * l51 - l52 * l52 - l53 * l53 - l54 * l54
    if not d > 0.0:
        return None
    l55 = math.sqrt(d)
    i5 = 1.0 / l55
    z0 = (b0) * i0
    z1 = (b1 - l10 * z0) * i1
    z2 = (b2 - l20 * z0 - l21 * z1) * i2
    z3 = (b3 - l30 * z0 - l31 * z1 - l32 * z2) * i3
    z4 = (b4 - l40 * z0 - l41 * z1 - l42 * z2 - l43 * z3) * i4
    z5 = (b5 - l50 * z0 - l51 * z1 - l52 * z2 - l53 * z3 - l54 * z4) * i5
    x5 = (z5) * i5
    x4 = (z4 - l54 * x5) * i4
    x3 = (z3 - l43 * x4 - l53 * x5) * i3
    x2 = (z2 - l32 * x3 - l42 * x4 - l52 * x5) * i2
    x1 = (z1 - l21 * x2 - l31 * x3 - l41 * x4 - l51 * x5) * i1
    x0 = (z0 - l10 * x1 - l20 * x2 - l30 * x3 - l40 * x4 - l50 * x5) * i0
    lo = min(l00, l11, l22, l33, l44, l55)
    hi = max(l00, l11, l22, l33, l44, l55)
    return x0, x1, x2, x3, x4, x5, lo, hi
