"""Camera intrinsics: pixels ↔ normalised image coordinates (ViSP ``vpCameraParameters``).

:mod:`servo` computes in normalised coordinates (``x = X/Z, y = Y/Z``, camera frame x
right, y down, z forward; :mod:`servo.features`).  Users of ViSP and of Corke's toolbox
measure in pixels; :class:`CameraParameters` converts, with ViSP's names and its
perspective model without distortion:

    u = u0 + px · x,   v = v0 + py · y          (vpMeterPixelConversion::convertPoint)
    x = (u − u0) / px,  y = (v − v0) / py       (vpPixelMeterConversion::convertPoint)

``px, py`` are the focal length divided by the pixel size (pixels), ``(u0, v0)`` the
principal point (pixels), the image spans ``u ∈ [0, width]``, ``v ∈ [0, height]``.
A distance or threshold of ``d`` pixels is ``d / √(px·py)`` in normalised units (exact
when px = py, the geometric mean otherwise).  Corke's ``CentralCamera`` has
``px = f/ρu``, ``py = f/ρv`` and ``(u0, v0) = pp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

__all__ = ["CameraParameters"]


def _positive(name: str, v) -> float:
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"CameraParameters: {name} must be a finite number > 0, got {v!r}")
    return v


@dataclass(frozen=True)
class CameraParameters:
    """Pinhole intrinsics in ViSP's names: ``px, py`` (pixels), principal point
    ``u0, v0`` (pixels), image ``width × height`` (pixels)."""

    px: float
    py: float
    u0: float
    v0: float
    width: int
    height: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "px", _positive("px", self.px))
        object.__setattr__(self, "py", _positive("py", self.py))
        for name in ("u0", "v0"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"CameraParameters: {name} must be finite, got {v!r}")
            object.__setattr__(self, name, v)
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not float(v).is_integer() or v <= 0:
                raise ValueError(f"CameraParameters: {name} must be a whole number > 0, got {v!r}")
            object.__setattr__(self, name, int(v))

    # -- constructors ----------------------------------------------------------------
    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> CameraParameters:
        """Square pixels, principal point at the image centre, horizontal field of view
        ``hfov_deg``: ``px = py = (width/2) / tan(hfov/2)``."""
        h = float(hfov_deg)
        if not (0.0 < h < 180.0):
            raise ValueError(f"hfov_deg must be in (0, 180), got {hfov_deg!r}")
        p = 0.5 * width / math.tan(math.radians(h) / 2.0)
        return cls(p, p, 0.5 * width, 0.5 * height, width, height)

    @classmethod
    def from_vfov(cls, width: int, height: int, vfov_deg: float) -> CameraParameters:
        """Square pixels, principal point at the image centre, *vertical* field of view
        ``vfov_deg`` (the director's cameras, :class:`director.world.Camera`):
        ``px = py = (height/2) / tan(vfov/2)``."""
        v = float(vfov_deg)
        if not (0.0 < v < 180.0):
            raise ValueError(f"vfov_deg must be in (0, 180), got {vfov_deg!r}")
        p = 0.5 * height / math.tan(math.radians(v) / 2.0)
        return cls(p, p, 0.5 * width, 0.5 * height, width, height)

    @classmethod
    def from_focal(
        cls, f: float, pixel_size: float | tuple[float, float], width: int, height: int,
        principal_point: tuple[float, float] | None = None,
    ) -> CameraParameters:  # fmt: skip
        """From the focal length ``f`` and the pixel size (m; one value or (ρu, ρv)), as
        Corke's ``CentralCamera(f=…, rho=…, imagesize=…, pp=…)``; the principal point
        defaults to the image centre."""
        f = _positive("f", f)
        if np.ndim(pixel_size) == 0:
            ru = rv = cast(float, pixel_size)
        else:
            ru, rv = cast("tuple[float, float]", pixel_size)
        u0, v0 = (0.5 * width, 0.5 * height) if principal_point is None else principal_point
        return cls(f / _positive("pixel size", ru), f / _positive("pixel size", rv), u0, v0,
                   width, height)  # fmt: skip

    # -- conversions -----------------------------------------------------------------
    def normalized(self, uv) -> np.ndarray:
        """Pixels (…, 2) → normalised coordinates (…, 2): ``x = (u − u0)/px``,
        ``y = (v − v0)/py`` (ViSP ``vpPixelMeterConversion``)."""
        a = self._pairs(uv, "pixel coordinates")
        return (a - (self.u0, self.v0)) / (self.px, self.py)

    def pixels(self, xy) -> np.ndarray:
        """Normalised coordinates (…, 2) → pixels (…, 2): ``u = u0 + px·x``,
        ``v = v0 + py·y`` (ViSP ``vpMeterPixelConversion``)."""
        a = self._pairs(xy, "normalised coordinates")
        return a * (self.px, self.py) + (self.u0, self.v0)

    def project(self, P, min_depth: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
        """Camera-frame points ``P`` (n, 3) or (3,) → pixels (n, 2) or (2,) and depths Z:
        ``u = u0 + px·X / Z``, ``v = v0 + py·Y / Z`` (the perspective projection, in that
        order of operations: the director's recordings hold these bits).  Points with
        ``Z ≤ min_depth`` (behind the camera) get pixels ``inf``."""
        P = np.asarray(P, dtype=float)
        X, Y, Z = P[..., 0], P[..., 1], P[..., 2]
        front = Z > min_depth
        s = np.where(front, Z, 1.0)
        uv = np.stack([self.u0 + self.px * X / s, self.v0 + self.py * Y / s], axis=-1)
        uv[~front] = np.inf
        return uv, Z

    def back_project(self, u: float, v: float, Z: float) -> np.ndarray:
        """The camera-frame point of pixel ``(u, v)`` at depth ``Z`` (inverse of
        :meth:`project`): ``X = (u − u0)·Z / px``, ``Y = (v − v0)·Z / py``."""
        return np.array([(u - self.u0) * Z / self.px, (v - self.v0) * Z / self.py, Z])

    def K(self) -> np.ndarray:
        """The 3×3 intrinsic matrix ``[[px, 0, u0], [0, py, v0], [0, 0, 1]]``."""
        return np.array([[self.px, 0.0, self.u0], [0.0, self.py, self.v0], [0.0, 0.0, 1.0]])

    def features(self, uv) -> np.ndarray:
        """Desired (or measured) image points given in pixels, (n, 2) or (2n,), as the
        feature vector ``s = (x1, y1, …, xn, yn)`` of :class:`servo.features.Points`."""
        return self.normalized(np.asarray(uv, dtype=float).reshape(-1, 2)).reshape(-1)

    def feature_pixels(self, s) -> np.ndarray:
        """A point feature vector ``(x1, y1, …)`` back in pixels, (n, 2)."""
        return self.pixels(np.asarray(s, dtype=float).reshape(-1, 2))

    def to_normalized_distance(self, d_pixels: float) -> float:
        """A distance or threshold in pixels → normalised units: ``d / √(px·py)``."""
        return float(d_pixels) / math.sqrt(self.px * self.py)

    def to_pixel_distance(self, d: float) -> float:
        """A distance or error norm in normalised units → pixels: ``d · √(px·py)``."""
        return float(d) * math.sqrt(self.px * self.py)

    def image_half_extent(self) -> tuple[float, float]:
        """``(x_max, y_max)`` for :class:`servo.law.VisualTask`'s ``image``: the farther
        image edge from the principal point, in normalised units (exact for a centred
        principal point; the servo's field-of-view test is symmetric)."""
        return (
            max(self.u0, self.width - self.u0) / self.px,
            max(self.v0, self.height - self.v0) / self.py,
        )

    def in_image(self, uv) -> np.ndarray:
        """Which pixel points (…, 2) fall inside ``[0, width] × [0, height]``."""
        a = self._pairs(uv, "pixel coordinates")
        return (a[..., 0] >= 0) & (a[..., 0] <= self.width) & (a[..., 1] >= 0) & (
            a[..., 1] <= self.height
        )

    @staticmethod
    def _pairs(a, what: str) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        if a.shape[-1:] != (2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"{what} must be finite (…, 2) pairs, got shape {a.shape}")
        return a
