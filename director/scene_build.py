"""Story -> world: the builder of the :class:`director.world.World` a story declares.

The world is data and geometry and knows nothing of stories; the story is a
validated description and knows nothing of worlds.  This module, above both,
turns one into the other.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from director import world as W
from director.story import ObjectSpec, PathSpec, Problem, Story, StoryError
from director.world import World
from servo.se3 import look_at_pose


def build_world(story: Story, world_cls: type[World] = World) -> World:
    """The :class:`director.world.World` of a story at time 0: objects (images and
    meshes loaded, meshes decimated), lights, cameras and object motions (paths
    declared on objects and timeline moves).  Actors are posed by the engine."""
    world = world_cls(background=story.background, ambient=story.ambient)
    problems: list[Problem] = []
    label = str(story.file)
    moves: dict[str, list[PathSpec]] = {}
    for e in story.timeline:
        if e.move is not None and e.path is not None:
            moves.setdefault(e.move, []).append(e.path)
    for o in story.objects:
        try:
            world.add(_build_object(o, moves.get(o.name, [])))
        except W.WorldError as exc:
            problems.append(Problem(o.line, f"object '{o.name}': {exc}", label))
    w0, h0 = story.render.width, story.render.height
    for c in story.cameras:
        if c.look_at is not None:
            pose, _ = look_at_pose(c.position, c.look_at)
        else:
            rot = W.rotation_rpy(*c.rotation) if c.rotation else look_at_pose(
                (0, 0, 0), (1, 0, 0))[0][:3, :3]
            pose = W.homogeneous(rot, c.position)
        w, h = c.size or (w0, h0)
        world.add_camera(W.Camera(c.name, pose, fov=c.fov, width=w, height=h))
    for li in story.lights:
        if li.bound_to is not None:  # position: offset in the camera frame; shines along z
            offset = W.homogeneous(None, li.position or (0.0, 0.0, 0.0))
            pose = np.eye(4)
        else:
            position = li.position or (0.0, 0.0, 3.0)
            target = li.look_at
            if target is None:
                d = li.direction or (0.0, 0.0, -1.0)
                target = tuple(np.add(position, d))
            pose, _ = look_at_pose(position, target)
            offset = np.eye(4)
        try:
            world.add_light(W.Light(li.name, li.type, pose, color=li.color,
                                    intensity=li.intensity, inner_cone_deg=li.inner_cone,
                                    outer_cone_deg=li.outer_cone, bound_to=li.bound_to,
                                    offset=offset, room=li.room))
        except W.WorldError as exc:
            problems.append(Problem(li.line, f"light '{li.name}': {exc}", label))
    if problems:
        world.close()
        raise StoryError(problems)
    return world


def _build_object(o: ObjectSpec, moves: list[PathSpec]) -> W.SceneObject:
    if o.facing is not None:
        rot = W.facing_rotation(o.facing)
    elif o.rotation is not None:
        rot = W.rotation_rpy(*o.rotation)
    else:
        rot = np.eye(3)
    if o.type == "box":
        shape = W.Box(cast("tuple[float, float, float]", tuple(o.size)))  # 3 numbers
    elif o.type == "sphere":
        shape = W.Sphere(o.radius)
    elif o.type == "cylinder":
        shape = W.Cylinder(o.radius, o.height)
    elif o.type == "plane":
        shape = W.Quad(o.size[0], o.size[1])
    elif o.type in ("painting", "text"):
        if o.type == "painting":
            img = W.load_image(o.image)
        else:
            img = W.text_image(o.text, o.font_size, o.text_color[:3], (o.color or (0, 0, 0))[:3])
        h = o.height or o.width * img.shape[0] / img.shape[1]
        shape = W.Quad(o.width, h, img)
    else:
        shape = W.MeshShape(W.load_mesh(o.file, o.faces, o.scale))
    paths = []
    if o.path is not None:
        paths.append(o.path)
    paths.extend(moves)
    motion = None
    if paths:
        motion = W.MotionSequence([W.KochanekPath(p.points, p.times, p.tension, p.continuity,
                                                  p.bias, p.loop) for p in paths],
                                  rest=o.position)
    color = (1.0, 1.0, 1.0, 1.0) if o.type in ("painting", "text") else (
        o.color or (0.8, 0.8, 0.8, 1.0))
    return W.SceneObject(o.name, shape, W.homogeneous(rot, o.position), color=color,
                         kind=o.type, info=dict(o.info), path=motion, visible=not o.hidden,
                         emissive=o.type == "text")

