"""Drawing what a character's perception made of its eye view (``director replay RUN
--view eyes:ACTOR --overlay``), from the run folder's ``perception.jsonl``.

Over the eye view at tick time t, the latest map of that actor consumed at or before
t: its saliency map (32x32, as a red veil, warped from the eye pose at capture into
the current view: each pixel's ray is expressed in the capture's eye frame and
projected with the capture's field of view), its fixations (numbered discs, 1 =
most salient, at their world points projected into the view) and the inhibition
zones active then (circles of the inhibition radius around their world points).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from servo.camera import CameraParameters
from servo.se3 import inv, transform_points


def load(folder) -> dict[str, list[dict]]:
    """The maps of ``perception.jsonl`` by actor, in time order ({} without the file)."""
    p = Path(folder) / "perception.jsonl"
    out: dict[str, list[dict]] = {}
    if not p.exists():
        return out
    for line in p.read_text(encoding="utf-8").splitlines():
        e = json.loads(line)
        if "actor" in e:
            out.setdefault(e["actor"], []).append(e)
    return out


def latest(maps: list[dict], t: float) -> dict | None:
    best = None
    for e in maps:
        if e["t"] <= t + 1e-9:
            best = e
        else:
            break
    return best


def draw(rgb: np.ndarray, cam, entry: dict | None, label: str) -> np.ndarray:
    """``rgb`` (the eye view seen by ``cam``, a director.world.Camera) with the map,
    fixations and inhibition zones of ``entry`` drawn over it."""
    from PIL import Image, ImageDraw

    h, w = rgb.shape[:2]
    out = rgb.astype(np.float32)
    # the eye camera's intrinsics (director.world.Camera.params) at the drawn image's size
    f = cam.params.px * (w / cam.width)
    K = CameraParameters(f, f, w / 2, h / 2, w, h)
    if entry is not None:
        M0 = np.asarray(entry["eye_pose"], dtype=float)
        small = np.asarray(entry["map32"], dtype=np.float32).reshape(32, 32) / 255.0
        uu, vv = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        xy = K.normalized(np.stack([uu, vv], axis=-1))
        rays = np.concatenate([xy, np.ones_like(uu)[..., None]], axis=-1)
        R = M0[:3, :3].T @ cam.pose[:3, :3]  # current eye frame -> capture eye frame
        r0 = rays @ R.T
        front = r0[..., 2] > 1e-6
        # the 32x32 map's pixels (the capture's eye image, as saliency.eye_params)
        eye = CameraParameters.from_fov(32, 32, float(entry["fov"]))
        muv, _ = eye.project(r0, min_depth=1e-6)
        mu, mv = muv[..., 0], muv[..., 1]
        ok = front & (mu >= 0) & (mu < 32) & (mv >= 0) & (mv < 32)
        val = np.zeros((h, w), dtype=np.float32)
        val[ok] = small[mv[ok].astype(int), mu[ok].astype(int)]
        a = 0.55 * val[..., None]
        out = out * (1 - a) + a * np.array([255.0, 30.0, 30.0])
    img = Image.fromarray(np.clip(out, 0, 255).astype(np.uint8))
    d = ImageDraw.Draw(img)
    if entry is not None:
        rad = math.radians(entry.get("ior_radius_deg", 8.0))

        cMw = inv(cam.pose)

        def project(p):
            pc = transform_points(cMw, p)
            if pc[2] <= 1e-6:
                return None
            uv, _ = K.project(pc)
            return (uv[0], uv[1], pc[2])

        for p in entry.get("zones", []):
            q = project(p)
            if q is not None:
                r = f * math.tan(rad)
                d.ellipse([q[0] - r, q[1] - r, q[0] + r, q[1] + r], outline=(80, 160, 255),
                          width=2)
        for k, fx in enumerate(entry.get("fixations", []), 1):
            q = project(fx["point"])
            if q is None:
                continue
            d.ellipse([q[0] - 5, q[1] - 5, q[0] + 5, q[1] + 5], fill=(255, 230, 40))
            d.text((q[0] + 7, q[1] - 7), f"{k} {fx.get('object') or ''}", fill=(255, 255, 255))
        label += f"  map of t={entry['t']:.2f}s"
    d.text((6, h - 14), label, fill=(255, 255, 255))
    return np.asarray(img)
