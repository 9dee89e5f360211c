"""Lights moved by behaviours: the light as a virtual camera (thesis §2.6.2, eq 2.29)."""

from __future__ import annotations

import numpy as np

from director.errors import AgentError
from director.shots.base import IMPOSSIBLE, Report
from director.world import Camera, World
from servo.features import Sphere
from servo.law import Servo, TaskStatus, VisualTask
from servo.se3 import exp_se3, inv


class LightTask:
    """A light moved by a behaviour to light a target for a camera (thesis §2.6.2,
    eq 2.29, Fig 2.22b): the light is a *virtual camera* whose primary task focuses on
    the target -- a sphere feature around the target's box (Annex B) held centred at
    the distance it had at the start, 3 constraints -- while
    :class:`~servo.secondary.lighting.LightLighting` runs in the null space (the 3
    rotations about the target): the light circles the target so that the image of
    the target seen by ``camera_fn()`` (the live camera) gets brighter
    (``criterion="luminance"``, eq 2.24) or more contrasted (``"contrast"``, eq
    2.25-2.28).

    Each step renders the target alone (the other objects hidden: without shadows
    they do not change its shading) from the camera, ``size`` pixels, with the light
    at its current pose: one render per tick with ``gradient="image"`` (the default,
    the camera-frame image gradient carried to the light frame by eq 2.29), 12 with
    ``"finite"``.  ``value`` is the criterion's value seen by the camera (mean
    intensity in [0, 1], or mean squared gradient).  Never done (the light keeps
    lighting while the camera or the target move); impossible when the target leaves
    the light's view (behind it).  The light's pose is world ``wMl`` (z = the
    direction it shines along, :mod:`director.world`); it moves by
    ``wMl <- wMl exp_se3(T, dt)`` like a camera."""

    kind = "light"

    def __init__(self, world: World, light: str, target: str, camera_fn, criterion: str,
                 size: tuple[int, int] = (64, 36), gradient: str = "image",
                 weight: float | None = None, gain: float = 1.0, v_max: float = 1.0,
                 w_max: float = 1.0):
        # the lighting criteria (scipy.ndimage) and the renderer are loaded by the first
        # light_target only: a run without one never imports them (start-up, issue 12 §2)
        from servo.secondary.lighting import LightLighting

        self.world, self.light, self.target = world, light, target
        self.camera_fn = camera_fn
        self.criterion = criterion
        self.size = size
        self.report = Report()
        self.twist = np.zeros(6)
        self.value = 0.0
        box = world.objects[target].aabb()
        self.centre = box.center.copy()
        self.radius = float(np.linalg.norm(box.hi - box.lo) / 2)
        li = world.lights[light]
        d = float(np.linalg.norm(self.centre - li.pose[:3, 3]))
        if d <= self.radius * 1.05:
            raise AgentError(f"light {light} is inside {target}'s bounding sphere: "
                             "it cannot be a virtual camera looking at it")
        s_star = Sphere([0.0, 0.0, d], self.radius).value(np.eye(4))
        task = VisualTask(Sphere(self.centre, self.radius), s_star, gain=gain,
                          precision=1e-3, margin=None, image=(2.0, 2.0))
        w = weight if weight is not None else (40.0 if criterion == "luminance" else 0.5)
        self.lighting = LightLighting(self.render, self._cMw, criterion, gradient=gradient,
                                      weight=w)
        self.servo = Servo(task, [(self.lighting, 1.0)], alpha=1.0, v_max=v_max, w_max=w_max)

    def _camera(self) -> Camera:
        cam = self.world.camera(self.camera_fn())
        w, h = self.size
        # same vertical field of view, reduced size (square pixels, same aspect if given)
        return Camera("__light_view__", cam.pose.copy(), fov=cam.fov, width=w, height=h)

    def _cMw(self, t):
        return inv(self.world.camera(self.camera_fn()).pose)

    def render(self, cMw: np.ndarray, lMw: np.ndarray):
        """The renderer of :mod:`servo.secondary.lighting`: intensity and depth of the
        target alone seen from ``cMw`` with the light at ``lMw``."""
        world = self.world
        li = world.lights[self.light]
        cam = self._camera()
        cam.pose = inv(cMw)
        saved_pose = li.pose
        hidden = [o for o in world.objects.values() if o.visible and o.name != self.target]
        for o in hidden:
            o.visible = False
        li.pose = inv(lMw)
        try:
            # render-only module, imported on the first render: a run without a
            # light_target never loads pyrender (start-up, issue 12 §2)
            from director.render import renderer_of

            rgb, depth = renderer_of(world).render(cam, cam.width, cam.height)
        finally:
            li.pose = saved_pose
            for o in hidden:
                o.visible = True
        from servo.secondary.lighting import View  # lazy: see LightTask.__init__

        f = cam.focal_px
        return View(rgb.astype(float).mean(axis=2) / 255.0, np.asarray(depth),
                          f, f, cam.width / 2, cam.height / 2)

    def measure(self) -> float:
        """The criterion seen by the camera now (mean intensity of the target, or its
        mean squared image gradient)."""
        from servo.secondary.lighting import criterion_cost  # lazy: see LightTask.__init__

        li = self.world.lights[self.light]
        return -criterion_cost(self.render(self._cMw(0.0), inv(li.pose)),
                               self.criterion)

    def step(self, t: float, dt: float) -> None:
        if self.report.status == IMPOSSIBLE:
            self.twist = np.zeros(6)
            return
        li = self.world.lights[self.light]
        lMw = inv(li.pose)
        res = self.servo.compute(lMw, t, cMw=lMw)
        self.report.error = res.error_norm
        if res.status is TaskStatus.IMPOSSIBLE or not np.all(np.isfinite(res.twist)):
            self.report.status = IMPOSSIBLE
            self.report.reason = res.reason or "non-finite light twist"
            self.twist = np.zeros(6)
            return
        self.twist = res.twist
        li.pose = li.pose @ exp_se3(res.twist, dt)
