"""The film grammar's host primitives: ``shot``, ``two_shot``, ``cut_to``, ``blend_to``.

Installed on the engine's :class:`director.bridge.Bridge` by :func:`install`; each
checks its arguments and raises :class:`director.bridge.BridgeError` for a bad request
(unknown size, angle, side or placement; a subject that is not an actor; a two-shot
of one actor), which the hpts runtime reports at the call's ``file:line:col``.

``shot(camera, subject, size="medium", angle="eye", side="auto", thirds="centre")``
    frame an actor at a size (:mod:`director.framing`, thesis §5.2.1), held by a
    visual servo on two anthropometric points (:class:`director.shots.shot.ShotTask`).
``two_shot(camera, a, b, size="medium")``
    frame two actors together from the side of their line of interest that every
    shot of the pair keeps (:class:`director.shots.shot.TwoShot`).
``cut_to(camera)``
    the calling machine shows ``camera`` from the next frame (a cut).
``blend_to(camera, duration)``
    the calling machine shows ``camera``, which flies from the live camera's pose to
    its own framing in ``duration`` s (an animated transition; recorded as a
    ``blend_to`` task of the camera, so the film report lists a blend).
"""

from __future__ import annotations

from director import framing as F

SIZE_LIST = ", ".join(F.SIZE_ORDER)


def _choice(value, choices, what: str, error):
    if not isinstance(value, str) or value not in choices:
        raise error(f"unknown {what} {value!r}; {what}s: {', '.join(choices)}")
    return value


def line_side(bridge, a: str, b: str) -> float:
    """The side of the line of interest of the pair (a, b) that the pair's shots keep,
    for the oriented line a -> b: the right of min(a, b) -> max(a, b), where
    ``over_shoulder(cam, a, b)`` stands for either order (its camera is at
    ``shoulder * (up x u)``, u from max to min) -- so a dialogue's shots never cross
    the line."""
    return -1.0 if a <= b else 1.0


def install(bridge) -> None:
    """Register the film primitives on a bridge."""
    from director.bridge import BridgeError
    from director.shots.shot import ShotTask, TwoShot

    def live_of(cam):
        return lambda: bridge.live_camera() == cam.name

    def actor(name, what):
        if not isinstance(name, str) or name not in bridge.actors:
            pool = ", ".join(bridge.actors) or "none"
            kind = ("a camera" if name in bridge.cameras else "an object"
                    if isinstance(name, str) and name in bridge.world.objects else None)
            raise BridgeError(f"{what} must be an actor, got {name!r}"
                              + (f" ({kind})" if kind else "") + f"; actors: {pool}")
        return bridge.actors[name]

    def p_shot(ctx, camera, subject, size="medium", angle="eye", side="auto",
               thirds="centre"):
        cam = bridge._camera(camera)
        a = actor(subject, "shot subject")
        _choice(size, F.SIZE_ORDER, "shot size", BridgeError)
        _choice(angle, tuple(F.ANGLES), "shot angle", BridgeError)
        _choice(side, F.SIDES, "shot side", BridgeError)
        _choice(thirds, ("centre", "left", "right"), "thirds placement", BridgeError)
        task = ShotTask(a, size, angle=angle, side=side, thirds=thirds, live=live_of(cam))
        return bridge._camera_task(ctx, "shot", cam, task, args=(subject, size, angle))

    def p_two_shot(ctx, camera, a, b, size="medium", angle="eye"):
        cam = bridge._camera(camera)
        A = actor(a, "two_shot actor")
        B = actor(b, "two_shot actor")
        if a == b:
            raise BridgeError(f"two_shot needs two different actors, got {a!r} twice")
        _choice(size, F.SIZE_ORDER, "shot size", BridgeError)
        _choice(angle, tuple(F.ANGLES), "shot angle", BridgeError)
        lo, hi = (a, b) if a <= b else (b, a)
        first, second = bridge.actors[lo], bridge.actors[hi]
        task = TwoShot(first, second, size, side=line_side(bridge, lo, hi), angle=angle,
                       live=live_of(cam))
        del A, B
        return bridge._camera_task(ctx, "two_shot", cam, task, args=(lo, hi, size))

    def p_cut_to(ctx, camera):
        bridge._camera(camera)
        bridge.shown[ctx.machine] = camera
        return None

    bridge.register("shot", p_shot)
    bridge.register("two_shot", p_two_shot)
    bridge.register("cut_to", p_cut_to)


__all__ = ["install", "line_side"]
