"""Lighting — the "photography" problem (thesis §2.6, eq 2.24–2.29).

Two criteria on the target's pixels O of an image rendered for the current poses:

* luminance (eq 2.24): maximise the mean intensity, h_s = −(1/N) Σ_O I(X, Y);
* contrast (eq 2.25): maximise the image gradients, h_s = −(1/N) Σ_O (I_X² + I_Y²),
  over the target pixels 2 px inside its silhouette (the edge against the background
  is not the shading's contrast).

(The thesis sums over O; dividing by N = |O| keeps the cost independent of the
target's image size, which the primary task holds anyway.) Intensities are in
[0, 1], X, Y normalised image coordinates, I_X = ∂I/∂X.

Gradients e2 = ∂h_s/∂r (camera twist (v, ω), see :mod:`servo.secondary`):

* ``gradient="image"`` — the thesis's image-gradient form (eq 2.24, 2.26–2.28), a
  "locally correct approximation": the intensity pattern is taken to move with the
  image points (ṗ = L T, brightness constancy) over target pixels that stay put (the
  primary task holds the target), so I(p, t + dt) = I(p − L T dt, t) and

      luminance: e2 = +(1/N) Σ (I_X L_X + I_Y L_Y)
      contrast:  e2 = +(2/N) Σ [(I_XX I_X + I_XY I_Y) L_X + (I_XY I_X + I_YY I_Y) L_Y]

  with L_X, L_Y the rows of the point interaction matrix (eq 2.6) at each pixel's
  depth. The OCR'd thesis loses the sign; this one is derived above, and it is the one
  that brings the camera to the light's side on the rendered sphere (the opposite
  sign sends it away: 94.7° → 104.7° in 60 iterations). One render per call;
* ``gradient="finite"`` (default) — central differences of the rendered cost along
  the six twist directions through the SE(3) exponential (12 renders): exact up to
  the step, it sees what really changes the shading.

Two modes (Fig 2.22):

* :class:`CameraLighting` — the camera moves, the light is fixed (§2.6.1);
* :class:`LightLighting` — the camera stays (or moves on its own) and the light moves,
  coupled to a virtual camera whose primary task focuses on the target (§2.6.2,
  eq 2.29). The pose handed to the task is the light's ``lMw``; its gradient is taken
  along the light's own twist. With ``gradient="image"`` the camera-frame gradient is
  carried to the light frame by the twist transform of eq 2.29 (``servo.se3.adjoint``),
  with a minus sign: e2_l = −ᶜV_lᵀ e2_c. Moving the light drags the shading pattern
  over the object *with* the light, whereas the same motion of the camera makes the
  image content move the other way (ṗ = L T). Without the sign the luminance criterion
  sends the light behind the statue (68° → 153° from the camera); with it the light
  comes to the camera's side (→ 15°) and the contrast criterion keeps it grazing (77°).

The renderer is a callback, so servo stays engine-free::

    render(cMw, lMw) -> View(intensity (H, W) in [0, 1], depth (H, W) in m, 0 = empty,
                             fx, fy, cx, cy)   # pixel intrinsics

``lMw`` is the pose of the world in the light's frame: a directional light shines
along its +z axis (the convention of a camera looking at the target).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_erosion

from servo.features import point_interaction
from servo.se3 import adjoint, inv
from servo.secondary import numeric_gradient

CRITERIA = ("luminance", "contrast")
GRADIENTS = ("finite", "image")


@dataclass(frozen=True)
class View:
    """One rendered view of the target: intensity, depth (0 where empty), intrinsics."""

    intensity: np.ndarray
    depth: np.ndarray
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def mask(self) -> np.ndarray:
        return self.depth > 0


Renderer = Callable[[np.ndarray, np.ndarray], View]


def criterion_cost(view: View, criterion: str) -> float:
    """h_s of eq 2.24 (luminance) or eq 2.25 (contrast), averaged over the target pixels.

    An image with no target pixel gives 0 (the worst possible value of both criteria).
    """
    m = view.mask if criterion == "luminance" else _interior(view.mask)
    n = int(m.sum())
    if n == 0:
        return 0.0
    if criterion == "luminance":
        return -float(view.intensity[m].mean())
    gx, gy = _gradients(view)
    return -float((gx[m] ** 2 + gy[m] ** 2).mean())


def _interior(mask: np.ndarray) -> np.ndarray:
    """Target pixels at least 2 pixels away from the silhouette: the contrast criterion
    is about the shading, not about the target/background edge."""
    return binary_erosion(mask, iterations=2)


def _gradients(view: View):
    """I_X, I_Y in normalised image units (pixel central differences × f)."""
    gy_px, gx_px = np.gradient(view.intensity)
    return gx_px * view.fx, gy_px * view.fy


def image_gradient(view: View, criterion: str) -> np.ndarray:
    """e2 by the image-gradient formulas (eq 2.24, eq 2.27–2.28; sign: module docstring)."""
    m = view.mask if criterion == "luminance" else _interior(view.mask)
    n = int(m.sum())
    if n == 0:
        return np.zeros(6)
    v, u = np.nonzero(m)
    Z = view.depth[m]
    X = (u - view.cx) / view.fx
    Y = (v - view.cy) / view.fy
    L = point_interaction(X, Y, Z).reshape(-1, 2, 6)
    gx, gy = _gradients(view)
    Ix, Iy = gx[m], gy[m]
    if criterion == "luminance":
        w = np.stack([Ix, Iy], axis=1)
        return np.einsum("nk,nkj->j", w, L) / n
    gxy, gxx = np.gradient(gx)
    gyy, gyx = np.gradient(gy)
    Ixx, Ixy, Iyy = (gxx * view.fx)[m], (0.5 * (gxy * view.fy + gyx * view.fx))[m], (
        gyy * view.fy)[m]
    w = np.stack([Ixx * Ix + Ixy * Iy, Ixy * Ix + Iyy * Iy], axis=1)
    return 2.0 * np.einsum("nk,nkj->j", w, L) / n


def _check(criterion: str, gradient: str) -> None:
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    if gradient not in GRADIENTS:
        raise ValueError(f"gradient must be one of {GRADIENTS}, got {gradient!r}")


class _LightingTask:
    """What both lighting tasks hold: the renderer, the criterion, how its gradient is
    taken (``gradient``: the ``mode``), the cost's scale ``weight`` and the
    finite-difference step ``eps``; the other pose (the light's, or the camera's) is a
    4×4 matrix or a callable ``t -> pose``, read by :meth:`_at`."""

    def __init__(self, render: Renderer, criterion: str, gradient: str, weight: float,
                 eps: float, name: str) -> None:
        _check(criterion, gradient)
        self.render = render
        self.criterion, self.mode = criterion, gradient
        self.weight, self.eps = float(weight), float(eps)
        self.name = name

    @staticmethod
    def _at(pose, t) -> np.ndarray:
        return pose(t) if callable(pose) else np.asarray(pose, dtype=float)

    def time_derivative(self, pose, t) -> np.ndarray:
        return np.zeros(6)


class CameraLighting(_LightingTask):
    """The camera moves to light the target well; the light is fixed (thesis §2.6.1).

    ``light``: the light's pose ``lMw`` (4×4) or a callable ``t -> lMw``.
    ``weight``: scale of the cost (and gradient); ``eps``: finite-difference step (m, rad)
    — rendered costs are noisy at the pixel scale (rasterisation, 8-bit colour), so the
    step is large: 0.08 held the sphere within ~6° of the optimum where 0.02 let it
    drift by 20° (tools/experiments/lighting.py).
    """

    def __init__(self, render: Renderer, light, criterion: str = "luminance",
                 gradient: str = "finite", weight: float = 1.0, eps: float = 0.08,
                 name: str | None = None) -> None:
        super().__init__(render, criterion, gradient, weight, eps,
                         name or f"lighting_{criterion}")
        self.light = light

    def _lMw(self, t):
        return self._at(self.light, t)

    def cost(self, cMw, t) -> float:
        return self.weight * criterion_cost(self.render(cMw, self._lMw(t)), self.criterion)

    def gradient(self, cMw, t) -> np.ndarray:
        lMw = self._lMw(t)
        if self.mode == "image":
            return self.weight * image_gradient(self.render(cMw, lMw), self.criterion)
        return self.weight * numeric_gradient(
            lambda M: criterion_cost(self.render(M, lMw), self.criterion), cMw, self.eps)


class LightLighting(_LightingTask):
    """The light moves, as a virtual camera, to light the target for the real camera
    (thesis §2.6.2, eq 2.29). The pose given to cost/gradient is the light's ``lMw``.

    ``camera``: the real camera's ``cMw`` (4×4) or a callable ``t -> cMw`` (the camera
    may move on its own; the light follows).
    """

    def __init__(self, render: Renderer, camera, criterion: str = "luminance",
                 gradient: str = "finite", weight: float = 1.0, eps: float = 0.08,
                 name: str | None = None) -> None:
        super().__init__(render, criterion, gradient, weight, eps, name or f"light_{criterion}")
        self.camera = camera

    def _cMw(self, t):
        return self._at(self.camera, t)

    def cost(self, lMw, t) -> float:
        return self.weight * criterion_cost(self.render(self._cMw(t), lMw), self.criterion)

    def gradient(self, lMw, t) -> np.ndarray:
        cMw = self._cMw(t)
        if self.mode == "image":
            # eq 2.29: the camera-frame gradient carried to the light frame; minus: the
            # light drags the shading with it, the camera makes the image move against it
            g_c = image_gradient(self.render(cMw, lMw), self.criterion)
            cMl = cMw @ inv(lMw)
            return -self.weight * adjoint(cMl).T @ g_c
        return self.weight * numeric_gradient(
            lambda M: criterion_cost(self.render(cMw, M), self.criterion), lMw, self.eps)
