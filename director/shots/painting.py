"""The painting shot: a 4-corner servo from the painting's front (thesis §2.2, Fig 4.4)."""

from __future__ import annotations

from director.shots.base import FeatureServo
from director.world import Quad, World, inverse_pose, look_at
from servo.features import Points


def painting_shot(world: World, name: str, distance: float, hold: float = 1.5) -> FeatureServo:
    """Shoot a painting from its front at ``distance`` metres: 4 corner points (thesis
    §2.2, 8x6 interaction matrix, rank 6); s* is the image of the corners seen from
    the desired pose (centre + distance x normal, looking at the centre, level).
    The shot is done ``hold`` seconds after convergence (a shot lasts on screen).
    Impossible at once when that viewpoint is blocked (a wall, another object)."""
    obj = world.objects[name]
    corners = obj.corners()
    centre = corners.mean(axis=0)
    normal = obj.pose[:3, 2]
    eye = centre + distance * normal
    wMcd, ok = look_at(eye, centre)
    feature = Points(corners)
    cdMw = inverse_pose(wMcd)
    task = FeatureServo(lambda w, t: (feature, cdMw, None), aim_fn=lambda t: centre,
                        gain=1.5, interaction="mean", precision=0.01, level_roll=False,
                        hold=hold, v_max=1.6, w_max=1.0)
    if not ok:
        task.fail("the painting faces straight up or down")
    elif not world.line_of_sight(eye, centre, ignore=(name,)):
        hit = world.ray_cast(centre + 1e-3 * normal, normal, distance, ignore=(name,))
        task.fail(f"the shot of {name} from {distance:g} m is blocked"
                  + (f" by {hit.name}" if hit else ""))
    return task


def is_painting(world: World, name: str) -> bool:
    """A painting: a textured quad declared ``type: painting`` (a plane -- the floor --
    or a text panel is a quad too, but not a painting)."""
    o = world.objects.get(name)
    if o is None or not isinstance(o.shape, Quad) or o.kind in ("plane", "text", "actor"):
        return False
    return o.kind == "painting" or o.shape.image is not None
