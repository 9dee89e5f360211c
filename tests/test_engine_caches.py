"""What the engine keeps between calls to go faster is never stale: an object's box
follows it when it moves, the shots' anthropometry read from the disk cache is the one
built from the URDF's visual model, a forgotten task's recorded target goes with it."""

from __future__ import annotations

import numpy as np
import pytest
from test_director_bridge import OBSERVE, gallery

from director.engine import Engine
from director.story import load_story
from director.world import Box, SceneObject, World


def test_an_object_that_moves_gets_a_new_box_and_rays_find_it_there():
    w = World()
    o = w.add(SceneObject("crate", Box((1.0, 1.0, 1.0)), pose=np.eye(4)))
    box = o.aabb()
    assert np.allclose(box.lo, -0.5) and np.allclose(box.hi, 0.5)
    assert o.aabb() is box  # kept while it does not move
    with pytest.raises(ValueError):
        box.lo[0] = 3.0  # a kept box is read-only: nobody can change it under others
    hit = w.ray_cast([0.0, -5.0, 0.0], [0.0, 1.0, 0.0])
    assert hit is not None and hit.name == "crate" and abs(hit.distance - 4.5) < 1e-9
    o.pose[0, 3] = 10.0  # moved in place
    assert np.allclose(o.aabb().lo, [9.5, -0.5, -0.5])
    assert w.ray_cast([0.0, -5.0, 0.0], [0.0, 1.0, 0.0]) is None
    p = np.eye(4)
    p[:3, 3] = [0.0, 2.0, 0.0]
    o.pose = p  # moved by a new pose
    hit = w.ray_cast([0.0, -5.0, 0.0], [0.0, 1.0, 0.0])
    assert hit is not None and abs(hit.distance - 6.5) < 1e-9


def test_the_anthropometry_read_from_the_disk_cache_is_the_visual_models(tmp_path,
                                                                          monkeypatch):
    from director import framing as F
    from servo.humanoid.body import BodyPlacements
    from servo.humanoid.model import load_humanoid

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    F.clear_vertex_cache()  # nothing in memory: the disk or the meshes
    h = load_humanoid()
    built = F.Anthropometry(h)  # a cold cache: from the visual model, then written
    files = sorted(p.name for p in (tmp_path / "director").iterdir())
    assert any(n.startswith("parts-") for n in files)
    # one file per distinct mesh and scale of the head, thorax and feet
    assert sum(n.startswith("verts-") for n in files) == F.cached_parts() >= 3
    F.clear_vertex_cache()
    h2 = load_humanoid()
    read = F.Anthropometry(h2)  # a warm cache: no visual model built
    assert not h2.visual_model_built
    assert read.notch == built.notch
    for p in built.verts:
        assert np.array_equal(read.verts[p], built.verts[p])
        assert np.array_equal(read.normals[p], built.normals[p])
    # the parts placed as Pinocchio's own geometry placements of the visual model

    class Agent:
        ground = 0.93

    rng = np.random.default_rng(5)
    body = BodyPlacements(h)
    index = {p.name: i for i, p in enumerate(body.parts)}
    for _ in range(3):
        a = Agent()
        a.q = h.q_neutral + rng.normal(0.0, 0.2, h.q_neutral.shape)
        a.head = lambda: np.array([0.0, 0.0, 1.6])
        body.update(a.q)
        poses = body.part_poses()
        parts = read.part_world(a)
        from director.humanoid_agent import H2W_R

        for p, (v, _n) in parts.items():
            M = poses[index[p]]
            want = built.verts[p] @ (H2W_R @ M[:3, :3]).T + (H2W_R @ M[:3, 3]
                                                             + [0.0, 0.0, a.ground])
            assert np.allclose(v, want, atol=1e-12)
        pts, ref = read.points(a), built.points(a)
        assert all(np.array_equal(pts[k], ref[k]) for k in ref)
    # a damaged cache file is read as no cache
    for f in (tmp_path / "director").rglob("*"):  # (visual-frames/ is a folder of its own)
        if f.is_file():
            f.write_bytes(b"not a cache")
    F.clear_vertex_cache()
    again = F.Anthropometry(load_humanoid())
    assert again.notch == built.notch
    assert all(np.array_equal(again.verts[p], built.verts[p]) for p in built.verts)


def test_a_forgotten_task_takes_its_recorded_target_with_it(tmp_path):
    # two painting shots in turn: the first handle is forgotten when the second starts
    # (its id may then be a new handle's: it must not lend it its target)
    path = gallery(tmp_path, OBSERVE, """\
  - {name: o, file: b.hpts, machine: Observe, agent: cam, args: {paintings: [red, blue]}}
""", duration=6.0)
    engine = Engine(load_story(path), bodies=False)
    started = set()
    for _ in range(engine.n_ticks):
        rec = engine.step()
        started |= {k for k, t in rec.tasks.items() if t["primitive"] == "look_at_painting"}
        live = {id(it[0]) for it in engine.bridge.tasks}
        assert set(engine.bridge.targets) <= live
    assert len(started) == 2  # both shots were recorded (with their targets)


def test_a_part_table_naming_meshes_that_are_gone_is_rebuilt(tmp_path, monkeypatch):
    """The part table holds absolute mesh paths: one written by another install (a
    removed clone's .venv) must not be trusted -- the shots still frame the actor."""
    import json

    from director import framing as F
    from servo.humanoid.model import load_humanoid

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    F.clear_vertex_cache()
    built = F.Anthropometry(load_humanoid())
    (table,) = (tmp_path / "director").glob("parts-*.json")
    raw = json.loads(table.read_text())
    for row in raw.values():
        row[0] = "/nonexistent/install" + row[0]
    table.write_text(json.dumps(raw))
    F.clear_vertex_cache()
    again = F.Anthropometry(load_humanoid())
    assert again.notch == built.notch
    assert all(np.array_equal(again.verts[p], built.verts[p]) for p in built.verts)
    assert "/nonexistent/" not in table.read_text()  # written again, from this install


def test_the_parts_placed_in_one_pinocchio_pass_have_the_python_products_bits():
    """servo.humanoid.body.PartPlacements (the anthropometry's parts, frames of a copy of
    the model) gives ``oMi[joint] * placement`` as Python takes it, bit for bit, and
    leaves the humanoid's own model alone."""
    import pinocchio as pin

    from servo.humanoid.body import PartPlacements, placement_of
    from servo.humanoid.model import load_humanoid

    h = load_humanoid()
    nframes = h.model.nframes
    rng = np.random.default_rng(3)
    parts = [(int(j), placement_of(np.vstack([np.hstack([pin.utils.rotate("z", a)
                                                          @ pin.utils.rotate("x", b),
                                                          rng.normal(size=(3, 1))]),
                                               [0.0, 0.0, 0.0, 1.0]])))
             for j, a, b in zip(rng.integers(1, h.model.njoints, 5),
                                rng.uniform(-3, 3, 5), rng.uniform(-3, 3, 5))]
    parts.append((1, placement_of(np.eye(4))))  # an axis-aligned one: exact zeros
    placed = PartPlacements(h, parts)
    assert h.model.nframes == nframes
    data = h.model.createData()
    for k in range(60):
        q = h.q_neutral if k == 0 else h.q_neutral + rng.normal(0.0, 0.4, h.q_neutral.shape)
        pin.forwardKinematics(h.model, data, q)
        want = np.array([(data.oMi[j] * pl).homogeneous for j, pl in parts])
        assert placed.homogeneous(q).tobytes() == want.tobytes()
