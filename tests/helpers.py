"""Helpers shared by the test modules (``from helpers import …``: pytest puts ``tests/``
on ``sys.path``): the scripts of ``tools/`` loaded or run by file path, and what the
hpts runtime tests read off a runtime."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_tool(rel: str, name: str | None = None):
    """The script ``ROOT/rel`` (``"tools/experiments/museum.py"``) loaded as a fresh module,
    registered in ``sys.modules`` as ``name`` (default ``tool_<stem>``): dataclasses need
    their module registered."""
    path = ROOT / rel
    spec = importlib.util.spec_from_file_location(name or f"tool_{path.stem}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def run_tool_json(rel: str, *args: str, timeout: float = 120) -> dict:
    """Run the script ``ROOT/rel`` with ``args`` and ``--json`` in a new interpreter; the
    JSON object its last line prints (the run must succeed)."""
    out = subprocess.run(
        [sys.executable, str(ROOT / rel), *args, "--json"],
        capture_output=True,
        text=True,
        check=True,
        timeout=timeout,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def holders(rt) -> dict[str, set]:
    """Resource -> names of the machines whose active states use it, read from the
    configurations of an hpts ``Runtime``."""
    out: dict[str, set] = {}
    for inst in rt.instances:
        if inst.top is None or inst.stopped:
            continue
        for s in inst.top.walk():
            for r in s.state.uses:
                out.setdefault(r, set()).add(inst.name)
    return out


def load_experiment(name: str):
    """``tools/experiments/<name>.py`` loaded by :func:`load_tool` as ``exp_<name>``."""
    return load_tool(f"tools/experiments/{name}.py", f"exp_{name}")


def face_and_gaze(rp, actor: str, camera: str, k: int) -> tuple[float, float]:
    """On a replayed run ``rp`` (:class:`director.replay.Replay`) at tick index ``k``:
    the face's column in ``camera``'s render -- the middle of the actor's two eyeballs'
    pixel columns in the item buffer (one eyeball when the other is hidden; the head's
    middle when the eyes are too small to count), as a fraction of the width -- and the
    way the actor looks across that image: the image
    x motion (fraction of the width) of a point 0.3 m along the gaze, from the recorded
    joint configuration (Pinocchio's eyes frame), positive to the right."""
    import numpy as np

    from director import render as R
    from director.world import inverse_pose

    rp.set_tick(k)
    cam = rp.world.cameras[camera]
    ids = R.item_buffer(rp.world, camera, cam.width, cam.height)
    cols = []
    for e in ("eye_l", "eye_r"):
        m = np.nonzero(ids == rp.world.objects[f"{actor}/{e}"].id)[1]
        if m.size >= 5:
            cols.append(0.5 * (m.min() + m.max() + 1) / cam.width)
    if not cols:  # a far face: its eyes are a few pixels, the head stands for it
        m = np.nonzero(ids == rp.world.objects[f"{actor}/middle_head_0"].id)[1]
        if m.size >= 5:
            cols.append(0.5 * (m.min() + m.max() + 1) / cam.width)
    assert cols, f"{actor}'s face is not seen by {camera} at tick {k}"
    E = rp.bodies[actor].H2W @ rp.humanoids[actor].eyes_pose(rp.rec.joints(actor)[k])
    cMw = inverse_pose(cam.pose)

    def u(p):
        pc = cMw[:3, :3] @ p + cMw[:3, 3]
        return (cam.width / 2 + cam.focal_px * pc[0] / pc[2]) / cam.width

    return float(np.mean(cols)), u(E[:3, 3] + 0.3 * E[:3, 2]) - u(E[:3, 3])


def actor_coverage(rp, actor: str, camera: str, k: int,
                   above: float = 1.0) -> tuple[float, float]:
    """How much of ``camera``'s render at tick index ``k`` an actor fills: the share of
    the frame's pixels that are the actor's (item buffer: body, hair, eyes, lids) and
    the share of the width from the nearer side edge to the actor's farthest column
    (among the rows above ``above``, a fraction of the height from the top)."""
    import numpy as np

    from director import render as R

    rp.set_tick(k)
    cam = rp.world.cameras[camera]
    ids = R.item_buffer(rp.world, camera, cam.width, cam.height)
    mine = [o.id for o in rp.world.objects.values() if o.kind == "actor"
            and (o.info or {}).get("actor") == actor]
    mask = np.isin(ids, mine)
    if not mask.any():
        return 0.0, 0.0
    cols = np.nonzero(mask[: int(round(above * cam.height))].any(axis=0))[0]
    w = cam.width
    span = (cols.max() + 1) / w if cols.min() < w - 1 - cols.max() else (w - cols.min()) / w
    return float(mask.mean()), float(span)


#: seconds a call that must not block (a FIFO refused before it is opened) gets before
#: it counts as blocked: a hang detector, not a timing -- far above any load
HANG_S = 120.0


def returns_without_blocking(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``'s result (or its exception, raised again), run in a
    daemon thread; an ``AssertionError`` if it is still running after :data:`HANG_S`
    -- a call blocked on a FIFO never returns, so the test fails instead of hanging."""
    import threading

    out: dict = {}

    def call() -> None:
        try:
            out["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # noqa: BLE001 - raised again in the caller
            out["error"] = exc

    t = threading.Thread(target=call, daemon=True)
    t.start()
    t.join(HANG_S)
    assert not t.is_alive(), f"{getattr(fn, '__name__', fn)} blocked (> {HANG_S:g} s)"
    if "error" in out:
        raise out["error"]
    return out["value"]
