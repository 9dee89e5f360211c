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
  continuous).
* :func:`rank`.
* :func:`cascade_step` / :func:`null_projector` — the null-space priority cascade
  ``P_0 = I − W⁺W``, ``P_i = P_{i−1} − (P_{i−1} g_i)(P_{i−1} g_i)ᵀ / ‖P_{i−1} g_i‖²``
  (thesis §2.3, eq 2.12–2.13; Baerlocher 98 for gradient tasks, named by the thesis).

Never NaN: a zero or non-finite matrix gives a zero pseudo-inverse and rank 0.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dpotrs as _dpotrs

__all__ = [
    "RCOND",
    "CHOLESKY_PIVOT_RATIO",
    "pinv",
    "pinv_small",
    "pinv_damped",
    "rank",
    "null_projector",
    "cascade_step",
]

#: singular values ≤ RCOND · σ_max are zero; cascade directions ≤ RCOND · ‖g‖ are dropped
RCOND = 1e-6
#: Cholesky fast path: used when every pivot r_ii of the Gram matrix is above this
#: fraction of the largest (σ_min/σ_max then safely above RCOND); else the SVD decides
CHOLESKY_PIVOT_RATIO = 1e-3


def pinv(A: np.ndarray, rcond: float = RCOND) -> tuple[np.ndarray, int]:
    """``(A⁺, rank)``: Moore–Penrose pseudo-inverse by SVD, ``σ_i ≤ rcond·σ_max`` dropped.

    A full-rank matrix with 2 rows (the look-at task: one image point) takes the closed
    form ``Aᵀ (A Aᵀ)⁻¹`` — the same matrix, no LAPACK call; its rank test is exact
    (``λ_min(AAᵀ) = det/λ_max > rcond² λ_max`` ⇔ ``σ_min > rcond σ_max``).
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
        if lmax > 0 and math.isfinite(lmax) and det > (rcond * rcond) * lmax * lmax:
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
