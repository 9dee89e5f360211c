"""Transitions between gaze tasks and between chains (thesis §3.4, eq 3.16–3.24).

Three kinds of switch, all driven by one blend weight α(v) that goes smoothly from
1 (the current task or chain, index 1) to 0 (the destination, index 2) over a
period τ (thesis Fig 3.11):

* **chain switch, same features** (eq 3.16): ``q̇ = α q̇1 ⊕ (1 − α) q̇2`` —
  :class:`ChainSwitch`;
* **same-type feature morph** (eq 3.17–3.20): features, desired features and
  interaction matrices interpolated with α, law ``q̇ = −λ H3⁺ (P3 − P3*)`` —
  :func:`morph` and :func:`morph_velocity`;
* **different types**, by *embedding* the smaller feature into the larger one
  (§3.4.2.2): a point as four coincident points that then spread (eq 3.21–3.22,
  :func:`point_as_points`), a point as a sphere of radius 0 (eq 3.24,
  :func:`point_as_sphere`);

and, preferred when the targets are 3D objects, **interpolation of the virtual
target itself in polar coordinates around the body** (§3.4.2.3, Fig 3.14):
:func:`polar_interpolate`, :class:`PolarTargetTransition`, with the validity test
"the target is in front of the image plane" (:func:`in_front_of_image_plane`).

The gaze servo runs all of them inside its tick: :meth:`GazeServo.transition_to
<servo.humanoid.gaze.GazeServo.transition_to>` (joint limits, secondary terms and
statuses kept; the morph's pseudo-inverse damped so that directions appearing or
fading do not make the velocity jump).  The functions here are the building blocks and
stay usable alone (:func:`morph_velocity` is eq 3.20 without limits).

Conventions: α = 1 at the start of the transition, 0 at its end (the thesis's
``α(v) P1 + (1 − α(v)) P2`` with P1 the current task). Body-polar coordinates are
(r, azimuth, elevation) about a body centre: azimuth about the body's up axis,
0 straight ahead, positive to the body's left (the sense of a positive yaw about
up); elevation positive up. Camera (eyes) frame: x right, y down, z forward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from servo.linalg import pinv
from servo.se3 import inverse_transform_points

__all__ = [
    "blend_weight",
    "ChainSwitch",
    "morph",
    "morph_velocity",
    "point_as_points",
    "point_as_sphere",
    "to_body_polar",
    "from_body_polar",
    "polar_interpolate",
    "in_front_of_image_plane",
    "PolarTargetTransition",
    "BodyFrame",
    "points_interaction",
]


def _finite(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (no NaN or infinity)")
    return a


def blend_weight(t: float, t_start: float, tau: float, steepness: float = 10.0) -> float:
    """The sigmoid α(v) of thesis Fig 3.11 / eq 3.16, v = (t − t_start) / τ.

    A logistic curve rescaled so that α = 1 exactly at ``t_start`` and 0 exactly at
    ``t_start + τ`` (1 before, 0 after); ``steepness`` sets how sharp the middle is
    (10 ≈ the thesis's plot; small values tend to a linear ramp). τ = 0 is a cut.
    """
    t, t_start, tau = float(t), float(t_start), float(tau)
    if not (np.isfinite(t) and np.isfinite(t_start) and np.isfinite(tau)):
        raise ValueError("blend_weight: t, t_start and tau must be finite")
    if tau < 0.0:
        raise ValueError(f"transition period tau must be >= 0, got {tau}")
    if not (np.isfinite(steepness) and steepness > 0.0):
        raise ValueError(f"steepness must be > 0, got {steepness}")
    if t <= t_start:
        return 1.0
    if tau == 0.0 or t >= t_start + tau:
        return 0.0
    u = (t - t_start) / tau

    def sig(x: float) -> float:
        return 1.0 / (1.0 + np.exp(-steepness * (x - 0.5)))

    lo, hi = sig(0.0), sig(1.0)
    return float(1.0 - (sig(u) - lo) / (hi - lo))


class ChainSwitch:
    """Switch from chain 1 to chain 2 keeping the same features (thesis eq 3.16).

    ``q̇ = α(v) q̇1 ⊕ (1 − α(v)) q̇2``: each chain's solution is written into the
    full body's velocity vector; on the joints the chains share, the two are mixed
    linearly. On a joint only one chain has, the other chain's solution counts as a
    zero velocity (it does not move that joint), so the blend is the same linear
    mix everywhere: ``H q̇ = α H q̇1 + (1 − α) H q̇2`` — if both solve the task, the
    blend does too, and nothing jumps when the old chain is dropped at α = 0.
    ``keep_unshared=True`` is the literal reading of the thesis ("⊕ leaves the
    joints not common to both chains unchanged"): each chain's own joints keep
    their unscaled velocity (the task is then over-driven during the switch).

    The chains are :class:`servo.humanoid.model.Chain` views (``v_index`` into the
    full velocity vector).
    """

    def __init__(self, chain1, chain2, t_start: float, tau: float, keep_unshared: bool = False):
        for c in (chain1, chain2):
            if not hasattr(c, "v_index"):
                raise TypeError("ChainSwitch needs chains with a v_index (Humanoid.chain(...))")
        self.chain1, self.chain2 = chain1, chain2
        self.t_start, self.tau = float(t_start), float(tau)
        blend_weight(self.t_start, self.t_start, self.tau)  # validates tau
        self.keep_unshared = bool(keep_unshared)
        v1, v2 = set(map(int, chain1.v_index)), set(map(int, chain2.v_index))
        self.shared = np.array(sorted(v1 & v2), dtype=int)
        self.only1 = np.array(sorted(v1 - v2), dtype=int)
        self.only2 = np.array(sorted(v2 - v1), dtype=int)

    def alpha(self, t: float) -> float:
        return blend_weight(t, self.t_start, self.tau)

    def done(self, t: float) -> bool:
        return self.alpha(t) == 0.0

    def blend(
        self, qdot1: np.ndarray, qdot2: np.ndarray, t: float, nv: int, alpha: float | None = None
    ) -> np.ndarray:
        """Full-body velocity (nv,) from the two chains' solutions at time t (or at the
        weight ``alpha`` when given: the gaze servo's own sigmoid)."""
        qdot1 = _finite(qdot1, "qdot1").reshape(-1)
        qdot2 = _finite(qdot2, "qdot2").reshape(-1)
        if qdot1.shape != (len(self.chain1.v_index),):
            raise ValueError(f"qdot1 must have {len(self.chain1.v_index)} entries (chain 1)")
        if qdot2.shape != (len(self.chain2.v_index),):
            raise ValueError(f"qdot2 must have {len(self.chain2.v_index)} entries (chain 2)")
        a = self.alpha(t) if alpha is None else float(alpha)
        if not 0.0 <= a <= 1.0:
            raise ValueError(f"alpha must be in [0, 1], got {alpha}")
        full1 = np.zeros(nv)
        full2 = np.zeros(nv)
        full1[self.chain1.v_index] = qdot1
        full2[self.chain2.v_index] = qdot2
        out = a * full1 + (1.0 - a) * full2
        if self.keep_unshared:
            out[self.only1] = full1[self.only1]
            out[self.only2] = full2[self.only2]
        return out


def morph(x1, x2, alpha: float) -> np.ndarray:
    """Barycentric morph ``α x1 + (1 − α) x2`` (thesis eq 3.17–3.19).

    Applies alike to features P (3.17), desired features P* (3.18) and interaction
    matrices L (3.19); the shapes must match (same-type features)."""
    a1 = _finite(x1, "x1")
    a2 = _finite(x2, "x2")
    if a1.shape != a2.shape:
        raise ValueError(
            f"morph needs same-type features (same shape), got {a1.shape} and {a2.shape}; "
            "embed the smaller one first (point_as_points, point_as_sphere)"
        )
    alpha = float(alpha)
    if not (0.0 <= alpha <= 1.0):
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    return alpha * a1 + (1.0 - alpha) * a2


def morph_velocity(
    L3: np.ndarray,
    J: np.ndarray,
    s3: np.ndarray,
    s3_star: np.ndarray,
    gain: float,
    rcond: float = 1e-3,
) -> np.ndarray:
    """Joint velocities during a morph: ``q̇ = −λ H3⁺ (P3(t) − P3*(t))``, H3 = L3·J
    (thesis eq 3.20, with H = L·J of eq 3.4). ``J`` is the chain's eyes Jacobian
    (6, n) in the eyes' frame. Directions of H3 weaker than ``rcond·σ_max`` are
    dropped from the pseudo-inverse: a chain that can only rotate the eyes barely
    changes a sphere's image size (σ ≈ 1e-4 σ_max), and inverting that direction
    would ask for huge joint speeds."""
    L3 = _finite(L3, "L3")
    J = _finite(J, "J")
    e = _finite(s3, "s3").reshape(-1) - _finite(s3_star, "s3_star").reshape(-1)
    if L3.shape != (e.size, 6) or J.shape[0] != 6:
        raise ValueError(f"shapes: L3 {L3.shape}, J {J.shape}, error {e.shape}")
    H = L3 @ J
    Hp, _ = pinv(H, rcond)
    return -float(gain) * (Hp @ e)


def _point_L(X: float, Y: float, z: float) -> np.ndarray:
    """Point interaction matrix, thesis eq 2.6 (camera x right, y down, z forward)."""
    return np.array(
        [
            [-1.0 / z, 0.0, X / z, X * Y, -(1.0 + X * X), Y],
            [0.0, -1.0 / z, Y / z, 1.0 + Y * Y, -X * Y, -X],
        ]
    )


def _image_point(point_xy, z) -> tuple[float, float, float]:
    """``(X, Y, z)`` of an image point and its depth, checked: finite, in front of the eyes."""
    X, Y = (float(v) for v in _finite(point_xy, "point_xy").reshape(2))
    z = float(z)
    if not (np.isfinite(z) and z > 0.0):
        raise ValueError(f"the point must be in front of the eyes (depth z > 0), got z={z}")
    return X, Y, z


def point_as_points(point_xy, z: float, n: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Embed one image point in ``n`` coincident points (thesis eq 3.21–3.22).

    Returns ``(s, L, depths)``: ``s`` the 2n stacked coordinates (all equal to the
    point), ``L`` the stacked 2n×6 interaction matrix — rank 2 like a single point's
    — and the n depths. Morphing ``s``, the depths and ``L`` toward the n
    destination points (:func:`morph`) makes the points spread and the stacked
    matrix reach rank 6."""
    X, Y, z = _image_point(point_xy, z)
    if int(n) < 1:
        raise ValueError("n must be >= 1")
    s = np.tile([X, Y], int(n))
    L = np.vstack([_point_L(X, Y, z)] * int(n))
    return s, L, np.full(int(n), z)


def points_interaction(s: np.ndarray, depths: np.ndarray) -> np.ndarray:
    """Stacked point interaction matrices (eq 3.22) for image coords ``s`` (2n) and
    depths (n) — the matrix recomputed from the morphed points and depths."""
    s = _finite(s, "s").reshape(-1, 2)
    depths = _finite(depths, "depths").reshape(-1)
    if len(depths) != len(s) or np.any(depths <= 0.0):
        raise ValueError("one positive depth per point is needed")
    return np.vstack([_point_L(X, Y, z) for (X, Y), z in zip(s, depths)])


def point_as_sphere(point_xy, z: float, sphere_dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Embed an image point in a sphere feature of radius 0 (thesis eq 3.24).

    A sphere feature's first two entries are the image centre (Xc, Yc); the others
    (ellipse moments or radius terms) are 0 for a zero radius, and so are their
    interaction rows: the ``sphere_dim``×6 matrix has the point's two rows then zeros
    (rank 2, equivalent to the point's). Returns ``(s, L)``."""
    X, Y, z = _image_point(point_xy, z)
    if int(sphere_dim) < 2:
        raise ValueError("a sphere feature has at least its centre (2 entries)")
    s = np.zeros(int(sphere_dim))
    s[:2] = X, Y
    L = np.zeros((int(sphere_dim), 6))
    L[:2] = _point_L(X, Y, z)
    return s, L


# -- 3D virtual targets, polar around the body (thesis §3.4.2.3, Fig 3.14) ----------


@dataclass(frozen=True)
class BodyFrame:
    """Where polar coordinates are taken: a centre and the body's up / forward axes
    (world coordinates; forward ⟂ up)."""

    centre: np.ndarray
    up: np.ndarray
    forward: np.ndarray

    @classmethod
    def make(cls, centre, up, forward) -> BodyFrame:
        c = _finite(centre, "centre").reshape(3)
        u = _finite(up, "up").reshape(3)
        f = _finite(forward, "forward").reshape(3)
        nu = np.linalg.norm(u)
        if nu < 1e-9:
            raise ValueError("up axis must be non-zero")
        u = u / nu
        f = f - (f @ u) * u
        nf = np.linalg.norm(f)
        if nf < 1e-9:
            raise ValueError("forward axis must not be parallel to up")
        return cls(c, u, f / nf)

    @property
    def left(self) -> np.ndarray:
        return np.cross(self.up, self.forward)


def to_body_polar(p, body: BodyFrame) -> np.ndarray:
    """World point → (r, azimuth, elevation) about the body centre (rad)."""
    d = _finite(p, "p").reshape(3) - body.centre
    r = float(np.linalg.norm(d))
    if r < 1e-9:
        raise ValueError("a target at the body centre has no polar direction")
    az = float(np.arctan2(d @ body.left, d @ body.forward))
    el = float(np.arcsin(np.clip((d @ body.up) / r, -1.0, 1.0)))
    return np.array([r, az, el])


def from_body_polar(rae, body: BodyFrame) -> np.ndarray:
    r, az, el = (float(v) for v in _finite(rae, "rae").reshape(3))
    horiz = np.cos(az) * body.forward + np.sin(az) * body.left
    return body.centre + r * (np.cos(el) * horiz + np.sin(el) * body.up)


def polar_interpolate(p1, p2, alpha: float, body: BodyFrame) -> np.ndarray:
    """``α P1 + (1 − α) P2`` on the body-polar coordinates (r, azimuth, elevation)
    of two 3D targets (thesis §3.4.2.3, Fig 3.14b): the path circles the body
    (azimuth the short way round) instead of crossing it, so the target never passes
    through the body nor, for targets around the eyes, behind the image plane."""
    alpha = float(alpha)
    if not (0.0 <= alpha <= 1.0):
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    a = to_body_polar(p1, body)
    b = to_body_polar(p2, body)
    daz = (b[1] - a[1] + np.pi) % (2.0 * np.pi) - np.pi  # shortest way round
    rae = np.array(
        [
            alpha * a[0] + (1 - alpha) * b[0],
            a[1] + (1 - alpha) * daz,
            alpha * a[2] + (1 - alpha) * b[2],
        ]
    )
    return from_body_polar(rae, body)


def in_front_of_image_plane(oMeyes, p, radius: float = 0.0, min_depth: float = 1e-3) -> bool:
    """Validity test of a visual target (thesis §3.4.2): perspective projection only
    means something for an object in front of the eyes. A point (``radius`` 0) or a
    whole sphere of that radius must lie beyond ``min_depth`` on the optical axis
    (eyes frame z forward)."""
    M = _finite(oMeyes, "oMeyes")
    if M.shape != (4, 4):
        raise ValueError("oMeyes must be a 4x4 pose")
    pc = inverse_transform_points(M, _finite(p, "p").reshape(3))
    return bool(pc[2] - float(radius) > float(min_depth))


class PolarTargetTransition:
    """A moving virtual target going from ``p1`` to ``p2`` (3D, world), and a radius
    from ``r1`` to ``r2`` (spheres), with the sigmoid α of :func:`blend_weight`
    over [t_start, t_start + τ] and polar interpolation around ``body``
    (thesis §3.4.2.3, results Fig 3.15–3.16). A low ``steepness`` (≈ 2) makes α
    almost a ramp: the target then moves at a near-constant speed and the servo's
    lag error is near-constant too."""

    def __init__(self, p1, p2, t_start, tau, body: BodyFrame, r1=0.0, r2=0.0, steepness=10.0):
        self.p1 = _finite(p1, "p1").reshape(3)
        self.p2 = _finite(p2, "p2").reshape(3)
        self.t_start, self.tau = float(t_start), float(tau)
        blend_weight(self.t_start, self.t_start, self.tau)
        self.body = body
        self.r1, self.r2 = float(r1), float(r2)
        if self.r1 < 0 or self.r2 < 0:
            raise ValueError("sphere radii must be >= 0")
        self.steepness = float(steepness)
        blend_weight(0.0, 0.0, 1.0, self.steepness)  # validates steepness

    def alpha(self, t: float) -> float:
        return blend_weight(t, self.t_start, self.tau, self.steepness)

    def target(self, t: float) -> tuple[np.ndarray, float]:
        """(centre, radius) of the virtual target at time t."""
        a = self.alpha(t)
        if a == 1.0:
            return self.p1.copy(), self.r1
        if a == 0.0:
            return self.p2.copy(), self.r2
        return polar_interpolate(self.p1, self.p2, a, self.body), a * self.r1 + (1 - a) * self.r2
