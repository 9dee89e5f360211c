"""Rendering a :class:`director.world.World` with pyrender, offscreen through EGL.

One :class:`Renderer` per world: it builds the pyrender scene from the world
**once**, then only updates node poses before each frame, and owns the one
``pyrender.OffscreenRenderer`` of that scene (a second renderer on the same
scene fails), resized as needed.  Views:

- :meth:`Renderer.render` -- RGB + depth seen by a camera (the world's
  convention: x right, y down, z forward; pyrender's OpenGL camera looks along
  -z with y up, so ``gl_pose = wMc @ diag(1, -1, -1, 1)``; lights likewise);
- :meth:`Renderer.item_buffer` -- flat colours encoding object ids (24 bits,
  id = r + 256 g + 65536 b; 0 = background), exact (pyrender draws its SEG pass
  without multisampling, so edges never blend two ids), for visibility;
- :meth:`Renderer.top_view` -- an orthographic view from above (image up =
  world +y, right = world +x) with the mapping world xy -> pixel, for replay.

Without a display, ``PYOPENGL_PLATFORM`` is set to ``egl`` before pyrender is
imported (headless llvmpipe on this machine).
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass

import numpy as np

if not os.environ.get("DISPLAY") and "PYOPENGL_PLATFORM" not in os.environ:
    os.environ["PYOPENGL_PLATFORM"] = "egl"

import pyrender  # noqa: E402

from director.world import Box, Camera, Cylinder, MeshShape, Quad, World  # noqa: E402

# camera/light frame (x right, y down, z forward) -> OpenGL (x right, y up, -z forward)
CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def id_to_rgb(oid: int) -> tuple[int, int, int]:
    return oid & 255, (oid >> 8) & 255, (oid >> 16) & 255


def rgb_to_id(rgb: np.ndarray) -> np.ndarray:
    rgb = rgb.astype(np.int32)
    return rgb[..., 0] + (rgb[..., 1] << 8) + (rgb[..., 2] << 16)


@dataclass(frozen=True)
class TopView:
    """A top view image and its mapping: pixel = (u0 + s x, v0 - s y)."""

    image: np.ndarray
    center: tuple[float, float]
    pixels_per_metre: float

    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        h, w = self.image.shape[:2]
        s = self.pixels_per_metre
        return np.column_stack([w / 2 + s * (xy[:, 0] - self.center[0]),
                                h / 2 - s * (xy[:, 1] - self.center[1])])


def _material(color, texture: np.ndarray | None = None, double_sided: bool = False,
              emissive: bool = False):
    kw = dict(metallicFactor=0.0, roughnessFactor=0.9, doubleSided=double_sided)
    tex = None
    if texture is not None:
        tex = pyrender.Texture(source=np.ascontiguousarray(texture), source_channels="RGB")
    # floats: pyrender reads integer colours as 0..255
    base = (1.0, 1.0, 1.0, 1.0) if tex is not None else tuple(float(c) for c in color)
    if emissive:  # unlit: no diffuse, the colour (or texture) as emission
        return pyrender.MetallicRoughnessMaterial(
            baseColorFactor=(0.0, 0.0, 0.0, 1.0), emissiveTexture=tex,
            emissiveFactor=base[:3], **kw)
    return pyrender.MetallicRoughnessMaterial(baseColorTexture=tex, baseColorFactor=base, **kw)


def _quad_mesh(shape: Quad, color, emissive: bool = False) -> pyrender.Mesh:
    v = shape.corners_local().astype(np.float32)  # TL, TR, BR, BL
    # pyrender uploads image row 0 at texture v = 1: TL, TR, BR, BL
    uv = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], dtype=np.float32)
    normals = np.tile(np.array([0, 0, 1], dtype=np.float32), (4, 1))
    faces = np.array([[3, 2, 1], [3, 1, 0]], dtype=np.uint32)
    prim = pyrender.Primitive(positions=v, normals=normals, texcoord_0=uv, indices=faces,
                              material=_material(color, shape.image, double_sided=True,
                                                 emissive=emissive))
    return pyrender.Mesh([prim])


class Renderer:
    """The offscreen renderer of one world (see the module docstring)."""

    def __init__(self, world: World, width: int = 640, height: int = 360,
                 shadows: bool = False):
        self.world = world
        self.shadows = bool(shadows)
        self.scene = pyrender.Scene(bg_color=(*world.background[:3], 1.0),
                                    ambient_light=world.ambient[:3])
        self.object_nodes: dict[str, pyrender.Node] = {}
        self.light_nodes: dict[str, pyrender.Node] = {}
        self._seg_map: dict[pyrender.Node, tuple[int, int, int]] = {}
        self._cam = pyrender.PerspectiveCamera(yfov=1.0, znear=0.05, zfar=200.0)
        self._cam_node = self.scene.add(self._cam, name="__camera__")
        self._top = pyrender.OrthographicCamera(xmag=1.0, ymag=1.0, znear=0.01, zfar=500.0)
        self._top_node = self.scene.add(self._top, name="__top__")
        self.sync()
        self._offscreen = pyrender.OffscreenRenderer(width, height)

    def _add_object(self, obj) -> None:
        if isinstance(obj.shape, Quad):
            mesh = _quad_mesh(obj.shape, obj.color, obj.emissive)
        else:
            tm = obj.shape.trimesh()
            if isinstance(obj.shape, (Cylinder, MeshShape)):
                tm = tm.smooth_shaded  # split vertices at sharp edges (caps, creases)
            mesh = pyrender.Mesh.from_trimesh(tm, material=_material(obj.color,
                                                                     emissive=obj.emissive),
                                              smooth=not isinstance(obj.shape, Box))
        node = self.scene.add(mesh, name=obj.name, pose=obj.pose)
        self.object_nodes[obj.name] = node
        self._seg_map[node] = id_to_rgb(obj.id)

    def _add_light(self, li) -> None:
        color = np.asarray(li.color, dtype=float)
        if li.kind == "directional":
            light = pyrender.DirectionalLight(color=color, intensity=li.intensity)
        elif li.kind == "point":
            light = pyrender.PointLight(color=color, intensity=li.intensity)
        else:
            light = pyrender.SpotLight(color=color, intensity=li.intensity,
                                       innerConeAngle=math.radians(li.inner_cone_deg),
                                       outerConeAngle=math.radians(li.outer_cone_deg))
        self.light_nodes[li.name] = self.scene.add(light, name=li.name, pose=li.pose @ CV_TO_GL)

    # -- per frame -------------------------------------------------------------
    def sync(self) -> None:
        """Copy the world's current poses (and visibility flags) into the scene;
        objects and lights added to the world since the last frame get their
        nodes now (the scene is never rebuilt)."""
        for obj in self.world.objects.values():
            node = self.object_nodes.get(obj.name)
            if node is None:
                self._add_object(obj)
                node = self.object_nodes[obj.name]
            self.scene.set_pose(node, obj.pose)
            node.mesh.is_visible = bool(obj.visible)
        for li in self.world.lights.values():
            if li.name not in self.light_nodes:
                self._add_light(li)
            self.scene.set_pose(self.light_nodes[li.name], li.pose @ CV_TO_GL)

    def _flags(self) -> int:
        if self.shadows:
            return pyrender.RenderFlags.SHADOWS_DIRECTIONAL | pyrender.RenderFlags.SHADOWS_SPOT
        return pyrender.RenderFlags.NONE

    def _size(self, width, height):
        if self._offscreen.viewport_width != width or self._offscreen.viewport_height != height:
            self._offscreen.viewport_width = int(width)
            self._offscreen.viewport_height = int(height)

    def _aim(self, camera: str | Camera, width, height) -> tuple[int, int]:
        cam = self.world.camera(camera)
        w, h = int(width or cam.width), int(height or cam.height)
        self._cam.yfov = math.radians(cam.fov)
        self._cam.aspectRatio = w / h
        self.scene.set_pose(self._cam_node, cam.pose @ CV_TO_GL)
        self.scene.main_camera_node = self._cam_node
        self._size(w, h)
        self.sync()
        return w, h

    def render(self, camera: str | Camera, width: int | None = None,
               height: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and depth (H, W) float32 (Z along the optical axis,
        0 where nothing is seen) from a camera; size defaults to the camera's."""
        self._aim(camera, width, height)
        color, depth = self._offscreen.render(self.scene, flags=self._flags())
        return color, depth

    def item_buffer(self, camera: str | Camera, width: int | None = None,
                    height: int | None = None) -> np.ndarray:
        """(H, W) int32 ids of the objects seen by a camera (0 = background)."""
        self._aim(camera, width, height)
        color, _ = self._offscreen.render(self.scene, flags=pyrender.RenderFlags.SEG,
                                          seg_node_map=self._seg_map)
        return rgb_to_id(color)

    def top_view(self, width: int = 640, height: int = 640, bounds=None,
                 margin: float = 0.5) -> TopView:
        """Orthographic view from above covering ``bounds`` ((lo, hi) world boxes;
        default: every object) plus ``margin`` metres."""
        if bounds is None:
            boxes = self.world.boxes()
            pts = [b.lo for b in boxes] + [b.hi for b in boxes]
            pts += [c.pose[:3, 3] for c in self.world.cameras.values()]
            pts = np.array(pts) if pts else np.zeros((1, 3))
            lo, hi = pts.min(axis=0), pts.max(axis=0)
        else:
            lo, hi = (np.asarray(b, dtype=float) for b in bounds)
        lo, hi = lo - margin, hi + margin
        cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
        s = min(width / max(hi[0] - lo[0], 1e-6), height / max(hi[1] - lo[1], 1e-6))
        self._top.xmag = width / (2 * s)
        self._top.ymag = height / (2 * s)
        self._top.zfar = float(hi[2] - lo[2] + 2.0)
        pose = np.eye(4)  # OpenGL camera: looks along world -z, image up = world +y
        pose[:3, 3] = (cx, cy, hi[2] + 1.0)
        self.scene.set_pose(self._top_node, pose)
        self.scene.main_camera_node = self._top_node
        self._size(width, height)
        self.sync()
        color, _ = self._offscreen.render(self.scene, flags=self._flags())
        return TopView(color, (float(cx), float(cy)), float(s))

    def close(self) -> None:
        """Free this renderer's GL resources and context.  Under EGL the display is
        shared by every renderer of the process and pyrender's ``delete()`` would
        terminate it (killing the other worlds' renderers), so the context alone
        is destroyed here (pyrender 0.1.45 internals, pinned)."""
        off, self._offscreen = self._offscreen, None
        if off is None:
            return
        plat = getattr(off, "_platform", None)
        if plat is None or type(plat).__name__ != "EGLPlatform":
            off.delete()
            return
        from OpenGL.EGL import eglDestroyContext

        plat.make_current()
        off._renderer.delete()
        if plat._egl_context is not None:
            eglDestroyContext(plat._egl_display, plat._egl_context)
        plat._egl_context = None
        plat._egl_display = None
        off._renderer = None
        off._platform = None

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


def benchmark(world: World, camera: str, width: int = 640, height: int = 360,
              frames: int = 100, dt: float = 0.04) -> dict:
    """Frames per second of :meth:`Renderer.render` (poses updated each frame by
    ``world.set_time``); the best of 5 blocks, since the machine is shared."""
    import time

    r = world.renderer
    r.render(camera, width, height)
    block = max(1, frames // 5)
    best = math.inf
    k = 0
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(block):
            world.set_time(k * dt)
            r.render(camera, width, height)
            k += 1
        best = min(best, (time.perf_counter() - t0) / block)
    t0 = time.perf_counter()
    for _ in range(block):
        r.item_buffer(camera, width, height)
    item = (time.perf_counter() - t0) / block
    return {"render_fps": 1.0 / best, "render_ms": 1000 * best, "item_buffer_ms": 1000 * item,
            "width": width, "height": height, "objects": len(world.objects),
            "lights": len(world.lights)}


def main(argv: list[str] | None = None) -> int:
    """``python -m director.render STORY [--camera NAME] [--size WxH] [--frames N]``:
    render speed of a story's scene (best of 5 blocks); last line is JSON."""
    import argparse
    import json

    from director.story import StoryError, load_story

    ap = argparse.ArgumentParser(prog="python -m director.render", description=main.__doc__)
    ap.add_argument("story")
    ap.add_argument("--camera")
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--png", help="save the first frame there")
    a = ap.parse_args(argv)
    try:
        w, h = (int(x) for x in a.size.lower().split("x"))
        story = load_story(a.story)
    except ValueError:
        ap.error("--size must be WIDTHxHEIGHT")
    except StoryError as exc:
        print(exc, file=sys.stderr)
        return 1
    world = World.from_story(story)
    cam = a.camera or next(iter(world.cameras), None)
    if cam not in world.cameras:
        print(f"no camera {cam!r} in the story", file=sys.stderr)
        return 1
    if a.png:
        from PIL import Image

        Image.fromarray(world.render(cam, w, h)[0]).save(a.png)
    res = benchmark(world, cam, w, h, a.frames, story.dt)
    print(f"{res['render_ms']:.1f} ms/frame = {res['render_fps']:.1f} fps at {w}x{h}; "
          f"item buffer {res['item_buffer_ms']:.1f} ms")
    print(json.dumps(res))
    world.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
