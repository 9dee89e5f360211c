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

Speed (issue 5 §7: the 640x360 director's cut at >= 25 fps on 2 CPU cores, where
Mesa llvmpipe rasterises): the pyrender renderer inside the
``OffscreenRenderer`` is replaced by :class:`LeanPyrenderer`, a subclass that

- draws into a **single-sample** framebuffer (``msaa=0``, the default; pyrender
  0.1.45 hard-codes 4x multisampling, i.e. four depth tests and a resolve blit per
  pixel on the CPU) -- ``msaa=2`` or ``4`` brings multisampling back;
- reads back **colour only** when the depth is not asked for (film frames:
  ``render(..., depth=False)``), into a preallocated buffer, one copy out;
- compiles pyrender's ``mesh.frag`` with its three light loops bounded by the
  scene's light counts (constants, so llvmpipe unrolls them) instead of uniforms:
  the biggest saving -- CPU per museum frame 36 -> 17 ms (single-sample), same
  pixels (:class:`_LightCountProgram`; a scene whose light counts change gets a
  program per set of counts), and with its BRDF evaluated without ``pow`` and with
  one division instead of four (:data:`_FAST_BRDF`: the same formula, the same
  pixels to rounding);
- lights a frame only with the lights that may light something in it: a light
  with a ``room`` (``director.world.Light.room``, the story key ``room``: the box
  it lights) is masked to its box in the shader (``in_room``: walls stop light,
  a lamp never lights the next room through the wall), so a light whose box is
  outside the view frustum, or two walls away (the camera is inside another
  light's room that this one's neither is nor touches), lights no visible
  fragment and is left out -- the shader variant of the remaining light counts
  (:meth:`LeanPyrenderer._lit_by`; ``lights_used`` names them).  The night
  grocery's five lights (two shop tubes, two house lamps, the title panels'
  light) are one to two per frame;
- binds the camera and the lights **once per shader program per frame** instead of
  once per primitive, and caches uniform locations (pyrender looks every uniform
  up by name at every draw) -- the same shaders, the same uniform values;
- **culls** the nodes whose bounding sphere is outside the view frustum, draws the
  opaque nodes **nearest first** (llvmpipe's early depth test skips the shading of
  hidden fragments; pyrender draws them farthest first), sets a material's uniforms
  only when it changes on a program, and calls the inner loop's GL entry points as
  plain ctypes functions (``glGetError`` checked once per frame): the night grocery
  draws ~60 of its ~114 nodes in a shop frame, and its Python-side cost per frame
  halved (measured on 160x90 frames, where rasterising is negligible:
  24 -> 50 frames per CPU second at load ~4.5, ``python tools/bench/engine_bench.py
  --grocery``).

Measured on the museum cut, 640x360, side by side in one process
(``tools/bench/engine_bench.py``): pyrender as shipped ~57 ms of CPU per frame,
lean 4x MSAA ~23 ms, lean single-sample ~14.5 ms (of which ~6 ms Python and vertex
work in the calling thread).  Without MSAA, edges are aliased (visible when zoomed,
hardly at 640x360); ``Renderer(world, msaa=4)`` trades ~9 ms of CPU per frame
for smooth edges.

It depends on pyrender 0.1.45 internals (pinned in ``constraints.txt``):
``Renderer._configure_main_framebuffer`` / ``_delete_main_framebuffer`` /
``_read_main_framebuffer`` / ``_forward_pass`` and the attributes they use
(``_main_fb``, ``_main_fb_ms``, ``_main_fb_dims``, ``_program_cache``),
``_get_primitive_program``, ``_bind_texture``, ``_reset_active_textures``,
``_sorted_mesh_nodes``, ``_get_camera_matrices``, ``_compute_max_n_lights``,
``ShaderProgram._program_id`` / ``_bind`` / ``_load``, ``ShaderProgramCache.
_program_cache`` / ``shader_dir``, the loop text ``i < n_point_lights;`` (and
directional, spot) of ``shaders/mesh.frag`` (if absent, the loops stay dynamic),
``Primitive._bind`` / ``_unbind``, ``Scene._path_cache`` and ``Node._matrix`` (a
root child's pose read without ``get_pose``'s copies), the text of ``compute_brdf``
in ``mesh.frag`` (:data:`_BRDF_LINES`, else pyrender's is kept) and its lines
``vec3 radiance = attenuation * ..._lights[i].color;`` (the room masks), and
``OffscreenRenderer._renderer`` / ``_platform``.  Shadows, SEG, depth-only and
normals passes go through pyrender's own ``_forward_pass`` (only the framebuffer
is ours).  ``tests/test_director_render.py`` checks the lean pass against
pyrender's own pass pixel for pixel.
"""

from __future__ import annotations

import ctypes
import math
import os
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

if not os.environ.get("DISPLAY") and "PYOPENGL_PLATFORM" not in os.environ:
    os.environ["PYOPENGL_PLATFORM"] = "egl"

import OpenGL.contextdata  # noqa: E402
import OpenGL.error  # noqa: E402
import OpenGL.platform  # noqa: E402
import pyrender  # noqa: E402
from OpenGL import GL as gl  # noqa: E402
from pyrender.constants import GLTF, ProgramFlags, RenderFlags, TexFlags  # noqa: E402
from pyrender.light import DirectionalLight, PointLight, SpotLight  # noqa: E402
from pyrender.material import MetallicRoughnessMaterial  # noqa: E402
from pyrender.renderer import Renderer as _PyRenderer  # noqa: E402
from pyrender.shader_program import ShaderProgram, ShaderProgramCache  # noqa: E402

from director.world import (  # noqa: E402
    Box,
    Camera,
    Cylinder,
    MeshShape,
    Quad,
    Visibility,
    World,
    WorldError,
)
from servo.se3 import inv  # noqa: E402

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


_LEAN_FLAGS = RenderFlags.OFFSCREEN | RenderFlags.RGBA  # the only flags of the lean pass
_LIGHT_LOOPS = ("n_directional_lights", "n_spot_lights", "n_point_lights")
_LIGHT_ARRAYS = ("directional_lights", "point_lights", "spot_lights")
_NO_ROOM = ((-1e30, -1e30, -1e30), (1e30, 1e30, 1e30))  # a light without a room: everywhere
_ROOM_FUNCTION = """
uniform vec3 directional_room_lo[{d}];
uniform vec3 directional_room_hi[{d}];
uniform vec3 point_room_lo[{p}];
uniform vec3 point_room_hi[{p}];
uniform vec3 spot_room_lo[{s}];
uniform vec3 spot_room_hi[{s}];
// 1 inside the light's room box (lo <= frag_position <= hi), else 0
float in_room(vec3 lo, vec3 hi)
{{
    vec3 s = step(lo, frag_position) * step(frag_position, hi);
    return s.x * s.y * s.z;
}}

void main()"""


class _LightCountProgram(ShaderProgram):
    """pyrender's ``mesh.frag`` with its three light loops bounded by constants
    (``for (int i = 0; i < n_point_lights; i++)`` -> ``i < 2``): llvmpipe unrolls
    them instead of running a dynamic loop over SIMD lanes -- the same arithmetic,
    the same pixels, half the fragment cost on the museum story."""

    def __init__(self, *a, light_counts: tuple[int, ...], rooms: bool = False, **kw):
        self.light_counts = light_counts
        self.rooms = bool(rooms)
        self.has_rooms = False  # True once mesh.frag was compiled with its rooms
        self.fast_brdf = False  # True once compiled with _FAST_BRDF
        super().__init__(*a, **kw)

    def _load(self, shader_filename):
        text = super()._load(shader_filename)
        if os.path.basename(shader_filename) == "mesh.frag":
            for name, n in zip(_LIGHT_LOOPS, self.light_counts):
                loop = f"i < {name};"
                if loop not in text:  # not the shader of pyrender 0.1.45: keep it dynamic
                    return super()._load(shader_filename)
                text = text.replace(loop, f"i < {int(n)};")
            text = _with_fast_brdf(text)
            self.fast_brdf = "one division" in text
            if self.rooms:
                text = _with_rooms(text, self.light_counts)
                self.has_rooms = "in_room(" in text
        return text


# pyrender 0.1.45's compute_brdf (mesh.frag), the lines it must hold to be replaced
_BRDF_LINES = ("vec3 F = specular_reflection(info);", "float G = geometric_occlusion(info);",
               "float D = microfacet_distribution(info);",
               "vec3 diffuse_contrib = (1.0 - F) * c_diff / PI;",
               "vec3 spec_contrib = F * G * D / (4.0 * nl * nv + 0.001);",
               "vec3 color = nl * radiance * (diffuse_contrib + spec_contrib);")
_FAST_BRDF = """vec3 compute_brdf(vec3 n, vec3 v, vec3 l,
                  float roughness, float metalness,
                  vec3 f0, vec3 c_diff, vec3 albedo,
                  vec3 radiance)
{
    // pyrender's BRDF, the same terms evaluated with one division and no pow:
    // F = f0 + (1 - f0) (1 - v.h)^5 (Schlick), G = g1 g2 (Smith, k = (r + 1)^2 / 8),
    // D = a2 / (pi d^2) (GGX, a = r^2), spec = F G D / (4 nl nv + 0.001)
    vec3 h = normalize(l + v);
    float nl = clamp(dot(n, l), 0.001, 1.0);
    float nv = clamp(abs(dot(n, v)), 0.001, 1.0);
    float nh = clamp(dot(n, h), 0.0, 1.0);
    float vh = clamp(dot(v, h), 0.0, 1.0);
    float x = clamp(1.0 - vh, 0.0, 1.0);
    float x2 = x * x;
    vec3 F = f0 + (1.0 - f0) * (x2 * x2 * x);
    float r = roughness + 1.0;
    float k = r * r / 8.0;
    float a = roughness * roughness;
    float a2 = a * a;
    float d = nh * nh * (a2 - 1.0) + 1.0;
    float gd = (nv * nl * a2) / ((nv * (1.0 - k) + k) * (nl * (1.0 - k) + k)
                                 * PI * d * d * (4.0 * nl * nv + 0.001));
    return nl * radiance * ((1.0 - F) * c_diff / PI + F * gd);
}

"""


def _with_fast_brdf(text: str) -> str:
    """``mesh.frag`` with pyrender's ``compute_brdf`` (Cook-Torrance: Schlick's
    Fresnel with ``pow(x, 5.0)``, Smith's G, GGX's D: four divisions and a pow per
    light and fragment, llvmpipe computing pow as exp2(log2)) replaced by the same
    formula evaluated with one division and multiplications: the same picture to
    rounding (``tests/test_director_render.py`` compares), ~10% less CPU per grocery
    frame.  Unchanged when the text is not pyrender 0.1.45's."""
    start, end = text.find("vec3 compute_brdf("), text.find("float texture2DCompare(")
    if start < 0 or end < start or not all(ln in text[start:end] for ln in _BRDF_LINES):
        return text
    return text[:start] + _FAST_BRDF + text[end:]


def _with_rooms(text: str, counts: tuple[int, ...]) -> str:
    """``mesh.frag`` with every light's radiance multiplied by ``in_room(lo, hi)`` of
    its room box (uniform arrays beside the lights'); unchanged when the text is not
    pyrender 0.1.45's (the caller then knows: no ``in_room`` in it)."""
    lines = [f"vec3 radiance = attenuation * {a}[i].color;" for a in _LIGHT_ARRAYS]
    if text.count("void main()") != 1 or not all(ln in text for ln in lines):
        return text
    for ln, a in zip(lines, _LIGHT_ARRAYS):
        kind = a.split("_")[0]
        text = text.replace(ln, ln[:-1] + f" * in_room({kind}_room_lo[i], {kind}_room_hi[i]);")
    n_d, n_s, n_p = (max(1, int(n)) for n in counts)  # (directional, spot, point)
    return text.replace("void main()", _ROOM_FUNCTION.strip("\n").format(d=n_d, p=n_p, s=n_s))


class _LeanProgramCache(ShaderProgramCache):
    """pyrender's program cache; while ``light_counts`` is set (the lean pass),
    ``mesh.frag`` programs are specialised to those light counts."""

    light_counts: tuple[int, ...] | None = None
    rooms = False  # the lights have room boxes: mesh.frag masks each light by its box

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None,
                    defines=None):
        if self.light_counts is None or fragment_shader != "mesh.frag":
            return super().get_program(vertex_shader, fragment_shader, geometry_shader,
                                       defines)
        defines = dict(defines or {})
        key = ("lean", OpenGL.contextdata.getContext(), vertex_shader, geometry_shader,
               self.light_counts, tuple(sorted(defines.items())), self.rooms)
        prog = self._program_cache.get(key)
        if prog is None:
            path = os.path.join
            prog = self._program_cache[key] = _LightCountProgram(
                vertex_shader=path(self.shader_dir, vertex_shader),
                fragment_shader=path(self.shader_dir, fragment_shader),
                geometry_shader=(None if geometry_shader is None
                                 else path(self.shader_dir, geometry_shader)),
                defines=defines, light_counts=self.light_counts, rooms=self.rooms)
        return prog
_RAW_GL = None


def _raw_gl():
    """The GL entry points of the lean pass's inner loop as plain ctypes functions
    of the platform's GL library (fresh function objects: PyOpenGL's own, with their
    argument conversion and per-call ``glGetError``, are untouched); the pass checks
    ``glGetError`` once per frame instead."""
    global _RAW_GL
    if _RAW_GL is None:
        import types
        from ctypes import c_float, c_int, c_ubyte, c_uint, c_void_p

        lib = OpenGL.platform.PLATFORM.GL

        def fn(name, *argtypes):
            f = lib[name]
            f.argtypes, f.restype = list(argtypes), None
            return f

        ufv = {k: fn(f"glUniform{k}fv", c_int, c_int, c_void_p) for k in (1, 2, 3, 4)}
        _RAW_GL = types.SimpleNamespace(
            umat4=fn("glUniformMatrix4fv", c_int, c_int, c_ubyte, c_void_p),
            u1f=fn("glUniform1f", c_int, c_float), u1i=fn("glUniform1i", c_int, c_int),
            ufv=ufv,
            bind_vao=fn("glBindVertexArray", c_uint),
            draw_elements=fn("glDrawElementsInstanced", c_uint, c_int, c_uint, c_void_p,
                             c_int),
            draw_arrays=fn("glDrawArraysInstanced", c_uint, c_int, c_int, c_int))
    return _RAW_GL




class LeanPyrenderer(_PyRenderer):
    """pyrender 0.1.45's renderer with a single-sample (or ``samples``-sample)
    framebuffer, colour-only readback and a lean colour pass (module docstring)."""

    # pyrender's framebuffer handles, set by its __init__ and by the methods below
    _main_fb: Any
    _main_fb_dims: Any

    def __init__(self, width: int, height: int, samples: int = 0):
        super().__init__(width, height)
        self.samples = int(samples)
        self.read_depth = True  # set per render by director's Renderer
        self.lean = True  # False: pyrender's own _forward_pass (checked equal in tests)
        self._locs: dict[int, dict[str, int]] = {}
        self._pixels: np.ndarray | None = None
        self._program_cache = _LeanProgramCache()
        self._prim_programs: dict[tuple, ShaderProgram] = {}  # (prim, light counts)
        self._spheres: dict[int, tuple[float, float, float, float]] = {}
        self._mat_uniforms: dict[int, tuple[object, int, list]] = {}
        self._drawn: list = []  # (node, pose) the last lean pass drew, in order
        # light node -> (lo, hi) of the box it lights (director's Renderer fills it)
        self.light_rooms: dict = {}
        self._lights_used: list = []  # light nodes the last lean pass lit with

    def delete(self):
        super().delete()
        self._locs.clear()  # program ids may be reused by a later context
        self._prim_programs.clear()

    # -- framebuffers (pyrender: 4x multisampled + a resolve target, always) ----------
    def _configure_main_framebuffer(self):
        dims = (self.viewport_width, self.viewport_height)
        if self._main_fb is not None and self._main_fb_dims != dims:
            self._delete_main_framebuffer()
        if self._main_fb is not None:
            return
        w, h = dims

        def storage(fmt, samples):
            rb = gl.glGenRenderbuffers(1)
            gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, rb)
            if samples:
                gl.glRenderbufferStorageMultisample(gl.GL_RENDERBUFFER, samples, fmt, w, h)
            else:
                gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, fmt, w, h)
            return rb

        def framebuffer(cb, db):
            fb = gl.glGenFramebuffers(1)
            gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, fb)
            gl.glFramebufferRenderbuffer(gl.GL_DRAW_FRAMEBUFFER, gl.GL_COLOR_ATTACHMENT0,
                                         gl.GL_RENDERBUFFER, cb)
            gl.glFramebufferRenderbuffer(gl.GL_DRAW_FRAMEBUFFER, gl.GL_DEPTH_ATTACHMENT,
                                         gl.GL_RENDERBUFFER, db)
            return fb

        self._main_cb = storage(gl.GL_RGBA8, 0)
        self._main_db = storage(gl.GL_DEPTH_COMPONENT24, 0)
        self._main_fb = framebuffer(self._main_cb, self._main_db)
        if self.samples:  # draw multisampled, resolve into _main_fb when reading
            self._main_cb_ms = storage(gl.GL_RGBA8, self.samples)
            self._main_db_ms = storage(gl.GL_DEPTH_COMPONENT24, self.samples)
            self._main_fb_ms = framebuffer(self._main_cb_ms, self._main_db_ms)
        else:  # pyrender draws into _main_fb_ms: the same single-sample framebuffer
            self._main_fb_ms, self._main_cb_ms, self._main_db_ms = self._main_fb, None, None
        self._main_fb_dims = dims
        self._pixels = None

    def _delete_main_framebuffer(self):
        fbs = sorted({f for f in (self._main_fb, self._main_fb_ms) if f is not None})
        rbs = [b for b in (self._main_cb, self._main_db, self._main_cb_ms, self._main_db_ms)
               if b is not None]
        if fbs:
            gl.glDeleteFramebuffers(len(fbs), fbs)
        if rbs:
            gl.glDeleteRenderbuffers(len(rbs), rbs)
        self._main_fb = self._main_cb = self._main_db = None
        self._main_fb_ms = self._main_cb_ms = self._main_db_ms = None
        self._main_fb_dims = (None, None)
        self._pixels = None

    def _read_main_framebuffer(self, scene, flags):
        """(colour, depth or None), or the depth alone with DEPTH_ONLY; depth is Z in
        metres (pyrender's linearisation), 0 where nothing was drawn."""
        w, h = self._main_fb_dims
        want_depth = self.read_depth or bool(flags & RenderFlags.DEPTH_ONLY)
        if self._main_fb_ms != self._main_fb:  # resolve the multisampled buffers
            gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._main_fb_ms)
            gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self._main_fb)
            gl.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.GL_COLOR_BUFFER_BIT, gl.GL_LINEAR)
            if want_depth:
                gl.glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.GL_DEPTH_BUFFER_BIT,
                                     gl.GL_NEAREST)
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._main_fb)
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
        depth = None
        if want_depth:
            z = np.empty((h, w), np.float32)
            gl.glReadPixels(0, 0, w, h, gl.GL_DEPTH_COMPONENT, gl.GL_FLOAT, z.ctypes.data)
            z = z[::-1]
            cam = scene.main_camera_node.camera
            n, f = cam.znear, cam.zfar
            seen = z != 1.0
            ndc = 2.0 * z[seen] - 1.0
            depth = np.zeros((h, w), np.float32)
            if f is None:
                depth[seen] = 2.0 * n / (1.0 - ndc)
            else:
                depth[seen] = 2.0 * n * f / (f + n - ndc * (f - n))
            if flags & RenderFlags.DEPTH_ONLY:
                return depth
        ch = 4 if flags & RenderFlags.RGBA else 3
        if self._pixels is None or self._pixels.shape != (h, w, ch):
            self._pixels = np.empty((h, w, ch), np.uint8)
        gl.glReadPixels(0, 0, w, h, gl.GL_RGBA if ch == 4 else gl.GL_RGB, gl.GL_UNSIGNED_BYTE,
                        self._pixels.ctypes.data)
        return self._pixels[::-1].copy(), depth

    # -- the lean colour pass ----------------------------------------------------------
    def _set(self, program, name: str, value) -> None:
        """``ShaderProgram.set_uniform`` with the location cached and the GL entry
        points called directly (``_raw_gl``; same conversions: float32 vectors and
        matrices, the latter transposed; unknown uniforms and None are skipped, as
        pyrender does)."""
        locs = self._locs.setdefault(program._program_id, {})
        loc = locs.get(name)
        if loc is None:
            loc = locs[name] = int(gl.glGetUniformLocation(program._program_id, name))
        if loc < 0 or value is None:
            return
        raw = _raw_gl()
        if isinstance(value, np.ndarray):
            v = np.ascontiguousarray(value, dtype=np.float32)
            if v.ndim == 2:
                raw.umat4(loc, 1, 1, v.ctypes.data)
            else:
                raw.ufv[v.shape[0]](loc, 1, v.ctypes.data)
        elif isinstance(value, float):
            raw.u1f(loc, value)
        elif isinstance(value, int):
            raw.u1i(loc, int(value))

    def _lit_by(self, scene, planes, cam_pos=None) -> list:
        """The light nodes that may light something in view.  A light with a room box
        lights nothing outside it (its shader term is masked to the box), so it is
        dropped -- the same pixels, one light loop fewer per fragment -- when its box
        lies wholly outside one of the view frustum's planes, or when the camera is
        inside a room (the box of another light) that the light's room neither is
        nor touches: rooms are closed, but for openings into the rooms they touch
        (a doorway), so a room two walls away is hidden.  Lights without a room are
        all kept."""
        rooms = self.light_rooms
        here = [] if cam_pos is None else [
            (lo, hi) for lo, hi in {(tuple(lo), tuple(hi)) for lo, hi in rooms.values()}
            if all(a <= c <= b for a, c, b in zip(lo, cam_pos, hi))]
        kept = []
        for node in scene.light_nodes:
            room = rooms.get(node)
            if room is not None:
                lo, hi = room
                # the box's corner farthest along each plane's normal (the p-vertex)
                far = np.where(planes[:, :3] >= 0.0, hi, lo)
                if ((far * planes[:, :3]).sum(axis=1) + planes[:, 3] < 0.0).any():
                    continue
                if here and not any((lo <= np.add(c_hi, 1e-6)).all()
                                    and (np.subtract(c_lo, 1e-6) <= hi).all()
                                    for c_lo, c_hi in here):
                    continue
            kept.append(node)
        return kept

    def _light_uniforms(self, scene, planes=None, cam_pos=None
                        ) -> list[tuple[str, object]] | None:
        """The lighting uniforms of ``_bind_lighting`` (no shadows) for the lights
        that may light something in view (:meth:`_lit_by`; all without ``planes``),
        their room boxes when the scene's lights have rooms, or None when a light
        type has more lights than the shader takes (pyrender then picks the nearest
        per object: left to pyrender)."""
        mx = self._compute_max_n_lights(RenderFlags.NONE)
        nodes = (list(scene.light_nodes) if planes is None
                 else self._lit_by(scene, planes, cam_pos))
        n_d = sum(isinstance(n.light, DirectionalLight) for n in nodes)
        n_s = sum(isinstance(n.light, SpotLight) for n in nodes)
        n_p = sum(isinstance(n.light, PointLight) for n in nodes)
        if n_d > mx[0] or n_s > mx[1] or n_p > mx[2]:
            return None
        self._lights_used = nodes
        out: list[tuple[str, object]] = [
            ("ambient_light", scene.ambient_light), ("n_directional_lights", n_d),
            ("n_spot_lights", n_s), ("n_point_lights", n_p)]
        count = {"p": 0, "s": 0, "d": 0}
        rooms = self.light_rooms if self._program_cache.rooms else None
        for node in nodes:
            light, pose = node.light, scene.get_pose(node)
            position, direction = pose[:3, 3], -pose[:3, 2]
            if isinstance(light, PointLight):
                b = f"point_lights[{count['p']}]."
                count["p"] += 1
                out.append((b + "position", position))
            elif isinstance(light, SpotLight):
                b = f"spot_lights[{count['s']}]."
                count["s"] += 1
                las = 1.0 / max(0.001, np.cos(light.innerConeAngle)
                                - np.cos(light.outerConeAngle))
                out += [(b + "direction", direction), (b + "position", position),
                        (b + "light_angle_scale", float(las)),
                        (b + "light_angle_offset", float(-np.cos(light.outerConeAngle) * las))]
            else:
                assert isinstance(light, DirectionalLight)
                b = f"directional_lights[{count['d']}]."
                count["d"] += 1
                out.append((b + "direction", direction))
            out += [(b + "color", light.color), (b + "intensity", float(light.intensity))]
            if rooms is not None:
                lo, hi = rooms.get(node, _NO_ROOM)
                kind, k = b.split("_lights[")  # "point", "0]."
                out += [(f"{kind}_room_lo[{k[:-1]}", np.array(lo, np.float32)),
                        (f"{kind}_room_hi[{k[:-1]}", np.array(hi, np.float32))]
        return out

    @property
    def lights_used(self) -> list[str]:
        """Names of the lights the last lean pass lit with (those that may light
        something in view)."""
        return sorted(n.name for n in self._lights_used)

    @staticmethod
    def _frustum_planes(V, P) -> np.ndarray:
        """The six planes (n, d) of the view frustum, n pointing inward and of unit
        length (Gribb & Hartmann's extraction from ``P V``): n.x + d >= 0 inside."""
        M = P @ V
        planes = np.vstack([M[3] + M[0], M[3] - M[0], M[3] + M[1], M[3] - M[1],
                            M[3] + M[2], M[3] - M[2]])
        return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)

    def _forward_pass(self, scene, flags, seg_node_map=None):
        if not self.lean or flags & ~_LEAN_FLAGS:
            return super()._forward_pass(scene, flags, seg_node_map)
        V, P = self._get_camera_matrices(scene)
        planes = self._frustum_planes(V, P)
        self._program_cache.rooms = any(n in self.light_rooms for n in scene.light_nodes)
        try:
            cam_pos = scene.get_pose(scene.main_camera_node)[:3, 3]
            lights = self._light_uniforms(scene, planes, cam_pos)
            if lights is None:
                return super()._forward_pass(scene, flags, seg_node_map)
            self._configure_forward_pass_viewport(flags)
            gl.glClearColor(*scene.bg_color)
            gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
            gl.glEnable(gl.GL_MULTISAMPLE)
            gl.glEnable(gl.GL_BLEND)
            gl.glDisable(gl.GL_PROGRAM_POINT_SIZE)
            gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_FILL)
            counts = {name: value for name, value in lights[1:4]}
            self._program_cache.light_counts = tuple(cast(int, counts[n]) for n in _LIGHT_LOOPS)
            return self._lean_pass(scene, flags, V, P, planes, cam_pos, lights)
        finally:
            self._program_cache.light_counts = None
            self._program_cache.rooms = False

    def _lean_nodes(self, scene, planes, cam_pos) -> list:
        """(node, pose) of the visible mesh nodes inside the view frustum, in drawing
        order: opaque nodes nearest first (llvmpipe's early depth test then skips the
        shading of hidden fragments; pyrender draws them farthest first), then the
        transparent ones farthest first (as pyrender, for blending).  A node is culled
        when its bounding sphere lies wholly outside one of the six frustum planes
        (Gribb & Hartmann's plane extraction from ``P V``); instanced meshes are
        always drawn (their bounds ignore the instances' rotations)."""
        nodes, poses = [], []
        paths = scene._path_cache
        for node in scene.mesh_nodes:
            if node.mesh.is_visible:
                nodes.append(node)
                path, m = paths.get(node), node._matrix
                if path is not None and len(path) == 2 and m is not None:
                    poses.append(m)  # a child of the root: its pose is its matrix
                else:
                    poses.append(scene.get_pose(node))
        if not nodes:
            return []
        Ps = np.array(poses)
        spheres = self._spheres
        cr = np.array([spheres.get(id(n.mesh)) or self._sphere(n.mesh) for n in nodes])
        R = Ps[:, :3, :3]
        centre = np.einsum("nij,nj->ni", R, cr[:, :3]) + Ps[:, :3, 3]
        radius = cr[:, 3] * np.sqrt((R * R).sum(axis=1).max(axis=1))
        dist = centre @ planes[:, :3].T + planes[:, 3]
        inside = (dist >= -radius[:, None]).all(axis=1) | np.isinf(radius)
        d_cam = np.linalg.norm(centre - cam_pos, axis=1)
        solid, trans = [], []
        for k in np.flatnonzero(inside):
            node = nodes[k]
            (trans if node.mesh.is_transparent else solid).append((d_cam[k], k))
        solid.sort()
        trans.sort(reverse=True)
        return [(nodes[k], Ps[k]) for _, k in solid + trans]

    @property
    def drawn(self) -> list[str]:
        """Names of the nodes the last lean pass drew, in drawing order."""
        return [n.name for n, _ in self._drawn]

    @property
    def primitive_programs(self) -> tuple[_LightCountProgram, ...]:
        """The ``mesh.frag`` programs the lean pass has compiled (one per primitive
        kind and set of light counts), in compile order -- a read-only view: each
        one's ``fast_brdf`` / ``has_rooms`` say how it was built; ``len()`` is the
        number compiled."""
        return tuple(self._prim_programs.values())

    def _sphere(self, mesh) -> tuple[float, float, float, float]:
        """The bounding sphere (centre, radius) of a mesh in its own frame, cached;
        radius inf for instanced meshes (never culled)."""
        # (pyrender's ``Mesh.bounds`` uses ``np.infty``, gone in numpy 2)
        lo = np.min([p.positions.min(axis=0) for p in mesh.primitives], axis=0)
        hi = np.max([p.positions.max(axis=0) for p in mesh.primitives], axis=0)
        c = 0.5 * (lo + hi)
        r = float(np.linalg.norm(hi - lo)) * 0.5
        if any(p.poses is not None for p in mesh.primitives):
            r = float("inf")
        sph = (float(c[0]), float(c[1]), float(c[2]), r)
        self._spheres[id(mesh)] = sph
        return sph

    def _lean_pass(self, scene, flags, V, P, planes, cam_pos, lights):
        ready: set[int] = set()  # programs whose camera and light uniforms are set
        program = None
        state: dict[str, object] = {}
        raw = _raw_gl()
        light_counts = (self._program_cache.light_counts, self._program_cache.rooms)
        drawn = self._lean_nodes(scene, planes, cam_pos)
        self._drawn = drawn
        for node, pose in drawn:
            m32 = np.ascontiguousarray(pose, dtype=np.float32)
            for prim in node.mesh.primitives:
                key = (id(prim), light_counts)
                prog = self._prim_programs.get(key)
                if prog is None:
                    prog = self._prim_programs[key] = self._get_primitive_program(
                        prim, flags, ProgramFlags.USE_MATERIAL)
                if prog is not program:
                    prog._bind()
                    program = prog
                pid = prog._program_id
                if pid not in ready:
                    ready.add(pid)
                    self._set(prog, "V", V)
                    self._set(prog, "P", P)
                    self._set(prog, "cam_pos", cam_pos)
                    for name, value in lights:
                        self._set(prog, name, value)
                    state[pid] = None  # the material last set on this program
                if self._material_uniforms(prim.material)[0]:  # textured: general path
                    self._draw(prim, pose, prog, state)
                    self._reset_active_textures()
                    state[pid] = None
                    continue
                self._draw_plain(raw, prim, m32, prog, state)
        raw.bind_vao(0)  # the plain draws leave their vertex array bound
        if program is not None:
            program._unbind()
        gl.glFlush()
        err = gl.glGetError()  # the raw calls are checked once per frame
        if err:
            raise OpenGL.error.GLError(err, "lean colour pass")
        return self._read_main_framebuffer(scene, flags)

    def _draw_plain(self, raw, prim, m32, program, state) -> None:
        """``_draw`` of an untextured primitive through the GL entry points directly
        (``_raw_gl``; PyOpenGL's wrappers cost ~20 us a call): the model matrix, the
        material's uniforms only when they differ from the last ones set on this
        program (uniforms persist per program), GL state on change, one draw."""
        pid = program._program_id
        locs = self._locs.setdefault(pid, {})
        loc = locs.get("M")
        if loc is None:
            loc = locs["M"] = int(gl.glGetUniformLocation(pid, "M"))
        if loc >= 0:
            raw.umat4(loc, 1, 1, m32.ctypes.data)
        mat = prim.material
        if state.get(pid) is not mat:
            state[pid] = mat
            for name, value in self._material_uniforms(mat)[1]:
                loc = locs.get(name)
                if loc is None:
                    loc = locs[name] = int(gl.glGetUniformLocation(pid, name))
                if loc < 0 or value is None:
                    continue
                if isinstance(value, np.ndarray):
                    raw.ufv[value.shape[0]](loc, 1, value.ctypes.data)
                else:
                    raw.u1f(loc, value)
        self._gl_state(mat, prim, state)
        raw.bind_vao(prim._vaid)
        n = 1 if prim.poses is None else len(prim.poses)
        if prim.indices is not None:
            raw.draw_elements(prim.mode, prim.indices.size, gl.GL_UNSIGNED_INT, None, n)
        else:
            raw.draw_arrays(prim.mode, 0, len(prim.positions), n)

    def _gl_state(self, mat, prim, state: dict) -> None:
        """Blending, polygon mode, face culling and point size for a primitive, set
        only when they change (``state`` holds the current ones)."""
        blend = mat.alphaMode == "BLEND"
        if state.get("blend") is not blend:
            state["blend"] = blend
            if blend:
                gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
            else:
                gl.glBlendFunc(gl.GL_ONE, gl.GL_ZERO)
        wire = bool(mat.wireframe)
        if state.get("wire", False) is not wire:
            state["wire"] = wire
            gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_LINE if wire else gl.GL_FILL)
        cull = not mat.doubleSided
        if state.get("cull") is not cull:
            state["cull"] = cull
            if cull:
                gl.glEnable(gl.GL_CULL_FACE)
                gl.glCullFace(gl.GL_BACK)
            else:
                gl.glDisable(gl.GL_CULL_FACE)
        points = prim.mode == GLTF.POINTS
        if state.get("points", False) is not points:
            state["points"] = points
            if points:
                gl.glEnable(gl.GL_PROGRAM_POINT_SIZE)
                gl.glPointSize(self.point_size)
            else:
                gl.glDisable(gl.GL_PROGRAM_POINT_SIZE)

    def _material_uniforms(self, mat) -> tuple[int, list[tuple[str, object]]]:
        """(texture flags, uniforms) of a material as ``_draw`` sets them, converted
        once (float32 vectors, Python floats) and cached per material object (pyrender
        recomputes ``tex_flags`` at every access)."""
        got = self._mat_uniforms.get(id(mat))
        if got is not None and got[0] is mat:
            return got[1:]

        def conv(v):
            if v is None:
                return None
            if isinstance(v, np.ndarray):
                return np.ascontiguousarray(v, dtype=np.float32)
            return float(v)

        if isinstance(mat, MetallicRoughnessMaterial):
            names = (("material.base_color_factor", mat.baseColorFactor),
                     ("material.metallic_factor", mat.metallicFactor),
                     ("material.roughness_factor", mat.roughnessFactor))
        else:
            names = (("material.diffuse_factor", mat.diffuseFactor),
                     ("material.specular_factor", mat.specularFactor),
                     ("material.glossiness_factor", mat.glossinessFactor))
        out = [("material.emissive_factor", conv(mat.emissiveFactor))]
        out += [(n, conv(v)) for n, v in names]
        self._mat_uniforms[id(mat)] = (mat, int(mat.tex_flags), out)
        return int(mat.tex_flags), out

    def _draw(self, prim, pose, program, state) -> None:
        """``_bind_and_draw_primitive`` for the colour pass, GL state set on change."""
        self._set(program, "M", pose)
        prim._bind()
        mat = prim.material
        tf = mat.tex_flags
        for flag, attr, uniform in (
                (TexFlags.NORMAL, "normalTexture", "normal_texture"),
                (TexFlags.OCCLUSION, "occlusionTexture", "occlusion_texture"),
                (TexFlags.EMISSIVE, "emissiveTexture", "emissive_texture"),
                (TexFlags.BASE_COLOR, "baseColorTexture", "base_color_texture"),
                (TexFlags.METALLIC_ROUGHNESS, "metallicRoughnessTexture",
                 "metallic_roughness_texture"),
                (TexFlags.DIFFUSE, "diffuseTexture", "diffuse_texture"),
                (TexFlags.SPECULAR_GLOSSINESS, "specularGlossinessTexture",
                 "specular_glossiness_texture")):
            if tf & flag:
                self._bind_texture(getattr(mat, attr), "material." + uniform, program)
        self._set(program, "material.emissive_factor", mat.emissiveFactor)
        if isinstance(mat, MetallicRoughnessMaterial):
            self._set(program, "material.base_color_factor", mat.baseColorFactor)
            self._set(program, "material.metallic_factor", mat.metallicFactor)
            self._set(program, "material.roughness_factor", mat.roughnessFactor)
        else:
            self._set(program, "material.diffuse_factor", mat.diffuseFactor)
            self._set(program, "material.specular_factor", mat.specularFactor)
            self._set(program, "material.glossiness_factor", mat.glossinessFactor)
        self._gl_state(mat, prim, state)
        n = 1 if prim.poses is None else len(prim.poses)
        if prim.indices is not None:
            gl.glDrawElementsInstanced(prim.mode, prim.indices.size, gl.GL_UNSIGNED_INT,
                                       ctypes.c_void_p(0), n)
        else:
            gl.glDrawArraysInstanced(prim.mode, 0, len(prim.positions), n)
        prim._unbind()


class Renderer:
    """The offscreen renderer of one world (see the module docstring)."""

    def __init__(self, world: World, width: int = 640, height: int = 360,
                 shadows: bool = False, msaa: int = 0, lean: bool = True):
        """``msaa``: samples per pixel of the lean renderer (0 = none); ``lean=False``
        keeps pyrender's own renderer (4x MSAA, depth always read back): the peer of
        ``tools/bench/engine_bench.py``."""
        if msaa not in (0, 2, 4, 8):
            raise ValueError(f"msaa must be 0, 2, 4 or 8 samples, got {msaa!r}")
        self.world = world
        self.shadows = bool(shadows)
        self.msaa = int(msaa)
        self.lean = bool(lean)
        self.scene = pyrender.Scene(bg_color=(*world.background[:3], 1.0),
                                    ambient_light=world.ambient[:3])
        self.object_nodes: dict[str, pyrender.Node] = {}
        self.light_nodes: dict[str, pyrender.Node] = {}
        self._seg_map: dict[pyrender.Node, tuple[int, int, int]] = {}
        self._light_rooms: dict[pyrender.Node, tuple[np.ndarray, np.ndarray]] = {}
        self._cam = pyrender.PerspectiveCamera(yfov=1.0, znear=0.05, zfar=200.0)
        self._cam_node = self.scene.add(self._cam, name="__camera__")
        self._top = pyrender.OrthographicCamera(xmag=1.0, ymag=1.0, znear=0.01, zfar=500.0)
        self._top_node = self.scene.add(self._top, name="__top__")
        self.sync()
        self._offscreen = pyrender.OffscreenRenderer(width, height)
        if self.lean:  # swap pyrender's renderer for ours (nothing is in its context yet)
            off = self._offscreen
            off._platform.make_current()
            off._renderer.delete()
            off._renderer = LeanPyrenderer(width, height, samples=self.msaa)
            off._renderer.light_rooms = self._light_rooms  # the same dict, kept filled
            off._platform.make_uncurrent()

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
            if isinstance(obj.shape, MeshShape) and tm.visual.kind == "vertex":
                # a mesh's own vertex colours are kept (times the object's colour):
                # pyrender drops them when a material is given
                vc = np.asarray(tm.visual.vertex_colors, dtype=np.float32)[:, :3] / 255.0
                for prim in mesh.primitives:
                    prim.color_0 = vc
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
        node = self.scene.add(light, name=li.name, pose=li.pose @ CV_TO_GL)
        self.light_nodes[li.name] = node
        if getattr(li, "room", None) is not None:
            self._light_rooms[node] = (np.asarray(li.room[0], float),
                                       np.asarray(li.room[1], float))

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
               height: int | None = None, depth: bool = True
               ) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB (H, W, 3) uint8 and depth (H, W) float32 (Z along the optical axis,
        0 where nothing is seen) from a camera; size defaults to the camera's.
        ``depth=False`` (film frames) skips reading the depth back: (rgb, None)."""
        self._aim(camera, width, height)
        return self._render(self._flags(), depth)

    def render_reference(self, camera: str | Camera, width: int | None = None,
                         height: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The same frame as :meth:`render` (colour and depth), drawn by pyrender's own
        forward pass into the same framebuffer: the reference the lean pass is
        checked against (``tests/test_director_render.py``).  Without the lean
        renderer it is :meth:`render`."""
        gl_renderer = self._offscreen._renderer
        if not isinstance(gl_renderer, LeanPyrenderer):
            return self.render(camera, width, height)
        gl_renderer.lean = False
        try:
            return self.render(camera, width, height)
        finally:
            gl_renderer.lean = True

    @property
    def lean_pass(self) -> LeanPyrenderer | None:
        """The lean renderer (``None`` with ``lean=False`` or once closed): what its
        last pass drew (``drawn``), lit with (``lights_used``) and the programs it
        compiled (``primitive_programs``) -- read-only views, for checks and tests."""
        gl = self._offscreen._renderer if self._offscreen is not None else None
        return gl if isinstance(gl, LeanPyrenderer) else None

    def light_count_programs(self) -> list[tuple[int, int, int]]:
        """The (directional, point, spot) light counts the lean pass has compiled
        ``mesh.frag`` for (one program per set of counts, constant loop bounds)."""
        cache = getattr(self._offscreen._renderer, "_program_cache", None)
        keys = getattr(cache, "_program_cache", {})
        return sorted({k[4] for k in keys if isinstance(k, tuple) and k and k[0] == "lean"})

    def _render(self, flags: int, depth: bool = False, seg_node_map=None):
        self._offscreen._renderer.read_depth = bool(depth)  # pyrender's own ignores it
        color, z = self._offscreen.render(self.scene, flags=flags, seg_node_map=seg_node_map)
        return color, (z if depth else None)

    def item_buffer(self, camera: str | Camera, width: int | None = None,
                    height: int | None = None) -> np.ndarray:
        """(H, W) int32 ids of the objects seen by a camera (0 = background)."""
        self._aim(camera, width, height)
        color, _ = self._render(pyrender.RenderFlags.SEG, seg_node_map=self._seg_map)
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
        color, _ = self._render(self._flags())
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


# --------------------------------------------------------------------------- a world's views


def renderer_of(world: World) -> Renderer:
    """The one offscreen renderer of ``world`` (created on first use, attached to the
    world: ``world.close()`` frees it)."""
    r = world.attached.get("renderer")
    if r is None:
        r = world.attach("renderer", Renderer(world))
    return r


def set_renderer(world: World, renderer: Renderer) -> Renderer:
    """Make ``renderer`` (e.g. ``Renderer(world, msaa=4)``) the one of ``world``; the
    previous one is closed."""
    old = world.attached.get("renderer")
    if old is not None and old is not renderer:
        old.close()
    return world.attach("renderer", renderer)


def render(world: World, camera: str | Camera, width: int | None = None,
           height: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """RGB (H, W, 3) uint8 and depth (H, W) float32 (0 = nothing) seen by a camera."""
    return renderer_of(world).render(camera, width, height)


def item_buffer(world: World, camera: str | Camera, width: int | None = None,
                height: int | None = None) -> np.ndarray:
    """(H, W) int32 object ids seen by a camera (0 = background)."""
    return renderer_of(world).item_buffer(camera, width, height)


def item_visibility(world: World, camera: str | Camera, width: int | None = None,
                    height: int | None = None) -> dict[str, int]:
    """Pixel count of every object visible in the camera's item buffer."""
    ids = item_buffer(world, camera, width, height)
    counts = np.bincount(ids.ravel())
    return {o.name: int(counts[o.id]) for o in world.objects.values()
            if o.id < len(counts) and counts[o.id] > 0}


def item_visibility_of(world: World, camera: str | Camera, name: str,
                       width: int | None = None, height: int | None = None) -> Visibility:
    """Visibility of ``name`` by item buffer: its pixels in the camera's item buffer
    over its pixels when every other object is hidden (two renders).  Counts are
    pixels; status as :meth:`director.world.World.visibility`."""
    if name not in world.objects:
        raise WorldError(f"no object named {name!r}")
    oid = world.objects[name].id
    seen = int((item_buffer(world, camera, width, height) == oid).sum())
    hidden = [o for o in world.objects.values() if o.name != name and o.visible]
    for o in hidden:
        o.visible = False
    try:
        alone = int((item_buffer(world, camera, width, height) == oid).sum())
    finally:
        for o in hidden:
            o.visible = True
    if alone == 0:
        status = "out_of_view"
    elif seen == alone:
        status = "visible"
    elif seen == 0:
        status = "occluded"
    else:
        status = "partly_occluded"
    return Visibility(seen / alone if alone else 0.0, alone, seen, alone, status)


def render_from(world: World, cMw: np.ndarray, fov: float = 60.0, width: int = 160,
                height: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """servo's render callback: RGB and depth seen from the pose ``cMw`` (the world
    frame in the camera frame, servo's convention)."""
    return render(world, Camera("__render_from__", inv(np.asarray(cMw, float)),
                                fov=fov, width=width, height=height))
