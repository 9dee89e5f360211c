"""``shot`` and ``two_shot``: the shot grammar of thesis §5.2.1 as camera tasks.

A :class:`ShotTask` frames an actor at a **size** (:mod:`director.framing`): the two
anthropometric points of the size (silhouette extremes of the actor's body parts, as
the camera sees them) are servoed onto the size's two frame lines, at the image column
``x*`` of the horizontal placement (centre or a third line), by the point features of
thesis eq 2.6 stacked (4 rows):

    e1 = s - s*,   s = (x_top, y_top, x_bot, y_bot),   T1 = -lambda L+ e1 - L+ ds/dt_obj

(the last term compensates the subject's own motion, thesis §2.2.4.2, eq 2.10-2.11,
alpha = 1: a walking subject stays framed).  The two points leave the camera two free
DoF -- the orbit round the subject, horizontal and vertical -- used by the
**secondary task** of thesis eq 2.13 in the null space of L: the camera is pulled
toward the point of the sphere round the subject at the **angle** (elevation: eye,
high, low) and the **side** (azimuth from the subject's facing: left, right, or auto =
where the camera is) of the shot:

    e2 = cRw (c - c*),   T = T1 - (I - L+ L) (lambda2 e2 - cRw v_subj, 0)

so the angle is kept while the primary task holds the framing (thesis Fig 5.6).  c*
moves with the subject (v_subj, its body's velocity): the secondary task's own motion
is fed forward as the primary's is (eq 2.13 with de2/dt; the tracking term of eq 2.11
for the null space).  Without it the orbit was a P law on a moving goal, 0.4 m
behind a 0.7 m/s walker: the framing lagged (the column 4 % of the width off) and a
live shot of a walker never converged.  The camera stays level (Annex A).

**A walker** (body faster than :data:`WALKING`): its head bobs at the step frequency,
close to a sinusoid (servo.humanoid.locomotion.Locomotion._smooth_crouch) -- 28 mm peak
to peak at 0.7 m/s (0.5 s period), 48 mm at 1.2 m/s (0.39 s) -- and the lowest sole in
the image swaps feet at each step.  Chasing each point's velocity over the last tick
made the eased live camera hunt (5-10 % off the lines): a feedback on a periodic signal
through an acceleration limiter lags it.  So the servo frames the stride
(:meth:`ShotTask._gait_mid`): each point's column at the middle of the columns it took
over the last :data:`GAIT_WINDOW` s, its row at the bob's **predicted fundamental** --
a least-squares fit of its rows on the gait's phase, one known periodic reference,
evaluated half a tick ahead and its velocity fed forward with the body's level one
(eq 2.10-2.11's ds/dt_obj) -- so the eased camera tracks the bob without lag, by as much
of it as the acceleration bounds allow (:meth:`ShotTask.bob_row`); the shot is done
closer to its lines (:data:`WALKER_PRECISION`).

Placement: when the task begins on a camera that is not live (nobody sees it), the
camera is placed at once at :func:`director.framing.shot_placement` -- the look-from
pose that frames the two points -- so a cut to it shows a settled shot; on the live
camera the servo carries it there (an animated transition, §5.2.2).  Done at
convergence (``|e1| < precision``); it keeps servoing afterwards (a settled shot stays
settled while the subject moves), live or not.

A :class:`TwoShot` frames two actors: the virtual subject is their pair -- the higher
skull to the size's top line, the lower bottom point to its bottom line, the middle of
the two heads on the centre column -- seen from the side of the line of interest
(the line through the two actors) that the caller chooses, square to that line; the
frame is widened (the lines drawn closer) until both heads fit within the frame box
(|x| <= 0.38 of the frame width from the centre).
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from director import framing as F
from director.shots.base import DONE, IMPOSSIBLE, RUNNING, CameraTask
from servo import se3_float as V
from servo.linalg import null_projector, pinv

#: actor -> {(task class, top point, bottom point): the offsets ShotTask._gait_mid keeps}
_GAIT_HISTORY: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
THIRD = 1.0 / 3.0  # the thirds verticals are at x = +-(1/3)(w/2) from the centre
#: m/s, a subject whose body moves faster (horizontally) is a walker: its points are
#: framed over the last GAIT_WINDOW s of its strides (ShotTask._gait_mid)
WALKING = 0.2
#: s, over two strides' bob (0.5 s at 0.7 m/s, 0.39 s at 1.2 m/s: the period of the
#: locomotion's skull height, tests/test_camera_motion_walker.py): the fit of its bob
#: (ShotTask.bob_row) is steady from one step to the next
GAIT_WINDOW = 1.2
#: a walker's shot is done below this fraction of the task's precision
WALKER_PRECISION = 1.0 / 3.0
#: the share of the camera's acceleration bounds a walker's predicted bob may ask
#: (ShotTask.bob_row): its amplitude is scaled down beyond (the eased limiter clips the
#: rest; at 1.2 m/s, every live frame, a close shot's worst error: share 0.8: 5.6 %,
#: 1: 5.6 %, 1.3: 5.8 %, 1.6: 7.8 %; /tmp/walk-bob/measure.py, load ~3)
BOB_SHARE = 1.0
#: ticks ahead the predicted bob is framed: the camera's step ends a tick later, the
#: eased twist reaching it over the tick; half a tick measured best on renders (0.7 m/s,
#: every live frame, worst close / extreme_close: lead 0: 3.1 / 3.9 %, 0.5: 2.2 / 3.0 %,
#: 1: 3.1 / 3.3 %, 1.5: 4.2 / 5.1 %; /tmp/walk-bob/measure.py)
BOB_LEAD = 0.5


def thirds_x(where: str, width: int, focal_px: float) -> float:
    """Normalised image x of a horizontal placement: ``centre`` 0, ``left`` / ``right``
    the left / right third vertical (x = -+ w / (6 f))."""
    off = width / (6.0 * focal_px)
    return {"centre": 0.0, "left": -off, "right": off}[where]


def looking_room_third(gaze_c: np.ndarray, facing_c: np.ndarray,
                       min_lateral: float = 0.15) -> str:
    """The third a face goes on so that the frame's open side is the one it looks into
    (looking room, "nose room": the face on the left third when it looks to the right of
    the image, on the right third when it looks left).  ``gaze_c`` / ``facing_c``: the
    subject's gaze and body facing directions in the camera frame (x right, z forward);
    the gaze decides when it has a lateral component (>= ``min_lateral`` of its
    horizontal length), else the facing does, else ``centre`` (a subject looking into
    the lens has no side)."""
    for d in (gaze_c, facing_c):
        d = np.asarray(d, float)
        h = math.hypot(float(d[0]), float(d[2]))
        if h > 1e-9 and abs(float(d[0])) >= min_lateral * h:
            return "left" if d[0] > 0 else "right"
    return "centre"


class ShotTask(CameraTask):
    """The ``shot`` primitive's task (module docstring).  ``actor`` is a
    :class:`director.agents.HumanoidAgent`; ``live()`` tells whether the camera is
    the live one; ``side`` left / right / auto; ``thirds`` centre / left / right /
    auto.  ``auto`` is chosen once, when the task begins, by
    :func:`looking_room_third` from the shot's look-from pose: the face on the third
    opposite the way it looks.  On a third the column feature is the face (the middle
    of the eyeballs, :func:`director.framing.face_point`), not the top of the skull: in
    a three-quarter view the skull's top stands ~5 % of the width behind the eyes, and
    the eyes are what the rule of thirds puts on the line."""

    kind = "shot"
    #: (the phases, their cosines and sines, their sums) of this tick's :meth:`bob_row`
    _bob_trig: tuple | None = None

    def __init__(self, actor, size: str, angle: str = "eye", side: str = "auto",
                 thirds: str = "centre", live=None, gain: float = 2.0,
                 orbit_gain: float = 0.8, precision: float = 0.015, v_max: float = 1.6,
                 w_max: float = 1.4):
        super().__init__()
        self.actor = actor
        self.size = F.size_of(size)
        self.angle, self.side, self.thirds = angle, side, thirds
        self.thirds_asked = thirds
        self.elevation = F.ANGLES[angle]
        self.live = live or (lambda: False)
        self.gain, self.orbit_gain, self.precision = gain, orbit_gain, precision
        self.v_max, self.w_max = v_max, w_max
        self.an = F.anthropometry(actor.h)
        self.azimuth: float | None = None  # from the subject's facing, deg
        self.lines = (self.size.top_line, self.size.bottom_line)
        #: (the camera's intrinsics, the placement and the lines) -> (x*, s*, tan(fov/2))
        self._stars: tuple | None = None
        #: (t, top - feet, bottom - feet, gait phase) of the last GAIT_WINDOW s
        #: (:meth:`_gait_mid`): the actor's, shared by its shots on the same two points
        #: (a shot that follows another on the same walker starts with its strides)
        self._offsets: list[tuple] | None = None
        #: the world velocities of the two framed points' predicted bob (_gait_mid)
        self.bob_v: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        #: the camera's (accel m/s^2, angular_accel deg/s^2), set by the camera agent
        #: that eases it (director.agents.CameraAgent._film_motion)
        self.ease_bounds: tuple[float, float] = (2.0, 180.0)

    # -- geometry ------------------------------------------------------------------
    def facing(self) -> np.ndarray:
        hd = self.actor.heading()
        return np.array([math.cos(hd), math.sin(hd), 0.0])

    def _facing_xy(self) -> tuple[float, float]:
        """The x, y of :meth:`facing` as floats (the same values)."""
        hd = self.actor.heading()
        return math.cos(hd), math.sin(hd)

    def points(self, cMw) -> tuple[np.ndarray, np.ndarray]:
        pts = self.an.points(self.actor, cMw, names=(self.size.top, self.size.bottom))
        return pts[self.size.top], pts[self.size.bottom]

    def _points_f(self, cMw_rows) -> list[tuple[float, ...]]:
        """:meth:`points` as two float triples (``cMw_rows``: the camera's pose rows as
        floats, or None), the same values; a shot of its own :meth:`points` (a two
        shot's virtual subject) is asked through them."""
        if type(self).points is not ShotTask.points:
            cMw = None if cMw_rows is None else np.array(
                tuple(cMw_rows[:3]) + ((0.0, 0.0, 0.0, 1.0),))
            top, bot = self.points(cMw)
            return [tuple(np.asarray(top, dtype=float).tolist()),
                    tuple(np.asarray(bot, dtype=float).tolist())]
        return self.an.points_f(self.actor, cMw_rows, (self.size.top, self.size.bottom))

    def subject_velocity(self) -> np.ndarray:
        return np.asarray(self.actor.velocity, float)

    def anchor(self, top: np.ndarray, bot: np.ndarray) -> np.ndarray:
        """The point the camera is placed and orbits round: half-way up the two points,
        on the vertical through the pelvis.  Not the middle of the two points: the
        bottom one (the lowest sole) swaps from one foot to the other at every step of
        a walker, and a placement goal that jumps by half a stride kept a walking
        subject's ``full`` shot from ever settling."""
        r = self.actor.feet
        return np.array([r[0], r[1], 0.5 * (top[2] + bot[2])])

    def _anchor_f(self, top: tuple, bot: tuple) -> tuple:
        """:meth:`anchor` of float points, as floats (the same values)."""
        r0, r1, _r2 = self.actor.feet.tolist()
        return (r0, r1, 0.5 * (top[2] + bot[2]))

    def _stars_of(self, cam) -> tuple:
        """(x*, s*, tan(fov/2)) of the step (:meth:`_x_star`, the lines' rows), kept
        while the camera's size and field of view, the placement and the lines are the
        same."""
        key = (cam.width, cam.height, cam.fov, self.thirds, self.lines)
        got = self._stars
        if got is None or got[0] != key:
            th = math.tan(math.radians(cam.fov) / 2)
            xs = self._x_star(cam)
            got = self._stars = (key, (xs, (xs, F.line_y(self.lines[0], th),
                                             F.line_y(self.lines[1], th)), th))
        return got[1]

    def _x_star(self, cam) -> float:
        return thirds_x(self.thirds, cam.width, cam.focal_px)

    def _choose_azimuth(self, cam) -> float:
        if self.side == "left":
            return 35.0
        if self.side == "right":
            return -35.0
        d = cam.pose[:3, 3] - self.actor.head()
        d[2] = 0.0
        f = self.facing()
        if np.linalg.norm(d) < 1e-6:
            return 0.0
        a = math.degrees(math.atan2(f[0] * d[1] - f[1] * d[0], f @ d))
        return a

    def placement(self, cam) -> np.ndarray:
        top, bot = self.points(None)
        size = F.Size(self.size.name, self.size.top, self.lines[0], self.size.bottom,
                      self.lines[1])
        mid = self.anchor(top, bot)
        dz = 0.5 * (top[2] - bot[2])
        top, bot = mid + [0.0, 0.0, dz], mid - [0.0, 0.0, dz]
        return F.shot_placement(top, bot, self.facing(), size, cam.fov, self.elevation,
                                self.azimuth, self._x_star(cam))

    def _auto_thirds(self, cam) -> str:
        """``thirds="auto"`` resolved (class docstring): the subject's gaze and facing
        seen from the shot's look-from pose with the face centred."""
        keep = self.thirds
        self.thirds = "centre"
        try:
            pose = self.placement(cam)
        finally:
            self.thirds = keep
        if not np.all(np.isfinite(pose)):
            pose = cam.pose
        R_cw = pose[:3, :3].T
        return looking_room_third(R_cw @ self.actor.eyes_pose()[:3, 2],
                                  R_cw @ self.facing())

    def begin(self, cam, world, t):
        self.azimuth = self._choose_azimuth(cam)
        if self.thirds_asked == "auto":
            self.thirds = self._auto_thirds(cam)
        self.t0 = t
        self._placed = False
        if not self.live() or t <= 1e-9:  # unseen, or before the film's first frame
            self._place(cam)

    def _place(self, cam) -> None:
        pose = self.placement(cam)
        if np.all(np.isfinite(pose)):
            cam.pose = pose
            self._placed = True

    def _gait_mid(self, t: float, top: tuple, bot: tuple, walking: bool, R, t_cw,
                  dt: float = 0.0) -> tuple[tuple, tuple]:
        """The two points of a walker as the servo frames them, in the camera's current
        view: each point's offsets from the body's feet over the last
        :data:`GAIT_WINDOW` s, put back on the feet where they are now and projected
        (``R`` = wRc, ``t_cw`` = cMw's translation), give the columns and rows the point
        took over the strides.  Its column is the middle of their extremes (the head
        sways forward and back over each step, seen 35 deg off its path).  Its row is
        the bob's **predicted fundamental** (:meth:`bob_row`): the rows fitted by
        least squares on the gait's phase, ``y = m + a cos(theta) + b sin(theta)``,
        theta = 4 pi (locomotion phase) (two steps a cycle), evaluated one tick
        ahead -- a periodic reference known from the gait, which the eased camera
        tracks without the lag of a feedback on the raw bob, its velocity fed forward
        (``self.bob_v``, world, per point).  The bob's amplitude is scaled down when
        following it would need more than :data:`BOB_SHARE` of the camera's
        acceleration bounds.  Without a phase (no locomotion) or over less than one
        step, the row is the middle of its extremes (the bob swings about the line).
        The offsets are kept every step; a standing subject's points are its own."""
        f0, f1, f2 = self.actor.feet.tolist()
        hist = self._offsets
        if hist is None:  # (the actor's, for these points: shared by its shots)
            store = _GAIT_HISTORY.setdefault(self.actor, {})
            hist = self._offsets = store.setdefault(
                (type(self).__name__, self.size.top, self.size.bottom), [])
        loco = getattr(self.actor, "loco", None)
        ph = float(loco.phase) if loco is not None and getattr(loco, "walking", False) \
            else None
        if hist and hist[-1][0] >= t:  # another camera's shot stepped this tick
            hist.pop()
        hist.append((t, V.sub(top, (f0, f1, f2)), V.sub(bot, (f0, f1, f2)), ph))
        while hist[0][0] < t - GAIT_WINDOW:
            hist.pop(0)
        self.bob_v = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        if not walking or len(hist) < 2:
            return top, bot
        # the gait's phase over the window, unwrapped, in bob radians (two a cycle)
        thetas: list[float] | None = []
        turn = 0.0
        for i, h in enumerate(hist):
            if h[3] is None:
                thetas = None
                break
            if i and h[3] < hist[i - 1][3] - 0.5:  # type: ignore[operator]
                turn += 1.0
            thetas.append(4.0 * math.pi * (h[3] + turn))  # type: ignore[union-attr]
        out, vel = [], []
        # (V.add(V.tmul(R, v), t_cw) written out, the same operations in the same order)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        tx, ty, tz = t_cw
        for k, p in ((1, top), (2, bot)):
            ys = []
            x_lo, x_hi = math.inf, -math.inf  # (the columns' extremes: all they give)
            for h in hist:
                o = h[k]
                v0, v1, v2 = f0 + o[0], f1 + o[1], f2 + o[2]
                qz = (r02 * v0 + r12 * v1 + r22 * v2) + tz
                if qz < 0.05:
                    return top, bot
                x = ((r00 * v0 + r10 * v1 + r20 * v2) + tx) / qz
                if x < x_lo:
                    x_lo = x
                if x > x_hi:
                    x_hi = x
                ys.append(((r01 * v0 + r11 * v1 + r21 * v2) + ty) / qz)
            pc = V.add(V.tmul(R, p), t_cw)
            if pc[2] < 0.05:
                return top, bot
            fit = self.bob_row(thetas, hist, ys, pc[2], dt)
            y, ydot = fit if fit is not None else (0.5 * (min(ys) + max(ys)), 0.0)
            # (camera frame: the same depth, the framed column and row)
            dx = 0.5 * (x_lo + x_hi) * pc[2] - pc[0]
            dy = y * pc[2] - pc[1]
            out.append((p[0] + R[0][0] * dx + R[0][1] * dy, p[1] + R[1][0] * dx + R[1][1] * dy,
                        p[2] + R[2][0] * dx + R[2][1] * dy))
            # the row's velocity as a world velocity along the camera's y axis at the
            # point's depth (its image velocity is then ydot: thesis eq 2.6)
            vy = ydot * pc[2]
            vel.append((R[0][1] * vy, R[1][1] * vy, R[2][1] * vy))
        self.bob_v = (vel[0], vel[1])
        return out[0], out[1]

    def bob_row(self, thetas, hist, ys, depth: float, dt: float):
        """(row, row velocity) of a walker's point: the least-squares fundamental of its
        rows ``ys`` on the bob phases ``thetas`` (:meth:`_gait_mid`), one tick ahead;
        None without phases or over less than one step.  The normal equations of
        (1, cos, sin) are solved by Cramer's rule."""
        if thetas is None or thetas[-1] - thetas[0] < 2.0 * math.pi:
            return None
        n = float(len(ys))
        # the phases' cosines and sines and their sums, once a tick for both points (the
        # same list of phases: the same floats, each sum in the same order)
        kept = self._bob_trig
        if kept is None or kept[0] is not thetas:
            trig = [(math.cos(th), math.sin(th)) for th in thetas]
            sc = ss = scc = sss = scs = 0.0
            for c, s in trig:
                sc += c
                ss += s
                scc += c * c
                sss += s * s
                scs += c * s
            kept = self._bob_trig = (thetas, trig, (sc, ss, scc, sss, scs))
        trig = kept[1]
        sc, ss, scc, sss, scs = kept[2]
        sy = syc = sys_ = 0.0
        for (c, s), y in zip(trig, ys):
            sy += y
            syc += y * c
            sys_ += y * s
        det = (n * (scc * sss - scs * scs) - sc * (sc * sss - scs * ss)
               + ss * (sc * scs - scc * ss))
        if abs(det) < 1e-12:
            return None
        m = (sy * (scc * sss - scs * scs) - sc * (syc * sss - scs * sys_)
             + ss * (syc * scs - scc * sys_)) / det
        a = (n * (syc * sss - sys_ * scs) - sy * (sc * sss - scs * ss)
             + ss * (sc * sys_ - syc * ss)) / det
        b = (n * (scc * sys_ - scs * syc) - sc * (sc * sys_ - syc * ss)
             + sy * (sc * scs - scc * ss)) / det
        w = (thetas[-1] - thetas[0]) / max(hist[-1][0] - hist[0][0], 1e-9)
        # the image acceleration the fundamental asks (A w^2) against what the bounds
        # give a point at this depth: accel / Z by translation + angular_accel by a tilt
        acc, ang = self.ease_bounds
        need = math.sqrt(a * a + b * b) * w * w
        cap = BOB_SHARE * (acc / max(depth, 0.05) + math.radians(ang))
        g = 1.0 if need <= cap else cap / need
        # the residual's extremes centred on the line (its mean is not its mid-range:
        # the bob dwells longer up, in single support, than down)
        lo = hi = 0.0
        for (c, s), y in zip(trig, ys):
            r = y - m - g * (a * c + b * s)
            lo = r if r < lo else lo
            hi = r if r > hi else hi
        m += 0.5 * (lo + hi)
        th = thetas[-1] + w * dt * BOB_LEAD
        c, s = math.cos(th), math.sin(th)
        return m + g * (a * c + b * s), g * w * (b * c - a * s)

    # -- control -------------------------------------------------------------------
    def _targets(self, cam):
        """s* = (x*, y_top*, y_bottom*) and the look-from pose c*, R* of the shot."""
        th = math.tan(math.radians(cam.fov) / 2)
        xs = self._x_star(cam)
        s_star = np.array([xs, F.line_y(self.lines[0], th), F.line_y(self.lines[1], th)])
        return s_star, self.placement(cam)

    def _goal_eye(self, cam, th: float, xs: float, axis: tuple) -> tuple:
        """The position of :meth:`placement` (the look-from point c* of the shot), in
        floats: :func:`director.framing.shot_placement`'s eye, without its rotation
        (the step reads only where c* is)."""
        top, bot = self._points_f(None)
        f0, f1 = self._facing_xy()
        r = axis  # (x, y of the vertical the placement stands on: the anchor's)
        tz, bz = top[2], bot[2]
        mz = 0.5 * (tz + bz)
        dz = 0.5 * (tz - bz)
        top_z, bot_z = mz + dz, mz - dz
        l0, l1 = self.lines
        span = abs(top_z - bot_z)
        frac = (l1 - l0) * 2 * th
        el = math.radians(self.elevation)
        dist = span * math.cos(el) / max(frac, 1e-6) if span > 1e-6 else 1.0
        n = max(math.sqrt(f0 * f0 + f1 * f1), 1e-9)
        f0, f1 = f0 / n, f1 / n
        az = math.radians(self.azimuth)
        c, s = math.cos(az), math.sin(az)
        u0, u1 = c * f0 - s * f1, s * f0 + c * f1  # subject -> camera, horizontal
        ce, se = math.cos(el), math.sin(el)
        # the look-from point: from the points' middle (on the pelvis vertical), at the
        # shot's distance, azimuth and elevation
        return (r[0] + dist * (ce * u0), r[1] + dist * (ce * u1),
                0.5 * (top_z + bot_z) + dist * se)

    def step(self, cam, world, t, dt):
        """One servo step (module docstring), in float arithmetic on the 3-vectors
        (:mod:`servo.se3_float`): the image points' rows of eq 2.6, L+ of the 3 x 5
        framing matrix as ``L^T (L L^T)^-1`` (full row rank; the SVD otherwise)."""
        if (not getattr(self, "_placed", True) and not self.live()
                and self.report.status != DONE):
            # given while live, the camera was cut away from before the shot settled (a
            # behaviour re-tasks the live camera and cuts to another in one action
            # list): unseen now, it is placed at once -- anew, if the servo gave up from
            # the old framing -- and servoes from there on the next tick (this tick's
            # error is not one of a pose the recording holds)
            self._place(cam)
            if self._placed:
                if self.report.status == IMPOSSIBLE:
                    self.report.status, self.report.reason = RUNNING, ""
                self.twist = np.zeros(6)
                self._prev = None
                return cam.pose
        if self.report.status == IMPOSSIBLE:
            self.twist = np.zeros(6)
            return cam.pose
        R, c = V.pose_parts(cam.pose)  # wRc, camera position
        t_cw = V.scale(V.tmul(R, c), -1.0)  # cMw's translation, -R^T c
        # cMw's rows = [R^T | -R^T c] (servo.se3.inv's floats)
        top, bot = self._points_f(((R[0][0], R[1][0], R[2][0], t_cw[0]),
                                   (R[0][1], R[1][1], R[2][1], t_cw[1]),
                                   (R[0][2], R[1][2], R[2][2], t_cw[2])))
        xs, s_star, th = self._stars_of(cam)
        v_subj = tuple(np.asarray(self.subject_velocity(), float).tolist())
        # a walker: the points over the last strides, their bob's fundamental framed
        # (the head's bob predicted on the gait's phase; module docstring)
        raw = (top, bot)
        walking = v_subj[0] * v_subj[0] + v_subj[1] * v_subj[1] > WALKING * WALKING
        top, bot = self._gait_mid(t, top, bot, walking, R, t_cw, dt)
        # the anchor: its vertical (x, y) is the subject's, whichever points it is given
        mid = self._anchor_f(top, bot)
        c_goal = self._goal_eye(cam, th, xs, mid)
        # each point's own world velocity (the head bobs as the subject walks), from
        # its motion over the last tick; the body's for the first tick
        prev = getattr(self, "_prev", None)
        vel = [v_subj, v_subj]
        # the time since the last step: dt, or a few ticks for a standby camera at rest
        # (director.agents: it steps at the standby rate)
        last = getattr(self, "_prev_t", None)
        el = dt if last is None else max(1, round((t - last) / dt)) * dt if dt > 0 else dt
        self._prev_t = t
        if prev is not None and dt > 0:
            vel = [((p[0] - p0[0]) / el, (p[1] - p0[1]) / el, (p[2] - p0[2]) / el)
                   for p, p0 in ((raw[0], prev[0]), (raw[1], prev[1]))]
            vel = [v if V.norm(V.sub(v, v_subj)) < 2.0 else v_subj for v in vel]
        self._prev = raw
        # a walker's framed points move with its body, level, plus their predicted bob:
        # the body's horizontal velocity and the fit's own are fed forward, not the
        # points' motion over the last tick (a feedback on the raw bob lags it)
        v_walk = (v_subj[0], v_subj[1], 0.0)
        if walking:  # (+ the predicted bob's own velocity, _gait_mid)
            bv = self.bob_v
            vel = [V.add(v_walk, bv[0]), V.add(v_walk, bv[1])]
        face = self.thirds != "centre" and self.kind == "shot"
        pts = [top, bot]
        if face:  # the eyes' point gives the column (class docstring)
            eye = tuple(F.face_point(self.actor).tolist())
            prev_eye = getattr(self, "_prev_eye", None)
            v_eye = v_subj
            if prev_eye is not None and dt > 0:
                v_eye = ((eye[0] - prev_eye[0]) / el, (eye[1] - prev_eye[1]) / el,
                         (eye[2] - prev_eye[2]) / el)
                if V.norm(V.sub(v_eye, v_subj)) >= 2.0:
                    v_eye = v_subj
            self._prev_eye = eye
            if walking:
                v_eye = v_walk
            pts, vel = [top, bot, eye], [vel[0], vel[1], v_eye]
        rows, s, dsdt = [], [], []
        for k, p in enumerate(pts):
            vo = V.tmul(R, vel[k])
            pc = V.add(V.tmul(R, p), t_cw)
            Z = pc[2]
            if Z < 0.05:
                self.fail("the subject is behind the camera")
                self.twist = np.zeros(6)
                return cam.pose
            x, y = pc[0] / Z, pc[1] / Z
            iz = 1.0 / Z
            rows.append(((-iz, 0.0, x * iz, x * y, -(1.0 + x * x)),
                         (0.0, -iz, y * iz, 1.0 + y * y, -(x * y))))
            s.append((x, y))
            dsdt.append(((vo[0] - x * vo[2]) / Z, (vo[1] - y * vo[2]) / Z))
        # features: the column of the top point (the head: what is centred or put on a
        # third; the lowest foot of a walker swaps sides at every step) and the rows
        # of both points (3 rows); 5 DoF: the roll stays level (Annex A)
        col = 2 if face else 0
        L = (rows[col][0], rows[0][1], rows[1][1])
        e1 = (s[col][0] - s_star[0], s[0][1] - s_star[1], s[1][1] - s_star[2])
        ds = (dsdt[col][0], dsdt[0][1], dsdt[1][1])
        # secondary (thesis eq 2.13): orbit toward the shot's angle and side, in the
        # null space of the framing
        dist = V.norm(V.sub(c, mid))
        u = V.sub(c_goal, mid)
        u = V.scale(u, 1.0 / max(V.norm(u), 1e-9))
        c_star = V.add(mid, V.scale(u, dist))
        e2 = V.tmul(R, V.sub(c, c_star))
        # c* moves with the subject: its velocity fed forward in the null space too
        # (thesis eq 2.13 with the secondary error's own motion, de2/dt = -cRw v_subj:
        # T2 = -orbit_gain (e2 - cRw v_subj / orbit_gain)); without it the orbit is a
        # P law on a moving goal and lags by |v| / orbit_gain -- 0.4 m behind a 0.7 m/s
        # walker, the framing then biased by the far-law blend and never done
        if v_subj[0] or v_subj[1] or v_subj[2]:
            vo = V.tmul(R, v_subj)
            k2 = self.orbit_gain
            e2 = (e2[0] - vo[0] / k2, e2[1] - vo[1] / k2, e2[2] - vo[2] / k2)
        T5 = framing_twist(L, e1, ds, e2, self.gain, self.orbit_gain)
        T_ibvs = T5 + [0.0]
        # far from the framing: move and turn together toward the look-from pose c*,
        # the subject kept framed from wherever the camera is (thesis Annex A), the
        # subject's own motion fed forward; the image servo takes over near it
        far = V.norm(V.sub(c, c_goal))
        # (the dead zone grows with the shot's distance: the look-from pose takes the
        # points as at one depth, the servo's equilibrium differs from it by ~15 % of
        # the distance for a walker's spread feet seen at 35 deg)
        near = max(0.2, 0.2 * dist)
        w = (far - near) / max(0.6, 0.3 * dist)
        w = 0.0 if w < 0.0 else 1.0 if w > 1.0 else w
        if w > 0.0:
            here = _framing_rot(c, mid, 0.5 * (s_star[1] + s_star[2]), s_star[0])
            v_p = V.tmul(R, V.add(V.scale(V.sub(c_goal, c), 1.2), v_subj))
            w_p = V.scale(V.log_rot(V.tmatmul(R, here)), 3.0)
            T = [w * a + (1.0 - w) * b for a, b in zip(v_p + w_p, T_ibvs)]
        else:
            T = T_ibvs
        nv, nw = math.sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]), math.sqrt(
            T[3] * T[3] + T[4] * T[4] + T[5] * T[5])
        if nv > self.v_max:
            k = self.v_max / nv
            T[0], T[1], T[2] = T[0] * k, T[1] * k, T[2] * k
        if nw > self.w_max:
            k = self.w_max / nw
            T[3], T[4], T[5] = T[3] * k, T[4] * k, T[5] * k
        if not math.isfinite(sum(T)):
            self.fail("degenerate framing")
            self.twist = np.zeros(6)
            return cam.pose
        self.twist = np.array(T)
        pose = V.to_pose(*V.exp_twist_level(R, c, T, dt))
        err = math.sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2])
        self.report.error = err
        f, cx, cy = cam.focal_px, cam.width / 2, cam.height / 2
        if face:  # the skull and the lowest point on their rows, the face on its column
            self.report.features = [[cx + f * s[k][0], cy + f * s[k][1]] for k in range(3)]
            self.report.desired = [[cx + f * s[0][0], cy + f * s_star[1]],
                                   [cx + f * s[1][0], cy + f * s_star[2]],
                                   [cx + f * s_star[0], cy + f * s[2][1]]]
        else:
            self.report.features = [[cx + f * s[0][0], cy + f * s[0][1]],
                                    [cx + f * s[1][0], cy + f * s[1][1]]]
            self.report.desired = [[cx + f * s_star[0], cy + f * s_star[1]],
                                   [cx + f * s_star[0], cy + f * s_star[2]]]
        # (a walker's framing is done closer to its lines: its bob swings about them
        # by up to half its peak to peak on top of this error -- the 3 % rule)
        precision = self.precision * (WALKER_PRECISION if walking else 1.0)
        if err < precision and w == 0.0 and self.report.status != DONE:
            self.finish(err)
        return pose


def framing_twist(L, e1, ds, e2, gain: float, orbit_gain: float) -> list:
    """The 5-DoF twist of the framing servo: ``T5 = -gain L+ e1 - L+ ds - orbit_gain
    (I - L+ L) (e2, 0, 0)`` (thesis eq 2.13), L the 3 x 5 matrix of rows ``L``.  L+ =
    ``L^T G^-1`` with ``G = L L^T`` (the Moore-Penrose inverse of a full-row-rank
    matrix) by a Cholesky factorisation of G; when a pivot is below 1e-6 of the
    largest (L nearly rank-deficient) :func:`servo.linalg.pinv` (its rank threshold) decides."""
    r0, r1, r2 = L
    g00, g01, g02 = _dot5(r0, r0), _dot5(r0, r1), _dot5(r0, r2)
    g11, g12, g22 = _dot5(r1, r1), _dot5(r1, r2), _dot5(r2, r2)
    # G = C C^T, C lower triangular
    ok = g00 > 0.0
    if ok:
        c00 = math.sqrt(g00)
        c10, c20 = g01 / c00, g02 / c00
        d1 = g11 - c10 * c10
        ok = d1 > 1e-12 * g00
    if ok:
        c11 = math.sqrt(d1)
        c21 = (g12 - c20 * c10) / c11
        d2 = g22 - c20 * c20 - c21 * c21
        ok = d2 > 1e-12 * max(g00, g11)
    if not ok:
        # (a degenerate view: servo.linalg's pseudo-inverse, its one rank threshold, and
        # the null-space projector of eq 2.12)
        Lm = np.array(L)
        Lp, _rank = pinv(Lm)
        P = null_projector(Lp, Lm)
        T5 = (-gain * Lp @ np.array(e1) - Lp @ np.array(ds)
              - orbit_gain * P @ np.concatenate([np.array(e2), np.zeros(2)]))
        return T5.tolist()
    c22 = math.sqrt(d2)

    def solve(b0, b1, b2):  # G^-1 b: C y = b, C^T x = y
        y0 = b0 / c00
        y1 = (b1 - c10 * y0) / c11
        y2 = (b2 - c20 * y0 - c21 * y1) / c22
        x2 = y2 / c22
        x1 = (y1 - c21 * x2) / c11
        x0 = (y0 - c10 * x1 - c20 * x2) / c00
        return x0, x1, x2

    # L e2 (e2 padded with two zeros): the part of the orbit the framing would see
    m0 = r0[0] * e2[0] + r0[1] * e2[1] + r0[2] * e2[2]
    m1 = r1[0] * e2[0] + r1[1] * e2[1] + r1[2] * e2[2]
    m2 = r2[0] * e2[0] + r2[1] * e2[1] + r2[2] * e2[2]
    # T5 = L^T a - orbit_gain (e2, 0, 0): a = G^-1 (-gain e1 - ds + orbit_gain L e2)
    a0, a1, a2 = solve(-gain * e1[0] - ds[0] + orbit_gain * m0,
                       -gain * e1[1] - ds[1] + orbit_gain * m1,
                       -gain * e1[2] - ds[2] + orbit_gain * m2)
    out = [r0[j] * a0 + r1[j] * a1 + r2[j] * a2 for j in range(5)]
    out[0] -= orbit_gain * e2[0]
    out[1] -= orbit_gain * e2[1]
    out[2] -= orbit_gain * e2[2]
    return out


def _dot5(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]


def _framing_rot(eye, mid, mid_y: float, x: float):
    """The rotation of :func:`director.framing.framing_pose` in floats (look at ``mid``
    from ``eye``, tilt by atan(mid_y), pan by atan(x)); its numpy form in the
    degenerate look-at cases."""
    R = V.look_rot(eye, mid)
    if R is None:
        P = F.framing_pose(np.array(eye), np.array(mid), mid_y, x)
        return V.pose_parts(P)[0]
    pitch, yaw = math.atan(mid_y), math.atan(x)
    cp, sp, cy, sy = math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    # Ry(yaw) Rx(pitch) of framing_pose
    A = ((cy, -sy * sp, -sy * cp), (0.0, cp, -sp), (sy, cy * sp, cy * cp))
    return V.matmul(R, A)


__all__ = ["ShotTask", "framing_twist", "thirds_x"]
