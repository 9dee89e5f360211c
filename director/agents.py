"""The camera agent: a camera and its active shot (one at a time).

A camera that is not live keeps servoing, so a cut shows a settled shot (seed
§5.2.2.2).  A **standby camera at rest** -- not live, no blend, its shot done
(converged: error below its task's precision; a placement or rails done), the camera
still (the editor's threshold: < 0.05 m/s and < 0.1 rad/s) and clear of the actors --
servoes at a
perception rate, one tick's step every :data:`STANDBY_TICKS` ticks (staggered by the
camera's place in the story), standing in between: Cinemachine's standby update "round
robin", for a camera that has nothing to correct (its subject still: were it to move,
the camera's step would move it and it steps every tick again).  A camera that moves,
is live, is blended into, gets a new task or would come closer than its clearance to
an actor steps every tick.  Shots are in
:mod:`director.shots`, the humanoid agent in :mod:`director.humanoid_agent`, lights
moved by behaviours in :mod:`director.lights`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from director import camera_motion as M
from director.shots.base import DONE, CameraTask
from director.shots.blend import blend_pose
from director.world import Camera, Quad, World

if TYPE_CHECKING:
    from director.shots.blend import Blend

#: the task kinds whose motion the live camera eases (director.camera_motion)
#: (a placement -- look_at / look_from -- is eased when given to the live camera: it
#: pans to its new subject and comes to rest there, camera_motion.eased_pose(goal=True))
EASED = ("servo", "shot", "two_shot", "placement")
#: a standby camera at rest steps once every this many ticks (module docstring); 1:
#: every camera every tick
STANDBY_TICKS = 4
#: the task kinds a camera at rest may step at the standby rate (a placement or rails
#: once done: the camera looks at its target from where it stands)
RESTING = ("servo", "shot", "two_shot", "over_shoulder", "placement", "rails")


#: m beyond the clearance an idle unseen camera steps aside by: the actors move after
#: the cameras in a tick, so this covers one tick (0.04 s) of a 1.5 m/s walk
STEP_ASIDE_MARGIN = 0.06
#: m, the least margin an unseen camera keeps beyond the clearance (CameraAgent._unseen_caps)
UNSEEN_MARGIN_MIN = 0.035


#: m, every camera (live or not) keeps this far from the world's solids (walls,
#: ceilings, furniture: :func:`solid_boxes`), as it keeps ``film.clearance`` from the
#: actors: a cut to an unseen camera, or the grid view, never shows the inside of a wall
SOLID_CLEARANCE = 0.2
#: m, a step longer than this is a jump (a placement): a camera it takes into a solid's
#: margin is pushed out across the nearest face, not stopped on the face it crossed
SOLID_JUMP = 0.5


def solid_boxes(world) -> tuple[tuple[float, ...], ...]:
    """The world's solids as float boxes ``(lo0, lo1, lo2, hi0, hi1, hi2)`` (their
    world AABBs): the visible objects that are not actors, not flat quads (floors,
    panels, text) and not graspable props (carried by the actors).  Looked up once a
    tick (kept on the world with its time: the objects move between ticks); the floats
    are rebuilt only when an object's box changed (a :class:`director.world.SceneObject`
    keeps its AABB object while it does not move), so a tick with the solids where they
    were returns the same tuple (and :func:`keep_off_solids` its grown boxes)."""
    t = getattr(world, "time", None)
    got = getattr(world, "_camera_solids", None)
    if got is not None and got[0] == t:
        return got[1]
    objs = getattr(world, "objects", {}) or {}
    # the objects that may be solids (not actors, quads or graspable props), kept while
    # the world's objects and their shapes are the same; their visibility read each tick
    src = (id(objs), len(objs), next(reversed(objs)) if objs else None)
    cand = getattr(world, "_camera_solid_objs", None)
    if cand is None or cand[0] != src or any(o.shape is not sh for o, sh in cand[1]):
        cand = world._camera_solid_objs = (src, [(o, o.shape) for o in objs.values()], [
            o for o in objs.values() if not (o.kind == "actor" or isinstance(o.shape, Quad)
                                             or (o.info or {}).get("graspable"))])
    now = [o.aabb() for o in cand[2] if o.visible]
    if got is not None and len(got[2]) == len(now) and all(
            a is b for a, b in zip(got[2], now)):
        out = got[1]
    else:
        rows = []
        for b in now:
            lo, hi = b.lo.tolist(), b.hi.tolist()
            rows.append((lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]))
        out = tuple(rows)
    world._camera_solids = (t, out, now)
    return out


#: the boxes of the last few (solid_boxes tuple, clearance) grown by the clearance
_GROWN: dict[tuple[int, float], tuple] = {}


def _grown(boxes, clearance: float) -> list | tuple:
    """``boxes`` grown by ``clearance`` on every side (the same subtractions and
    additions as the test itself), kept for a :func:`solid_boxes` tuple (immutable: the
    same object is the same boxes)."""
    if type(boxes) is not tuple:
        return [(b[0] - clearance, b[1] - clearance, b[2] - clearance,
                 b[3] + clearance, b[4] + clearance, b[5] + clearance) for b in boxes]
    key = (id(boxes), clearance)
    got = _GROWN.get(key)
    if got is not None and got[0] is boxes:
        return got[1]
    grown = tuple((b[0] - clearance, b[1] - clearance, b[2] - clearance,
                   b[3] + clearance, b[4] + clearance, b[5] + clearance) for b in boxes)
    if len(_GROWN) >= 8:
        _GROWN.pop(next(iter(_GROWN)))
    _GROWN[key] = (boxes, grown)
    return grown


def keep_off_solids(old: np.ndarray, pose: np.ndarray, boxes, clearance: float
                    ) -> np.ndarray:
    """``pose`` with its position kept ``clearance`` m outside every box (Minkowski
    sum: the box grown by the clearance, Ericson, *Real-Time Collision Detection*
    §5.3.3 -- a point outside the grown AABB is that far from the box).  A step from
    ``old`` that enters a grown box stops on the face it crossed (the axis whose slab
    it entered last, the slab test's entry time) and slides along it; a jump
    (:data:`SOLID_JUMP`) or a camera already inside leaves across the nearest face of
    those the lens looks through (its subject is on that side of a wall), the nearest
    of all when none.  The pose itself when nothing is in the way."""
    (_a, _b, f0, x), (_c, _d, f1, y), (_e, _f, f2, z), _r = pose.tolist()
    p = [x, y, z]
    p0 = old[:3, 3].tolist()
    fwd = (f0, f1, f2)  # the optical axis (z forward)
    jump = math.dist(p, p0) > SOLID_JUMP
    moved = False
    grown = _grown(boxes, clearance)
    for _ in range(3):
        again = False
        for box in grown:
            if not (box[0] < x < box[3] and box[1] < y < box[4] and box[2] < z < box[5]):
                continue
            lo, hi = box[:3], box[3:]
            axis, to, best = -1, 0.0, -1.0
            if not jump:  # the face crossed: the last slab entered on the way
                for k in range(3):
                    for face in (lo[k], hi[k]):
                        out0 = p0[k] <= lo[k] if face == lo[k] else p0[k] >= hi[k]
                        step = p[k] - p0[k]
                        if out0 and abs(step) > 1e-12:
                            f = (face - p0[k]) / step
                            if f > best:
                                axis, to, best = k, face, f
            if axis < 0:  # inside already, or a jump: out across the nearest face of
                # those in front of the lens (the subject's side of a wall), if any
                gaps = [(p[k] - lo[k], k, lo[k], -fwd[k]) for k in range(3)] + [
                    (hi[k] - p[k], k, hi[k], fwd[k]) for k in range(3)]
                ahead = [g for g in gaps if g[3] > 1e-6] or gaps
                _gap, axis, to, _n = min(ahead)
            p[axis] = to
            x, y, z = p
            moved = again = True
        if not again:
            break
    if not moved:
        return pose
    out = pose.copy()
    out[:3, 3] = p
    return out


class CameraAgent:
    """A camera and its active task (one at a time: a new shot replaces the old)."""

    kind = "camera"

    def __init__(self, camera: Camera, world: World):
        self.name = camera.name
        self.camera = camera
        self.world = world
        self.task: CameraTask | None = None
        self.handle = None
        self.twist = np.zeros(6)
        self.velocity = np.zeros(3)  # world velocity of the camera's origin (m/s)
        self.suspended = False
        #: set by the engine each tick: is this camera the live one?
        self.live = False
        #: world-frame (v, omega) of the last step (eased motion, director.camera_motion)
        self.world_twist = np.zeros(6)
        #: the film keys (story ``film:``): acceleration bounds and actor clearance
        self.accel, self.angular_accel, self.clearance = 2.0, 180.0, 0.5
        #: the clearance this step keeps (:meth:`_film_motion`: less while a live camera
        #: already inside it leaves it eased)
        self.clear_now = 0.5
        #: the engine's one-slot holder of this tick's actor capsules, shared by its
        #: cameras (the actors do not move while the cameras step; emptied every tick);
        #: None: computed at every step
        self.capsules: list | None = None
        #: a blend under way into this camera (director.shots.blend): the camera shown
        #: from, and the pose its own task moves meanwhile
        self.blend: Blend | None = None
        self.blend_from: CameraAgent | None = None
        self.task_pose: np.ndarray | None = None
        #: when the camera's current move started (None: still), for the editing rule
        #: "no cut in the first 0.5 s of a camera move" (director.editing)
        self.moving_since: float | None = None
        #: the standby rate (module docstring): this camera's slot among the ticks (its
        #: place in the story's cameras), the tick of its last step and whether it was
        #: at rest after it (the task it rested on)
        names = list(getattr(world, "cameras", {}) or {})
        self.slot = names.index(camera.name) if camera.name in names else 0
        self.last_step: int | None = None
        self.rest_task: CameraTask | None = None
        #: ticks this camera stepped (a test reads the standby rate from it)
        self.steps = 0

    def own_bounds(self, spec) -> None:
        """This camera's own acceleration bounds where its story entry gives them
        (``cameras[].accel``, m/s^2, and ``angular_accel``, deg/s^2: issue 8 §2, "an
        acceleration bound per camera"); else the film's (``film.accel``,
        ``film.angular_accel``).  :meth:`_film_motion` eases this camera by them and a
        blend into it (:meth:`start_blend`) is stretched to its ``accel``."""
        if getattr(spec, "accel", None) is not None:
            self.accel = float(spec.accel)
        if getattr(spec, "angular_accel", None) is not None:
            self.angular_accel = float(spec.angular_accel)

    def _track_motion(self, t: float) -> None:
        v0, v1, v2 = self.velocity.tolist()
        _a, _b, _c, w0, w1, w2 = self.world_twist.tolist()
        moving = (math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) > 0.05
                  or math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) > 0.1)
        if not moving:
            self.moving_since = None
        elif self.moving_since is None:
            self.moving_since = t

    def assign(self, task: CameraTask, handle, t: float) -> None:
        if self.handle is not None and self.handle is not handle:
            self.handle.cancel()
        self.task, self.handle = task, handle
        before = self.camera.pose
        task.begin(self.camera, self.world, t)
        if (self.live and t > 0 and self.camera.pose is before
                and getattr(task, "kind", "") in EASED):
            return  # the live camera, not placed: its eased steps keep the clearance
        # a placement (the task put the camera somewhere at once) keeps the clearance
        # too, and the solids' (a placement is recorded before the camera's next step)
        actors = getattr(self.world, "actors", {}) or {}
        caps = [c for a in actors.values() for c in M.actor_capsules_f(a.feet, a.head())]
        self.camera.pose = self._off_solids(M.keep_clear_f(self.camera.pose, caps,
                                                           self.clearance), before, caps)

    def drop(self, handle) -> None:
        if self.handle is handle:
            self.task, self.handle = None, None
            self.twist = np.zeros(6)

    def start_blend(self, blend, source: CameraAgent, t: float) -> None:
        """Become live through a blend from ``source`` (director.shots.blend): the
        frame starts at the source camera's pose, this camera's task goes on, unseen,
        on :attr:`task_pose`."""
        self.task_pose = self.camera.pose.copy()
        d = float(np.linalg.norm(self.task_pose[:3, 3] - source.camera.pose[:3, 3]))
        blend.start(source.name, t, d, self.accel)
        self.blend, self.blend_from = blend, source
        self.camera.pose = source.camera.pose.copy()
        self.world_twist = source.world_twist.copy()

    def _end_blend(self) -> None:
        if self.blend is not None:
            self.blend.finish()
        if self.task_pose is not None:
            self.camera.pose = self.task_pose
        self.blend, self.blend_from, self.task_pose = None, None, None

    def step(self, t: float, dt: float) -> None:
        k = int(round(t / dt)) if dt > 0 else 0
        if self._idle(k):
            return
        self.last_step = k
        self.steps += 1
        self._step(t, dt)
        self._track_motion(t)
        task = self.task
        self.rest_task = task if (
            task is not None and not self.live and self.blend is None
            and self.moving_since is None and task.report.status == DONE
            and getattr(task, "kind", "") in RESTING
            and task.report.error < getattr(task, "precision", math.inf)) else None

    def _idle(self, k: int) -> bool:
        """Does this tick pass without a step (module docstring: a standby camera at
        rest, not on its slot)?  The camera stands, its twist and velocity those of its
        last step."""
        if (STANDBY_TICKS <= 1 or self.rest_task is None or self.live
                or self.blend is not None or self.task is not self.rest_task
                or self.last_step is None or (k - self.slot) % STANDBY_TICKS == 0
                or k - self.last_step >= STANDBY_TICKS
                or (self.handle is not None and self.handle.suspended)
                or self.task.report.status != DONE):
            return False
        # an actor coming within the clearance: a real step (it keeps the clearance)
        pose = self.camera.pose
        return M.keep_clear_f(pose, self._capsules(),
                              self.clearance + STEP_ASIDE_MARGIN) is pose

    def _capsules(self) -> list:
        """This tick's actor capsules as floats (shared by the engine's cameras through
        :attr:`capsules`)."""
        holder = self.capsules
        caps = holder[0] if holder is not None else None
        if caps is None:
            actors = getattr(self.world, "actors", {}) or {}
            caps = [c for a in actors.values() for c in M.actor_capsules_f(a.feet, a.head())]
            if holder is not None:
                holder[0] = caps
        return caps

    def _step(self, t: float, dt: float) -> None:
        if self.blend is not None:
            if not self.live:  # cut away during the blend: the camera is its task's
                self._end_blend()
            else:
                self._blend_step(t, dt)
                return
        if self.task is None or (self.handle is not None and self.handle.suspended):
            self.twist = np.zeros(6)
            self.velocity = np.zeros(3)
            self.world_twist = np.zeros(6)
            if not self.live:
                # an unseen camera without a task is not a post an actor walks through:
                # it steps aside (a jump is unseen), so a later cut to it never shows the
                # inside of a head, and the clearance holds for every camera
                self._step_aside()
            return
        pose = stepped = self.task.step(self.camera, self.world, t, dt)
        rows = pose.tolist()
        r0, r1, r2, r3 = rows
        if not math.isfinite(sum(r0) + sum(r1) + sum(r2) + sum(r3)):
            # never NaN: a degenerate step is a status
            self.task.fail("non-finite camera pose")
            pose = stepped = self.camera.pose
            rows = pose.tolist()
        pose = self._film_motion(pose, dt)
        pose = self._off_solids(pose)
        # the origin's real motion over the step, whatever the task (servo twists,
        # placements and rails set the pose directly): a camera used as a target
        # moves at this velocity (tracking compensation, thesis eq 2.10-2.11)
        (_a, _b, _c, x1), (_d, _e, _f, y1), (_g, _h, _i, z1), _r = (
            rows if pose is stepped else pose.tolist())
        (_a, _b, _c, x0), (_d, _e, _f, y0), (_g, _h, _i, z0), _r = self.camera.pose.tolist()
        self.velocity = np.array(((x1 - x0) / dt, (y1 - y0) / dt, (z1 - z0) / dt))
        self.camera.pose = pose
        self.twist = self.task.twist

    def _off_solids(self, pose: np.ndarray, old: np.ndarray | None = None,
                    caps: list | None = None) -> np.ndarray:
        """``pose`` kept :data:`SOLID_CLEARANCE` off the solids and, still, the
        clearance off the actors: a wall's push must not put the camera into an actor
        standing by it (an unseen camera framing Sara over Jean's shoulder by the hall
        wall was pushed into him).  Alternate projections on the two constraints (a
        few rounds); with no room between the two, the actors' clearance and the solids
        themselves (no margin); failing that too, the camera stays where it was
        (``old``, default its pose).  ``caps``: the actors' float capsules (default the
        tick's shared ones; a task assigned between two ticks passes its own)."""
        old = self.camera.pose if old is None else old
        boxes = solid_boxes(self.world)
        pose = keep_off_solids(old, pose, boxes, SOLID_CLEARANCE)
        clearance = self.clearance
        if caps is None:
            caps = self._capsules()
            # (this step's clearance: less for a live camera leaving it, _film_motion)
            clearance = self.clear_now
        if M.keep_clear_f(pose, caps, clearance) is pose:
            return pose
        for _ in range(4):
            pose = keep_off_solids(old, M.keep_clear_f(pose, caps, clearance), boxes,
                                   SOLID_CLEARANCE)
            if M.keep_clear_f(pose, caps, clearance) is pose:
                return pose
        # no room for both (an actor standing up from a sofa into a camera behind it):
        # the actor's clearance first, out of the solids themselves (not their margin)
        clear = M.keep_clear_f(pose, caps, clearance)
        pose = keep_off_solids(old, clear, boxes, 0.0)
        return pose if M.keep_clear_f(pose, caps, clearance) is pose else old

    def _step_aside(self) -> None:
        if not (getattr(self.world, "actors", {}) or {}):
            return
        caps = self._capsules()
        # (the actors step after the cameras: a margin of one tick of a brisk walk)
        pose = M.keep_clear_f(self.camera.pose, caps, self.clearance + STEP_ASIDE_MARGIN)
        self.camera.pose = keep_off_solids(self.camera.pose, pose, solid_boxes(self.world),
                                           SOLID_CLEARANCE)

    def _blend_step(self, t: float, dt: float) -> None:
        """One tick of a blend: the task steps on its own pose (as an unseen camera:
        not eased), the frame is the interpolation of the two cameras' poses."""
        shown = self.camera.pose
        self.camera.pose = self.task_pose
        active = self.task is not None and not (self.handle is not None
                                                and self.handle.suspended)
        if active:
            self.live = False
            try:
                pose = self.task.step(self.camera, self.world, t, dt)
                if not np.all(np.isfinite(pose)):
                    self.task.fail("non-finite camera pose")
                    pose = self.camera.pose
                pose = self._film_motion(pose, dt)
            finally:
                self.live = True
            self.task_pose = pose
            self.twist = self.task.twist
        s = self.blend.fraction(t + dt)
        out = blend_pose(self.blend_from.camera.pose, self.task_pose, s)
        out = M.keep_clear_f(out, self._capsules(), self.clearance)
        out = keep_off_solids(shown, out, solid_boxes(self.world), SOLID_CLEARANCE)
        self.velocity = (out[:3, 3] - shown[:3, 3]) / dt
        self.world_twist = M.twist_between(shown, out, dt)
        self.camera.pose = out
        if self.blend.over(t + dt):
            self.task_pose = out  # the frame is the task's from now on
            self._end_blend()

    def _film_motion(self, want: np.ndarray, dt: float) -> np.ndarray:
        """Camera work an operator accepts (director.camera_motion): actors' capsules
        kept ``clearance`` m away; the live camera's velocity and angular velocity
        changing by at most ``accel`` and ``angular_accel`` (eased: no step at a task
        start or switch -- the old twist blends into the new one); an unseen camera
        may jump (a placement before a cut), and then starts from rest."""
        caps = self._capsules()
        old = self.camera.pose
        eased = self.live and getattr(self.task, "kind", "") in EASED
        self.clear_now = self.clearance
        if want is old and not (eased and any(self.world_twist.tolist())):
            # the task stood (a settled shot) and the camera is still: nothing to ease
            # (the step below would give this pose and a zero twist, to 1e-16), unless
            # an actor comes within the clearance
            if self.live:
                near = M.keep_clear_f(old, caps, self.clearance + (0.03 if eased else 0.0))
            else:
                near = M.keep_clear_f(old, self._unseen_caps(dt), self.clearance)
            if near is old:
                self.world_twist = np.zeros(6)
                return old
        # the desired pose keeps a margin (the easing lags it), the reached one the
        # clearance itself (a last resort push, rarely active)
        # servoed shots are eased; rails (their own ease in / out), placements, pans and
        # the over-the-shoulder placement keep the path their task gives
        if eased:
            # (the bounds the task's next steps may ask of: a walker's bob, shot.py)
            if hasattr(self.task, "ease_bounds"):
                self.task.ease_bounds = (self.accel, self.angular_accel)
            want = M.keep_clear_f(want, caps, self.clearance + 0.03)
            pose, self.world_twist = M.eased_pose(old, want, self.world_twist, dt,
                                                  self.accel, self.angular_accel,
                                                  goal=self.task.kind == "placement")
            # (the reached pose: the clearance itself -- the margin is the desired
            # pose's, reached eased; pushing the live camera by it would be a jump)
            inside = M.clearance_of(old, caps)
            if inside < self.clearance:
                # a live camera already inside the clearance (placed there by the story,
                # or given its task there) leaves it eased, toward the desired pose that
                # keeps it, never coming closer than it was: a push to the clearance in
                # one tick was a jump (67 m/s^2 for 10 cm)
                self.clear_now = max(inside, 0.0)
                return M.keep_clear_f(pose, caps, self.clear_now)
            return M.keep_clear_f(pose, caps, self.clearance)
        # (unseen: with the margin of one tick of the actors' motion, which comes after)
        want = (M.keep_clear_f(want, caps, self.clearance) if self.live
                else M.keep_clear_f(want, self._unseen_caps(dt), self.clearance))
        w = M.twist_between_f(old, want, dt)
        v0, v1, v2, w0, w1, w2 = w
        jump = (math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) > 3.0
                or math.sqrt(w0 * w0 + w1 * w1 + w2 * w2) > 4.0)
        self.world_twist = np.zeros(6) if jump else np.array(w)
        return want

    def _unseen_caps(self, dt: float) -> list:
        """The actors' capsules an unseen camera keeps its clearance from: each grown by
        one tick of its own actor's motion (the actors step after the cameras), |v| dt
        + :data:`UNSEEN_MARGIN_MIN` (a standing actor's head turns), at most
        :data:`STEP_ASIDE_MARGIN`.  (It was STEP_ASIDE_MARGIN round every actor: an
        unseen extreme close-up 0.2 m from a standing face, film.clearance 0, was
        pushed 6 % of the frame off its lines and never settled.)  Grown from the
        tick's capsules (:meth:`_capsules`: two per actor, in the actors' order) and
        kept beside them in the engine's holder for the tick's other unseen cameras."""
        caps = self._capsules()
        holder = self.capsules
        if holder is not None and len(holder) > 1:
            got = holder[1]
            if got[0] is caps and got[1] == dt:
                return got[2]
        out = []
        actors = (getattr(self.world, "actors", {}) or {}).values()
        for j, a in enumerate(actors):
            v0, v1, v2 = np.asarray(getattr(a, "velocity", (0.0, 0.0, 0.0)),
                                    dtype=float).tolist()
            m = min(STEP_ASIDE_MARGIN,
                    math.sqrt(v0 * v0 + v1 * v1 + v2 * v2) * dt + UNSEEN_MARGIN_MIN)
            for c in caps[2 * j:2 * j + 2]:
                out.append(c[:6] + (c[6] + m,) + c[7:10] + (c[10] + m,))
        if holder is not None:
            del holder[1:]
            holder.append((caps, dt, out))
        return out
