"""The film report: a run folder read as a film -- shot list, statistics, rule checks.

``director report RUN [--json] [--png]`` reads ``RUN/recording`` (and the story it names,
to rebuild the world for the visibility checks) and prints:

* the **shot list**: one shot per stretch of the director's cut with one live camera
  filming one subject -- ``start``, ``end`` (s), ``camera``, ``size`` (the size class of
  :mod:`director.framing`, from the height the frame spans at the subject),
  ``subject`` (from the live camera's task: ``shot`` / ``pursuit`` / ``look_at_painting``
  / ``over_shoulder``'s speaker ...; when the task names none -- a look-at of a point,
  rails, a pan -- from what is in frame: over a dozen ticks of the shot, the thing
  nearest the optical axis that is in frame and unoccluded -- an actor (its eyes point)
  before any object; an object is a named solid whose centre is in frame and whose box
  fits in it (a text panel, a title card, may overfill it), not a plane, a marker, a
  hidden zone or a background that overfills the frame; the most frequent wins;
  ``subject_from`` says ``task`` or ``frame``; "" when nothing is -- an inferred subject
  names the shot and sets its size, the rules and the visible fraction keep judging
  what the task asked for, as the engine's editor does), ``transition``
  into it: ``cut`` (the live camera changes), ``blend`` (a ``blend_to`` was recorded:
  a task ``CAM:blend_to@t`` in the tick's task table) or ``move`` (same camera, new
  subject: an animated transition, thesis §5.2.2);
* **size of an object's shot** (a painting insert, a text panel): the human scale of
  :func:`director.framing.classify` reads a frame's span against a body, so an object is
  classed by its share of the frame height instead (its box's projected height over the
  frame's, median over the shot; :data:`OBJECT_SIZES`): >= 0.9 ``extreme_close`` (a
  detail: it overfills the frame), >= 0.6 ``close`` (an insert), >= 0.45
  ``medium_close``, >= 0.3 ``medium``, >= 0.2 ``medium_long``, >= 0.1 ``full``, else
  ``long`` (a thing in its space) -- the bounds follow the share a framed head takes
  from ``close`` (0.52) down;
* **statistics**: shot lengths (mean, median, min, max; a lognormal fit by maximum
  likelihood -- mu, sigma of log lengths, Salt's measure of editing pace), counted
  over the shots ended by a transition (the last one is cut short by the end of the
  film and is left out of the statistics, not of the list);
* **rule checks** (thesis §5.2.2, Arijon):
  ``line_of_action_violations`` -- a cut between two shots of the same pair of
  actors whose cameras are on the two sides of the line through them (a camera within
  15 deg of the line, seen from the pair's middle, is neutral and breaks no rule);
  ``jump_cuts`` -- a cut to the same subject that changes the viewing direction by
  less than 30 deg (horizontal) and keeps the size class (the 30-degree rule);
  ``short_shots`` -- shots ended by a transition before ``film.min_shot`` s;
  ``forced_cuts`` -- cuts a behaviour forced before ``film.min_shot``
  (``cut_to(camera, true)``: allowed, and counted as a violation);
  ``dead_air_s`` -- time during which nobody holds ``viewpoint`` or the live camera
  has no task (a frozen, unattended frame), in stretches of at least 0.5 s (a
  one-tick handover between two behaviours is not dead air);
  ``frozen_s`` -- dead air in spirit: the total length of the stretches, each longer
  than :meth:`FilmAnalysis.frozen_limit` = ``max(film.min_shot, 8 s)``, during which
  the picture does not move -- the live camera still (below
  :data:`FilmAnalysis.STILL_V` m/s and :data:`FilmAnalysis.STILL_W_DEG` deg/s), no
  actor whose eyes are in frame moving (eyes or feet below :data:`FilmAnalysis.STILL_V`)
  and the shot's subject object still; a cut (another live camera) ends a stretch.
  8 s: two thirds of the default ``max_shot``, longer than any still insert of the
  shipped stories after issue 8's fixes, shorter than the museum's 11.6 s end frame
  the issue complained of (``frozen_times`` lists the stretches' [start, end]);
* **camera work**: ``subject_visible_fraction`` -- the fraction of live frames whose
  subject is in frame and unoccluded (an actor: its eyes point; an object: at least
  half of its box corners and centre; occluders: the scene's solids by ray casts,
  and the other actors as capsules; during a blend, until the new subject is first
  in view, the last shot's subject counts: the frame is on its way between them),
  ``frames_subject_off_screen``,
  ``min_camera_actor_distance_m`` -- the least distance from any camera to any actor's
  capsules (body and head, :func:`actor_capsules`) over the run,
  ``max_camera_accel`` (m/s^2), ``max_camera_angular_accel_deg`` (deg/s^2) and
  ``max_camera_jerk`` (m/s^3) of the live camera, by finite differences of its
  recorded poses over stretches where it stays live (a camera moving while not
  live is not on screen).

Story keys (``film:`` in the story YAML, all optional): ``min_shot`` (1.5 s),
``max_shot`` (12 s), ``clearance`` (0.5 m), ``accel`` (2.0 m/s^2),
``angular_accel`` (180 deg/s^2); the report reads them for its checks.

With ``--json`` the last line printed is one JSON object with (at least) ``shots``,
``shot_length_s`` {mean, median, min, max, lognormal_mu, lognormal_sigma},
``line_of_action_violations``, ``jump_cuts``, ``short_shots``, ``dead_air_s``,
``subject_visible_fraction``, ``min_camera_actor_distance_m``, ``max_camera_accel``.
``--png`` writes ``RUN/film_report.png``: the timeline strip, one thumbnail per shot
placed at its time, framed in its camera's colour.

Exit codes: 0 ok, 2 a bad run folder (clean one-line message).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

FILM_DEFAULTS = {"min_shot": 1.5, "max_shot": 12.0, "clearance": 0.5, "accel": 2.0,
                 "angular_accel": 180.0}
from director.camera_motion import BODY_R, actor_capsules  # noqa: E402,F401
from director.editing import (  # noqa: E402  (the rules, written once)
    JUMP_DEG,
    side_of_line,
)
from director.errors import DirectorError  # noqa: E402
from director.framing import anthropometry, classify  # noqa: E402
from director.recording import Recording, RecordingError  # noqa: E402
from director.scenario_report import ScenarioReportError, report_fields  # noqa: E402
from servo.camera import CameraParameters  # noqa: E402
from servo.se3 import inverse_transform_points, log_so3  # noqa: E402

#: an object's share of the frame height -> size class (lower bounds, tightest first)
OBJECT_SIZES = ((0.9, "extreme_close"), (0.6, "close"), (0.45, "medium_close"),
                (0.3, "medium"), (0.2, "medium_long"), (0.1, "full"), (0.0, "long"))


def object_size_class(fraction: float) -> str:
    """The size class of an object covering ``fraction`` of the frame height."""
    if not math.isfinite(fraction) or fraction <= 0:
        return "unknown"
    return next(name for low, name in OBJECT_SIZES if fraction >= low)


class ReportError(DirectorError, ValueError):
    """A run folder that cannot be reported on."""


def film_settings(source: str) -> dict:
    """The story's ``film:`` keys over the defaults (:data:`FILM_DEFAULTS`, the same as
    :class:`director.story.FilmSettings`'s)."""
    import yaml

    try:
        data = yaml.safe_load(source) or {}
    except yaml.YAMLError:
        data = {}
    film = data.get("film") if isinstance(data, dict) else None
    out = dict(FILM_DEFAULTS)
    if isinstance(film, dict):
        for k in FILM_DEFAULTS:
            v = film.get(k)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                out[k] = float(v)
    return out


def point_segment_distance(p, a, b) -> float:
    p, a, b = (np.asarray(v, float) for v in (p, a, b))
    ab = b - a
    n = float(ab @ ab)
    s = 0.0 if n < 1e-12 else float(np.clip((p - a) @ ab / n, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + s * ab)))


def capsule_distance(p, capsules) -> float:
    """Distance from point p to the surface of the nearest capsule (0 inside)."""
    return max(0.0, min(point_segment_distance(p, a, b) - r for a, b, r in capsules))


def segment_distance(p1, q1, p2, q2) -> float:
    """Least distance between segments p1-q1 and p2-q2 (closed form, Ericson,
    *Real-Time Collision Detection* §5.1.9)."""
    p1, q1, p2, q2 = (np.asarray(v, float) for v in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    if a < 1e-12 and e < 1e-12:
        return float(np.linalg.norm(r))
    if a < 1e-12:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e < 1e-12:
            t, s = 0.0, min(max(-c / a, 0.0), 1.0)
        else:
            b = float(d1 @ d2)
            den = a * e - b * b
            s = min(max((b * f - c * e) / den, 0.0), 1.0) if den > 1e-12 else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, min(max(-c / a, 0.0), 1.0)
            elif t > 1.0:
                t, s = 1.0, min(max((b - c) / a, 0.0), 1.0)
    return float(np.linalg.norm((p1 + s * d1) - (p2 + t * d2)))


def segment_hits_capsule(o, q, a, b, r) -> bool:
    """Does the segment o -> q pass within r of the segment a -> b?"""
    return segment_distance(o, q, a, b) < r


@dataclass
class Shot:
    start: float
    end: float
    camera: str
    size: str
    subject: str
    transition: str
    primitive: str = ""
    pair: list = field(default_factory=list)
    side: float = 0.0  # side of the line of interest at the shot's start
    side_end: float = 0.0
    view_start: list = field(default_factory=list)  # subject -> camera (horizontal)
    view_end: list = field(default_factory=list)

    @property
    def length(self) -> float:
        return self.end - self.start

    subject_from: str = "task"  # task | frame (inferred from what is in frame)

    def public(self) -> dict:
        d = asdict(self)
        for k in ("pair", "side", "side_end", "view_start", "view_end"):
            d.pop(k)
        d["start"], d["end"] = round(self.start, 3), round(self.end, 3)
        return d


# --------------------------------------------------------------------------- the analysis


def _subject_of(task: dict | None) -> tuple[str, list]:
    """(subject, pair) named by a camera task of the recording."""
    if not task:
        return "", []
    prim, args = task.get("primitive", ""), [a for a in task.get("args", [])
                                              if isinstance(a, str)]
    if prim == "over_shoulder" and len(args) >= 2:
        return args[1], [args[0], args[1]]
    if prim == "group_shot" and len(args) >= 3:  # (outermost pair, the others, size)
        return "+".join(sorted(args[:-1])), list(args[:2])
    if (prim == "two_shot" and len(args) >= 2) or (prim == "master" and len(args) >= 3):
        return "+".join(args[:2]), list(args[:2])
    if args:
        return args[0], []
    return "", []


class FilmAnalysis:
    """The measurements of a run folder (see the module docstring)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        rec_dir = self.folder / "recording"
        if not rec_dir.is_dir():
            raise ReportError(f"{self.folder}: not a run folder (no recording/ inside); "
                              "make one with `director run STORY --out DIR`")
        try:
            self.rec = Recording.open(rec_dir)
        except RecordingError as exc:
            raise ReportError(str(exc)) from None
        if len(self.rec) == 0:
            raise ReportError(f"{rec_dir}: the recording holds no tick")
        self.meta = self.rec.meta if isinstance(self.rec.meta, dict) else {}
        copy = self.folder / "story.yaml"
        source = copy.read_text(encoding="utf-8") if copy.is_file() else ""
        self.film = film_settings(source)
        self.dt = float(self.rec.dt)
        self.times = np.asarray(self.rec.times, float)
        self.n = len(self.rec)
        self._world()

    # -- the world ------------------------------------------------------------------
    def _world(self) -> None:
        # the story and humanoid stack (pydantic, Pinocchio, the engine): loaded by a run's
        # analysis only, so the geometry helpers (capsule_distance, ...) import light
        from director.engine import EngineWorld
        from director.humanoid_agent import H2W_R, HumanoidAgent
        from director.scene_build import build_world
        from director.story import StoryError, load_story
        from servo.humanoid.model import load_humanoid

        name = self.meta.get("story")
        if not isinstance(name, str) or not name:
            raise ReportError(f"{self.folder}: the recording does not name its story")
        try:
            self.story = load_story(Path(name))
            self.world = build_world(self.story, EngineWorld)
        except (StoryError, OSError) as exc:
            raise ReportError(f"cannot rebuild the world of this run from {name}: "
                              f"{str(exc).splitlines()[0]}") from None
        self.fov = {c.name: float(c.fov) for c in self.story.cameras}
        size = self.meta.get("size") or [self.story.render.width, self.story.render.height]
        self.width, self.height = int(size[0]), int(size[1])
        self.actors = [a for a in self.rec.actors]
        self.pose_index = {n: i for i, n in enumerate(self.rec.pose_names)}
        poses = self.rec._a["poses"]
        self.cam_pos = {c: poses[:, self.pose_index[c], :3, 3].copy()
                        for c in self.fov if c in self.pose_index}
        self.cam_R = {c: poses[:, self.pose_index[c], :3, :3].copy()
                      for c in self.fov if c in self.pose_index}
        self.cam_pose = {c: poses[:, self.pose_index[c]].copy()
                         for c in self.fov if c in self.pose_index}
        # the cameras' intrinsics at the recorded image size (as director.world.Camera's)
        self.cam_params = {c: CameraParameters.from_vfov(self.width, self.height, f)
                           for c, f in self.fov.items()}
        self.obj_pose = {o: poses[:, i] for o, i in self.pose_index.items()
                         if o in self.world.objects}
        # actors: feet, eyes, skull, chin, soles per tick (FK of the recorded q)
        self.feet, self.eyes, self.skull, self.chin = {}, {}, {}, {}
        from director.humanoid_agent import actor_humanoid  # as _world's imports

        specs = {a.name: a for a in self.story.actors}
        for name in self.actors:
            spec = specs.get(name)
            h = actor_humanoid(spec) if spec is not None else load_humanoid()
            an = anthropometry(h)
            ground = HumanoidAgent(name, h, spec.position if spec else (0, 0),
                                   spec.heading if spec else 0.0,
                                   np.random.default_rng(0)).ground
            off = np.array([0.0, 0.0, ground])
            q_all = self.rec.joints(name)
            ri = [h.q_index(n) for n in ("root_x", "root_y", "root_z")]
            feet, eyes, skull, chin = (np.zeros((self.n, 3)) for _ in range(4))

            # what anthropometry.points reads of an agent: ground, q, head()
            ag = SimpleNamespace(ground=ground)
            for k in range(self.n):
                q = q_all[k]
                r = H2W_R @ q[ri] + off
                feet[k] = (r[0], r[1], 0.0)
                e = H2W_R @ h.eyes_pose(q)[:3, 3] + off
                eyes[k] = e
                ag.q = q
                ag.head = (lambda e=e: e)
                pts = an.points(ag, q=q)
                skull[k], chin[k] = pts["skull"], pts["neck"]
            self.feet[name], self.eyes[name] = feet, eyes
            self.skull[name], self.chin[name] = skull, chin

    def _set_objects(self, k: int) -> None:
        for o, arr in self.obj_pose.items():
            self.world.objects[o].pose = arr[k]

    # -- per tick ---------------------------------------------------------------------
    def live(self) -> list:
        return self.rec.live_cameras()

    def camera_task(self, k: int, cam: str) -> dict | None:
        tasks = self.rec.meta_at(k).get("tasks", {})
        # the camera's latest started task (on the tick of a re-tasking the table also
        # lists the one it replaced)
        best, when = None, -math.inf
        for key, t in sorted(tasks.items()):
            if t.get("agent") == cam and t.get("primitive") not in ("blend_to", "cut_to"):
                try:
                    started = float(key.rsplit("@", 1)[1])
                except (IndexError, ValueError):
                    started = -math.inf
                if started >= when:
                    best, when = dict(t, key=key), started
        return best

    def blends(self, k: int) -> dict[str, dict]:
        """Cameras entered by a ``blend_to`` recorded at tick k."""
        out = {}
        for key, t in self.rec.meta_at(k).get("tasks", {}).items():
            if t.get("primitive") == "blend_to":
                out[t.get("agent")] = dict(t, key=key)
        return out

    def subject_point(self, subject: str, k: int) -> np.ndarray | None:
        if subject in self.eyes:
            return self.eyes[subject][k]
        if "+" in subject:
            pts = [self.eyes[s][k] for s in subject.split("+") if s in self.eyes]
            return np.mean(pts, axis=0) if pts else None
        if subject in self.world.objects:
            self._set_objects(k)
            return self.world.objects[subject].aabb().center.copy()
        if subject in self.cam_pos:
            return self.cam_pos[subject][k]
        return None

    def span_at(self, cam: str, subject: str, k: int) -> float:
        """Height (m) the frame of ``cam`` spans at the subject's depth."""
        p = self.subject_point(subject, k)
        if p is None:
            return math.nan
        z = float(self.cam_R[cam][k][:, 2] @ (p - self.cam_pos[cam][k]))
        if z <= 1e-6:
            return math.nan
        return 2.0 * z * math.tan(math.radians(self.fov[cam]) / 2)

    def _project(self, cam: str, k: int, p: np.ndarray):
        pc = inverse_transform_points(self.cam_pose[cam][k], p)
        if pc[2] <= 1e-6:
            return None
        uv, _ = self.cam_params[cam].project(pc)
        return uv[0], uv[1]

    def _in_frame(self, cam, k, p) -> bool:
        uv = self._project(cam, k, p)
        return uv is not None and 0 <= uv[0] <= self.width and 0 <= uv[1] <= self.height

    def _occluded(self, cam: str, k: int, p: np.ndarray, subject: str) -> bool:
        c = self.cam_pos[cam][k]
        self._set_objects(k)
        ignore = [s for s in subject.split("+")] if subject else []
        if not self.world.line_of_sight(c, p, ignore=ignore):
            return True
        for a in self.actors:
            if a in ignore:
                continue
            for lo, hi, r in actor_capsules(self.feet[a][k], self.eyes[a][k]):
                if segment_hits_capsule(c, p, lo, hi, r):
                    return True
        return False

    def subject_visible(self, cam: str, subject: str, k: int) -> tuple[bool, bool]:
        """(in frame, visible) of the shot's subject at tick k."""
        if not subject:
            return True, True
        names = subject.split("+")
        if all(n in self.eyes for n in names):
            pts = [self.eyes[n][k] for n in names]
            inside = all(self._in_frame(cam, k, p) for p in pts)
            vis = inside and not any(self._occluded(cam, k, p, subject) for p in pts)
            return inside, vis
        if subject in self.world.objects:
            self._set_objects(k)
            box = self.world.objects[subject].aabb()
            c, h = box.center, 0.5 * (box.hi - box.lo)
            # the centre and four points of the box's middle cross (0.8 of the way to the
            # faces): a flat painting keeps them on its surface
            pts = [c] + [c + 0.8 * np.array(v) * h for v in
                         ((1, 1, 1), (-1, -1, 1), (1, -1, -1), (-1, 1, -1))]
            inside = [p for p in pts if self._in_frame(cam, k, p)]
            if 2 * len(inside) < len(pts):
                return False, False
            ok = [p for p in inside if not self._occluded(cam, k, p, subject)]
            return True, 2 * len(ok) >= len(pts)
        p = self.subject_point(subject, k)
        if p is None:
            return True, True
        inside = self._in_frame(cam, k, p)
        return inside, inside and not self._occluded(cam, k, p, subject)

    # -- the film -----------------------------------------------------------------------
    def shots(self) -> list[Shot]:
        lives = self.live()
        out: list[Shot] = []
        cur = None
        for k in range(self.n):
            cam = lives[k]
            task = self.camera_task(k, cam) if cam else None
            subject, pair = _subject_of(task)
            if cur is None:
                cur = dict(start=k, camera=cam, subject=subject, pair=pair, transition="cut",
                           primitive=(task or {}).get("primitive", ""))
                continue
            trans = None
            if cam != cur["camera"]:
                trans = "blend" if cam in self.blends(k) else "cut"
            elif subject != cur["subject"] and subject and cur["subject"]:
                trans = "move"
            if trans is not None:
                out.append(self._close(cur, k))
                cur = dict(start=k, camera=cam, subject=subject, pair=pair, transition=trans,
                           primitive=(task or {}).get("primitive", ""))
            elif not cur["subject"] and subject:  # the task names its subject later
                cur["subject"], cur["pair"] = subject, pair
                cur["primitive"] = (task or {}).get("primitive", "")
        if cur is not None:
            out.append(self._close(cur, self.n))
        return out

    def _pair_for(self, subject: str, pair: list) -> list:
        if len(pair) == 2:
            return sorted(pair)
        names = subject.split("+") if subject else []
        if len(self.actors) == 2 and any(n in self.actors for n in names):
            return sorted(self.actors)
        return []

    def _side(self, cam: str, pair: list, k: int) -> float:

        if len(pair) != 2 or pair[0] not in self.feet or pair[1] not in self.feet:
            return 0.0
        return side_of_line(self.feet[pair[0]][k], self.feet[pair[1]][k],
                            self.cam_pos[cam][k])

    def _view(self, cam: str, subject: str, k: int) -> list:
        p = self.subject_point(subject, k) if subject else None
        if p is None:
            return []
        d = (self.cam_pos[cam][k] - p)[:2]
        n = np.linalg.norm(d)
        return [] if n < 1e-6 else list(d / n)

    def _things(self) -> list[str]:
        """The scene's named objects a shot may be of (see the module docstring)."""
        if not hasattr(self, "_things_c"):
            self._things_c = [n for n, o in self.world.objects.items()
                              if o.visible and "/" not in n
                              and o.kind not in ("plane", "marker", "actor")]
        return self._things_c

    def _object_fraction(self, cam: str, name: str, k: int) -> float:
        """The object's box's projected height over the frame height at tick k (nan
        when a corner is behind the camera)."""
        self._set_objects(k)
        box = self.world.objects[name].aabb()
        lo, hi = box.lo, box.hi
        vs = []
        for x in (lo[0], hi[0]):
            for y in (lo[1], hi[1]):
                for z in (lo[2], hi[2]):
                    uv = self._project(cam, k, np.array([x, y, z]))
                    if uv is None:
                        return math.nan
                    vs.append(uv)
        a = np.asarray(vs)
        return float((a[:, 1].max() - a[:, 1].min()) / self.height)

    def _object_fits(self, cam: str, name: str, k: int) -> bool:
        self._set_objects(k)
        box = self.world.objects[name].aabb()
        lo, hi = box.lo, box.hi
        pts = [self._project(cam, k, np.array([x, y, z])) for x in (lo[0], hi[0])
               for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        if any(p is None for p in pts):
            return False
        a = np.asarray(pts)
        return bool(np.ptp(a[:, 0]) <= self.width and np.ptp(a[:, 1]) <= self.height)

    def infer_subject(self, cam: str, k0: int, k1: int) -> str:
        """The shot's subject from what is in frame (see the module docstring)."""
        votes: dict[str, int] = {}
        step = max(1, (k1 - k0) // 12)
        for k in range(k0, k1 + 1, step):
            axis = self.cam_R[cam][k][:, 2]
            c = self.cam_pos[cam][k]
            best, best_ang = "", math.inf
            for group in (self.actors, self._things()):
                for name in group:
                    if name in self.eyes:
                        p = self.eyes[name][k]
                    else:
                        self._set_objects(k)
                        p = self.world.objects[name].aabb().center.copy()
                    d = p - c
                    n = float(np.linalg.norm(d))
                    if n < 1e-6 or not self._in_frame(cam, k, p):
                        continue
                    if name not in self.eyes and not (
                            self.world.objects[name].kind == "text"
                            or self._object_fits(cam, name, k)):
                        continue
                    if self._occluded(cam, k, p, name):
                        continue
                    ang = math.acos(float(np.clip(axis @ d / n, -1, 1)))
                    if ang < best_ang:
                        best, best_ang = name, ang
                if best:  # an actor in frame comes before any object
                    break
            if best:
                votes[best] = votes.get(best, 0) + 1
        return max(sorted(votes), key=lambda n: votes[n]) if votes else ""

    def _close(self, cur: dict, end_k: int) -> Shot:
        cam, subject = cur["camera"], cur["subject"]
        k0, k1 = cur["start"], max(cur["start"], end_k - 1)
        origin = "task"
        if cam in self.cam_pos and not subject:
            subject = self.infer_subject(cam, k0, k1)
            origin = "frame" if subject else "task"
        size = "unknown"
        samples = range(k0, k1 + 1, max(1, (k1 - k0) // 20))
        if cam in self.cam_pos and subject in self.world.objects and subject not in self.eyes:
            fr = [self._object_fraction(cam, subject, k) for k in samples]
            fr = [f for f in fr if math.isfinite(f)]
            if fr:
                size = object_size_class(float(np.median(fr)))
        elif cam in self.cam_pos and subject:
            spans = [self.span_at(cam, subject, k) for k in samples]
            spans = [s for s in spans if math.isfinite(s)]
            if spans:
                size = classify(float(np.median(spans)))
        # the rules (line of action, 30 deg) and the visibility judge what the task asked
        # for, as the director's editor does: an inferred subject only names the shot
        told = subject if origin == "task" else ""
        pair = self._pair_for(told, cur["pair"]) if cam in self.cam_pos else []
        return Shot(start=float(self.times[k0]), end=float(self.times[end_k - 1] + self.dt)
                    if end_k > 0 else 0.0, camera=cam or "", size=size, subject=subject,
                    transition=cur["transition"], primitive=cur["primitive"], pair=pair,
                    subject_from=origin,
                    side=self._side(cam, pair, k0) if pair else 0.0,
                    side_end=self._side(cam, pair, k1) if pair else 0.0,
                    view_start=self._view(cam, told, k0) if cam in self.cam_pos else [],
                    view_end=self._view(cam, told, k1) if cam in self.cam_pos else [])

    # -- rules ---------------------------------------------------------------------------
    def rules(self, shots: list[Shot]) -> dict:
        loa, jumps = [], []
        for s0, s1 in zip(shots, shots[1:]):
            if s1.transition not in ("cut", "blend"):
                continue
            if s0.pair and s0.pair == s1.pair and s0.side_end and s1.side and \
                    s0.side_end != s1.side and s1.transition == "cut":
                loa.append(round(s1.start, 3))
            if s0.subject and s0.subject == s1.subject and s0.view_end and s1.view_start \
                    and s0.subject_from == s1.subject_from == "task" \
                    and s1.transition == "cut":  # a blend is no jump cut
                ang = math.degrees(math.acos(float(np.clip(
                    np.dot(s0.view_end, s1.view_start), -1, 1))))
                if ang < JUMP_DEG and s0.size == s1.size:
                    jumps.append(round(s1.start, 3))
        ended = shots[:-1]
        starts = {round(s.start, 3) for s in shots[1:]}
        forced = sorted({round(float(self.times[k]), 3) for k in range(self.n)
                         for t in self.rec.meta_at(k).get("tasks", {}).values()
                         if t.get("primitive") == "cut_to"
                         and t.get("reason") == "forced before min_shot"
                         and round(float(self.times[k]), 3) in starts})
        short = [round(s.start, 3) for s in ended if s.length < self.film["min_shot"] - 1e-6]
        long_ = [round(s.start, 3) for s in shots if s.length > self.film["max_shot"] + 1e-6]
        return {"line_of_action_violations": loa, "jump_cuts": jumps, "short_shots": short,
                "long_shots": long_, "forced_cuts": forced}

    #: a stretch without a holder shorter than this is a handover, not dead air
    HANDOVER_S = 0.5

    def dead_air(self) -> float:
        """Seconds of stretches (each at least :data:`HANDOVER_S` long) during which
        nobody holds ``viewpoint`` (when the story has it) or the live camera has no
        task: a frozen, unattended frame."""
        lives = self.live()
        declared = any(r.name == "viewpoint" for r in self.story.resources)
        total, run = 0, 0
        for k in range(self.n):
            m = self.rec.meta_at(k)
            holder = m.get("resources", {}).get("viewpoint")
            dead = (declared and holder is None) or (
                lives[k] and self.camera_task(k, lives[k]) is None)
            if dead:
                run += 1
            if not dead or k == self.n - 1:
                if run * self.dt >= self.HANDOVER_S - 1e-9:
                    total += run
                run = 0 if not dead else run
        return total * self.dt

    #: below this speed (m/s) a camera, an actor's eyes or feet, an object is still
    STILL_V = 0.02
    #: below this angular speed (deg/s) a camera is still
    STILL_W_DEG = 0.5

    def frozen_limit(self) -> float:
        """A still picture longer than this (s) is frozen: ``max(film.min_shot, 8)``."""
        return max(float(self.film["min_shot"]), 8.0)

    def frozen(self, shots: list[Shot]) -> tuple[float, list[list[float]]]:
        """(seconds, [[start, end], ...]) of the stretches longer than
        :meth:`frozen_limit` during which nothing moves in the live picture (see the
        module docstring)."""
        lives = self.live()
        dt = self.dt
        subject_at = np.full(self.n, "", dtype=object)
        for s in shots:
            k0, k1 = int(round(s.start / dt)), int(round(s.end / dt))
            subject_at[k0:min(k1, self.n)] = s.subject
        still = np.zeros(self.n, bool)
        for k in range(1, self.n):
            cam = lives[k]
            if cam not in self.cam_pos or lives[k - 1] != cam:
                continue
            v = float(np.linalg.norm(self.cam_pos[cam][k] - self.cam_pos[cam][k - 1])) / dt
            w = math.degrees(float(np.linalg.norm(log_so3(
                self.cam_R[cam][k - 1].T @ self.cam_R[cam][k])))) / dt
            if v >= self.STILL_V or w >= self.STILL_W_DEG:
                continue
            moving = False
            for a in self.actors:
                if not self._in_frame(cam, k, self.eyes[a][k]):
                    continue
                if max(float(np.linalg.norm(self.eyes[a][k] - self.eyes[a][k - 1])),
                       float(np.linalg.norm(self.feet[a][k] - self.feet[a][k - 1]))) \
                        / dt >= self.STILL_V:
                    moving = True
                    break
            subj = str(subject_at[k])
            if not moving and subj in self.obj_pose:
                d = self.obj_pose[subj][k][:3, 3] - self.obj_pose[subj][k - 1][:3, 3]
                moving = float(np.linalg.norm(d)) / dt >= self.STILL_V
            still[k] = not moving
        total, spans, k = 0.0, [], 0
        limit = self.frozen_limit()
        while k < self.n:
            if not still[k]:
                k += 1
                continue
            j = k
            while j + 1 < self.n and still[j + 1] and lives[j + 1] == lives[k]:
                j += 1
            length = (j - k + 1) * dt
            if length > limit + 1e-9:
                total += length
                spans.append([round(float(self.times[k]), 3),
                              round(float(self.times[j] + dt), 3)])
            k = j + 1
        return total, spans

    def visibility(self, shots: list[Shot]) -> tuple[float, int]:
        lives = self.live()
        seen = off = total = 0
        prev = ""
        for s in shots:
            k0 = int(round(s.start / self.dt))
            k1 = int(round(s.end / self.dt))
            # a blend carries the frame from the last shot's subject to this one's: until
            # this one is first in view, the last one's counts
            carry = prev if s.transition == "blend" else ""
            for k in range(k0, min(k1, self.n)):
                cam = lives[k]
                if cam not in self.cam_pos or not s.subject or s.subject_from != "task":
                    continue
                total += 1
                inside, vis = self.subject_visible(cam, s.subject, k)
                if vis:
                    carry = ""
                elif carry:
                    inside, vis = self.subject_visible(cam, carry, k)
                seen += int(vis)
                off += int(not inside)
            prev = s.subject
        return (seen / total if total else 1.0), off

    def distances(self) -> float:
        best = math.inf
        for P in self.cam_pos.values():
            for a in self.actors:
                for k in range(self.n):
                    d = capsule_distance(P[k], actor_capsules(self.feet[a][k],
                                                              self.eyes[a][k]))
                    best = min(best, d)
        return best

    def kinematics(self) -> dict:
        """Peak linear acceleration (m/s^2), angular acceleration (deg/s^2) and jerk
        (m/s^3) of the live camera over stretches where it stays live."""
        lives = self.live()
        dt = self.dt
        acc = ang = jerk = 0.0
        per: dict[str, float] = {}
        k = 0
        while k < self.n:
            cam = lives[k]
            j = k
            while j + 1 < self.n and lives[j + 1] == cam:
                j += 1
            if cam in self.cam_pos and j - k >= 3:
                P = self.cam_pos[cam][k:j + 1]
                v = np.diff(P, axis=0) / dt
                a = np.diff(v, axis=0) / dt
                if len(a):
                    am = float(np.max(np.linalg.norm(a, axis=1)))
                    acc = max(acc, am)
                    per[cam] = max(per.get(cam, 0.0), am)
                if len(a) > 1:
                    jerk = max(jerk, float(np.max(np.linalg.norm(np.diff(a, axis=0) / dt,
                                                                 axis=1))))
                R = self.cam_R[cam][k:j + 1]
                w = np.array([log_so3(R[i].T @ R[i + 1]) for i in range(len(R) - 1)]) / dt
                w = np.einsum("nij,nj->ni", R[:-1], w)  # world frame
                if len(w) > 1:
                    al = np.diff(w, axis=0) / dt
                    ang = max(ang, math.degrees(float(np.max(np.linalg.norm(al, axis=1)))))
            k = j + 1
        return {"max_camera_accel": acc, "max_camera_angular_accel_deg": ang,
                "max_camera_jerk": jerk, "max_camera_accel_by_camera": per}

    def report(self) -> dict:
        shots = self.shots()
        lengths = np.array([s.length for s in shots[:-1]] or [shots[-1].length])
        logl = np.log(np.maximum(lengths, 1e-6))
        stats = {"mean": float(lengths.mean()), "median": float(np.median(lengths)),
                 "min": float(lengths.min()), "max": float(lengths.max()),
                 "lognormal_mu": float(logl.mean()), "lognormal_sigma": float(logl.std())}
        rules = self.rules(shots)
        vis, off = self.visibility(shots)
        kin = self.kinematics()
        frozen_s, frozen_times = self.frozen(shots)
        out = {
            "run": str(self.folder),
            "duration_s": float(self.n * self.dt),
            "film": self.film,
            "shots": [s.public() for s in shots],
            "shot_length_s": {k: round(v, 4) for k, v in stats.items()},
            "line_of_action_violations": len(rules["line_of_action_violations"]),
            "line_of_action_violation_times": rules["line_of_action_violations"],
            "jump_cuts": len(rules["jump_cuts"]),
            "jump_cut_times": rules["jump_cuts"],
            "short_shots": len(rules["short_shots"]),
            "short_shot_times": rules["short_shots"],
            "long_shots": len(rules["long_shots"]),
            "long_shot_times": rules["long_shots"],
            "forced_cuts": len(rules["forced_cuts"]),
            "forced_cut_times": rules["forced_cuts"],
            "dead_air_s": round(self.dead_air(), 4),
            "frozen_s": round(frozen_s, 4),
            "frozen_times": frozen_times,
            "frozen_limit_s": self.frozen_limit(),
            "subject_visible_fraction": round(vis, 4),
            "frames_subject_off_screen": off,
            "min_camera_actor_distance_m": (round(self.distances(), 4) if self.actors
                                            else None),
        }
        out.update({k: (round(v, 4) if isinstance(v, float) else
                        {c: round(x, 4) for c, x in v.items()}) for k, v in kin.items()})
        return out


# --------------------------------------------------------------------------- output


def text(rep: dict) -> str:
    # each column as wide as its longest entry, two spaces apart (a 15-letter camera
    # name ran into the size: "cam_living_wideunknown")
    cw = max([len("camera")] + [len(str(s["camera"])) for s in rep["shots"]]) + 2
    zw = max([len("size")] + [len(str(s["size"])) for s in rep["shots"]]) + 2
    uw = max([len("subject")] + [len(str(s["subject"] or "-")) + 1 for s in rep["shots"]]) + 2
    lines = [f"film report: {rep['run']} ({rep['duration_s']:g} s)", "",
             f"{'#':>3}  {'start':>7}  {'end':>7}  {'len':>6}  {'camera':<{cw}}{'size':<{zw}}"
             f"{'subject':<{uw}}transition"]
    for i, s in enumerate(rep["shots"], 1):
        subj = (s["subject"] or "-") + ("*" if s.get("subject_from") == "frame" else "")
        lines.append(f"{i:>3}  {s['start']:7.2f}  {s['end']:7.2f}  {s['end'] - s['start']:6.2f}"
                     f"  {str(s['camera']):<{cw}}{str(s['size']):<{zw}}"
                     f"{subj:<{uw}}{s['transition']}")
    if any(s.get("subject_from") == "frame" for s in rep["shots"]):
        lines.append("  (* the subject seen in frame: the task names none)")
    sl = rep["shot_length_s"]
    f = rep["film"]
    d = rep["min_camera_actor_distance_m"]
    lines += ["",
              f"shot length: mean {sl['mean']:.2f} s, median {sl['median']:.2f} s, "
              f"min {sl['min']:.2f} s, max {sl['max']:.2f} s; lognormal mu {sl['lognormal_mu']:.3f}"
              f" sigma {sl['lognormal_sigma']:.3f}",
              f"line of action violations: {rep['line_of_action_violations']}"
              f"  jump cuts (30 deg rule): {rep['jump_cuts']}"
              f"  short shots (< {f['min_shot']:g} s): {rep['short_shots']}"
              f"  long shots (> {f['max_shot']:g} s): {rep['long_shots']}"
              f"  forced cuts: {rep.get('forced_cuts', 0)}"
              f"  dead air: {rep['dead_air_s']:.2f} s",
              f"frozen (a still picture longer than {rep['frozen_limit_s']:g} s): "
              f"{rep['frozen_s']:.2f} s"
              + "".join(f"  [{a:.2f}, {b:.2f}]" for a, b in rep["frozen_times"]),
              f"subject visible in {100 * rep['subject_visible_fraction']:.1f} % of live frames"
              f" ({rep['frames_subject_off_screen']} frames off screen)",
              "min camera-actor distance: " + ("-" if d is None else f"{d:.3f} m")
              + f" (clearance {f['clearance']:g} m)",
              f"live camera peaks: accel {rep['max_camera_accel']:.2f} m/s^2 (bound "
              f"{f['accel']:g}), angular accel {rep['max_camera_angular_accel_deg']:.0f} deg/s^2"
              f" (bound {f['angular_accel']:g}), jerk {rep['max_camera_jerk']:.1f} m/s^3"]
    return "\n".join(lines)


CAMERA_COLOURS = [(230, 159, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66),
                  (0, 114, 178), (213, 94, 0), (204, 121, 167)]


def timeline_png(folder: str | Path, rep: dict, out: Path | None = None,
                 thumb=(160, 90)) -> Path:
    """The timeline strip: one thumbnail per shot (its middle frame), placed at its
    start time, framed in its camera's colour, with a coloured bar per shot."""
    # render-only (PIL, the replay's renderer): loaded by the timeline picture only
    from PIL import Image, ImageDraw

    from director.replay import Replay

    rp = Replay(folder)
    shots = rep["shots"]
    cams = sorted({s["camera"] for s in shots})
    col = {c: CAMERA_COLOURS[i % len(CAMERA_COLOURS)] for i, c in enumerate(cams)}
    tw, th = thumb
    dur = max(rep["duration_s"], 1e-6)
    width = max(960, int(tw * 1.1 * len(shots)) if len(shots) < 12 else 1600)
    rows = 2
    img = Image.new("RGB", (width, 40 + rows * (th + 24) + 40), (24, 24, 24))
    d = ImageDraw.Draw(img)
    x_of = lambda t: int(10 + (width - 20) * t / dur)  # noqa: E731
    for s in shots:
        d.rectangle([x_of(s["start"]), 12, max(x_of(s["end"]) - 1, x_of(s["start"]) + 1), 30],
                    fill=col[s["camera"]])
    lastx = [-10 ** 9] * rows
    for j, s in enumerate(shots):
        k = rp.index_at(0.5 * (s["start"] + s["end"]))
        frame = Image.fromarray(rp.frame("cut", k, thumb))
        x = min(max(x_of(s["start"]), 10), width - tw - 10)
        row = 0 if x >= lastx[0] + tw + 4 else (1 if x >= lastx[1] + tw + 4 else j % rows)
        lastx[row] = x
        y = 40 + row * (th + 24)
        d.rectangle([x - 3, y - 3, x + tw + 2, y + th + 2], outline=col[s["camera"]], width=3)
        img.paste(frame, (x, y))
        d.text((x, y + th + 4), f"{s['start']:.1f}s {s['size']} {s['transition']}",
               fill=(230, 230, 230))
    y = 40 + rows * (th + 24) + 8
    x = 10
    for c in cams:
        d.rectangle([x, y, x + 14, y + 14], fill=col[c])
        d.text((x + 20, y + 2), c, fill=(230, 230, 230))
        x += 30 + 8 * len(c)
    rp.world.close()
    out = out or Path(folder) / "film_report.png"
    img.save(out)
    return out


def analyse(folder: str | Path) -> dict:
    return FilmAnalysis(folder).report()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="director report",
                                 description="The film report of a run folder.")
    ap.add_argument("folder", help="run folder (made by director run)")
    ap.add_argument("--json", action="store_true", help="end with one JSON line")
    ap.add_argument("--png", action="store_true", help="write RUN/film_report.png")
    args = ap.parse_args(argv)
    return run(args)


def run(args) -> int:
    try:
        rep = analyse(args.folder)
        # the scenario's path (issue 10): the scenes visited and the ending, from the
        # trace (empty / null for a story without a scenario)
        rep.update(report_fields(args.folder))
    except (ReportError, ScenarioReportError) as exc:
        print(f"director: {exc}", file=sys.stderr)
        return 2
    print(text(rep))
    if rep.get("scenes"):
        print(f"scenes: {' > '.join(rep['scenes'])}; ending: {rep.get('ending')}")
    if args.png:
        p = timeline_png(args.folder, rep)
        print(f"timeline strip: {p}")
    if args.json:
        print(json.dumps(rep, sort_keys=True))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
