"""A small pyrender (EGL, offscreen) renderer of one target under one directional light,
the callback handed to :mod:`servo.secondary.lighting` (servo itself stays engine-free).

Frames: ``cMw`` / ``lMw`` follow servo's camera convention (x right, y down, z forward);
pyrender's camera looks along its −z with y up and a directional light shines along its
node's −z, so both poses are converted by a flip of the y and z axes.
"""

from __future__ import annotations

import os

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

import numpy as np  # noqa: E402
import pyrender  # noqa: E402
import trimesh  # noqa: E402

from servo.se3 import inv  # noqa: E402
from servo.secondary.lighting import View  # noqa: E402

_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])


class TargetRenderer:
    """Render ``mesh`` (trimesh) for a camera pose ``cMw`` and a light pose ``lMw``.

    ``size``: (width, height) in pixels; ``yfov``: vertical field of view (rad). The
    intensity returned is the grey level in [0, 1]; depth in metres, 0 where empty.
    One OffscreenRenderer per instance; call :meth:`close` when done.
    """

    def __init__(self, mesh: trimesh.Trimesh, size=(64, 64), yfov: float = 0.6,
                 light_intensity: float = 4.0, color=(0.8, 0.8, 0.8)) -> None:
        self.width, self.height = int(size[0]), int(size[1])
        self.yfov = float(yfov)
        self.scene = pyrender.Scene(ambient_light=[0.0, 0.0, 0.0], bg_color=[0, 0, 0, 0])
        material = pyrender.MetallicRoughnessMaterial(
            baseColorFactor=[*color, 1.0], metallicFactor=0.0, roughnessFactor=1.0)
        self.scene.add(pyrender.Mesh.from_trimesh(mesh, material=material, smooth=True))
        cam = pyrender.PerspectiveCamera(yfov=self.yfov,
                                         aspectRatio=self.width / self.height)
        self.cam_node = self.scene.add(cam, pose=np.eye(4))
        self.light_node = self.scene.add(pyrender.DirectionalLight(intensity=light_intensity),
                                         pose=np.eye(4))
        self.renderer = pyrender.OffscreenRenderer(self.width, self.height)
        self.fy = 0.5 * self.height / np.tan(0.5 * self.yfov)
        self.fx = self.fy
        self.cx, self.cy = 0.5 * (self.width - 1), 0.5 * (self.height - 1)
        self.renders = 0

    def __call__(self, cMw: np.ndarray, lMw: np.ndarray) -> View:
        self.scene.set_pose(self.cam_node, inv(cMw) @ _FLIP)
        self.scene.set_pose(self.light_node, inv(lMw) @ _FLIP)
        color, depth = self.renderer.render(self.scene)
        self.renders += 1
        grey = color[..., :3].astype(float).mean(axis=2) / 255.0
        return View(grey, depth.astype(float), self.fx, self.fy, self.cx, self.cy)

    def close(self) -> None:
        self.renderer.delete()


def bumpy_bust(seed: int = 0) -> trimesh.Trimesh:
    """A statue: a bumpy head (icosphere with smooth seeded radial bumps) on a neck and
    a torso, about 1.4 m tall, centred near the origin."""
    rng = np.random.default_rng(seed)
    head = trimesh.creation.icosphere(subdivisions=4, radius=0.35)
    v = head.vertices
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    bumps = np.zeros(len(v))
    for _ in range(12):
        c = rng.normal(size=3)
        c /= np.linalg.norm(c)
        bumps += rng.uniform(0.02, 0.06) * np.exp(-8.0 * np.sum((u - c) ** 2, axis=1))
    nose = np.array([0.0, -1.0, 0.0])
    bumps += 0.12 * np.exp(-40.0 * np.sum((u - nose) ** 2, axis=1))
    head.vertices = u * (0.35 + bumps)[:, None]
    head.apply_translation([0.0, 0.0, 0.45])
    neck = trimesh.creation.cylinder(radius=0.13, height=0.3, sections=32)
    neck.apply_translation([0.0, 0.0, 0.05])
    torso = trimesh.creation.capsule(height=0.3, radius=0.4, count=[32, 32])
    torso.apply_scale([1.3, 0.7, 1.0])
    torso.apply_translation([0.0, 0.0, -0.55])
    return trimesh.util.concatenate([head, neck, torso])
