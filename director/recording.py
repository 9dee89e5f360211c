"""The run recording: everything that happened, tick by tick, readable back bit for bit.

Format ``director-recording``, version 3.0 -- a folder::

    recording/
      header.json          {"format": "director-recording", "version": 3, "minor": 0,
                            "dt": 0.04, "chunk_ticks": 250, "meta": {...}}
      chunk_000000.npz     ticks [0, 250)
      chunk_000001.npz     ticks [250, 500)
      ...
      footer.json          {"ticks": N, "chunks": K, "complete": true}  (on a clean close)

Each chunk is a NumPy ``.npz`` archive holding, for its n ticks:

- ``tick`` (n,) int64 and ``time`` (n,) float64 (seconds);
- ``poses`` (n, P, 4, 4) float64 -- the 4x4 poses ``wMo`` (world frame, z up;
  cameras x right, y down, z forward -- :mod:`director.world`) of cameras,
  objects and lights, P names in the layout;
- ``joints_<i>`` (n, nq_i) float64 -- actor i's Pinocchio configuration q;
- ``eyelids_<i>`` (n, k_i) float64 -- actor i's lids (opening, and any angles);
- ``signals_<i>`` (n, m_i) float64 -- named numeric series (e.g. a camera's
  twist or a task's image error) for plots;
- ``meta`` (B,) uint8 and ``meta_at`` (n,) int64 -- per tick, a JSON object of the
  parts of the tick's metadata (below) that **changed** since the tick before, as
  UTF-8, the ticks' texts one after another, ``meta_at`` where each starts: every
  part on a chunk's first tick, a part missing means "as on the tick before", except
  ``events`` (missing: none);
  ``meta_parts`` (n,) uint8 -- the parts each tick's object holds (bit i: part i of
  ``behaviours, events, live_camera, machines, resources, tasks``);
- the task table's numbers: ``task_numbers`` (M,) float64 -- for every tick, for its
  tasks in key order, a task's ``error``, then its ``features``' u v, then its
  ``desired``'s; ``task_at`` (n,) int64 -- where each tick's numbers start.  In
  ``meta``, such a task's record keeps ``"#": [n_features, n_desired]`` (-1: absent) in
  place of its numbers (:func:`pack_record`: a record whose ``error`` is a float and
  whose points are [u, v] floats; any other record is written whole, wrapped as
  ``{"#": 0, "whole": record}`` if it has a ``"#"`` key of its own);
- ``layout`` () str -- JSON: {"poses": [names], "joints": [[actor, nq]],
  "eyelids": [[actor, k]], "signals": [[name, m]]}; the same in every chunk.

A tick's metadata, as :meth:`Recording.meta_at` gives it back whole (the parts taken
from the last tick that wrote them, the numbers put back): ``live_camera``,
``machines`` (instance -> active state path; instances are hpts names,
``ObservePaintings#1``), ``behaviours`` (every top-level instance launched so far ->
the story's behaviour name, ``{"ObservePaintings#1": "observe"}``;
:meth:`Recording.behaviours` and :meth:`Recording.instance_of` read it), ``resources``
(resource -> holder or null), ``tasks`` (task -> {status, error, ...}), ``events``
(list of {name, args, ...}).  Writing a tick's metadata as its changes, with no float
of the task table turned to text, is what makes recording a tick cheap (the museum's
metadata text is 28 times shorter than whole; ``tools/bench/engine_bench.py
--sim-only --cpu-phases`` times the ``recording`` phase).

Ticks are consecutive from 0 and ``time == tick * dt``; the reader checks it (a
forged time cannot make a replay last 10^9 s).  Chunks are written whole to
``*.partial`` then renamed (atomic on POSIX) after
an fsync, every ``chunk_ticks`` ticks (default 250 = 10 s at 25 Hz): a run
killed midway leaves a recording readable up to its last complete chunk
(``footer.json`` missing -> :attr:`Recording.complete` is False); a write error (a
full disk) removes the ``.partial`` file and names the path.  A chunk is written in a
background thread while the next one fills (``RecordingWriter(background=True)``, the
default: the fsync waits on the disk, not on the simulation), one chunk at a time and
in order; :meth:`RecordingWriter.flush` and :meth:`~RecordingWriter.close` return when
every chunk is on disk, and a write error of the background chunk is raised by the
next ``append`` that ends a chunk, ``flush`` or ``close`` (the same error, naming the
path).  Each chunk reads on its
own (its first tick holds every part).  Reading checks everything
(:meth:`Recording.open`): a damaged chunk ends the readable part, damaged
per-tick metadata is a :class:`RecordingError`, never a ``KeyError``.  Floats are
stored as float64 in the arrays and as ``repr`` in JSON, so a recording reads
back **bit-exact**; NaN and infinities are refused when writing.
JSON values come back as JSON types (lists, not tuples or arrays).

Versions: ``version`` changes when a reader of the previous one could misread a
recording (it refuses newer ones); ``minor`` counts additions an older reader
ignores safely.  1.0: every tick's metadata whole in ``meta`` (numbers as JSON), without
``behaviours``; 1.1 adds ``behaviours`` (a 1.0 recording reads back with
``behaviours`` empty); 2.0: the metadata as changes and the task table's numbers in
arrays (above), ``meta`` an (n,) str array; 3.0: ``meta`` as UTF-8 bytes and
``meta_at`` (a str array is as wide as its longest text, 4 bytes a character: the
museum's chunks were 1.9 MB, 1.1 MB of it padding; 0.8 MB now).  This reader reads
all four.
"""

from __future__ import annotations

import errno
import json
import math
import os
import re
import threading
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from director import safe_io
from director.errors import DirectorError

FORMAT = "director-recording"
VERSION = 3  # 3.0: the per-tick metadata texts as UTF-8 bytes (2.0: as changes, the
# task table's numbers in arrays)
MINOR = 0


def _instance_order(name: str):
    """``Machine#12`` after ``Machine#2``: by machine, then instance number."""
    base, _, num = name.rpartition("#")
    return (base, int(num)) if num.isdigit() else (name, 0)


class RecordingError(DirectorError, ValueError):
    """A recording that cannot be written or read (bad folder, newer format...)."""


@dataclass
class Tick:
    """The state of a run after one tick (see the module docstring for units)."""

    tick: int
    time: float
    poses: dict[str, np.ndarray] = field(default_factory=dict)
    joints: dict[str, np.ndarray] = field(default_factory=dict)
    eyelids: dict[str, np.ndarray] = field(default_factory=dict)
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    live_camera: str | None = None
    machines: dict[str, Any] = field(default_factory=dict)
    resources: dict[str, str | None] = field(default_factory=dict)
    tasks: dict[str, Any] = field(default_factory=dict)
    events: list[Any] = field(default_factory=list)
    behaviours: dict[str, str] = field(default_factory=dict)  # instance -> behaviour
    #: optional, the engine's: ``(pose_block, value_block, sizes[, task_skeleton,
    #: task_numbers])`` -- the poses as one (P, 4, 4) array whose rows are ``poses``'
    #: values, in order, and the joints, eyelids and signals side by side in one vector
    #: (in that order, each dict in its order) whose slices are their values, ``sizes``
    #: their lengths; the writer then copies the two blocks at once
    #: (:meth:`RecordingWriter.append`); and ``tasks`` already split as the writer
    #: stores it (:func:`pack_record` of each record in key order, the same skeleton
    #: object while it does not change)
    packed: tuple | None = field(default=None, repr=False, compare=False)

    def meta(self) -> dict[str, Any]:
        return {"live_camera": self.live_camera, "machines": self.machines,
                "behaviours": self.behaviours, "resources": self.resources,
                "tasks": self.tasks, "events": self.events}


class PackedTick(Tick):
    """A :class:`Tick` made of its blocks (:attr:`Tick.packed`, the engine's every tick):
    its ``poses``, ``joints``, ``eyelids`` and ``signals`` dicts -- views of the blocks,
    the values of a plain :class:`Tick` -- are made when first read (during a run the
    writer copies the two blocks and nothing else reads them).  :attr:`names` is the
    layout, ``(pose names, channel names, number of actors)`` -- channel names in the
    writer's order (the actors' joints, their eyelids, then the signals); the same
    object while the layout is the same (the writer then does not compare the names
    again).  Built by :meth:`of_blocks`; ``PackedTick(...)`` takes :class:`Tick`'s
    arguments (e.g. from ``dataclasses.replace``)."""

    names: tuple | None = None

    @classmethod
    def of_blocks(cls, tick: int, time: float, names: tuple, packed: tuple,
                  **meta: Any) -> PackedTick:
        """The tick ``tick`` at ``time``: ``packed`` = ``(pose_block, value_block,
        sizes, ...)`` as :attr:`Tick.packed`, ``names`` as :attr:`names`, ``meta``
        the other fields (``live_camera``, ``machines``, ...; defaults as in
        :class:`Tick`)."""
        t = cls.__new__(cls)
        d = t.__dict__
        d.update(tick=tick, time=time, live_camera=None, packed=packed, names=names)
        if len(meta) != len(_META_KEYS) or meta.keys() != _META_KEY_SET:
            for key in ("machines", "resources", "tasks", "behaviours"):
                d[key] = {}
            d["events"] = []
        d.update(meta)
        return t

    def _part(self, key: str) -> dict:
        d = self.__dict__
        v = d.get(key)
        if v is None:  # made from the blocks
            pose_names, chan_names, na = d["names"]
            block, values, sizes = d["packed"][:3]
            if key == "_poses":
                v = d[key] = dict(zip(pose_names, block))
            else:
                vals, o = [], 0
                for n in sizes:
                    vals.append(values[o:o + n])
                    o += n
                d["_joints"] = dict(zip(chan_names[:na], vals[:na]))
                d["_eyelids"] = dict(zip(chan_names[na:2 * na], vals[na:2 * na]))
                d["_signals"] = dict(zip(chan_names[2 * na:], vals[2 * na:]))
                v = d[key]
        return v


def _lazy_part(key: str) -> property:
    def get(self: PackedTick) -> dict:
        return self._part(key)

    def put(self: PackedTick, value: dict) -> None:
        self.__dict__[key] = value

    return property(get, put)


for _key in ("poses", "joints", "eyelids", "signals"):
    setattr(PackedTick, _key, _lazy_part("_" + _key))


def world_poses(world) -> dict[str, np.ndarray]:
    """Copies of the poses of every camera, object and light of a
    :class:`director.world.World` (names are unique across the three)."""
    out = {}
    for table in (world.cameras, world.objects, world.lights):
        for name, thing in table.items():
            out[name] = np.array(thing.pose, dtype=np.float64)
    return out


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"cannot record a {type(o).__name__}")


def _non_finite_at(obj) -> str:
    """Where the first NaN or infinity in ``obj`` is: ``.tasks["look#1"].error[2]``
    (``""``: none found, e.g. only a numpy array holds it)."""
    stack = [(obj, "")]
    while stack:
        x, where = stack.pop()
        if isinstance(x, float | np.floating) and not math.isfinite(x):
            return where or "(the value)"
        if isinstance(x, np.ndarray) and x.dtype.kind == "f" and not np.all(np.isfinite(x)):
            return where or "(the value)"
        if isinstance(x, Mapping):
            stack.extend((v, f"{where}[{json.dumps(str(k))}]") for k, v in
                         reversed(list(x.items())))
        elif isinstance(x, list | tuple):
            stack.extend((v, f"{where}[{i}]") for i, v in reversed(list(enumerate(x))))
    return ""


def _dumps(obj, what: str = "") -> str:
    """``obj`` as compact JSON; a NaN or infinity is a :class:`RecordingError`
    naming ``what`` (the folder, the tick) and where in ``obj`` it is."""
    try:
        return json.dumps(obj, default=_json_default, allow_nan=False, sort_keys=True,
                          separators=(",", ":"))
    except ValueError as exc:
        at = _non_finite_at(obj)
        head = f"{what}: " if what else ""
        where = f" at {at}" if at else f": {exc}"
        raise RecordingError(f"{head}cannot record NaN or infinity{where}") from None


def write_atomic(path: Path, write, sync: bool = True) -> None:
    """Write ``path`` whole or not at all: to ``path.partial``, (fsync,) rename.  On any
    error the ``.partial`` file is removed and the ``OSError`` names ``path`` (a full
    disk, no permission).  ``write(f)`` writes bytes to the open file."""
    tmp = path.with_name(path.name + ".partial")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            if sync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise OSError(exc.errno or errno.EIO, exc.strerror or str(exc), str(path)) from None
        raise


def _vec(x, what: str) -> np.ndarray:
    a = np.array(x, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(a)):
        raise RecordingError(f"{what}: NaN or infinity in a recorded value")
    return a


_META_KEYS = ("behaviours", "events", "live_camera", "machines", "resources", "tasks")
_META_KEY_SET = frozenset(_META_KEYS)


#: the parts of a tick's metadata kept from tick to tick until they change (version 2)
_CARRIED = ("behaviours", "live_camera", "machines", "resources", "tasks")
_BIT = {k: 1 << i for i, k in enumerate(_META_KEYS)}  # the bit of a part in meta_parts
_ALL_CARRIED = sum(_BIT[k] for k in _CARRIED)
_NUMBERS = ("desired", "error", "features")  # a task's numbers (version 2: task_numbers)
_FLOATS = (float, np.float64)
_ABSENT = object()


def _n_points(x) -> int | None:
    """How many [u, v] float points ``x`` holds (-1: absent); None: not such a list."""
    if x is _ABSENT:
        return -1
    if type(x) is not list:
        return None
    for p in x:
        if type(p) is not list or len(p) != 2 or type(p[0]) not in _FLOATS or (
                type(p[1]) not in _FLOATS):
            return None
    return len(x)


def pack_record(rec, nums: list) -> dict | None:
    """A task record without its numbers (version 2), or None when it keeps them (it is
    stored whole): a record whose ``error`` is a float and whose ``features`` /
    ``desired`` (if any) are lists of [u, v] floats appends those numbers to ``nums``
    (error, then the features' u v, then the desired's) and keeps
    ``"#": [n_features, n_desired]`` (-1: absent) in their place."""
    if type(rec) is not dict or "#" in rec or type(rec.get("error")) not in _FLOATS:
        return None
    f, d = rec.get("features", _ABSENT), rec.get("desired", _ABSENT)
    nf, nd = _n_points(f), _n_points(d)
    if nf is None or nd is None:
        return None
    s = {k: v for k, v in rec.items() if k not in _NUMBERS}
    s["#"] = [nf, nd]
    nums.append(rec["error"])
    for p in f if nf > 0 else ():
        nums += p
    for p in d if nd > 0 else ():
        nums += p
    return s


def whole_record(rec) -> Any:
    """A task record stored whole in the table without numbers (:func:`pack_record`
    gave None): as it is, or wrapped ``{"#": 0, "whole": rec}`` when it has a ``"#"``
    key of its own."""
    return {"#": 0, "whole": rec} if type(rec) is dict and "#" in rec else rec


def _skeleton(tasks, nums: list) -> Any:
    """The task table without its numbers (version 2): each record by
    :func:`pack_record` (its numbers appended to ``nums`` in key order, the order of
    the JSON object read back) or whole (:func:`whole_record`)."""
    if type(tasks) is not dict or not all(type(k) is str for k in tasks):
        return tasks
    sk = {}
    for key in sorted(tasks):
        rec = tasks[key]
        s = pack_record(rec, nums)
        sk[key] = whole_record(rec) if s is None else s
    return sk


def _unpack(sk, nums: list, folder: Path, i: int) -> Any:
    """The task table of :func:`_skeleton` with its numbers put back (keys sorted, as
    the JSON of version 1 read back); damaged: a :class:`RecordingError`."""
    if type(sk) is not dict:
        return sk
    out, k = {}, 0
    try:
        for key, s in sk.items():
            if type(s) is dict and "#" in s and s["#"] == 0 and type(s["#"]) is int:
                out[key] = s["whole"]
            elif type(s) is dict and "#" in s:
                nf, nd = s["#"]
                if not (type(nf) is int and type(nd) is int and nf >= -1 and nd >= -1):
                    raise ValueError
                r = {n: v for n, v in s.items() if n != "#"}
                r["error"] = nums[k]
                k += 1
                for name, n in (("features", nf), ("desired", nd)):
                    if n >= 0:
                        if k + 2 * n > len(nums):
                            raise ValueError
                        r[name] = [[nums[k + 2 * j], nums[k + 2 * j + 1]] for j in range(n)]
                        k += 2 * n
                out[key] = dict(sorted(r.items()))
            else:
                out[key] = s
        if k != len(nums):
            raise ValueError
    except (ValueError, TypeError, IndexError, KeyError):
        raise RecordingError(f"{folder}: tick {i}: damaged metadata ('tasks')") from None
    return out


class _MetaDelta:
    """A tick's metadata as written since version 2: one compact JSON object (keys
    sorted) of the parts that changed since the last tick -- every part on a chunk's
    first tick (:attr:`fresh`), ``events`` only when there are some -- with the task
    table's numbers taken out (:func:`_skeleton`: no float is turned to text, the costly
    part of a tick), and the bits of the parts written.  A part of strings only
    (``machines``, ``behaviours``, ``resources``: name -> name or null) equal to the last
    tick's reuses its text without encoding it again; the others are compared as texts
    (1 == 1.0 == True and 0.0 == -0.0 are different texts)."""

    def __init__(self) -> None:
        self._last: dict[str, tuple[dict, str]] = {}
        self._enc = json.JSONEncoder(default=_json_default, allow_nan=False, sort_keys=True,
                                     separators=(",", ":")).encode
        self._texts: dict[str, str] = {}  # part -> its text as last written
        self._sk: Any = None  # the last tick's task skeleton given by the engine
        self._live: tuple[str | None, str] = (None, "")  # a live camera's name, its text
        self.fresh = True  # the next tick writes every part (a chunk's first tick)

    def _names(self, key: str, value) -> str:
        got = self._last.get(key)
        if got is not None and got[0] is not value and got[0] == value:
            return got[1]
        text = self._enc(value)
        if type(value) is dict and all(type(k) is str and (type(v) is str or v is None)
                                       for k, v in value.items()):
            self._last[key] = (dict(value), text)
        else:
            self._last.pop(key, None)
        return text

    def encode(self, meta: dict, what: str, tasks: tuple | None = None
               ) -> tuple[str, int, list]:
        """(text, bits of the parts in it, the task table's numbers) of a tick's
        ``meta`` (:meth:`Tick.meta`); NaN or infinity: a :class:`RecordingError` saying
        where (nothing is kept of a refused tick).  ``tasks``: the task table already
        split, ``(skeleton, numbers)`` (:attr:`Tick.packed`); a skeleton given again as
        the same object is unchanged."""
        if meta.keys() != _META_KEY_SET:
            raise RecordingError(f"{what}: metadata keys {sorted(meta)}, expected "
                                 f"{list(_META_KEYS)}")
        nums: list = []
        sk = None
        if tasks is not None:
            sk, given = tasks
            nums = given
        out, bits, texts = [], 0, {}
        last = self._texts
        fresh = self.fresh
        names = self._names
        # the parts in _META_KEYS order, each written when it changed (or fresh)
        try:
            text = names("behaviours", meta["behaviours"])
            if fresh or last.get("behaviours") != text:
                texts["behaviours"] = text
                out.append('"behaviours":' + text)
                bits |= _B_BEHAVIOURS
            v = meta["events"]
            if not (type(v) is list and not v):  # (none: not written)
                out.append('"events":' + self._enc(v))
                bits |= _B_EVENTS
            v = meta["live_camera"]
            if type(v) is str and v == self._live[0]:
                text = self._live[1]  # the same camera: its text again
            else:
                text = self._enc(v)
                if type(v) is str:
                    self._live = (v, text)
            if fresh or last.get("live_camera") != text:
                texts["live_camera"] = text
                out.append('"live_camera":' + text)
                bits |= _B_LIVE
            text = names("machines", meta["machines"])
            if fresh or last.get("machines") != text:
                texts["machines"] = text
                out.append('"machines":' + text)
                bits |= _B_MACHINES
            text = names("resources", meta["resources"])
            if fresh or last.get("resources") != text:
                texts["resources"] = text
                out.append('"resources":' + text)
                bits |= _B_RESOURCES
            if sk is None or sk is not self._sk or fresh:  # (the engine's, unchanged: no)
                text = self._enc(_skeleton(meta["tasks"], nums) if sk is None else sk)
                if fresh or last.get("tasks") != text:
                    texts["tasks"] = text
                    out.append('"tasks":' + text)
                    bits |= _B_TASKS
        except ValueError:  # NaN or infinity: the whole object says where
            _dumps(meta, what)
            raise
        if nums and not math.isfinite(sum(nums)) and not all(map(math.isfinite, nums)):
            _dumps(meta, what)  # raises, saying where
        last.update(texts)
        self._sk = sk
        self.fresh = False
        return "{" + ",".join(out) + "}", bits, nums


_B_BEHAVIOURS, _B_EVENTS, _B_LIVE, _B_MACHINES, _B_RESOURCES, _B_TASKS = (
    _BIT[k] for k in _META_KEYS)


def _write_chunk(path: Path, n: int, lay, ticks: list, times: list, poses: np.ndarray,
                 meta_json: list, meta_bits: list, task_nums: list, task_at: list,
                 values: np.ndarray, channels: list) -> None:
    """Write one chunk (``n`` ticks of :class:`RecordingWriter`'s buffers) to ``path``
    (:func:`write_atomic`)."""
    texts = [m.encode("utf-8") for m in meta_json]
    starts, at = [], 0
    for b in texts:
        starts.append(at)
        at += len(b)
    arrays: dict[str, Any] = {  # arrays (Any: np.savez types **kwds as its options)
        "tick": np.array(ticks, dtype=np.int64),
        "time": np.array(times, dtype=np.float64),
        "poses": poses[:n],
        # (the texts' UTF-8 one after another: a str array is as wide as its longest
        # text, 4 bytes a character -- the chunk's first, whole, text made the museum's
        # chunks 1.1 MB of mostly padding)
        "meta": np.frombuffer(b"".join(texts), dtype=np.uint8),
        "meta_at": np.array(starts, dtype=np.int64),
        "meta_parts": np.array(meta_bits, dtype=np.uint8),
        "task_numbers": np.array(task_nums, dtype=np.float64),
        "task_at": np.array(task_at, dtype=np.int64),
        "layout": np.array(_dumps(lay)),
    }
    for key, chans in channels:
        for i, (_name, _size, o0, o1) in enumerate(chans):
            arrays[f"{key}_{i}"] = np.ascontiguousarray(values[:n, o0:o1])
    write_atomic(path, lambda f: np.savez(f, **arrays))


class RecordingWriter:
    """Writes ticks to a recording folder in chunks (see the module docstring).

    ``meta`` (JSON-able) goes to the header: story title, seed, run settings.
    """

    def __init__(self, folder: str | Path, dt: float, meta: Mapping[str, Any] | None = None,
                 chunk_ticks: int = 250, background: bool = True):
        if not (math.isfinite(dt) and dt > 0):
            raise RecordingError(f"dt must be a positive number of seconds, got {dt}")
        if chunk_ticks < 1:
            raise RecordingError("chunk_ticks must be >= 1")
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        if any(self.folder.glob("chunk_*.npz")) or (self.folder / "header.json").exists():
            raise RecordingError(f"{self.folder} already holds a recording")
        self.dt = float(dt)
        self.chunk_ticks = int(chunk_ticks)
        self.header = {"format": FORMAT, "version": VERSION, "minor": MINOR, "dt": self.dt,
                       "chunk_ticks": self.chunk_ticks, "meta": dict(meta or {})}
        text = _dumps(self.header, f"{self.folder}: header")
        write_atomic(self.folder / "header.json", lambda f: f.write(text.encode()))
        self._layout: dict[str, Any] | None = None
        self._buf: list[int] = []  # the buffered ticks' numbers (their arrays: below)
        self._times: list[float] = []
        self._meta_json: list[str] = []  # the buffered ticks' meta, serialised once
        self._meta_bits: list[int] = []  # ... the parts each holds
        self._task_nums: list = []  # ... their task tables' numbers, side by side
        self._task_at: list[int] = []  # ... where each tick's numbers start
        self._meta = _MetaDelta()
        self._names: dict[str, tuple] = {}
        self._poses = np.empty((0, 0, 4, 4))
        self._poses_flat = self._poses.reshape(0, 0)
        self._channels: list = []
        self._values = np.empty((0, 0))
        self._keys: dict[str, tuple] = {}
        self._names_seen: tuple | None = None  # a PackedTick's names found the layout's
        self._sizes: tuple = ()
        self._chunks = 0
        self._ticks = 0
        self._last_tick: int | None = None
        self.closed = False
        #: write each chunk in a background thread (module docstring)
        self.background = bool(background)
        self._writing: threading.Thread | None = None  # the chunk being written
        self._write_error: BaseException | None = None  # ... the error it raised

    def _layout_of(self, t: Tick) -> dict[str, Any]:
        return {"poses": list(t.poses),
                "joints": [[k, int(np.size(v))] for k, v in t.joints.items()],
                "eyelids": [[k, int(np.size(v))] for k, v in t.eyelids.items()],
                "signals": [[k, int(np.size(v))] for k, v in t.signals.items()]}

    def append(self, t: Tick) -> None:
        """Record one tick; ticks must be increasing; the channels (pose names,
        actors and their sizes, signals) must be those of the first tick."""
        if self.closed:
            raise RecordingError("the recording is closed")
        if self._last_tick is not None and t.tick <= self._last_tick:
            raise RecordingError(f"tick {t.tick} recorded after tick {self._last_tick}")
        want = 0 if self._last_tick is None else self._last_tick + 1
        if t.tick != want:  # the reader checks ticks are consecutive from 0
            raise RecordingError(f"tick {t.tick} recorded where tick {want} was due")
        if not math.isfinite(t.time):
            raise RecordingError(f"tick {t.tick}: time is not finite")
        if not math.isclose(t.time, t.tick * self.dt, rel_tol=1e-9, abs_tol=1e-9):
            raise RecordingError(f"tick {t.tick}: time {t.time!r} is not tick * dt")
        names = t.names if type(t) is PackedTick else None
        if self._layout is None:
            self._start_layout(t)
            self._names_seen = names
        elif names is None or names is not self._names_seen:
            if not self._same_channels(t):
                raise RecordingError(f"tick {t.tick}: channels changed during the run "
                                     f"({self._layout_of(t)} instead of {self._layout})")
            self._names_seen = names  # the same names: not compared again
        # the tick goes straight into the chunk's preallocated arrays (row n); a refused
        # tick leaves row n to the next one
        n = len(self._buf)
        row = self._poses[n]
        vrow = self._values[n]
        packed = t.packed
        if (packed is not None and packed[2] == self._sizes
                and packed[0].shape == row.shape and packed[1].shape == vrow.shape):
            row[...] = packed[0]  # the engine's tick: its two blocks copied at once
            vrow[...] = packed[1]
        else:
            self._copy_channels(t, row, vrow)
        # a finite sum of squares: every value finite (one C call; a sum that overflows
        # or is not finite: numpy's test, then which value)
        flat = self._poses_flat[n]
        if not math.isfinite(flat.dot(flat)) and not np.isfinite(row).all():
            for name, m in t.poses.items():
                _vec(m, f"pose of {name!r}")
        if not math.isfinite(vrow.dot(vrow)) and not np.isfinite(vrow).all():
            for key, chans in self._channels:
                for name, _size, o0, o1 in chans:
                    if not np.isfinite(vrow[o0:o1]).all():
                        raise RecordingError(f"{self.folder}: tick {t.tick}: {key} of "
                                             f"{name!r}: NaN or infinity in a recorded value")
        # refuse unrecordable meta now, not at flush
        text, bits, nums = self._meta.encode(
            t.meta(), f"{self.folder}: tick {t.tick} metadata",
            packed[3:5] if packed is not None and len(packed) == 5 else None)
        self._meta_json.append(text)
        self._meta_bits.append(bits)
        self._task_at.append(len(self._task_nums))
        self._task_nums += nums
        self._buf.append(t.tick)
        self._times.append(t.time)
        self._last_tick = t.tick
        if len(self._buf) >= self.chunk_ticks:
            self._end_chunk()

    def _copy_channels(self, t: Tick, row: np.ndarray, vrow: np.ndarray) -> None:
        """Copy a tick's poses into ``row`` and its joints, eyelids, signals into
        ``vrow`` (a refused tick leaves them to the next one)."""
        poses = list(t.poses.values())
        if all(type(m) is np.ndarray and m.shape == (4, 4) for m in poses):
            row[...] = poses  # the usual tick: every pose a 4x4 array, copied at once
        else:
            for j, (name, m) in enumerate(t.poses.items()):
                if getattr(m, "shape", None) != (4, 4) and np.shape(m) != (4, 4):
                    raise RecordingError(f"tick {t.tick}: pose of {name!r} is not 4x4")
                row[j] = m
        parts: list | None = []
        for key, chans in self._channels:
            values = getattr(t, key)
            for name, size, _o0, _o1 in chans:
                v = values[name]
                if type(v) is not np.ndarray or v.ndim != 1 or v.shape[0] != size:
                    parts = None
                    break
                parts.append(v)
            if parts is None:
                break
        if parts:  # the usual tick: every channel a vector of its size, copied at once
            np.concatenate(parts, out=vrow)
        else:
            for key, chans in self._channels:
                values = getattr(t, key)
                for name, size, o0, o1 in chans:
                    v = values[name]
                    if np.size(v) != size:
                        raise RecordingError(f"tick {t.tick}: channels changed during the "
                                             f"run ({self._layout_of(t)} instead of "
                                             f"{self._layout})")
                    vrow[o0:o1] = np.reshape(v, -1)

    def _start_layout(self, t: Tick) -> None:
        """The channels of the first tick, and one chunk's arrays for them."""
        self._layout = lay = self._layout_of(t)
        self._names = {"poses": tuple(t.poses)}
        for key in ("joints", "eyelids", "signals"):
            self._names[key] = tuple((k, int(np.size(v))) for k, v in getattr(t, key).items())
        c = self.chunk_ticks
        self._poses = np.empty((c, len(lay["poses"]), 4, 4), dtype=np.float64)
        self._poses_flat = self._poses.reshape(c, len(lay["poses"]) * 16)  # a view: rows flat
        # every joints / eyelids / signals channel side by side in one row per tick
        self._channels, off = [], 0
        for key in ("joints", "eyelids", "signals"):
            chans = []
            for name, size in self._names[key]:
                chans.append((name, size, off, off + size))
                off += size
            self._channels.append((key, chans))
        self._values = np.empty((c, off), dtype=np.float64)
        self._sizes = tuple(size for _key, chans in self._channels for _n, size, _o0, _o1 in chans)
        self._keys = {key: tuple(k for k, _s in self._names[key])
                      for key in ("joints", "eyelids", "signals")}

    def _same_channels(self, t: Tick) -> bool:
        """The first tick's channel names, in order (their sizes are checked as each
        tick is written)."""
        if tuple(t.poses) != self._names["poses"]:
            return False
        keys = self._keys
        return (tuple(t.joints) == keys["joints"] and tuple(t.eyelids) == keys["eyelids"]
                and tuple(t.signals) == keys["signals"])

    @property
    def chunks(self) -> int:
        """The number of chunks written or being written."""
        return self._chunks

    def flush(self) -> None:
        """Write the buffered ticks as the next chunk (nothing if empty); return when
        every chunk is on disk (a background chunk's write error is raised here)."""
        self._end_chunk()
        self._wait()

    def _end_chunk(self) -> None:
        """Hand the buffered ticks to the chunk writer (the background thread, or this
        one) and start the next chunk in fresh arrays (the thread owns the old ones)."""
        if not self._buf:
            return
        self._wait()  # the previous chunk first: in order, one chunk in flight (its error
        # raised here keeps these ticks buffered)
        n, lay = len(self._buf), self._layout
        job = (self.folder / f"chunk_{self._chunks:06d}.npz", n, lay, self._buf, self._times,
               self._poses, self._meta_json, self._meta_bits, self._task_nums, self._task_at,
               self._values, self._channels)
        self._chunks += 1
        self._ticks += n
        self._buf, self._times, self._meta_json = [], [], []
        self._meta_bits, self._task_nums, self._task_at = [], [], []
        self._meta.fresh = True  # a chunk's first tick holds every part
        self._poses = np.empty_like(self._poses)
        self._poses_flat = self._poses.reshape(self._poses.shape[0], -1)
        self._values = np.empty_like(self._values)
        if self.background:
            self._writing = threading.Thread(target=self._write_in_background, args=(job,),
                                             name="recording-writer")
            self._writing.start()
        else:
            _write_chunk(*job)

    def _write_in_background(self, job: tuple) -> None:
        try:
            _write_chunk(*job)
        except BaseException as exc:  # raised again by the main thread (_wait)
            self._write_error = exc

    def _wait(self) -> None:
        """Wait for the chunk being written; raise its write error, once."""
        if self._writing is not None:
            self._writing.join()
            self._writing = None
        exc, self._write_error = self._write_error, None
        if exc is not None:
            raise exc

    def close(self) -> None:
        """Flush and write the footer (the mark of a complete recording)."""
        if self.closed:
            return
        self.flush()
        text = _dumps({"ticks": self._ticks, "chunks": self._chunks, "complete": True})
        write_atomic(self.folder / "footer.json", lambda f: f.write(text.encode()))
        self.closed = True

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, *exc) -> None:
        if exc[0] is None:
            self.close()
        else:  # keep what was recorded; no footer: the run did not finish
            self.flush()


#: uncompressed bytes a chunk may hold (a forged archive cannot fill the memory)
MAX_CHUNK_BYTES = 1 << 30
#: bytes of header.json / footer.json
MAX_JSON_BYTES = 10_000_000
_META_TYPES: dict[str, type | tuple[type, ...]] = {
    "live_camera": (str, type(None)), "machines": dict, "behaviours": dict,
    "resources": dict, "tasks": dict, "events": list}


def _short(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def _read_json(path: Path):
    try:
        return json.loads(safe_io.read_text(path, MAX_JSON_BYTES))
    except OSError as exc:
        raise RecordingError(f"{path}: unreadable ({exc.strerror or exc})") from None
    except (ValueError, RecursionError) as exc:
        raise RecordingError(f"{path}: unreadable ({_short(exc)})") from None


def _valid_layout(lay) -> bool:
    if not isinstance(lay, dict) or set(lay) != {"poses", "joints", "eyelids", "signals"}:
        return False
    if not (isinstance(lay["poses"], list) and all(isinstance(n, str) for n in lay["poses"])):
        return False
    for key in ("joints", "eyelids", "signals"):
        v = lay[key]
        if not isinstance(v, list) or not all(
                isinstance(e, list) and len(e) == 2 and isinstance(e[0], str)
                and isinstance(e[1], int) and not isinstance(e[1], bool) and 0 <= e[1] < 10**6
                for e in v):
            return False
    return True


def _read_chunk(path: Path, dt: float, first_tick: int, version: int = VERSION
                ) -> tuple[dict, dict]:
    """One chunk's arrays and layout, every array checked (ValueError when damaged)."""
    why = safe_io.regular_problem(path)
    if why is not None:
        raise ValueError(why)
    with zipfile.ZipFile(path) as zf:
        total = sum(i.file_size for i in zf.infolist())
    if total > MAX_CHUNK_BYTES:
        raise ValueError(f"{total} bytes uncompressed, more than {MAX_CHUNK_BYTES}")
    with np.load(path, allow_pickle=False) as z:
        data = {n: z[n] for n in z.files}
    layout = data.pop("layout")
    if layout.shape != () or layout.dtype.kind != "U":
        raise ValueError("bad layout")
    lay = json.loads(str(layout))
    if not _valid_layout(lay):
        raise ValueError("bad layout")
    tick, time = data["tick"], data["time"]
    n = len(tick) if tick.ndim == 1 else -1
    if n < 1 or tick.dtype.kind not in "iu" or time.shape != (n,) or time.dtype.kind != "f":
        raise ValueError("bad tick or time array")
    meta = data["meta"]
    if version >= 3:  # the texts' UTF-8 one after another, where each starts
        at = data.pop("meta_at", None)
        if (at is None or at.shape != (n,) or at.dtype.kind not in "iu" or meta.ndim != 1
                or meta.dtype != np.uint8 or at[0] != 0 or np.any(at[1:] < at[:-1])
                or at[-1] > len(meta)):
            raise ValueError("bad meta array")
        raw = meta.tobytes()
        ends = at.tolist()[1:] + [len(raw)]
        data["meta"] = [raw[a:b].decode("utf-8") for a, b in zip(at.tolist(), ends)]
    elif meta.shape != (n,) or meta.dtype.kind != "U":
        raise ValueError("bad meta array")
    shapes: dict[str, tuple[int, ...]] = {"poses": (n, len(lay["poses"]), 4, 4)}
    for key in ("joints", "eyelids", "signals"):
        for i, (_, size) in enumerate(lay[key]):
            shapes[f"{key}_{i}"] = (n, size)
    extra = {"meta_parts", "task_numbers", "task_at"} if version >= 2 else set()
    if set(data) != set(shapes) | {"tick", "time", "meta"} | extra:
        raise ValueError("unexpected or missing arrays")
    if extra:  # version 2: the parts of each tick's metadata, the task tables' numbers
        bits, nums, at = data["meta_parts"], data["task_numbers"], data["task_at"]
        if bits.shape != (n,) or bits.dtype.kind not in "iu" or not (
                np.all(bits >= 0) and np.all(bits < 1 << len(_META_KEYS))):
            raise ValueError("bad meta_parts")
        if int(bits[0]) & _ALL_CARRIED != _ALL_CARRIED:
            raise ValueError("the first tick's metadata is not whole")
        if nums.ndim != 1 or nums.dtype.kind != "f" or not np.all(np.isfinite(nums)):
            raise ValueError("bad task_numbers")
        if at.shape != (n,) or at.dtype.kind not in "iu" or at[0] != 0 or np.any(
                at[1:] < at[:-1]) or at[-1] > len(nums):
            raise ValueError("bad task_at")
        data["meta_parts"] = bits.astype(np.uint8)
        data["task_at"] = at.astype(np.int64)
    for name, shape in shapes.items():
        a = data[name]
        if a.shape != shape or a.dtype.kind != "f":
            raise ValueError(f"{name}: shape {a.shape}, expected {shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: NaN or infinity")
    if not np.array_equal(tick, np.arange(first_tick, first_tick + n)):
        raise ValueError(f"ticks are not consecutive from {first_tick}")
    if not (np.all(np.isfinite(time)) and np.allclose(time, tick * dt, rtol=1e-9, atol=1e-9)):
        raise ValueError("times are not tick * dt")
    return data, lay


def _checked_meta(text: str, folder: Path, i: int) -> dict[str, Any]:
    try:
        m = json.loads(text)
    except (ValueError, RecursionError):
        m = None
    if not isinstance(m, dict):
        raise RecordingError(f"{folder}: tick {i}: damaged metadata (not a JSON object)")
    return _checked_types(m, folder, i)


def _checked_types(m: dict, folder: Path, i: int) -> dict[str, Any]:
    """``m`` with every metadata part there (a missing one: empty) and of its type."""
    for key, typ in _META_TYPES.items():
        if key not in m:
            m[key] = None if key == "live_camera" else [] if key == "events" else {}
        elif not isinstance(m[key], typ):
            raise RecordingError(f"{folder}: tick {i}: damaged metadata ('{key}')")
    if not all(isinstance(v, str) for v in m["behaviours"].values()):
        raise RecordingError(f"{folder}: tick {i}: damaged metadata ('behaviours')")
    if not all(isinstance(v, dict) for v in m["tasks"].values()):
        raise RecordingError(f"{folder}: tick {i}: damaged metadata ('tasks')")
    return m


class Recording:
    """A recording read back (all chunks up to the first missing or damaged one)."""

    def __init__(self, folder: Path, header: dict, layout: dict | None, arrays: dict,
                 meta: list[str], complete: bool, warnings: list[str]):
        self.folder = folder
        self.header = header
        self.dt: float = header["dt"]
        self.meta: dict = header.get("meta", {})
        self.layout = layout or {"poses": [], "joints": [], "eyelids": [], "signals": []}
        self._a = arrays
        self._meta_text = meta
        self._meta_cache: dict[int, dict] = {}
        self.complete = complete
        self.warnings = warnings
        #: version 2: part -> for each tick, the index of the tick whose text holds it
        self._from: dict[str, np.ndarray] = {}
        self._parsed: dict[int, dict] = {}
        if "meta_parts" in arrays:
            bits = arrays["meta_parts"].astype(np.int64)
            ticks = np.arange(len(bits))
            for key in _CARRIED:  # a chunk's first tick holds every part: never -1
                self._from[key] = np.maximum.accumulate(
                    np.where(bits & _BIT[key], ticks, -1)) if len(bits) else ticks

    # -- opening ------------------------------------------------------------
    @classmethod
    def open(cls, folder: str | Path) -> Recording:
        """Read a recording folder.  Everything in it is checked before use (it may
        come from anyone): ``header.json`` (format, version, ``dt``), then chunk after
        chunk -- regular files only, at most :data:`MAX_CHUNK_BYTES` uncompressed, the
        layout well-formed, every array of the right shape and dtype, poses, joints,
        lids and signals finite, ticks consecutive from 0 and times equal to
        ``tick * dt`` -- reading up to the first missing or damaged chunk (a warning
        says why).  The per-tick metadata is checked when read (:meth:`meta_at`)."""
        folder = Path(folder)
        hpath = folder / "header.json"
        if not hpath.exists() and not hpath.is_symlink():
            raise RecordingError(f"{folder}: no recording here (header.json missing)")
        header = _read_json(hpath)
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise RecordingError(f"{folder}: not a {FORMAT} folder")
        version = header.get("version")
        if isinstance(version, bool) or not isinstance(version, int) or version > VERSION:
            raise RecordingError(f"{folder}: recording format version {version!r} "
                                 f"is newer than this reader ({VERSION})")
        dt = header.get("dt")
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not (
                math.isfinite(dt) and dt > 0):
            raise RecordingError(f"{folder}/header.json: dt must be a number > 0, got {dt!r}")
        if not isinstance(header.get("meta", {}), dict):
            raise RecordingError(f"{folder}/header.json: 'meta' must be a mapping")
        warnings: list[str] = []
        parts: dict[str, list[np.ndarray]] = {}
        meta: list[str] = []
        layout = None
        k = 0
        n_ticks = n_numbers = 0
        while True:
            path = folder / f"chunk_{k:06d}.npz"
            if not path.exists():
                break
            try:
                data, lay = _read_chunk(path, float(dt), n_ticks, version)
            except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError,
                    RecursionError, MemoryError, NotImplementedError) as exc:
                # NotImplementedError: an unknown zip compression method (fuzz finding)
                warnings.append(f"{path.name}: damaged ({_short(exc)}); read up to the chunk "
                                f"before")
                break
            if layout is None:
                layout = lay
            elif lay != layout:
                warnings.append(f"{path.name}: channels differ from the first chunk; "
                                f"read up to the chunk before")
                break
            meta.extend(str(s) for s in data.pop("meta"))
            n_ticks += len(data["tick"])
            if "task_at" in data:  # where each tick's numbers start, in the whole run
                data["task_at"] = data["task_at"] + n_numbers
                n_numbers += len(data["task_numbers"])
            for n, a in data.items():
                parts.setdefault(n, []).append(a)
            k += 1
        later = sorted(p.name for p in folder.glob("chunk_*.npz")
                       if re.fullmatch(r"chunk_\d{1,9}\.npz", p.name) and int(p.stem[6:]) > k)
        if later:
            warnings.append(f"chunk {k:06d} missing or damaged: {len(later)} later chunk(s) "
                            f"ignored")
        arrays = {n: np.concatenate(v) for n, v in parts.items()}
        footer = folder / "footer.json"
        complete = False
        if footer.exists():
            try:
                f = _read_json(footer)
                complete = (isinstance(f, dict) and f.get("complete") is True
                            and f.get("ticks") == len(meta) and not later)
            except RecordingError:
                pass
        if not complete:
            warnings.append("the run did not finish: recording read up to its last chunk")
        return cls(folder, header, layout, arrays, meta, complete, warnings)

    # -- access -------------------------------------------------------------
    def arrays(self) -> dict[str, np.ndarray]:
        """Every recorded array by name (``poses``, ``joints``, ``signals``...), read-only
        views: two recordings are the same run when these and :attr:`meta_text` are
        equal byte for byte."""
        out = {}
        for k, a in self._a.items():
            v = a.view()
            v.flags.writeable = False
            out[k] = v
        return out

    @property
    def meta_text(self) -> list[str]:
        """The per-tick metadata as written (one JSON text a tick)."""
        return self._meta_text

    def poses_at(self, i: int) -> np.ndarray:
        """The (n_poses, 4, 4) poses of tick index ``i``, in :attr:`pose_names` order."""
        return self._a["poses"][i]

    def __len__(self) -> int:
        return len(self._meta_text)

    @property
    def ticks(self) -> np.ndarray:
        return self._a.get("tick", np.zeros(0, dtype=np.int64))

    @property
    def times(self) -> np.ndarray:
        return self._a.get("time", np.zeros(0))

    @property
    def pose_names(self) -> list[str]:
        return list(self.layout["poses"])

    @property
    def actors(self) -> list[str]:
        return [n for n, _ in self.layout["joints"]]

    @property
    def signal_names(self) -> list[str]:
        return [n for n, _ in self.layout["signals"]]

    def pose(self, name: str) -> np.ndarray:
        """(n, 4, 4) poses of a camera, object or light over the run."""
        try:
            i = self.layout["poses"].index(name)
        except ValueError:
            raise RecordingError(f"nothing named {name!r} was recorded"
                                 f"; recorded: {', '.join(self.pose_names)}") from None
        return self._a["poses"][:, i]

    def _channel(self, key: str, name: str) -> np.ndarray:
        names = [n for n, _ in self.layout[key]]
        if name not in names:
            raise RecordingError(f"no {key} recorded for {name!r}; recorded: {', '.join(names)}")
        return self._a[f"{key}_{names.index(name)}"]

    def joints(self, actor: str) -> np.ndarray:
        """(n, nq) joint configurations of an actor."""
        return self._channel("joints", actor)

    def eyelids(self, actor: str) -> np.ndarray:
        return self._channel("eyelids", actor)

    def signal(self, name: str) -> np.ndarray:
        return self._channel("signals", name)

    def meta_at(self, i: int) -> dict[str, Any]:
        """The metadata of tick index i (:class:`Tick`'s meta fields), checked: a
        damaged entry is a :class:`RecordingError` naming the tick, never a
        ``JSONDecodeError`` or ``KeyError``."""
        if i < 0:  # from the end, as a list
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(i)
        if i not in self._meta_cache:
            self._meta_cache[i] = (self._delta_meta(i) if self._from else
                                   _checked_meta(self._meta_text[i], self.folder, i))
        return self._meta_cache[i]

    def _text_at(self, j: int, i: int) -> dict:
        """The JSON object of tick j's text (version 2), read for tick i."""
        m = self._parsed.get(j)
        if m is None:
            try:
                m = json.loads(self._meta_text[j])
            except (ValueError, RecursionError):
                m = None
            if not isinstance(m, dict):
                raise RecordingError(f"{self.folder}: tick {i}: damaged metadata "
                                     f"(not a JSON object)")
            self._parsed[j] = m
        return m

    def _delta_meta(self, i: int) -> dict[str, Any]:
        """Tick i's metadata in a version 2 recording: each part from the last tick at or
        before i that wrote it, ``events`` from tick i (none when it wrote none), the
        task table's numbers put back from ``task_numbers``."""
        m: dict[str, Any] = {}
        for key in _CARRIED:
            src = self._text_at(int(self._from[key][i]), i)
            if key not in src:
                raise RecordingError(f"{self.folder}: tick {i}: damaged metadata ('{key}')")
            v = src[key]
            m[key] = dict(v) if type(v) is dict and key != "tasks" else v
        own = self._text_at(i, i)
        if int(self._a["meta_parts"][i]) & _BIT["events"]:
            if "events" not in own:
                raise RecordingError(f"{self.folder}: tick {i}: damaged metadata ('events')")
            m["events"] = own["events"]
        else:
            m["events"] = []
        at = self._a["task_at"]
        end = int(at[i + 1]) if i + 1 < len(at) else len(self._a["task_numbers"])
        nums = self._a["task_numbers"][int(at[i]):end].tolist()
        m["tasks"] = _unpack(m["tasks"], nums, self.folder, i)
        return _checked_types(m, self.folder, i)

    def live_cameras(self) -> list[str | None]:
        return [self.meta_at(i)["live_camera"] for i in range(len(self))]

    def __getitem__(self, i: int) -> Tick:
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(i)
        m = self.meta_at(i)
        lay = self.layout
        t = Tick(int(self.ticks[i]), float(self.times[i]),
                 poses={name: self._a["poses"][i, k] for k, name in enumerate(lay["poses"])},
                 live_camera=m["live_camera"], machines=m["machines"],
                 resources=m["resources"], tasks=m["tasks"], events=m["events"],
                 behaviours=m.get("behaviours", {}))
        for key in ("joints", "eyelids", "signals"):
            setattr(t, key, {name: self._a[f"{key}_{k}"][i]
                             for k, (name, _) in enumerate(lay[key])})
        return t

    def __iter__(self) -> Iterator[Tick]:
        for i in range(len(self)):
            yield self[i]

    def behaviours(self) -> dict[str, list[str]]:
        """The story's behaviour names -> the hpts instances launched for them, in
        launch order (``{"observe": ["ObservePaintings#1"]}``), read from the last tick
        (every launched instance is listed from its launch on).  Empty for a 1.0
        recording."""
        out: dict[str, list[str]] = {}
        if len(self):
            for inst, name in self.meta_at(len(self) - 1).get("behaviours", {}).items():
                out.setdefault(name, []).append(inst)
        return {k: sorted(v, key=_instance_order) for k, v in sorted(out.items())}

    def instance_of(self, behaviour: str) -> str:
        """The hpts instance name of a story behaviour (its first launch), e.g.
        ``rec.machine_states(rec.instance_of("observe"))``; a clear error otherwise."""
        names = self.behaviours()
        if behaviour not in names:
            raise RecordingError(f"no behaviour {behaviour!r} was launched in this run; "
                                 f"behaviours: {', '.join(names) or 'none recorded'}")
        return names[behaviour][0]

    def machine_states(self, instance: str) -> list[str | None]:
        """The active state path of a machine instance at every tick (None when it was
        not running); ``instance`` may also be a story behaviour name."""
        if instance in self.behaviours():
            instance = self.instance_of(instance)
        return [self.meta_at(i)["machines"].get(instance) for i in range(len(self))]

    def index_at(self, time: float) -> int:
        """Index of the last tick at or before ``time`` (0 before the first)."""
        return max(0, int(np.searchsorted(self.times, time, side="right")) - 1)
