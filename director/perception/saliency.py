"""Itti--Koch saliency of an eye's image, fixations and inhibition of return.

Thesis ch 6 (THESIS.md §2.3, §6.3): the exogenous attention of a character comes
from a **saliency map** of the image seen from its eyes (≈ 120° field of view,
128×128, with its depth buffer).  This module is pure numpy/scipy (it knows
nothing of the director); :mod:`director.perception.eyes` feeds it renders.

Model (Itti, Koch & Niebur 1998, *IEEE PAMI* 20:1254, "ItKo98" below; the
thesis's variant in §6.3.1):

* **Pyramids.**  Gaussian pyramid by the 5-tap binomial [1 4 6 4 1]/16,
  separable, decimated by 2: levels 0 (128²) … 5 (4²).  A pre-blur of level 0
  (the same kernel) removes the jaggy aliased edges of an un-antialiased render
  (the thesis's remark).
* **Channels** (ItKo98 eq 1--4): intensity I = (r+g+b)/3; broadly tuned colours
  R = r−(g+b)/2, G = g−(r+b)/2, B = b−(r+g)/2, Y = (r+g)/2 − |r−g|/2 − b
  (negative values set to 0), divided by I where I > 1/10 of its maximum (hue
  independent of intensity, 0 elsewhere); opponencies RG = R−G, BY = B−Y, each
  split by sign into two rectified maps (RG)+, (GR)+, (BY)+, (YB)+ (VOCUS,
  Frintrop 2006: with |RG| a red item among green ones would be one of many
  equal peaks; alone in its own map, N(·) promotes it -- the colour singleton).
* **Orientation**: a Gabor bank of **4 scales × 8 orientations** (thesis eq 6.1:
  a circular Gaussian envelope, f_x0 = f cos θ, f_y0 = f sin θ, θ = kπ/8):
  one complex kernel of wavelength 4 px applied by FFT to pyramid levels 1--4
  (equivalently wavelengths 8, 16, 32, 64 px of the full image); the energy
  |I * g| is the feature.  The images are tapered at the border before the FFT
  so the circular wrap adds no false edge.
* **Motion** (absent from the thesis): temporal change |I_t − I_{t−1}| of
  successive eye images ("flicker", Itti et al. 2003, *SPIE* 5200:64), the
  previous image first warped by the eye's rotation between the two captures
  (a homography H = K R K⁻¹ given by the caller) so the eye's own turning does
  not light up every edge.
* **Centre--surround** (ItKo98 eq 1--4): feature maps |F(c) ⊖ F(s)| for centres
  c ∈ {1, 2} and surrounds s = c + δ, δ ∈ {2, 3} (s ≤ 5; orientation s ≤ 4),
  ⊖ = bilinear upsampling of s to c then point-by-point difference (its
  on-centre part (F(c) − F(s))+ for the rectified colours); every map is brought
  to the output level 1 (64²: 128 px over 120° is ≈ 1.5° a pixel, so a level-2
  cell would already be 6° wide).
* **N(·)** (ItKo98 §2.2): a map is scaled to [0, 1], then multiplied by
  (1 − m̄)², m̄ the mean of its local maxima (3×3) other than the global one and
  above 1/10 of it -- a map with one strong peak is promoted, a map with many
  comparable peaks suppressed.
* **Conspicuity and fusion** (ItKo98 eq 5--7): Ī = ⊕ N(I(c,s)),
  C̄ = ⊕ [N(RG(c,s)) + N(BY(c,s))], Ō = Σ_θ N(⊕ N(O(c,s,θ))), M̄ = ⊕ N(M(c,s));
  S = Σ w_k N(k̄) / Σ w_k (channel weights, default equal).
* **Depth weighting** (thesis §6.3.1: closer is more salient): S ×= (1 − w) +
  w · clip(z_ref / Z, 0, 1), ``depth_weight`` w in [0, 1], Z the depth, 0 (no
  hit) counting as infinitely far.
* **Centre Gaussian** (thesis: the fovea): S ×= exp(−α² / 2σ²), α the pixel's
  angle off the optical axis, σ = ``centre_sigma_deg`` (a drunk character:
  narrower field of view and σ).

Fixations (thesis §6.3.1, Fig 6.13): successive maxima of S, each followed by
cutting a disc of angular radius ``ior_radius_deg`` around it (inhibition of
return within a map).  Each fixation is back-projected with the depth buffer to
a 3D point (pinhole model of :class:`director.world.Camera`: x right, y down,
z forward, u = W/2 + f X/Z, pixel i's centre at i + ½) and tagged with the id
of the item buffer under it (a fixation falling on background snaps to the most
frequent object id within 3 px).  :class:`InhibitionOfReturn` carries zones
across successive maps: world points, the same angular radius, an inhibition
decaying as exp(−Δt/τ).

Speed: every filter is separable, on small pyramid levels, batched over the
channels; a change of level (a surround brought to its centre's level, the
centre--surround maps to the output level, the fused map to full resolution) is one
pair of matrix products with the composed one-axis operators (:func:`_level_matrix`,
in blocks small enough for one BLAS thread: :func:`_matmul`); the Gabor bank is 4
FFTs and 4 batched inverse FFTs; N(·) runs once per stack of maps.
``tools/bench/saliency_bench.py`` measures it (target ≤ 10 ms per 128×128 map on this
2-core machine, the thesis took ≈ 1 s in 2003).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from servo.camera import CameraParameters
from servo.se3 import transform_points

# scipy.fft and scipy.ndimage are imported where a map is computed (gabor_energy,
# _warp), not here: importing them costs ≈ 0.5 s of CPU, which every ``director``
# command importing the perception package would pay before its first tick.

__all__ = [
    "SaliencyParams",
    "SaliencyResult",
    "Fixation",
    "InhibitionOfReturn",
    "inhibition_factor",
    "saliency",
    "find_fixations",
    "normalize",
    "pyramid",
    "gabor_energy",
    "eye_params",
    "focal_px",
    "back_project",
    "project",
    "pixel_rays",
    "rotation_homography",
    "OUTPUT_LEVEL",
]

#: the pyramid level of the fused map (64×64 for a 128×128 image)
OUTPUT_LEVEL = 2
CENTRES = (1, 2)
DELTAS = (2, 3)
GABOR_LEVELS = (1, 2, 3, 4)
N_ORIENTATIONS = 8
GABOR_WAVELENGTH_PX = 4.0
CHANNELS = ("intensity", "colour", "orientation", "motion")


@dataclass(frozen=True)
class SaliencyParams:
    """Story-tunable parameters of the map and its fixations (see the module docstring).

    ``fov_deg``: the eye image's field of view (horizontal = vertical, square image);
    ``depth_weight`` w in [0, 1] and ``depth_ref_m`` z_ref: near is more salient;
    ``centre_sigma_deg``: the centre Gaussian's width (``inf`` = none);
    ``ior_radius_deg``: the angular radius of an inhibition zone;
    ``n_fixations``: at most this many fixations per map, stopping earlier once a
    maximum falls under ``min_ratio`` × the first one; ``weights``: the channels'
    weights in the fusion (intensity, colour, orientation, motion)."""

    fov_deg: float = 120.0
    depth_weight: float = 0.5
    depth_ref_m: float = 1.0
    centre_sigma_deg: float = 40.0
    ior_radius_deg: float = 8.0
    n_fixations: int = 5
    min_ratio: float = 0.1
    weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        def bad(name, why):
            raise ValueError(f"saliency {name} {why}, got {getattr(self, name)!r}")

        if not (math.isfinite(self.fov_deg) and 0.0 < self.fov_deg < 180.0):
            bad("fov_deg", "must be in (0, 180) degrees")
        if not (math.isfinite(self.depth_weight) and 0.0 <= self.depth_weight <= 1.0):
            bad("depth_weight", "must be in [0, 1]")
        if not (math.isfinite(self.depth_ref_m) and self.depth_ref_m > 0.0):
            bad("depth_ref_m", "must be a positive distance")
        if not (self.centre_sigma_deg > 0.0) or math.isnan(self.centre_sigma_deg):
            bad("centre_sigma_deg", "must be positive (inf: no centre weighting)")
        if not (math.isfinite(self.ior_radius_deg) and self.ior_radius_deg > 0.0):
            bad("ior_radius_deg", "must be a positive angle")
        if not (isinstance(self.n_fixations, int) and 1 <= self.n_fixations <= 64):
            bad("n_fixations", "must be an integer in [1, 64]")
        if not (math.isfinite(self.min_ratio) and 0.0 <= self.min_ratio < 1.0):
            bad("min_ratio", "must be in [0, 1)")
        if len(self.weights) != 4 or any(not (math.isfinite(w) and w >= 0) for w in self.weights) \
                or sum(self.weights) <= 0:
            bad("weights", "must be 4 non-negative numbers, not all 0")


@dataclass
class Fixation:
    """One fixation: pixel (u, v) (continuous, image spans [0, W]), its saliency,
    depth Z (0: nothing there), the 3D point in the eye frame and in the world
    (when the eye pose was given), and the item-buffer id under it (0: none)."""

    u: float
    v: float
    value: float
    depth: float
    point_eye: np.ndarray
    point_world: np.ndarray | None = None
    item: int = 0


@dataclass
class SaliencyResult:
    """The fused map (level-2 resolution, [0, 1]), its full-resolution upsampling,
    the conspicuity maps by channel, and the image's intensity (for the next
    map's motion channel)."""

    map: np.ndarray
    full: np.ndarray
    conspicuity: dict[str, np.ndarray] = field(default_factory=dict)
    intensity: np.ndarray | None = None
    #: the fused map's maximum before its scaling to [0, 1]: high when one thing
    #: stands out (N(.) promoted it in its channels), low in clutter -- comparable
    #: between images, unlike the scaled map
    peak: float = 0.0


# ----------------------------------------------------------------- filters
def _down(x: np.ndarray) -> np.ndarray:
    """One pyramid step: binomial blur then keep every other row and column (the
    kept samples only, by slices; borders reflected, 'symmetric')."""
    n = x.shape[-1]
    p = np.empty(x.shape[:-1] + (n + 4,), dtype=x.dtype)
    p[..., 2:-2] = x
    p[..., 0], p[..., 1], p[..., -2], p[..., -1] = x[..., 1], x[..., 0], x[..., -1], x[..., -2]
    r = (p[..., 0:-4:2] + p[..., 4::2]) + 4.0 * (p[..., 1:-3:2] + p[..., 3:-1:2]) \
        + 6.0 * p[..., 2:-2:2]
    m = r.shape[-2]
    q = np.empty(r.shape[:-2] + (m + 4, r.shape[-1]), dtype=r.dtype)
    q[..., 2:-2, :] = r
    q[..., 0, :], q[..., 1, :] = r[..., 1, :], r[..., 0, :]
    q[..., -2, :], q[..., -1, :] = r[..., -1, :], r[..., -2, :]
    c = (q[..., 0:-4:2, :] + q[..., 4::2, :]) + 4.0 * (q[..., 1:-3:2, :] + q[..., 3:-1:2, :]) \
        + 6.0 * q[..., 2:-2:2, :]
    return c * np.float32(1.0 / 256.0)


def _up2(x: np.ndarray) -> np.ndarray:
    """Bilinear x2 upsampling of the last two axes (pixel centres kept, edges
    clamped), by slices."""
    def ax(a, axis_last: bool):
        if not axis_last:
            a = np.swapaxes(a, -1, -2)
        n = a.shape[-1]
        out = np.empty(a.shape[:-1] + (2 * n,), dtype=a.dtype)
        q = 0.25 * a
        t = 0.75 * a
        out[..., 0::2] = t
        out[..., 2::2] += q[..., :-1]
        out[..., 0] += q[..., 0]
        out[..., 1::2] = t
        out[..., 1:-1:2] += q[..., 1:]
        out[..., -1] += q[..., -1]
        return out if axis_last else np.swapaxes(out, -1, -2)

    return ax(ax(x, True), False)


@lru_cache(maxsize=64)
def _level_matrix(n: int, src: int, dst: int) -> np.ndarray:
    """The (m, n) matrix A taking the last two axes of an (n, n) map from pyramid level
    ``src`` to level ``dst`` as A x Aᵀ: the product of the one-axis operators of
    :func:`_down` (blur and decimate) or :func:`_up2` (bilinear), each built by applying
    that function to a basis (both are separable and linear: one axis at a time, the
    same sums).  One pair of matrix products instead of a step per level."""
    def one_axis(fn, k):  # fn on images constant along their last axis: its 1-D matrix
        basis = np.repeat(np.eye(k)[:, :, None], k, axis=2)
        return fn(basis)[:, :, 0].T
    A = np.eye(n)
    k = n
    for _ in range(abs(dst - src)):
        step = one_axis(_down if dst > src else _up2, k)
        A, k = step @ A, step.shape[0]
    A = A.astype(np.float32)
    A.setflags(write=False)
    return A


def _to_level(x: np.ndarray, src: int, dst: int) -> np.ndarray:
    """``x`` (..., n, n) taken from pyramid level ``src`` to ``dst`` (blur and decimate
    down, bilinear up: :func:`_level_matrix`)."""
    if src == dst:
        return x
    A = _level_matrix(x.shape[-1], src, dst)
    return _matmul(A, _matmul(x.astype(np.float32, copy=False), A.T))


#: the largest matrix product (M N K) :func:`_matmul` asks of the BLAS at once (OpenBLAS
#: computes a product below 4 x 65536 in one thread)
_GEMM_MAX = 1 << 17


def _matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` (numpy's broadcasting over the leading axes), ``a``'s rows in blocks
    small enough for one thread of the BLAS: a larger product is split over threads
    that, on a busy 2-core machine, spin waiting for a core (a 32x128 by 128x128
    product took 8 ms instead of 0.05 at a load of 6)."""
    M, K = a.shape[-2:]
    N = b.shape[-1]
    k = 1
    while (M // k) * K * N > _GEMM_MAX and M % (2 * k) == 0:
        k *= 2
    if k == 1:
        return a @ b
    r = a.reshape(a.shape[:-2] + (k, M // k, K)) @ b[..., None, :, :]
    return r.reshape(r.shape[:-3] + (M, N))


def pyramid(x: np.ndarray, levels: int) -> list[np.ndarray]:
    """Gaussian pyramid of the last two axes: ``levels`` + 1 arrays, level 0 = x."""
    out = [x]
    for _ in range(levels):
        out.append(_down(out[-1]))
    return out


# ----------------------------------------------------------------- Gabor bank
@lru_cache(maxsize=16)
def _gabor_bank(n: int) -> np.ndarray:
    """(8, n, n) frequency responses of the complex Gabor kernels of thesis eq 6.1:
    g(x, y) = exp(-(x^2+y^2)/2 sigma^2) exp(2 pi i (f_x0 x + f_y0 y)), f = 1/lambda,
    lambda = 4 px, sigma = 0.56 lambda (about one octave of bandwidth),
    f_x0 = f cos theta, f_y0 = f sin theta, theta = k pi/8.  Its Fourier transform
    is the Gaussian exp(-2 pi^2 sigma^2 ((u - f_x0)^2 + (v - f_y0)^2)) (the envelope
    has unit DC gain, so every orientation and scale is comparable)."""
    f = 1.0 / GABOR_WAVELENGTH_PX
    sigma = 0.56 * GABOR_WAVELENGTH_PX
    u = np.fft.fftfreq(n)
    uu, vv = np.meshgrid(u, u, indexing="xy")  # uu along x (columns), vv along y
    bank = np.empty((N_ORIENTATIONS, n, n), dtype=np.float32)
    for k in range(N_ORIENTATIONS):
        th = k * math.pi / N_ORIENTATIONS
        fx, fy = f * math.cos(th), f * math.sin(th)
        bank[k] = np.exp(-2.0 * math.pi ** 2 * sigma ** 2 * ((uu - fx) ** 2 + (vv - fy) ** 2))
    bank.setflags(write=False)
    return bank


#: mirror padding of each level before its FFT (about 3 sigma of the envelope): the
#: circular wrap then adds no false edge at the image border
_GABOR_PAD = 8


@lru_cache(maxsize=16)
def _mirror_index(n: int, r: int) -> np.ndarray:
    """Indices of an axis of n samples padded by r on each side, mirrored as numpy's
    ``pad(mode="symmetric")`` (the edge sample repeated: ... 1 0 | 0 1 ... n-1 | n-1 ...)."""
    i = np.arange(-r, n + r)
    i = np.where(i < 0, -1 - i, i)
    i = np.where(i >= n, 2 * n - 1 - i, i)
    return i


def gabor_energy(level_img: np.ndarray) -> np.ndarray:
    """(8, n, n) Gabor energies |I * g_theta| of one square pyramid level (by FFT)."""
    n = level_img.shape[-1]
    r = _GABOR_PAD
    idx = _mirror_index(n, r)
    x = level_img.astype(np.float32, copy=False)
    x = x[idx[:, None], idx[None, :]]  # mirror padding: no wrap-around edge
    x -= x[r:r + n, r:r + n].mean(dtype=np.float64).astype(np.float32)
    N = x.shape[-1]
    import scipy.fft as sfft  # lazily: see the imports

    spec = sfft.fft2(x)
    out = sfft.ifft2(spec[None] * _gabor_bank(N), overwrite_x=True)
    return np.abs(out[:, r:r + n, r:r + n])


# ----------------------------------------------------------------- N(.)
def normalize(maps: np.ndarray) -> np.ndarray:
    """ItKo98's N(.) on a stack (..., h, w): scale each map to [0, 1], multiply by
    (1 - mbar)^2, mbar the mean of its other local maxima (3x3, >= 1/10 of the
    maximum; mbar = 0 when it has none).  A flat map becomes 0."""
    m = np.asarray(maps, dtype=np.float32)
    shp = m.shape
    h, w = shp[-2:]
    v = m.reshape(-1, h * w)
    lo = v.min(axis=1)
    rng = v.max(axis=1) - lo
    ok = rng > 1e-12
    # scaled to [0, 1] (a flat map: 0), by a division: the maximum is exactly 1 (below,
    # the global maximum is told from the others by m < 1)
    m = (v - lo[:, None]) / np.where(ok, rng, 1.0)[:, None]
    m[~ok] = 0.0
    m = m.reshape(-1, h, w)
    # the 3x3 maximum around each pixel, one axis then the other (beyond the border: 0,
    # below every value of the scaled map)
    rows = m.copy()
    np.maximum(rows[:, :, 1:], m[:, :, :-1], out=rows[:, :, 1:])
    np.maximum(rows[:, :, :-1], m[:, :, 1:], out=rows[:, :, :-1])
    peaks = rows.copy()
    np.maximum(peaks[:, 1:], rows[:, :-1], out=peaks[:, 1:])
    np.maximum(peaks[:, :-1], rows[:, 1:], out=peaks[:, :-1])
    is_max = ((m == peaks) & (m >= 0.1) & (m < 1.0)).reshape(-1, h * w)
    cnt = is_max.sum(axis=1)
    tot = (m.reshape(-1, h * w) * is_max).sum(axis=1)
    mbar = np.where(cnt > 0, tot / np.maximum(cnt, 1), 0.0)
    m *= ((1.0 - mbar) ** 2).astype(np.float32)[:, None, None]
    return m.reshape(shp)


# ----------------------------------------------------------------- geometry
@lru_cache(maxsize=32)
def eye_params(width: int, fov_deg: float) -> CameraParameters:
    """The intrinsics of a square eye image of ``width`` px and field of view
    ``fov_deg`` (:class:`servo.camera.CameraParameters`; as :class:`director.world.Camera`
    with width = height)."""
    return CameraParameters.from_fov(width, width, fov_deg)


def focal_px(width: int, fov_deg: float) -> float:
    """Pinhole focal length (pixels) of a square image of ``width`` px and field of
    view ``fov_deg``: ``(width/2) / tan(fov/2)``, :func:`eye_params`' px."""
    return eye_params(width, fov_deg).px


@lru_cache(maxsize=32)
def _rays(n: int, fov_deg: float) -> np.ndarray:
    f = focal_px(n, fov_deg)
    c = (np.arange(n) + 0.5 - n / 2.0) / f
    xx, yy = np.meshgrid(c, c, indexing="xy")
    r = np.stack([xx, yy, np.ones_like(xx)], axis=-1)
    r /= np.linalg.norm(r, axis=-1, keepdims=True)
    r.setflags(write=False)
    return r


def pixel_rays(n: int, fov_deg: float) -> np.ndarray:
    """(n, n, 3) unit rays of the pixel centres in the eye frame (z forward)."""
    return _rays(int(n), float(fov_deg))


@lru_cache(maxsize=32)
def _centre_gauss(n: int, fov_deg: float, sigma_deg: float) -> np.ndarray:
    if math.isinf(sigma_deg):
        return np.ones((n, n))
    ang = np.arccos(np.clip(_rays(n, fov_deg)[..., 2], -1.0, 1.0))
    s = math.radians(sigma_deg)
    return np.exp(-(ang ** 2) / (2.0 * s * s))


def back_project(u: float, v: float, z: float, width: int, fov_deg: float) -> np.ndarray:
    """The eye-frame 3D point of pixel (u, v) at depth Z (inverse of
    :meth:`director.world.Camera.project`: X = (u − W/2) Z / f, Y = (v − H/2) Z / f)."""
    return eye_params(width, fov_deg).back_project(u, v, z)


def project(points_eye: np.ndarray, width: int, fov_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (n, 2) and depths (n,) of eye-frame points (Z ≤ 0: pixel inf)."""
    return eye_params(width, fov_deg).project(np.atleast_2d(points_eye))


def rotation_homography(R_cur_prev: np.ndarray, width: int, fov_deg: float) -> np.ndarray:
    """H = K R K⁻¹ mapping a pixel of the previous image to the current one when the
    eye only rotated by R (current ← previous, eye frames); parallax is neglected."""
    K = eye_params(width, fov_deg).K()
    return K @ np.asarray(R_cur_prev, dtype=float) @ np.linalg.inv(K)


@lru_cache(maxsize=8)
def _pixel_grid(n: int) -> np.ndarray:
    """(3, n²) homogeneous pixel centres (u, v, 1) of an n x n image, row by row."""
    c = np.arange(n) + 0.5
    uu, vv = np.meshgrid(c, c, indexing="xy")
    g = np.stack([uu.ravel(), vv.ravel(), np.ones(n * n)])
    g.setflags(write=False)
    return g


def _warp(img: np.ndarray, H: np.ndarray) -> np.ndarray:
    """img (previous frame) resampled into the current frame through H (cur ← prev)."""
    n = img.shape[0]
    p = np.linalg.inv(H) @ _pixel_grid(n)
    w = np.where(np.abs(p[2]) > 1e-12, p[2], 1e-12)
    x, y = p[0] / w - 0.5, p[1] / w - 0.5
    from scipy import ndimage  # lazily: see the imports

    out = ndimage.map_coordinates(img, [y, x], order=1, mode="nearest")
    return out.reshape(n, n)


# ----------------------------------------------------------------- the map
def _colour_channels(rgb: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Intensity and the four half-wave rectified opponencies (RG)+, (GR)+, (BY)+,
    (YB)+ (ItKo98 eq 1-4, then split by sign as in VOCUS, Frintrop 2006, LNAI
    3899 §3.2.1: a red item among green ones is then alone in its map, where N(.)
    promotes it; |R-G| would hold red and green alike)."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    inten = (r + g + b) / 3.0
    R = np.maximum(r - (g + b) / 2.0, 0.0)
    G = np.maximum(g - (r + b) / 2.0, 0.0)
    B = np.maximum(b - (r + g) / 2.0, 0.0)
    Y = np.maximum((r + g) / 2.0 - np.abs(r - g) / 2.0 - b, 0.0)
    mx = float(inten.max())
    norm = np.where(inten > 0.1 * mx, 1.0 / np.maximum(inten, 1e-6), 0.0).astype(inten.dtype) \
        if mx > 0 else np.zeros_like(inten)
    rg = (R - G) * norm
    by = (B - Y) * norm
    return inten, [np.maximum(rg, 0.0), np.maximum(-rg, 0.0),
                   np.maximum(by, 0.0), np.maximum(-by, 0.0)]


def _centre_surround(pyr: list, smax: int, signed: np.ndarray | None = None) -> np.ndarray:
    """Stack of centre-surround maps F(c) (-) F(s) at the output level, for c in
    CENTRES, s = c + delta <= smax: |F(c) - F(s)| (ItKo98), or the on-centre part
    (F(c) - F(s))+ for the channels flagged in ``signed`` (rectified colours).
    ``pyr[k]`` is (C, n_k, n_k); the result is (n_pairs, C, m, m).  Each surround is
    upsampled to its centre's level in one step (:func:`_to_level`)."""
    out = []
    for c in CENTRES:
        diffs = []
        for d in DELTAS:
            s = c + d
            if s > smax:
                continue
            diff = pyr[c] - _to_level(pyr[s], s, c)
            if signed is None:
                diff = np.abs(diff)
            else:
                diff = np.where(signed[:, None, None], np.maximum(diff, 0.0), np.abs(diff))
            diffs.append(diff)
        if diffs:
            out.append(_to_level(np.stack(diffs), c, OUTPUT_LEVEL))
    return np.concatenate(out)


def saliency(rgb: np.ndarray, depth: np.ndarray | None = None,
             params: SaliencyParams | None = None, prev_intensity: np.ndarray | None = None,
             prev_homography: np.ndarray | None = None) -> SaliencyResult:
    """The saliency map of a square RGB image (uint8 or float in [0, 1], side a
    multiple of 32, e.g. 128) and its depth buffer (Z, 0 = nothing), per the module
    docstring.  ``prev_intensity``: the previous image's intensity
    (``SaliencyResult.intensity``) for the motion channel (none: no motion
    channel); ``prev_homography``: H (current ← previous) compensating the eye's
    rotation between the two."""
    p = params or SaliencyParams()
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] < 3 or img.shape[0] != img.shape[1] or \
            img.shape[0] % 32 or img.shape[0] < 32:
        raise ValueError(f"saliency needs a square RGB image of side a multiple of 32, "
                         f"got shape {img.shape}")
    x = np.moveaxis(img[..., :3], -1, 0).astype(np.float32)  # (3, n, n), contiguous
    if img.dtype == np.uint8:
        x *= np.float32(1.0 / 255.0)
    n = x.shape[-1]
    base = [x]
    use_depth = depth is not None and p.depth_weight > 0
    if use_depth:  # near = clip(z_ref / Z, 0, 1), 0 where nothing is seen
        z = np.asarray(depth, dtype=np.float32)
        with np.errstate(divide="ignore"):
            near = np.where(z > 0, np.minimum(np.float32(p.depth_ref_m) / z, 1.0), 0.0)
        base.append(near.astype(np.float32)[None])
    lv1 = _down(np.concatenate(base))  # level 1: r, g, b (, near)
    # the channels are computed on level 1 (no centre is finer)
    inten, colours = _colour_channels(np.moveaxis(lv1[:3], 0, -1))
    chans = [inten, *colours]
    motion = prev_intensity is not None and prev_intensity.shape == inten.shape
    if motion:
        prev = prev_intensity
        if prev_homography is not None:  # H is in full-image pixels: scale it to level 1
            sc = np.diag([0.5, 0.5, 1.0])
            prev = _warp(prev_intensity, sc @ np.asarray(prev_homography) @ np.linalg.inv(sc))
        chans.append(np.abs(inten - prev))
    if use_depth:
        chans.append(lv1[3])
    stack = np.stack(chans)  # (C, n/2, n/2), the near map last (it rides the pyramid)
    pyr = [None] + pyramid(stack, 4)
    nfeat = len(chans) - (1 if use_depth else 0)
    signed = np.zeros(nfeat, dtype=bool)
    signed[1:5] = True
    cs = _centre_surround([None if lv is None else lv[:nfeat] for lv in pyr], 5, signed)
    m = cs.shape[-1]
    ncs = normalize(cs)
    consp: dict[str, np.ndarray] = {}
    consp["intensity"] = ncs[:, 0].sum(axis=0)
    consp["colour"] = ncs[:, 1:5].sum(axis=(0, 1))
    if motion:
        consp["motion"] = ncs[:, 5].sum(axis=0)
    # orientation: Gabor energies at 4 scales (levels 1..4), 8 orientations
    gab: list[np.ndarray | None] = [None] * (max(GABOR_LEVELS) + 1)
    for lv in GABOR_LEVELS:
        gab[lv] = gabor_energy(pyr[lv][0])  # (8, n_lv, n_lv)
    o = normalize(_centre_surround(gab, max(GABOR_LEVELS))).sum(axis=0)  # (8, m, m)
    consp["orientation"] = normalize(o).sum(axis=0)
    names = [k for k in CHANNELS if k in consp]
    w = np.array([p.weights[CHANNELS.index(k)] for k in names])
    nc = normalize(np.stack([consp[k] for k in names]))
    if w.sum() <= 0:  # only absent channels weighed (motion without a previous image)
        S = np.zeros(nc.shape[1:], dtype=np.float32)
    else:
        S = np.tensordot(w / w.sum(), nc, axes=1)
    # depth weighting (near is more salient) and centre Gaussian, at the output level
    if use_depth:
        S = S * ((1.0 - p.depth_weight) + p.depth_weight * pyr[OUTPUT_LEVEL][-1])
    S = S * _centre_gauss(m, p.fov_deg, float(p.centre_sigma_deg))
    mx = float(S.max())
    if mx > 1e-12:
        S = S / mx
    else:
        S, mx = np.zeros_like(S), 0.0
    full = _to_level(S, OUTPUT_LEVEL, 0)
    assert full.shape == (n, n)
    return SaliencyResult(S.astype(np.float32), full.astype(np.float32), consp, inten, mx)


# ----------------------------------------------------------------- fixations
@dataclass
class _Zone:
    point: np.ndarray
    t0: float
    strength: float


class InhibitionOfReturn:
    """Inhibition zones carried across successive maps (world points; thesis
    §6.3.1 cut a zone around each fixation within one map; across maps the zones
    decay as exp(−Δt/τ), ``tau_s``).  ``factor(rays_world, origin, t)`` is the
    multiplicative map (1 − inhibition) of a new capture."""

    def __init__(self, radius_deg: float = 8.0, tau_s: float = 3.0, max_zones: int = 32):
        if not (math.isfinite(radius_deg) and radius_deg > 0):
            raise ValueError(f"inhibition radius must be a positive angle, got {radius_deg!r}")
        if not (math.isfinite(tau_s) and tau_s > 0):
            raise ValueError(f"inhibition decay must be a positive time, got {tau_s!r}")
        self.radius = math.radians(radius_deg)
        self.tau = float(tau_s)
        self.max_zones = int(max_zones)
        self.zones: list[_Zone] = []

    def add(self, point_world, t: float, strength: float = 1.0) -> None:
        self.zones.append(_Zone(np.asarray(point_world, dtype=float).copy(), float(t),
                                float(strength)))
        self.zones = self.zones[-self.max_zones:]

    def level(self, zone: _Zone, t: float) -> float:
        return zone.strength * math.exp(-max(0.0, t - zone.t0) / self.tau)

    def active(self, t: float, floor: float = 0.02) -> list[tuple[np.ndarray, float]]:
        self.zones = [z for z in self.zones if self.level(z, t) >= floor]
        return [(z.point, self.level(z, t)) for z in self.zones]

    def factor(self, rays_world: np.ndarray, origin: np.ndarray, t: float) -> np.ndarray:
        return inhibition_factor(rays_world, origin, self.active(t), math.cos(self.radius))


def inhibition_factor(rays_world: np.ndarray, origin: np.ndarray, zones, cos_radius: float
                      ) -> np.ndarray:
    """The multiplicative map (1 − inhibition) of ``zones`` (``(world point, level)``,
    :meth:`InhibitionOfReturn.active`) seen along ``rays_world`` from ``origin``: the
    rays within the zone's angular radius (cosine ``cos_radius``) are multiplied by
    (1 − level)."""
    f = np.ones(rays_world.shape[:-1])
    for pt, lv in zones:
        d = pt - origin
        nd = np.linalg.norm(d)
        if nd < 1e-9:
            continue
        inside = rays_world @ (d / nd) >= cos_radius
        f[inside] *= (1.0 - lv)
    return f


def find_fixations(smap: np.ndarray, params: SaliencyParams | None = None,
                   depth: np.ndarray | None = None, items: np.ndarray | None = None,
                   eye_pose: np.ndarray | None = None,
                   inhibit: np.ndarray | None = None) -> list[Fixation]:
    """Successive maxima of a full-resolution saliency map (n, n) with inhibition
    of return: after each, a disc of ``ior_radius_deg`` around it is cut out
    (thesis §6.3.1).  ``inhibit``: a multiplicative map applied first (zones of
    earlier maps, visual memory).  Each fixation is back-projected with ``depth``
    and, when ``eye_pose`` (the 4×4 world pose of the eye **at capture**) is given,
    to the world; ``items`` tags it with the object id under it."""
    p = params or SaliencyParams()
    s = np.array(smap, dtype=np.float64)
    n = s.shape[0]
    if inhibit is not None:
        s *= inhibit
    rays = _rays(n, p.fov_deg)
    cr = math.cos(math.radians(p.ior_radius_deg))
    out: list[Fixation] = []
    first = None
    for _ in range(p.n_fixations):
        k = int(np.argmax(s))
        v_i, u_i = divmod(k, n)
        val = float(s[v_i, u_i])
        if val <= 1e-9 or (first is not None and val < p.min_ratio * first):
            break
        first = val if first is None else first
        item = 0
        if items is not None:
            item = int(items[v_i, u_i])
            if item == 0:  # snap to the most frequent object within 3 px
                win = items[max(0, v_i - 3):v_i + 4, max(0, u_i - 3):u_i + 4].ravel()
                win = win[win != 0]
                if win.size:
                    ids, cnt = np.unique(win, return_counts=True)
                    item = int(ids[np.argmax(cnt)])
        z = 0.0
        if depth is not None:
            z = float(depth[v_i, u_i])
            if (z <= 0 or item and items is not None and int(items[v_i, u_i]) != item):
                win_z = depth[max(0, v_i - 3):v_i + 4, max(0, u_i - 3):u_i + 4]
                if items is not None and item:
                    win_i = items[max(0, v_i - 3):v_i + 4, max(0, u_i - 3):u_i + 4]
                    sel = win_z[(win_i == item) & (win_z > 0)]
                else:
                    sel = win_z[win_z > 0]
                z = float(np.median(sel)) if sel.size else 0.0
        u, v = u_i + 0.5, v_i + 0.5
        pe = back_project(u, v, z, n, p.fov_deg) if z > 0 else rays[v_i, u_i] * 0.0
        pw = None
        if eye_pose is not None and z > 0:
            pw = transform_points(eye_pose, pe)
        out.append(Fixation(u, v, val, z, pe, pw, item))
        s[(rays @ rays[v_i, u_i]) >= cr] = 0.0
    return out
