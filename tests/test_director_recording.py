"""The run recording: bit-exact round trip, and a killed run readable up to its last chunk."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from director.recording import Recording, RecordingError, RecordingWriter, Tick, world_poses
from director.scene_build import build_world
from director.story import load_story

ROOT = Path(__file__).resolve().parents[1]


def make_tick(k: int, rng: np.random.Generator, dt: float = 0.04) -> Tick:
    """A tick with every kind of content; floats that do not survive text printing
    with few digits (0.1 + 0.2, tiny and huge magnitudes)."""
    poses = {name: rng.normal(size=(4, 4)) for name in ("cam_a", "cam_b", "ball", "sun")}
    poses["ball"][0, 0] = 0.1 + 0.2
    poses["sun"][1, 1] = 1e-300
    return Tick(
        tick=k,
        time=k * dt,
        poses=poses,
        joints={"visitor": rng.normal(size=38), "sara": rng.normal(size=7)},
        eyelids={"visitor": rng.uniform(size=3), "sara": rng.uniform(size=3)},
        signals={"cam_a.twist": rng.normal(size=6), "cam_a.error": rng.normal(size=1)},
        live_camera="cam_a" if k % 17 < 9 else "cam_b",
        machines={"observe": f"Observe/{k % 3}", "director": "Main"},
        resources={"viewpoint": "observe" if k % 5 else None, "visitor.vision": "gaze"},
        tasks={
            "shot": {
                "status": "running",
                "error": float(rng.normal()) * 1e7,
                "features": rng.normal(size=8).tolist(),
            }
        },
        events=[{"name": "phone_ring", "args": [k, "é", 2.5]}] if k % 11 == 0 else [],
    )


def same(a: Tick, b: Tick) -> bool:
    """Equal bit for bit: same shapes, same float64 bytes, same JSON values."""

    def arrays_equal(x, y):
        return x.keys() == y.keys() and all(
            np.shape(x[n]) == np.shape(y[n])
            and np.asarray(y[n]).dtype == np.float64
            and np.asarray(x[n], dtype=np.float64).tobytes() == np.asarray(y[n]).tobytes()
            for n in x
        )

    return (
        a.tick == b.tick
        and a.time == b.time
        and arrays_equal(a.poses, b.poses)
        and arrays_equal(a.joints, b.joints)
        and arrays_equal(a.eyelids, b.eyelids)
        and arrays_equal(a.signals, b.signals)
        and a.meta() == b.meta()
    )


def test_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(7)
    ticks = [make_tick(k, rng) for k in range(30)]
    with RecordingWriter(
        tmp_path / "rec", dt=0.04, meta={"story": "sample", "seed": 3}, chunk_ticks=7
    ) as w:
        for t in ticks:
            w.append(t)
    files = sorted(p.name for p in (tmp_path / "rec").iterdir())
    assert files == [
        "chunk_000000.npz",
        "chunk_000001.npz",
        "chunk_000002.npz",
        "chunk_000003.npz",
        "chunk_000004.npz",
        "footer.json",
        "header.json",
    ]
    rec = Recording.open(tmp_path / "rec")
    assert rec.complete and rec.warnings == [] and len(rec) == 30
    assert rec.dt == 0.04 and rec.meta == {"story": "sample", "seed": 3}
    assert all(same(a, b) for a, b in zip(ticks, rec))
    # whole-run series, as the replay and the plots read them
    assert np.array_equal(rec.pose("ball"), np.stack([t.poses["ball"] for t in ticks]))
    assert np.array_equal(rec.joints("visitor"), np.stack([t.joints["visitor"] for t in ticks]))
    assert rec.live_cameras() == [t.live_camera for t in ticks]
    assert rec.index_at(0.405) == 10 and rec.index_at(-1) == 0
    with pytest.raises(RecordingError, match="nothing named 'ghost'"):
        rec.pose("ghost")


KILLED_WRITER = """
import sys, time
import numpy as np
sys.path.insert(0, {tests!r}); sys.path.insert(0, {root!r})
from director.recording import RecordingWriter
from test_director_recording import make_tick
rng = np.random.default_rng(11)
w = RecordingWriter({folder!r}, dt=0.04, chunk_ticks=5)
for k in range(10_000):
    w.append(make_tick(k, rng))
    time.sleep(0.005)
"""


def test_a_killed_run_is_readable_up_to_its_last_chunk(tmp_path):
    folder = tmp_path / "rec"
    script = KILLED_WRITER.format(tests=str(ROOT / "tests"), root=str(ROOT), folder=str(folder))
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(script)])
    try:
        deadline = time.monotonic() + 60
        while not (folder / "chunk_000003.npz").exists():
            assert proc.poll() is None, "the writer died on its own"
            assert time.monotonic() < deadline, "the writer is too slow"
            time.sleep(0.02)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    rec = Recording.open(folder)
    assert not rec.complete and any("did not finish" in w for w in rec.warnings)
    assert len(rec) >= 20 and len(rec) % 5 == 0
    rng = np.random.default_rng(11)
    expected = [make_tick(k, rng) for k in range(len(rec))]
    assert all(same(a, b) for a, b in zip(expected, rec))


def test_a_damaged_chunk_ends_the_readable_part(tmp_path):
    rng = np.random.default_rng(1)
    w = RecordingWriter(tmp_path / "rec", dt=0.04, chunk_ticks=4)
    for k in range(12):
        w.append(make_tick(k, rng))
    w.close()
    last = tmp_path / "rec" / "chunk_000002.npz"
    last.write_bytes(last.read_bytes()[:200])  # a copy cut short
    (tmp_path / "rec" / "chunk_000003.npz.partial").write_bytes(b"half")  # a killed flush
    rec = Recording.open(tmp_path / "rec")
    assert len(rec) == 8 and not rec.complete
    assert any("chunk_000002.npz: damaged" in m for m in rec.warnings)


def test_what_cannot_be_recorded_is_refused(tmp_path):
    rng = np.random.default_rng(2)
    w = RecordingWriter(tmp_path / "rec", dt=0.04)
    t = make_tick(0, rng)
    t.poses["ball"][2, 3] = np.nan
    with pytest.raises(RecordingError, match="NaN"):
        w.append(t)
    t = make_tick(0, rng)
    t.tasks["shot"]["error"] = float("inf")
    with pytest.raises(RecordingError, match="NaN or infinity"):
        w.append(t)
    w.append(make_tick(0, rng))
    t = make_tick(1, rng)
    del t.poses["sun"]
    with pytest.raises(RecordingError, match="channels changed"):
        w.append(t)
    with pytest.raises(RecordingError, match="after tick 0"):
        w.append(make_tick(0, rng))
    with pytest.raises(RecordingError, match="already holds"):
        RecordingWriter(tmp_path / "rec", dt=0.04)


def test_reading_what_is_not_a_recording(tmp_path):
    with pytest.raises(RecordingError, match="no recording here"):
        Recording.open(tmp_path)
    (tmp_path / "header.json").write_text(
        json.dumps({"format": "director-recording", "version": 99, "dt": 0.04})
    )
    with pytest.raises(RecordingError, match="newer than this reader"):
        Recording.open(tmp_path)


def test_a_story_world_is_recorded_tick_by_tick(tmp_path):
    story = load_story(ROOT / "tests" / "data" / "stories" / "sample" / "story.yaml")
    world = build_world(story)
    with RecordingWriter(tmp_path / "rec", dt=story.dt, meta={"title": story.title}) as w:
        for k in range(story.ticks):
            world.set_time(k * story.dt)
            w.append(Tick(k, k * story.dt, poses=world_poses(world), live_camera="cam_front"))
    rec = Recording.open(tmp_path / "rec")
    assert len(rec) == 150 and rec.meta == {"title": "Sample gallery"}
    assert set(rec.pose_names) == {
        "cam_front",
        "cam_side",
        "floor",
        "red_painting",
        "blue_painting",
        "pillar",
        "ball",
        "credits",
        "sun",
        "lamp",
    }
    ball = rec.pose("ball")[:, :3, 3]
    assert np.allclose(ball[rec.index_at(2.0)], [0, 1.5, 0.2])  # the timeline move
    assert np.allclose(ball[0], [-1, 1, 0.2]) and np.allclose(ball[-1], [1, 1, 0.2])


def _plain(meta: dict) -> str:
    """A tick's metadata as compact sorted JSON, encoded whole (no text reused)."""
    return json.dumps(meta, sort_keys=True, separators=(",", ":"), allow_nan=False)


def test_metadata_written_as_changes_reads_back_as_each_tick_whole(tmp_path):
    """Version 2 writes a tick's metadata as the parts that changed and the task table's
    numbers as arrays; read back, every tick is what encoding it whole gives (the same
    JSON text once re-encoded) -- across chunks, for a run of the museum and for records
    with the same numbers but another zero sign or another number type; and most ticks'
    texts are much shorter than the whole."""
    from director.engine import Engine

    eng = Engine(load_story(ROOT / "stories" / "museum" / "story.yaml"), duration=4.0,
                 bodies=False)
    texts = []
    with RecordingWriter(tmp_path / "rec", dt=eng.dt, chunk_ticks=40) as w:
        for _ in range(eng.n_ticks):
            t = eng.step()
            texts.append(_plain(t.meta()))
            w.append(t)
        k = eng.n_ticks
        base = dict(t.tasks)
        rec = {"status": "done", "error": 0.0, "features": [[0.0, 1.5]], "desired": []}
        for v in ({**rec}, {**rec, "error": -0.0}, {**rec, "features": [[-0.0, 1.5]]},
                  {**rec, "error": 0}, {**rec, "features": [[1, 2]]}, {**rec, "desired": None},
                  {**rec, "#": [1, 1]}, {"error": 2.5}):
            t = Tick(k, k * eng.dt, poses=t.poses, joints=t.joints, eyelids=t.eyelids,
                     signals=t.signals, tasks={"shot": v, **base},
                     events=[{"name": "x", "args": [1.0]}] if k % 2 else [])
            texts.append(_plain(t.meta()))
            w.append(t)
            k += 1
    got = Recording.open(tmp_path / "rec")
    assert len(got) == len(texts) == eng.n_ticks + 8
    assert [_plain(got.meta_at(i)) for i in range(len(got))] == texts
    assert _plain(got.meta_at(eng.n_ticks + 1)["tasks"]["shot"]) == (
        '{"desired":[],"error":-0.0,"features":[[0.0,1.5]],"status":"done"}')
    assert sum(map(len, got.meta_text)) < 0.25 * sum(map(len, texts))
    assert got[eng.n_ticks - 1].tasks == json.loads(texts[eng.n_ticks - 1])["tasks"]


def _older_copy(tmp_path, seed: int, version: int, minor: int, drop: tuple, texts):
    """(the ticks, the recording written now, an older-format copy of it): 12 ticks in
    chunks of 5, each chunk's arrays less ``drop``, its ``meta`` the str array of
    ``texts(recording, first, n)``, the header saying ``version.minor``."""
    rng = np.random.default_rng(seed)
    ticks = [make_tick(k, rng) for k in range(12)]
    with RecordingWriter(tmp_path / "new", dt=0.04, chunk_ticks=5) as w:
        for t in ticks:
            w.append(t)
    new = Recording.open(tmp_path / "new")
    old = tmp_path / "old"
    old.mkdir()
    header = json.loads((tmp_path / "new" / "header.json").read_text())
    (old / "header.json").write_text(json.dumps(header | {"version": version, "minor": minor}))
    (old / "footer.json").write_text((tmp_path / "new" / "footer.json").read_text())
    i = 0
    for k in range(3):
        with np.load(tmp_path / "new" / f"chunk_{k:06d}.npz") as z:
            data = {n: z[n] for n in z.files if n not in drop}
        n = len(data["tick"])
        data["meta"] = np.array(texts(new, i, n))
        i += n
        with open(old / f"chunk_{k:06d}.npz", "wb") as f:
            np.savez(f, **data)
    return ticks, new, old


def test_a_version_1_recording_still_reads(tmp_path):
    """A recording of version 1.1 (every tick's metadata whole, numbers in its JSON) made
    from a version 3 one reads back the same ticks; a version 4 header is refused."""
    ticks, _new, old = _older_copy(
        tmp_path, 5, 1, 1, ("meta_parts", "task_numbers", "task_at", "meta_at"),
        lambda rec, i, n: [_plain(rec.meta_at(j)) for j in range(i, i + n)])
    v1 = Recording.open(old)
    assert v1.complete and len(v1) == 12 and v1.header["version"] == 1
    assert all(same(a, b) for a, b in zip(ticks, v1))
    header = json.loads((old / "header.json").read_text())
    (old / "header.json").write_text(json.dumps(header | {"version": 4}))
    with pytest.raises(RecordingError, match="newer than this reader"):
        Recording.open(old)


def test_a_version_2_recording_still_reads(tmp_path):
    """A recording of version 2.0 (the metadata texts as an (n,) str array) made from a
    version 3 one (their UTF-8 bytes one after another) reads back the same ticks and
    the same texts; version 3's chunk is smaller (11 kB against 18 kB here)."""
    ticks, v3, old = _older_copy(tmp_path, 6, 2, 0, ("meta_at",),
                                 lambda rec, i, n: rec.meta_text[i:i + n])
    v2 = Recording.open(old)
    assert v2.complete and len(v2) == 12 and v2.header["version"] == 2
    assert v2.meta_text == v3.meta_text
    assert all(same(a, b) for a, b in zip(ticks, v2))
    assert [v2.meta_at(j) for j in range(12)] == [v3.meta_at(j) for j in range(12)]
    # the version 2 array is as wide as the longest text (the first, whole), 4 bytes a
    # character; version 3 keeps the texts' own bytes
    size = [(d / "chunk_000000.npz").stat().st_size for d in (tmp_path / "new", old)]
    assert size[0] < 0.7 * size[1], size
    # a version 3 chunk's texts given as a str array are damaged: read up to before it
    (tmp_path / "new" / "chunk_000001.npz").write_bytes(
        (old / "chunk_000001.npz").read_bytes())
    cut = Recording.open(tmp_path / "new")
    assert len(cut) == 5 and any("damaged" in w for w in cut.warnings)


def test_damaged_version_2_metadata_is_a_clear_error(tmp_path):
    """A forged chunk whose task numbers do not match its task records, or whose text
    lacks a part its bits promise, reads as damaged metadata naming the tick."""
    rng = np.random.default_rng(9)
    with RecordingWriter(tmp_path / "rec", dt=0.04, chunk_ticks=6) as w:
        for k in range(6):
            t = make_tick(k, rng)
            t.tasks["look"] = {"status": "running", "error": 0.5, "features": [[1.0, 2.0]],
                               "desired": [[3.0, 4.0]]}
            w.append(t)
    rec = Recording.open(tmp_path / "rec")
    assert rec.meta_at(-1) == rec.meta_at(5) and rec.meta_at(5)["tasks"]["look"]["desired"] == [
        [3.0, 4.0]]
    with pytest.raises(IndexError):
        rec.meta_at(6)
    path = tmp_path / "rec" / "chunk_000000.npz"
    with np.load(path) as z:
        data = {n: z[n] for n in z.files}
    for change, part in ((lambda d: d.update(task_numbers=d["task_numbers"][:-1]), "tasks"),
                         (lambda d: d.update(meta=np.frombuffer(b"{}" * 6, dtype=np.uint8),
                                             meta_at=np.arange(0, 12, 2)), "behaviours")):
        forged = {n: a.copy() for n, a in data.items()}
        change(forged)
        with open(path, "wb") as f:
            np.savez(f, **forged)
        rec = Recording.open(tmp_path / "rec")
        with pytest.raises(RecordingError, match=rf"tick 5: damaged metadata \('{part}'\)"):
            rec.meta_at(5)


def test_chunks_written_in_the_background_are_the_same_bytes_and_in_order(tmp_path):
    """A chunk is written by a background thread while the next fills: the files are
    those the writing thread itself writes, and flush() returns with every chunk on
    disk."""
    folders = {}
    for background in (True, False):
        folder = folders[background] = tmp_path / f"rec_{background}"
        rng = np.random.default_rng(4)
        w = RecordingWriter(folder, dt=0.04, chunk_ticks=3, background=background)
        for k in range(10):
            w.append(make_tick(k, rng))
        w.flush()  # 4 chunks (3 + 3 + 3 + 1), all on disk now, no footer yet
        assert sorted(p.name for p in folder.glob("chunk_*.npz")) == [
            f"chunk_{i:06d}.npz" for i in range(4)]
        assert not list(folder.glob("*.partial")) and not (folder / "footer.json").exists()
        w.close()
    for a in sorted(folders[True].iterdir()):
        if a.name != "header.json":
            assert a.read_bytes() == (folders[False] / a.name).read_bytes(), a.name
    rng = np.random.default_rng(4)
    assert all(same(make_tick(k, rng), t) for k, t in enumerate(Recording.open(folders[True])))


def test_a_background_chunks_write_error_is_raised_by_the_next_chunk(tmp_path, monkeypatch):
    import director.recording as R

    folder = tmp_path / "rec"
    rng = np.random.default_rng(5)
    w = RecordingWriter(folder, dt=0.04, chunk_ticks=2)
    real = R.write_atomic

    def full_disk(path, write, sync=True):
        if path.name == "chunk_000000.npz":
            raise OSError(28, "No space left on device", str(path))
        real(path, write, sync)

    monkeypatch.setattr(R, "write_atomic", full_disk)
    w.append(make_tick(0, rng))
    w.append(make_tick(1, rng))  # chunk 0 handed to the thread: it fails there
    w.append(make_tick(2, rng))
    with pytest.raises(OSError, match="No space left") as e:
        w.append(make_tick(3, rng))  # the next chunk waits for chunk 0: its error
    assert "chunk_000000.npz" in str(e.value)
    assert not (folder / "footer.json").exists()
