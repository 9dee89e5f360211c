"""The over-the-shoulder dialogue shot (thesis §5.2.2.2, Fig 5.9)."""

from __future__ import annotations

import math

import numpy as np

from director import framing as F
from director.shots.base import IMPOSSIBLE, UP, FeatureServo, _pixels
from servo import se3_float as V
from servo.features import MIN_DEPTH, Line, Point, Stack, object_twist_in_camera
from servo.linalg import CHOLESKY_PIVOT_RATIO
from servo.se3 import inv, look_at_pose

#: the near actor's half-width (m, shoulders and arms, at 1.75 m tall) seen from behind
NEAR_HALF_WIDTH = 0.25
#: the share of the width the near actor's shoulder covers from its frame edge (Arijon:
#: a sliver of the shoulder in the foreground, the speaker's face the subject)
SLIVER = 0.25
#: the near actor's body axis stands this share of the width inside its frame edge
AXIS_MARGIN = 0.02


def over_shoulder_pose(axis_a, head_b, width: int, focal_px: float, side: float = 1.0,
                       shoulder: float = 0.45, size: str | None = None,
                       height: int | None = None, half_width: float = NEAR_HALF_WIDTH
                       ) -> np.ndarray | None:
    """The external reverse-angle pose of a dialogue (thesis §5.2.2.2, Fig 5.9; Arijon's
    over-the-shoulder shot): the camera stands behind actor A, on the ``side`` of the
    line B -> A, at the height of B's eyes, its optical axis pitched down (no roll) by
    :func:`eyes_on_third_tilt` so that B's eyes are on the upper third line (normal
    headroom; a level axis put them on the centre line, 40 % headroom), B's head (the
    speaker) on the thirds vertical of its side and A a sliver
    of shoulder in the foreground: A's body axis (a vertical line through ``axis_a``)
    just inside the frame's other edge (:data:`AXIS_MARGIN`), A's inner silhouette (the
    axis plus ``half_width``) at :data:`SLIVER` of the width from that edge.

    Horizontal plane, angles from the optical axis (normalised x = tan; w here is
    cos(phi) times the width, the level camera with the same bearings): B at
    ``beta = atan(w / 6f)``, A's axis at ``-alpha = -atan((1/2 - margin) w / f)``, A's
    silhouette edge at ``-atan((1/2 - sliver) w / f)``; A's half-width subtends
    ``delta = alpha - atan((1/2 - sliver) w / f)``, so the camera stands at
    ``d_A = half_width / sin(delta)`` from A's axis, and the triangle A, B, c (angle
    ``gamma = alpha + beta`` at c, side D = |AB|) gives by the law of sines the angle at
    B, ``asin(d_A sin(gamma) / D)``, and ``d_B = D sin(angle at A) / sin(gamma)``.
    When the pair is too close for that (``d_A sin(gamma) > D``, or the camera would
    stand in front of A), the older split is used: A's axis and B's head on the two
    thirds, the camera ``shoulder`` m beside A's axis (found by bisection).  None when
    the actors are at the same place or the field of view is too wide for such a shot.

    With a ``size`` (:mod:`director.framing`) the shot is also that size on the
    speaker: the frame must span the size's nominal height at B's depth
    (``z_B = span / (2 tan(fov/2))``), so the shoulder offset is chosen (bisection,
    the camera's distance to B grows with it at a fixed thirds angle) to put B at
    that depth, and the camera is tilted (level roll) to put B's skull on the size's
    top line.  None when the size is too tight for A to stay in front of the camera
    (the camera would stand less than 0.35 m behind A's axis)."""
    if size is not None:
        return _sized(axis_a, head_b, width, focal_px, side, size, height)
    # the tilt that puts B's eyes (the camera's height) on the upper third line
    phi = eyes_on_third_tilt(height or int(round(width * 9 / 16)), focal_px)
    a = np.asarray(axis_a, dtype=float)[:2]
    hb = np.asarray(head_b, dtype=float)
    b = hb[:2]
    D = float(np.linalg.norm(a - b))
    if D < 0.2:
        return None
    u = (a - b) / D
    n = side * np.array([-u[1], u[0]])  # up x u, on the chosen side
    # a point at the camera's height, at bearing beta from the axis' horizontal
    # projection, is imaged at x = tan(beta) / cos(phi): the bearings are those of a
    # level camera whose half-width is cos(phi) times narrower
    k = width * math.cos(phi) / focal_px
    beta = math.atan(k / 6.0)
    alpha = math.atan((0.5 - AXIS_MARGIN) * k)
    delta = alpha - math.atan((0.5 - SLIVER) * k)
    gamma = alpha + beta
    c = None
    if delta > 1e-3:
        d_a = half_width / math.sin(delta)
        sb = d_a * math.sin(gamma) / D
        if sb < 1.0:
            ang_b = math.asin(sb)
            ang_a = math.pi - gamma - ang_b
            if ang_a > 0.5 * math.pi:  # the camera behind A (not between the two)
                d_b = D * math.sin(ang_a) / math.sin(gamma)
                c = b + d_b * (math.cos(ang_b) * u + math.sin(ang_b) * n)
    if c is None:
        return _thirds_pose(a, hb, D, u, n, width * math.cos(phi), focal_px, shoulder, phi)
    eb = (b - c) / np.linalg.norm(b - c)
    # the optical axis: B's direction turned by beta toward A
    ea = (a - c) / np.linalg.norm(a - c)
    sgn = 1.0 if eb[0] * ea[1] - eb[1] * ea[0] > 0 else -1.0
    cb, sbb = math.cos(sgn * beta), math.sin(sgn * beta)
    d = np.array([cb * eb[0] - sbb * eb[1], sbb * eb[0] + cb * eb[1]])
    return _tilted_pose(np.array([c[0], c[1], hb[2]]), d, phi)


def eyes_on_third_tilt(height: int, focal_px: float) -> float:
    """The pitch (rad, down) of a camera at the speaker's eye height that images those
    eyes on the upper third line: a horizontal ray is imaged at ``y = -tan(phi)``
    (pinhole, y down), the line a third of the height from the top at
    ``y = -(1/3) (h/2) / f`` (:func:`director.framing.line_y`), so
    ``phi = atan(h / (6 f))`` -- the headroom of a medium shot (Arijon, Mascelli: the
    eyes on the upper third), where a level axis put them on the centre line."""
    return math.atan(height / (6.0 * focal_px))


def _tilted_pose(eye, d, phi: float) -> np.ndarray:
    """The pose at ``eye`` looking along the horizontal direction ``d`` pitched down by
    ``phi`` (no roll: the image's x axis stays horizontal)."""
    fwd = np.array([d[0] * math.cos(phi), d[1] * math.cos(phi), -math.sin(phi)])
    pose, _ = look_at_pose(eye, eye + fwd)
    return pose


def _thirds_pose(a, hb, D, u, n, width, focal_px, shoulder, phi=0.0):
    """The split of A's axis and B's head on the two thirds (over_shoulder_pose's
    fallback): the camera ``shoulder`` m beside A, s behind it, with
    ``theta(s) = atan(shoulder / s) - atan(shoulder / (s + D))`` = the thirds' angle
    ``2 atan(w / 6f)`` (bisection), the optical axis bisecting the two directions,
    pitched down by ``phi`` (``width`` is then the level-equivalent one, cos(phi) w)."""
    b = hb[:2]
    alpha = 2.0 * math.atan(width / (6.0 * focal_px))
    s = _solve_s(D, shoulder, alpha)
    if s is None:
        return None
    c = a + s * u + shoulder * n
    ea, eb = (a - c) / np.linalg.norm(a - c), (b - c) / np.linalg.norm(b - c)
    d = ea + eb
    d = d / np.linalg.norm(d)
    return _tilted_pose(np.array([c[0], c[1], hb[2]]), d, phi)


def _solve_s(D: float, shoulder: float, alpha: float) -> float | None:
    def theta(s):
        return math.atan2(shoulder, s) - math.atan2(shoulder, s + D)

    if alpha >= theta(0.0) - 1e-9:
        return None
    lo, hi = 0.0, 1.0
    while theta(hi) > alpha:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if theta(mid) > alpha else (lo, mid)
    return 0.5 * (lo + hi)


def _sized(axis_a, head_b, width, focal_px, side, size, height):
    sz = F.size_of(size)
    a = np.asarray(axis_a, dtype=float)[:2]
    hb = np.asarray(head_b, dtype=float)
    b = hb[:2]
    D = float(np.linalg.norm(a - b))
    if D < 0.2:
        return None
    height = height or int(round(width * 9 / 16))
    th = (height / 2) / focal_px  # tan(fov / 2), vertical
    alpha = 2.0 * math.atan(width / (6.0 * focal_px))
    z_want = F.SPANS[sz.name] / (2.0 * th)  # B's depth for that size
    u = (a - b) / D
    n = side * np.array([-u[1], u[0]])

    def place(shoulder):
        s = _solve_s(D, shoulder, alpha)
        if s is None:
            return None, None
        c = a + s * u + shoulder * n
        ea, eb = (a - c) / np.linalg.norm(a - c), (b - c) / np.linalg.norm(b - c)
        d = (ea + eb) / np.linalg.norm(ea + eb)
        return c, (s, d, float((b - c) @ d))  # B's depth along the axis

    lo, hi = 0.05, 3.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        c, info = place(mid)
        if info is None or info[2] > z_want:
            hi = mid
        else:
            lo = mid
    c, info = place(0.5 * (lo + hi))
    if info is None or abs(info[2] - z_want) > 0.05 * z_want or info[0] < 0.35:
        return None
    _s, d, zb = info
    # tilt (pitch down by phi) so that B's skull lands on the size's top line
    skull = F.REST["skull"] - F.REST["eyes"]
    phi = math.atan(-F.line_y(sz.top_line, th)) - math.atan(skull / zb)
    eye = np.array([c[0], c[1], hb[2]])
    fwd = np.array([d[0] * math.cos(phi), d[1] * math.cos(phi), -math.sin(phi)])
    pose, _ = look_at_pose(eye, eye + fwd)
    return pose


class OverShoulder(FeatureServo):
    """The dialogue shot of thesis Fig 5.9 (§5.2.2.2): placed at
    :func:`over_shoulder_pose` (the coarse look-at / look-from placement of the
    thesis, here exact), then a servo on a point at the speaker's head and a line
    along the other actor's body axis (the line forbids the roll); s* is their image
    from that pose (the thirds).  Done at convergence; it keeps servoing (the actors
    may move) whether the camera is live or not.  ``axis_fn(t)`` is a point of the
    other actor's body axis, ``head_fn(t)`` the speaker's head."""

    kind = "over_shoulder"

    def __init__(self, axis_fn, head_fn, side: float = 1.0, axis_vel=None, head_vel=None,
                 size: str | None = None, half_width: float = NEAR_HALF_WIDTH):
        super().__init__(self._make, gain=2.0, precision=0.01, converge_done=True,
                         timeout=None, v_max=1.5, w_max=1.2, level_roll=True,
                         dsdt_fn=self._dsdt if axis_vel is not None else None)
        self.axis_fn, self.head_fn, self.side = axis_fn, head_fn, side
        self.axis_vel, self.head_vel = axis_vel, head_vel
        self.size = size
        self.half_width = float(half_width)
        self.placement: np.ndarray | None = None
        self.s_star: np.ndarray | None = None

    def features(self, t: float) -> Stack:
        """The head point and the axis line at time t (built once per t: the step and
        its tracking term read the same)."""
        got = getattr(self, "_features_at", None)
        if got is not None and got[0] == t:
            return got[1]
        f = Stack([Point(self.head_fn(t)), Line(self.axis_fn(t), UP)])
        self._features_at = (t, f)
        return f

    def _dsdt(self, cMw, t):
        """Tracking (thesis eq 2.10-2.11, alpha = 1): each feature moves with its own
        actor -- the head point with the speaker, the axis line with the other."""
        ph = object_twist_in_camera(cMw, self.head_vel(t))
        pa = object_twist_in_camera(cMw, self.axis_vel(t))
        point, line = self.features(t).features
        return np.concatenate([point.dsdt_object(cMw, ph), line.dsdt_object(cMw, pa)])

    def _make(self, world, t):
        if self.s_star is None:
            self.s_star = self.features(t).value(inv(self.placement))
        return self.features(t), self.s_star, None

    def begin(self, cam, world, t):
        super().begin(cam, world, t)
        self.placement = over_shoulder_pose(self.axis_fn(t), self.head_fn(t), cam.width,
                                            cam.focal_px, self.side, size=self.size,
                                            height=cam.height, half_width=self.half_width)
        self.s_star = None
        if self.placement is None:
            self.placement = cam.pose.copy()
            why = (f"the size {self.size} is too tight for this pair and lens"
                   if self.size else "the actors are at the same place or the field of "
                   "view is too wide")
            self.fail(f"no over-the-shoulder shot: {why}")
            self._placed = False
            return
        # placed at once (before the engine records the tick): a cut to a camera given
        # this shot in the same tick shows it placed, never its previous framing
        cam.pose = self.placement.copy()
        self._placed = True

    def step(self, cam, world, t, dt):
        if not self._placed and self.report.status != IMPOSSIBLE:
            self._placed = True
            cam.pose = self.placement.copy()  # the placement, then the servo from there
        if self.report.status != IMPOSSIBLE and self.axis_vel is not None:
            pose = self._step_fused(cam, t, dt)
            if pose is not None:
                return pose
        return super().step(cam, world, t, dt)

    def _step_fused(self, cam, t: float, dt: float):
        """The servo step of :class:`FeatureServo` for this task -- the head point
        (thesis eq 2.6) and the axis line (Annex B, :class:`servo.features.Line`)
        stacked, current interaction matrix L (4 x 6), each feature's motion with its
        actor fed forward (eq 2.10-2.11, alpha = 1): ``T = -lambda L+ e - L+ ds/dt``
        (eq 2.13), ``L+ = L^T (L L^T)^-1`` by a Cholesky factorisation of the 4 x 4
        ``L L^T`` whose pivots are also the rank test (:func:`servo.linalg.pinv_small`'s
        threshold) -- in float arithmetic (:mod:`servo.se3_float`), the same law as the
        general path within rounding.  None (the general path decides and reports)
        when the head is behind the image plane, the line degenerate, L
        ill-conditioned or the twist not finite."""
        if self.s_star is None:
            self.s_star = self.features(t).value(inv(self.placement))
        R, c = V.pose_parts(cam.pose)  # wRc and the camera's position
        h = self.head_fn(t).tolist()
        a = self.axis_fn(t).tolist()
        # the head point in the camera frame, P = R^T (h - c)
        X, Y, Z = V.tmul(R, (h[0] - c[0], h[1] - c[1], h[2] - c[2]))
        if not Z > MIN_DEPTH:
            return None
        iz = 1.0 / Z
        x, y = X * iz, Y * iz
        # the axis line: a point and the up direction in the camera frame, n = P x u
        P = V.tmul(R, (a[0] - c[0], a[1] - c[1], a[2] - c[2]))
        u = (R[2][0], R[2][1], R[2][2])  # R^T (0, 0, 1)
        n = V.cross(P, u)
        n0, n1, n2 = n
        r2 = n0 * n0 + n1 * n1
        if not (P[2] > MIN_DEPTH or abs(u[2]) > 1e-9) or r2 < 1e-18 * max(
                1.0, n2 * n2) or V.norm(n) < 1e-9:
            return None  # (Line's degeneracies: the general path names them)
        r = math.sqrt(r2)
        rho, theta = -n2 / r, math.atan2(n1, n0)
        # L rows: the point's (eq 2.6), the line's (J [u]x | J [n]x), J = d(rho, theta)/dn
        j0 = (n2 * n0 / (r2 * r), n2 * n1 / (r2 * r), -1.0 / r)
        j1 = (-n1 / r2, n0 / r2, 0.0)
        rows = [(-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y),
                (0.0, -iz, y * iz, 1.0 + y * y, -(x * y), -x),
                _jskew(j0, u) + _jskew(j0, n), _jskew(j1, u) + _jskew(j1, n)]
        ss = self.s_star.tolist()
        dth = theta - ss[3]
        dth = math.pi - (math.pi - dth) % (2.0 * math.pi)  # wrapped to (-pi, pi]
        e = (x - ss[0], y - ss[1], rho - ss[2], dth)
        # ds/dt of each feature's own actor: -L[:, :3] (R^T v)
        vh = V.tmul(R, self.head_vel(t).tolist())
        va = V.tmul(R, self.axis_vel(t).tolist())
        ds = [-(rows[k][0] * v[0] + rows[k][1] * v[1] + rows[k][2] * v[2])
              for k, v in ((0, vh), (1, vh), (2, va), (3, va))]
        # G = L L^T = C C^T (C lower triangular), its pivots the rank test
        G = [[_dot6(rows[i], rows[j]) for j in range(4)] for i in range(4)]
        C = [[0.0] * 4 for _ in range(4)]
        for i in range(4):
            for j in range(i + 1):
                acc = G[i][j] - sum(C[i][k] * C[j][k] for k in range(j))
                if i == j:
                    if not acc > 0.0:
                        return None
                    C[i][i] = math.sqrt(acc)
                else:
                    C[i][j] = acc / C[j][j]
        d = (C[0][0], C[1][1], C[2][2], C[3][3])
        if not min(d) > CHOLESKY_PIVOT_RATIO * max(d):
            return None
        lam = self.gain
        b = [-lam * e[k] - ds[k] for k in range(4)]
        yv = [0.0] * 4
        for i in range(4):  # C y = b, C^T z = y
            yv[i] = (b[i] - sum(C[i][k] * yv[k] for k in range(i))) / C[i][i]
        z = [0.0] * 4
        for i in range(3, -1, -1):
            z[i] = (yv[i] - sum(C[k][i] * z[k] for k in range(i + 1, 4))) / C[i][i]
        T = [sum(rows[k][j] * z[k] for k in range(4)) for j in range(6)]
        # saturation (servo.law.saturate): one factor for the whole twist
        scale = 1.0
        mv = max(abs(T[0]), abs(T[1]), abs(T[2]))
        mw = max(abs(T[3]), abs(T[4]), abs(T[5]))
        if mv > self.v_max:
            scale = max(scale, mv / self.v_max)
        if mw > self.w_max:
            scale = max(scale, mw / self.w_max)
        if scale > 1.0:
            T = [v / scale for v in T]
        if not math.isfinite(sum(T)):
            return None
        e2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3]
        err = math.sqrt(e2)
        self.report.error = err
        self.report.features = _pixels(cam, (x, y, rho, theta))
        if getattr(self, "_desired_of", None) is not self.s_star:
            self._desired_px, self._desired_of = _pixels(cam, self.s_star), self.s_star
        self.report.desired = self._desired_px
        self.twist = np.array(T)
        pose = V.to_pose(*V.exp_twist_level(R, c, T, dt))  # level (Annex A)
        if not self._done and e2 < self.precision * self.precision:
            if self._converged_at is None:
                self._converged_at = t
            if t + dt - self._converged_at >= self.hold - 1e-9:
                self.finish(err)
        return pose

    # -- the two laws, for checks and tests ---------------------------------------------
    def fused_step(self, cam, t: float, dt: float):
        """The fused float step (:meth:`_step_fused`), or None where it declines."""
        return self._step_fused(cam, t, dt)

    def general_step(self, cam, world, t, dt):
        """:meth:`step` by the general law of :class:`FeatureServo` only (the fused
        step not tried): the reference the fused step is checked against."""
        if not self._placed and self.report.status != IMPOSSIBLE:
            self._placed = True
            cam.pose = self.placement.copy()
        return super().step(cam, world, t, dt)


def _jskew(j, a) -> tuple:
    """The row ``j^T [a]x`` (:func:`servo.se3.skew`), 3 floats."""
    return (j[1] * a[2] - j[2] * a[1], j[2] * a[0] - j[0] * a[2], j[0] * a[1] - j[1] * a[0])


def _dot6(p, q) -> float:
    return (p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3] + p[4] * q[4]
            + p[5] * q[5])
