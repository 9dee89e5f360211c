"""Export a run folder to a Rerun recording (``.rrd``) for the Rerun viewer.

``director replay RUN --rerun FILE.rrd`` writes, on one timeline ``sim`` (the
simulation time, seconds):

- ``world/objects/<name>``: every scene object's mesh (static, in its own frame)
  and its pose (``Transform3D``) whenever it changes -- actors' body parts included;
- ``world/cameras/<name>``: each camera's pose every tick, its pinhole (frustum),
  and its image rendered at ``image_size`` every ``1/image_fps`` s, with the task's
  current (green) and desired (red) image features on it
  (``world/cameras/<name>/features``, ``.../desired``);
- ``world/actors/<name>/skeleton``: the joints as line strips (parent -> child),
  ``world/actors/<name>/gaze``: the gaze ray from the eyes, and
  ``world/actors/<name>/eyes``: the eye view (a pinhole with its image);
- ``tasks/<task>/error``: each task's error as a time series, ``tasks/<task>/status``
  text logs when its status changes (with its primitive and target);
- ``resources/<resource>``: the holder as a text log when it changes;
- ``events``: every event of the run as a text log.

Frames follow the recording's conventions (world z up; cameras x right, y down,
z forward, which is Rerun's default ``RDF`` pinhole convention), units metres.
The file is written whole to ``FILE.rrd.partial`` and renamed when complete.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from director.errors import DirectorError
from servo.se3 import transform_points

TIMELINE = "sim"


class RerunExportError(DirectorError):
    """An export that cannot be made (clean message for the CLI)."""


def _rr():
    try:
        import rerun as rr
    except ImportError as exc:  # pragma: no cover - rerun-sdk is a dependency
        raise RerunExportError(f"rerun-sdk is not installed ({exc})") from None
    return rr


def _transform(rr, pose: np.ndarray):
    return rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3])


def _mesh(rr, obj) -> Any | None:
    try:
        m = obj.shape.trimesh()
    except Exception:  # noqa: BLE001 - a shape without a mesh is simply not drawn
        return None
    if m is None or len(m.faces) == 0:
        return None
    rgba = np.clip(np.asarray(obj.color, dtype=float) * 255, 0, 255).astype(np.uint8)
    return rr.Mesh3D(vertex_positions=np.asarray(m.vertices, dtype=np.float32),
                     triangle_indices=np.asarray(m.faces, dtype=np.uint32),
                     vertex_normals=np.asarray(m.vertex_normals, dtype=np.float32),
                     albedo_factor=rgba)


def _entity(name: str) -> str:
    """An entity path component from a scene name (``visitor/Torso`` keeps its
    hierarchy; other characters Rerun reserves are replaced)."""
    return "/".join("".join(c if (c.isalnum() or c in "_-.") else "_" for c in part) or "_"
                    for part in name.split("/"))


def export(replay, out: str | Path, image_size: tuple[int, int] = (192, 108),
           image_fps: float = 5.0, progress: Callable[[int, int], None] | None = None
           ) -> dict[str, Any]:
    """Write the run opened in ``replay`` (a :class:`director.replay.Replay`) to
    ``out``; returns a summary (entities, ticks, time range)."""
    from director.render import renderer_of  # render-only: pyrender, for the export only

    rr = _rr()
    out = Path(out)
    if out.suffix != ".rrd":
        raise RerunExportError(f"{out}: a Rerun recording file must end in .rrd")
    if not out.parent.is_dir():
        raise RerunExportError(f"{out.parent}: no such folder")
    if not (image_fps > 0 and math.isfinite(image_fps)):
        raise RerunExportError(f"--rerun-fps must be a positive number, got {image_fps}")
    w, h = image_size
    rec = replay.rec
    world = replay.world
    rid = hashlib.sha1(str(Path(replay.folder).resolve()).encode()).hexdigest()[:16]
    stream = rr.RecordingStream("vision-director", recording_id=rid)
    partial = out.with_name(out.name + ".partial")
    stream.save(str(partial))
    entities: set[str] = set()

    def log(path: str, *items, static: bool = False) -> None:
        entities.add(path)
        stream.log(path, *items, static=static)

    log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    objects = {n: o for n, o in world.objects.items() if getattr(o, "visible", True)}
    for name, obj in objects.items():
        m = _mesh(rr, obj)
        if m is not None:
            log(f"world/objects/{_entity(name)}", m, static=True)
    for name, cam in world.cameras.items():
        log(f"world/cameras/{_entity(name)}",
            rr.Pinhole(focal_length=cam.focal_px * w / cam.width, width=w,
                       height=round(cam.height * w / cam.width),
                       camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.4),
            static=True)
    for actor in replay.bodies:
        cam = replay.eyes_camera(actor, 0, w, w)
        log(f"world/actors/{_entity(actor)}/eyes",
            rr.Pinhole(focal_length=cam.focal_px, width=w, height=w,
                       camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.3),
            static=True)

    n = len(rec)
    times = rec.times
    every = max(1, round(1.0 / (image_fps * rec.dt)))
    last_pose: dict[str, np.ndarray] = {}
    last_status: dict[str, str] = {}
    last_holder: dict[str, Any] = {}
    skeletons = {a: _skeleton_of(replay.humanoids[a]) for a in replay.bodies}
    for i in range(n):
        stream.set_time(TIMELINE, duration=float(times[i]))
        replay.set_tick(i)
        for name, obj in objects.items():
            p = obj.pose
            if name not in last_pose or not np.array_equal(last_pose[name], p):
                log(f"world/objects/{_entity(name)}", _transform(rr, p))
                last_pose[name] = p.copy()
        for name, cam in world.cameras.items():
            log(f"world/cameras/{_entity(name)}", _transform(rr, cam.pose))
        meta = rec.meta_at(i)
        for actor, body in replay.bodies.items():
            q = rec.joints(actor)[i]
            pts = skeletons[actor](q)
            hw = body.H2W
            wp = transform_points(hw, pts)
            strips = [wp[[p, c]] for p, c in _skeleton_edges(replay.humanoids[actor])]
            log(f"world/actors/{_entity(actor)}/skeleton",
                rr.LineStrips3D(strips, colors=[255, 120, 90]))
            eyes = replay.eyes_camera(actor, i, w, w).pose
            log(f"world/actors/{_entity(actor)}/gaze",
                rr.Arrows3D(origins=[eyes[:3, 3]], vectors=[eyes[:3, 2] * 2.0],
                            colors=[255, 220, 40]))
            log(f"world/actors/{_entity(actor)}/eyes", _transform(rr, eyes))
        for tname, t in (meta.get("tasks") or {}).items():
            base = f"tasks/{_entity(tname)}"
            err = t.get("error")
            if isinstance(err, (int, float)) and math.isfinite(err):
                log(f"{base}/error", rr.Scalars(float(err)))
            status = str(t.get("status"))
            if last_status.get(tname) != status:
                target = t.get("target") or t.get("subject") or ""
                log(f"{base}/status", rr.TextLog(
                    f"{t.get('primitive', tname)} {status}"
                    + (f" (target {target})" if target else "")
                    + (f" on {t['agent']}" if t.get("agent") else "")))
                last_status[tname] = status
        for res, holder in (meta.get("resources") or {}).items():
            if last_holder.get(res, ()) != holder:
                log(f"resources/{_entity(res)}",
                    rr.TextLog(f"{res}: {holder if holder is not None else 'free'}"))
                last_holder[res] = holder
        live = meta.get("live_camera")
        if last_holder.get("__live__", ()) != live:
            log("director/live_camera", rr.TextLog(f"live: {live}"))
            last_holder["__live__"] = live
        for ev in meta.get("events") or []:
            args = ev.get("args")
            log("events", rr.TextLog(f"{ev.get('name')}" + (f" {args}" if args else "")))
        if i % every == 0:
            for name, cam in world.cameras.items():
                ch = round(cam.height * w / cam.width)
                rgb, _ = renderer_of(world).render(name, w, ch, depth=False)
                base = f"world/cameras/{_entity(name)}"
                log(base, rr.Image(rgb))
                cur, des = _features(meta, name, w / cam.width)
                log(f"{base}/features", rr.Points2D(cur, colors=[40, 220, 60], radii=2.0))
                log(f"{base}/desired", rr.Points2D(des, colors=[230, 40, 40], radii=2.0))
            for actor in replay.bodies:
                cam = replay.eyes_camera(actor, i, w, w)
                rgb, _ = renderer_of(world).render(cam, w, w, depth=False)
                log(f"world/actors/{_entity(actor)}/eyes", rr.Image(rgb))
        if progress is not None:
            progress(i + 1, n)
    stream.flush()
    # the file sink is closed when the stream goes; ensure it is fully written
    stream.disconnect()

    os.replace(partial, out)
    return {"file": str(out), "ticks": n, "time_range": [float(times[0]), float(times[-1])],
            "entities": sorted(entities)}


def _features(meta: dict, camera: str, scale: float) -> tuple[list, list]:
    cur: list = []
    des: list = []
    for t in (meta.get("tasks") or {}).values():
        if t.get("agent") != camera:
            continue
        cur += [[u * scale, v * scale] for u, v in (t.get("features") or [])]
        des += [[u * scale, v * scale] for u, v in (t.get("desired") or [])]
    return cur, des


def _skeleton_edges(humanoid) -> list[tuple[int, int]]:
    """(parent, child) index pairs over the humanoid's joints (universe excluded)."""
    parents = list(humanoid.joint_parents)
    return [(parents[j] - 1, j - 1) for j in range(2, len(parents)) if parents[j] >= 1]


def _skeleton_of(humanoid) -> Callable[[np.ndarray], np.ndarray]:
    names = list(humanoid.joint_names)

    def joints(q: np.ndarray) -> np.ndarray:
        return np.array([humanoid.frame_pose(q, nm)[:3, 3] for nm in names])

    return joints
