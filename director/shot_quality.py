"""Shot-quality perception: every camera, every tick, live or not (issue 8, §4).

For each camera whose task names a subject (an actor, two actors, or an object), from
geometry only (no render, so it costs a few hundred microseconds a tick):

* ``visible`` -- the fraction of the subject's sample points the shot shows (those
  in the frame, and always the eyes or an object's centre: a close-up leaves the
  legs out by design) that are in the frame and not occluded.  An actor's points:
  eyes, chest, hips, knees, ankles (on the vertical through its pelvis); an
  object's: its box centre and four points of its middle cross (as the film
  report).  Occluders: the scene's solids (their boxes, one vectorised slab test
  for all rays, :func:`_rays_hit_boxes`) and the other actors (as spheres along
  their capsules, :func:`actor_spheres`);
* ``size`` -- the subject's on-screen height, a fraction of the frame height;
* ``error`` -- the framing error of the camera's task (its image error, as recorded);
* ``predicted`` -- **predicted occlusion**: is the subject's first point hidden by
  another actor 0.5 s ahead, every actor and the camera moved on at their current
  velocities (the constant-velocity prediction of the servo occlusion module,
  :mod:`servo.occlusion`, here on the actors' spheres).

Recorded as the signal ``CAM.quality`` = (visible, size, error, predicted) -- visible
-1 when the camera names no subject.  A shot that **becomes bad** -- visible below
:data:`BAD_VISIBLE` for :data:`BAD_HOLD_S` s -- raises the event
``bad_shot(camera, reason)`` once; it is re-armed when visible is back above
:data:`GOOD_VISIBLE` (hysteresis).  A behaviour adapts on it (``-> Other on
bad_shot``), as it does on a task's ``impossible``.
"""

from __future__ import annotations

import math

import numpy as np

BAD_VISIBLE = 0.5
GOOD_VISIBLE = 0.8
BAD_HOLD_S = 0.3
PREDICT_S = 0.5
PERIOD = 4  # ticks between two measures of one camera (0.16 s at dt = 0.04)
#: sample heights (m above the feet) of an actor's points below the eyes
BODY_HEIGHTS = (1.25, 0.9, 0.45, 0.08)


def _rays_hit_boxes(o: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray
                    ) -> np.ndarray:
    """For segments o[i] -> q[i] (n x 3) and boxes [lo[j], hi[j]] (m x 3): does
    segment i cross box j anywhere strictly between its ends?  (slab test,
    Kay & Kajiya; n x m at once).  Returns a boolean array of n."""
    if lo.shape[0] == 0 or o.shape[0] == 0:
        return np.zeros(o.shape[0], dtype=bool)
    d = q - o
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
    t1 = (lo[None, :, :] - o[:, None, :]) * inv[:, None, :]
    t2 = (hi[None, :, :] - o[:, None, :]) * inv[:, None, :]
    tmin = np.max(np.minimum(t1, t2), axis=2)
    tmax = np.min(np.maximum(t1, t2), axis=2)
    hit = (tmax >= np.maximum(tmin, 1e-3)) & (tmin <= 1.0 - 1e-3)
    return hit.any(axis=1)


def _rays_hit_spheres(eye: np.ndarray, pts: np.ndarray, centres: np.ndarray,
                      radii: np.ndarray) -> np.ndarray:
    """For segments eye -> pts[i] (n x 3) and spheres (m): does segment i pass within
    radius j of centre j?  (closest point of a segment to a point, clamped; n x m at
    once).  Returns an n x m boolean array."""
    D = pts - eye
    W = centres - eye
    dd = np.maximum(np.einsum("ij,ij->i", D, D), 1e-12)
    t = np.clip((D @ W.T) / dd[:, None], 0.0, 1.0)
    closest = t[..., None] * D[:, None, :] - W[None, :, :]
    return np.einsum("ijk,ijk->ij", closest, closest) < (radii * radii)[None, :]


def actor_spheres(feet: np.ndarray, head: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """An actor as occluding spheres (cheaper than its capsules,
    :func:`director.camera_motion.actor_capsules`, and within 2 cm of them along the
    body): the head and four along the body axis."""
    from director.camera_motion import BODY_HI, BODY_LO, BODY_R, HEAD_R

    out = [(np.asarray(head, float) + [0.0, 0.0, 0.02], HEAD_R)]
    for z in np.linspace(BODY_LO, BODY_HI, 4):
        out.append((np.asarray(feet, float) + [0.0, 0.0, z], BODY_R))
    return out


class ShotQuality:
    """The per-tick shot quality of every camera (module docstring)."""

    def __init__(self, world, cameras: dict, actors: dict, bridge, post):
        self.world, self.cameras, self.actors, self.bridge = world, cameras, actors, bridge
        self.post = post  # post(event, args, at)
        self.bad_since: dict[str, float | None] = {c: None for c in cameras}
        self.told: dict[str, bool] = {c: False for c in cameras}
        self.last: dict[str, np.ndarray] = {}

    def subjects(self, cam: str) -> list[str]:
        ag = self.cameras[cam]
        if ag.handle is None or ag.task is None:
            return []
        args = self.bridge.args.get(id(ag.handle), [])
        names = [a for a in args if isinstance(a, str) and (
            a in self.actors or (a in self.world.objects
                                 and self.world.objects[a].kind != "actor"))]
        kind = getattr(ag.task, "kind", "")
        if kind == "over_shoulder" and len(names) >= 2:
            return names[1:2]  # the speaker (the other actor is the foreground)
        if kind == "two_shot":
            return names[:2]
        return names[:1]

    def _points(self, name: str) -> np.ndarray:
        if name in self.actors:
            f, head = self._feet[name], self._head[name]
            return np.array([head] + [f + [0.0, 0.0, h] for h in BODY_HEIGHTS])
        got = self._boxes.get(name)
        if got is not None:
            lo, hi = got[1], got[2]
        else:
            box = self.world.objects[name].aabb()
            lo, hi = box.lo, box.hi
        c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        return np.array([c] + [c + 0.8 * np.array(v) * h for v in
                               ((1, 1, 1), (-1, -1, 1), (1, -1, -1), (-1, 1, -1))])

    def _key_rows(self, names: list[str]) -> list[int]:
        rows, k = [], 0
        for n in names:
            rows.append(k)
            k += 1 + (len(BODY_HEIGHTS) if n in self.actors else 4)
        return rows

    def _refresh(self) -> None:
        """Once a tick: the actors' points and capsules, the solids' boxes (a box is
        recomputed only when its object moved)."""
        self._feet = {n: a.feet for n, a in self.actors.items()}
        self._head = {n: a.head() for n, a in self.actors.items()}
        self._caps = {n: actor_spheres(self._feet[n], self._head[n]) for n in self.actors}
        cache = getattr(self, "_boxes", {})
        names, lo, hi = [], [], []
        for o in self.world.objects.values():
            if not o.visible or o.kind in ("actor", "plane", "marker"):
                continue
            got = cache.get(o.name)
            if got is None or not np.array_equal(got[0], o.pose):
                b = o.aabb()
                got = (o.pose.copy(), b.lo, b.hi)
                cache[o.name] = got
            names.append(o.name)
            lo.append(got[1])
            hi.append(got[2])
        self._boxes = cache
        self._solid_names = names
        self._lo, self._hi = np.array(lo).reshape(-1, 3), np.array(hi).reshape(-1, 3)

    def _solids(self, ignore: set[str]):
        if not ignore & set(self._solid_names):
            return self._lo, self._hi
        keep = [i for i, n in enumerate(self._solid_names) if n not in ignore]
        return self._lo[keep], self._hi[keep]

    def refresh(self) -> None:
        """The actors' points and the solids' boxes as they are now (the director's
        coverage choice measures cameras outside :meth:`step`)."""
        self._refresh()

    def measure(self, cam: str, names: list[str] | None = None,
                pose: np.ndarray | None = None) -> np.ndarray:
        """(visible, size, error, predicted) of camera ``cam`` on its task's subjects --
        or on ``names``, seen from ``pose`` (default the camera's): what a camera would
        show of a subject it is not filming (the director's coverage choice)."""
        ag = self.cameras[cam]
        err = float(ag.task.report.error) if ag.task is not None else 0.0
        names = self.subjects(cam) if names is None else names
        if not names:
            return np.array([-1.0, 0.0, err, 0.0])
        c = ag.camera
        pose = c.pose if pose is None else pose
        R, eye = pose[:3, :3], pose[:3, 3]
        pts = np.concatenate([self._points(n) for n in names])
        pc = (pts - eye) @ R
        z = pc[:, 2]
        f = (c.height / 2) / math.tan(math.radians(c.fov) / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(z > 1e-6, c.width / 2 + f * pc[:, 0] / np.maximum(z, 1e-6), -1.0)
            v = np.where(z > 1e-6, c.height / 2 + f * pc[:, 1] / np.maximum(z, 1e-6), -1.0)
        inside = (z > 1e-6) & (u >= 0) & (u <= c.width) & (v >= 0) & (v <= c.height)
        lo, hi = self._solids(set(names))
        hidden = _rays_hit_boxes(np.repeat(eye[None], len(pts), axis=0), pts, lo, hi)
        others = [n for n in self.actors if n not in names]
        pred = 0.0
        if others:
            cc = np.array([c_ for n in others for c_, _r in self._caps[n]])
            cr = np.array([r_ for n in others for _c, r_ in self._caps[n]])
            hidden |= _rays_hit_spheres(eye, pts, cc, cr).any(axis=1)
            # predicted occlusion: everyone 0.5 s ahead at constant velocity
            dv = np.concatenate([np.repeat([np.asarray(self.actors[n].velocity, float)
                                            * PREDICT_S], len(self._caps[n]), axis=0)
                                 for n in others])
            eye_p = eye + ag.velocity * PREDICT_S
            p0 = pts[0] + np.asarray(getattr(self.actors.get(names[0]), "velocity",
                                             np.zeros(3)), float) * PREDICT_S
            pred = float(_rays_hit_spheres(eye_p, p0[None], cc + dv, cr).any())
        vis = inside & ~hidden
        # the points the shot shows: those in the frame, and always each actor's eyes
        # (and an object's centre): a close-up leaves the legs out of frame by design
        expected = inside.copy()
        expected[self._key_rows(names)] = True
        visible = float(vis.sum() / max(1, expected.sum()))
        size = float((v[inside].max() - v[inside].min()) / c.height) if inside.sum() > 1 \
            else 0.0
        return np.array([visible, size, err, pred])

    def step(self, t: float, dt: float) -> dict[str, np.ndarray]:
        """Measure the cameras due this tick -- each every :data:`PERIOD` ticks,
        staggered (camera i on the ticks k = i mod PERIOD), so a tick measures at most
        ceil(cameras / PERIOD) of them; raise ``bad_shot`` (module docstring).
        Returns the signals ``CAM.quality`` (the last measure of each camera)."""
        k = int(round(t / dt)) if dt > 0 else 0
        due = [cam for i, cam in enumerate(self.cameras)
               if (k - i) % PERIOD == 0 or cam not in self.last]
        if due:
            self._refresh()
        for cam in due:
            q = self.measure(cam)
            self.last[cam] = q
            vis = q[0]
            if vis < 0.0:
                self.bad_since[cam], self.told[cam] = None, False
                continue
            if vis < BAD_VISIBLE:
                if self.bad_since[cam] is None:
                    self.bad_since[cam] = t
                if not self.told[cam] and t - self.bad_since[cam] >= BAD_HOLD_S - 1e-9:
                    self.told[cam] = True
                    why = ("subject out of frame" if q[1] == 0.0
                           else f"subject {100 * vis:.0f} % visible")
                    self.post("bad_shot", [cam, why], t + dt)
            else:
                self.bad_since[cam] = None
                if vis >= GOOD_VISIBLE:
                    self.told[cam] = False
        return {f"{cam}.quality": self.last[cam].copy() for cam in self.cameras}


__all__ = ["ShotQuality", "BAD_VISIBLE", "BAD_HOLD_S", "GOOD_VISIBLE"]
