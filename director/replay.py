"""Replay: re-render any view of a run from its recording.

Views (``director replay DIR --view ...``):

- ``cut`` -- the director's cut: at every frame the camera that was live (hard cuts);
- ``camera:NAME`` -- one camera all along (live or not: cameras keep servoing);
- ``eyes:ACTOR`` -- what an actor's eyes see (the ``eyes`` frame, 70° vertical fov);
- ``grid`` -- every camera tiled in one frame (live or not), the live one framed in
  yellow and labelled, for checking coverage;
- ``top`` -- an orthographic view from above with every camera's and actor's
  trajectory so far and the cameras' view volumes (the live one in yellow).

``overlay`` draws, on camera views, the current image features of the camera's task
(green discs) and their desired positions (red crosses) as recorded.

The world is rebuilt from the story the run played (its path is in the recording's
header), which must be exactly the run folder's copy ``DIR/story.yaml``: a missing or
different copy is refused (the world would not be the one recorded); poses of
cameras, objects and lights come from the recording, actors are
posed from their recorded joint configurations (Pinocchio forward kinematics).
Frames are taken at the output fps: frame i shows the last tick at or before i / fps.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from director import safe_io
from director.actor_body import ActorBody
from director.engine import EngineError, EngineWorld
from director.errors import DirectorError
from director.humanoid_agent import HumanoidAgent, actor_humanoid
from director.perception import overlay as O
from director.recording import Recording, RecordingError
from director.render import Renderer, renderer_of, set_renderer
from director.scene_build import build_world
from director.story import StoryError, load_story
from director.subtitles import Subtitles
from director.video import FrameWriter, VideoError, parse_size
from director.world import Camera

EYES_FOV = 70.0
LIVE = (255, 220, 40)
OTHER = (90, 200, 255)
ACTOR = (255, 120, 90)


class ReplayError(DirectorError):
    """A run folder or a view that cannot be replayed (clean message for the CLI)."""


class Replay:
    """A run folder opened for rendering (see the module docstring)."""

    def __init__(self, folder: str | Path, msaa: int | None = None):
        """``msaa``: samples per pixel of the renders (0, 2, 4 or 8; default the
        story's ``render.msaa``)."""
        self.folder = Path(folder)
        rec_dir = self.folder / "recording"
        if not rec_dir.is_dir():
            raise ReplayError(f"{self.folder}: not a run folder (no recording/ inside); "
                              "make one with `director run STORY --out DIR`")
        try:
            self.rec = Recording.open(rec_dir)
        except RecordingError as exc:
            raise ReplayError(str(exc)) from None
        if len(self.rec) == 0:
            why = "; ".join(self.rec.warnings)
            raise ReplayError(f"{rec_dir}: the recording holds no tick"
                              + (f" ({why})" if why else ""))
        meta = self.rec.meta
        story_name = meta.get("story") if isinstance(meta, dict) else None
        if not isinstance(story_name, str) or not story_name:
            raise ReplayError(f"{rec_dir}: the recording does not name its story")

        if safe_io.name_problem(story_name) is not None:
            raise ReplayError(f"{rec_dir}: the recording names no valid story file")
        path = Path(story_name)
        copy = self.folder / "story.yaml"
        why = safe_io.regular_problem(copy)
        if why is not None:
            raise ReplayError(f"{copy}: {why}: the run folder's copy of the story it played "
                              "is missing, so replay cannot check it rebuilds the same "
                              "world; run the story again")
        try:
            played = safe_io.read_text(copy, 10_000_000)
        except OSError as exc:
            raise ReplayError(f"cannot read {copy}: {exc.strerror or exc}") from None
        try:
            self.story = load_story(path)
        except StoryError as exc:
            raise ReplayError(f"cannot rebuild the world of this run from {path}: "
                              f"{str(exc).splitlines()[0]}") from None
        if played != self.story.source:
            raise ReplayError(which_changed(path, copy))
        try:
            self.world = build_world(self.story, EngineWorld)
        except StoryError as exc:
            raise ReplayError(str(exc)) from None
        self.msaa = self.story.render.msaa if msaa is None else int(msaa)
        if self.msaa not in (0, 2, 4, 8):
            raise ReplayError(f"--msaa must be 0, 2, 4 or 8 samples per pixel, got {msaa}")
        set_renderer(self.world, Renderer(self.world, msaa=self.msaa))
        self.bodies: dict[str, ActorBody] = {}
        self.humanoids = {}
        for spec in self.story.actors:
            if spec.name not in self.rec.actors:
                continue
            h = actor_humanoid(spec)
            ground = HumanoidAgent(spec.name, h, spec.position, spec.heading,
                                   np.random.default_rng(0)).ground
            shirt = spec.params.get("shirt") if isinstance(spec.params.get("shirt"),
                                                           list) else None
            kw = {} if shirt is None else {"shirt": tuple(shirt) + (1.0,) * (4 - len(shirt))}
            self.bodies[spec.name] = ActorBody(self.world, spec.name, h, ground,
                                               look=spec.look.as_dict(), **kw)
            self.humanoids[spec.name] = h
        self.dt = self.rec.dt
        self.duration = float(self.rec.times[-1] + self.dt)

        self.subtitles = Subtitles.from_run(self.folder)
        self._top_bounds: tuple[np.ndarray, np.ndarray] | None = None
        self._names = set(self.rec.pose_names)

    # -- state --------------------------------------------------------------------
    def index_at(self, t: float) -> int:
        return self.rec.index_at(t + 1e-9)

    def set_tick(self, i: int) -> None:
        """Put the world in the recorded state of tick index i."""
        poses = self.rec.poses_at(i)
        for k, name in enumerate(self.rec.pose_names):
            if name in self.world.cameras:
                self.world.cameras[name].pose = poses[k].copy()
            elif name in self.world.objects:
                self.world.objects[name].pose = poses[k].copy()
            elif name in self.world.lights:
                self.world.lights[name].pose = poses[k].copy()
        for name, body in self.bodies.items():
            q = self.rec.joints(name)[i]
            lids = self.rec.eyelids(name)[i]
            body.pose(q, float(lids[0]))

    def eyes_camera(self, actor: str, i: int, w: int, h: int) -> Camera:
        if actor not in self.bodies:
            raise ReplayError(f"no actor {actor!r} in this run; actors: "
                              f"{', '.join(self.bodies) or 'none'}")
        body = self.bodies[actor]
        q = self.rec.joints(actor)[i]
        pose = body.H2W @ self.humanoids[actor].eyes_pose(q)
        return Camera(f"eyes:{actor}", pose, fov=EYES_FOV, width=w, height=h)

    def check_view(self, view: str) -> None:
        if view in ("cut", "top", "grid"):
            return
        kind, _, name = view.partition(":")
        if kind == "camera":
            if name not in self.world.cameras:
                raise ReplayError(f"no camera {name!r} in this run; cameras: "
                                  f"{', '.join(self.world.cameras)}")
            return
        if kind == "eyes":
            if name not in self.bodies:
                raise ReplayError(f"no actor {name!r} in this run; actors: "
                                  f"{', '.join(self.bodies) or 'none'}")
            return
        raise ReplayError(f"unknown view {view!r}: use cut, camera:NAME, grid, top or "
                          "eyes:ACTOR")

    def camera_at(self, view: str, i: int) -> str | None:
        if view in ("cut", "grid"):
            return self.rec.meta_at(i)["live_camera"]
        if view.startswith("camera:"):
            return view.split(":", 1)[1]
        return None

    # -- frames --------------------------------------------------------------------
    def frame(self, view: str, i: int, size: tuple[int, int], overlay: bool = False
              ) -> np.ndarray:
        """The image of view ``view`` at tick index i (H x W x 3 uint8)."""
        w, h = size
        self.set_tick(i)
        if view == "top":
            return self.top(i, w, h)
        if view == "grid":
            return self.grid(i, w, h, overlay)
        if view.startswith("eyes:"):
            actor = view.split(":", 1)[1]
            cam = self.eyes_camera(actor, i, w, h)
            # the actor's own body, eyeballs and lids are not in its view
            own = [o for o in self.world.objects.values()
                   if o.kind == "actor" and o.info.get("actor") == actor]
            for o in own:
                o.visible = False
            try:
                rgb, _ = renderer_of(self.world).render(cam, w, h, depth=False)
            finally:
                for o in own:
                    o.visible = True
            if overlay:  # saliency map, fixations, inhibition zones (perception.jsonl)
                if not hasattr(self, "_perception"):
                    self._perception = O.load(self.folder)
                t = float(self.rec.times[i])
                rgb = O.draw(rgb, cam, O.latest(self._perception.get(actor, []), t),
                             f"eyes:{actor}  t={t:.2f}s")
            return rgb
        name = self.camera_at(view, i)
        if name is None or name not in self.world.cameras:
            return np.zeros((h, w, 3), dtype=np.uint8)
        rgb, _ = renderer_of(self.world).render(name, w, h, depth=False)  # colour only
        if overlay:
            rgb = self.draw_overlay(rgb, name, i)
        if view == "cut" and self.subtitles.cues:  # the dialogue's lines, burnt in
            rgb = self.subtitles.burn(rgb, float(self.rec.times[i]))
        return rgb

    def grid(self, i: int, w: int, h: int, overlay: bool = False) -> np.ndarray:
        """Every camera at tick i tiled in a w x h frame (columns = ceil(sqrt(n))),
        each tile keeping its camera's aspect; the live camera framed in yellow."""
        from PIL import Image, ImageDraw

        names = list(self.world.cameras)
        live = self.rec.meta_at(i)["live_camera"]
        cols = max(1, math.ceil(math.sqrt(len(names))))
        rows = max(1, math.ceil(len(names) / cols))
        tw, th = max(16, w // cols), max(16, h // rows)
        img = Image.new("RGB", (w, h), (12, 12, 12))
        d = ImageDraw.Draw(img)
        for k, name in enumerate(names):
            cam = self.world.cameras[name]
            sw = min(tw - 4, round((th - 4) * cam.width / cam.height))
            sh = min(th - 4, round(sw * cam.height / cam.width))
            sw, sh = max(sw, 8), max(sh, 8)
            rgb, _ = renderer_of(self.world).render(name, sw, sh, depth=False)
            if overlay:
                rgb = self.draw_overlay(rgb, name, i)
            x = (k % cols) * tw + (tw - sw) // 2
            y = (k // cols) * th + (th - sh) // 2
            img.paste(Image.fromarray(rgb), (x, y))
            is_live = name == live
            if is_live:
                d.rectangle([x - 2, y - 2, x + sw + 1, y + sh + 1], outline=LIVE, width=3)
            d.text((x + 4, y + 3), name + ("  LIVE" if is_live else ""),
                   fill=LIVE if is_live else (230, 230, 230))
        return np.asarray(img)

    def draw_overlay(self, rgb: np.ndarray, camera: str, i: int) -> np.ndarray:
        """Current (green discs) and desired (red crosses) image features of the
        camera's task at tick i, plus the task's status and error."""
        from PIL import Image, ImageDraw

        cam = self.world.cameras[camera]
        h, w = rgb.shape[:2]
        sx, sy = w / cam.width, h / cam.height
        img = Image.fromarray(rgb)
        d = ImageDraw.Draw(img)
        tasks = self.rec.meta_at(i)["tasks"]
        y = 4
        for rec in tasks.values():
            if rec.get("agent") != camera:
                continue
            try:  # a damaged entry is drawn as far as it goes, never a traceback
                cur = _points(rec.get("features"))
                des = _points(rec.get("desired"))
                for (u, v), (ud, vd) in zip(cur, des):
                    d.line([(u * sx, v * sy), (ud * sx, vd * sy)], fill=(255, 255, 255),
                           width=1)
                for u, v in des:
                    u, v = u * sx, v * sy
                    d.line([(u - 6, v - 6), (u + 6, v + 6)], fill=(230, 40, 40), width=2)
                    d.line([(u - 6, v + 6), (u + 6, v - 6)], fill=(230, 40, 40), width=2)
                for u, v in cur:
                    u, v = u * sx, v * sy
                    d.ellipse([u - 4, v - 4, u + 4, v + 4], fill=(40, 220, 60))
                err = rec.get("error")
                err = f"{err:.3f}" if isinstance(err, int | float) else "?"
                d.text((6, y), f"{str(rec.get('primitive', '?'))[:40]} "
                               f"{str(rec.get('status', '?'))[:20]} |e|={err}",
                       fill=(255, 255, 255))
            except (TypeError, ValueError, OverflowError):
                pass
            y += 12
        d.text((6, h - 14), f"{camera}  t={self.rec.times[i]:.2f}s", fill=(255, 255, 255))
        return np.asarray(img)

    def top(self, i: int, w: int, h: int) -> np.ndarray:
        """Top view at tick i: trajectories so far, view volumes of the cameras."""
        from PIL import Image, ImageDraw

        r = renderer_of(self.world)
        if self._top_bounds is None:
            boxes = self.world.boxes()
            pts = [b.lo for b in boxes] + [b.hi for b in boxes]
            for name in self.world.cameras:
                pts.extend(self.rec.pose(name)[:, :3, 3])
            pts = np.array(pts)
            self._top_bounds = (pts.min(axis=0), pts.max(axis=0))
        tv = r.top_view(w, h, bounds=self._top_bounds)
        img = Image.fromarray(tv.image)
        d = ImageDraw.Draw(img)
        live = self.rec.meta_at(i)["live_camera"]
        for name, cam in self.world.cameras.items():
            traj = self.rec.pose(name)[: i + 1, :3, 3]
            px = tv.world_to_pixel(traj[:: max(1, len(traj) // 400)])
            col = LIVE if name == live else OTHER
            if len(px) > 1:
                d.line([tuple(p) for p in px], fill=col, width=2)
            self._frustum(d, tv, cam, col)
            p = tv.world_to_pixel(cam.pose[:3, 3])[0]
            d.text((p[0] + 6, p[1] - 6), name, fill=col)
        for name in self.bodies:
            q = self.rec.joints(name)[: i + 1]
            xy = np.column_stack([q[:, 0], -q[:, 2]])  # root_x, -root_z (H2W)
            px = tv.world_to_pixel(xy[:: max(1, len(xy) // 400)])
            if len(px) > 1:
                d.line([tuple(p) for p in px], fill=ACTOR, width=2)
            p = tv.world_to_pixel(xy[-1])[0]
            d.ellipse([p[0] - 5, p[1] - 5, p[0] + 5, p[1] + 5], fill=ACTOR)
            d.text((p[0] + 6, p[1] + 2), name, fill=ACTOR)
        d.text((6, h - 14), f"top  t={self.rec.times[i]:.2f}s  live: {live}",
               fill=(255, 255, 255))
        return np.asarray(img)

    @staticmethod
    def _frustum(d, tv, cam: Camera, col, depth: float = 2.5) -> None:
        """The camera's view volume cut by the horizontal plane of its centre."""
        hf = math.atan(math.tan(math.radians(cam.fov) / 2) * cam.width / cam.height)
        c = cam.pose[:3, 3]
        z = cam.pose[:3, 2].copy()
        z[2] = 0.0
        if np.linalg.norm(z) < 1e-6:
            return
        z /= np.linalg.norm(z)
        side = np.array([-z[1], z[0], 0.0])
        a = c + depth * (z + math.tan(hf) * side)
        b = c + depth * (z - math.tan(hf) * side)
        px = tv.world_to_pixel(np.array([c, a, b]))
        d.polygon([tuple(p) for p in px], outline=col)

    # -- whole films -----------------------------------------------------------------
    def frame_indices(self, fps: float, end: float | None = None) -> list[int]:
        span = self.duration if end is None else min(end, self.duration)
        n = max(1, int(math.floor(span * fps + 1e-9)))
        return [self.index_at(k / fps) for k in range(n)]

    def render(self, view: str, out: str | Path, size: tuple[int, int], fps: float,
               overlay: bool = False, progress: bool = False, end: float | None = None) -> int:
        """Write the view (up to ``end`` seconds) to ``out`` (.mp4, .gif or a folder
        of PNG frames); returns the number of frames."""
        self.check_view(view)
        idx = self.frame_indices(fps, end)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(idx), desc=f"render {view}", unit="frame", leave=False)
        try:
            with FrameWriter(out, fps) as fw:
                for i in idx:
                    fw.append(self.frame(view, i, size, overlay))
                    if bar is not None:
                        bar.update(1)
        except VideoError as exc:
            raise ReplayError(str(exc)) from None
        finally:
            if bar is not None:
                bar.close()
        return len(idx)

    def key_frames(self, n: int = 12) -> list[int]:
        """Tick indices of key frames: every cut of the director's cut, then evenly
        spread ticks, n in all (in time order)."""
        lives = self.rec.live_cameras()
        cuts = [i for i in range(1, len(lives)) if lives[i] != lives[i - 1]]
        even = [int(round(x)) for x in np.linspace(0, len(lives) - 1, n)]
        keys = sorted(set([min(c + 12, len(lives) - 1) for c in cuts] + even))
        while len(keys) > n:  # drop the even frame closest to its neighbours
            gaps = [keys[j + 1] - keys[j - 1] for j in range(1, len(keys) - 1)]
            keys.pop(1 + int(np.argmin(gaps)))
        return keys

    def contact_sheet(self, out: str | Path, view: str = "cut", n: int = 12,
                      thumb: tuple[int, int] = (320, 180), columns: int = 4) -> Path:
        """One PNG of ``n`` key frames of a view, labelled with time and camera."""
        from PIL import Image, ImageDraw

        self.check_view(view)
        keys = self.key_frames(n)
        rows = math.ceil(len(keys) / columns)
        tw, th = thumb
        sheet = Image.new("RGB", (columns * tw, rows * (th + 16)), (20, 20, 20))
        d = ImageDraw.Draw(sheet)
        for j, i in enumerate(keys):
            img = Image.fromarray(self.frame(view, i, thumb))
            x, y = (j % columns) * tw, (j // columns) * (th + 16)
            sheet.paste(img, (x, y))
            cam = self.camera_at(view, i) or view
            d.text((x + 4, y + th + 2), f"t={self.rec.times[i]:.2f}s  {cam}",
                   fill=(230, 230, 230))
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f"{out.stem}.partial{out.suffix}")
        try:  # whole or not at all, as the films (director.video)
            sheet.save(tmp, format="PNG")
            os.replace(tmp, out)
        except OSError as exc:
            tmp.unlink(missing_ok=True)
            raise OSError(exc.errno, exc.strerror or str(exc), str(out)) from None
        return out


def _points(v) -> list[tuple[float, float]]:
    """Recorded image points ``[[u, v], ...]`` (finite, on a sane scale) or []."""
    if not isinstance(v, list):
        return []
    out = []
    for p in v[:1000]:
        if (isinstance(p, list) and len(p) == 2 and all(isinstance(x, int | float)
                                                        and not isinstance(x, bool)
                                                        and abs(x) < 1e6 for x in p)):
            out.append((float(p[0]), float(p[1])))
    return out


def render_cut(folder: str | Path, size: tuple[int, int] | None = None,
               fps: float | None = None, progress: bool = False,
               msaa: int | None = None) -> Path:
    """Render the director's cut of a run folder to ``DIR/film.mp4`` (``msaa``: samples
    per pixel, default the story's ``render.msaa``)."""
    rp = Replay(folder, msaa=msaa)
    size = size or (rp.story.render.width, rp.story.render.height)
    fps = fps or rp.story.render.fps
    out = Path(folder) / "film.mp4"
    rp.render("cut", out, size, fps, progress=progress)
    rp.world.close()
    return out


__all__ = ["Replay", "ReplayError", "render_cut", "parse_size", "EngineError"]


def which_changed(path: Path, copy: Path) -> str:
    """The refusal of a run whose copy of its story differs from the story: the
    newer of the two was edited (the run writes its copy after the story's last
    edit), so the message names that one."""
    try:
        story_newer = path.stat().st_mtime > copy.stat().st_mtime
    except OSError:
        story_newer = True
    if story_newer:
        return (f"{path} changed since this run (its copy is {copy}): replay would rebuild "
                "a different world; run the story again")
    return (f"{copy}, this run's copy of the story it played, was changed after the run (it "
            f"differs from {path}): replay would rebuild a different world; run the story "
            "again")
