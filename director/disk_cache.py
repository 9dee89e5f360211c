"""Arrays rebuilt at every start, kept on disk between runs (issue 12 §2, start-up).

A few derived data cost more to rebuild than to read: the decimated body-part meshes
of the anthropometry (``director.framing``: importing trimesh and decimating takes
≈ 1 s of CPU, on a story's first tick).  :func:`arrays` keeps them in
``$XDG_CACHE_HOME/vision-director`` (default ``~/.cache/vision-director``), one
``.npz`` file per key, next to the parser tables ``hpts`` keeps in ``~/.cache/hpts``.

* The key names everything the result depends on (source file path, size and mtime,
  parameters, library versions); its SHA-256 names the file, so a changed source or
  library is a new file, never a stale read.
* Read with ``allow_pickle=False`` (plain arrays only); a missing, unreadable or
  malformed file is rebuilt; a folder that cannot be written is not an error (the
  result is then rebuilt next time).  The bytes read are the bytes written: a cached
  run is bit-for-bit the uncached one.
* ``VISION_DIRECTOR_NO_CACHE=1`` turns the cache off (always rebuild).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["cache_dir", "arrays", "file_stamp", "versions"]


def cache_dir() -> Path:
    """The cache folder (not created)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "vision-director"


def file_stamp(path: str | os.PathLike) -> tuple[str, int, int]:
    """``(path, size, mtime_ns)`` of a source file, for a key."""
    st = os.stat(path)
    return (os.fspath(path), int(st.st_size), int(st.st_mtime_ns))


def versions(*dists: str) -> tuple[str, ...]:
    """Installed versions of the named distributions ("-" when absent), for a key."""
    out = []
    for d in dists:
        try:
            out.append(f"{d}={importlib.metadata.version(d)}")
        except importlib.metadata.PackageNotFoundError:
            out.append(f"{d}=-")
    return tuple(out)


def arrays(
    kind: str, key: tuple, build: Callable[[], dict[str, np.ndarray]]
) -> dict[str, np.ndarray]:
    """The arrays ``build()`` returns for ``key``, read from the cache when present.

    ``kind`` names the sub-folder (one per kind of data); ``key`` is a tuple of
    strings and numbers naming everything the result depends on."""
    if os.environ.get("VISION_DIRECTOR_NO_CACHE"):
        return build()
    digest = hashlib.sha256(repr((kind, key)).encode()).hexdigest()[:32]
    path = cache_dir() / kind / f"{digest}.npz"
    try:
        with np.load(path, allow_pickle=False) as z:
            return {name: z[name] for name in z.files}
    except (OSError, ValueError, KeyError, EOFError):
        pass  # absent or unreadable: rebuild
    out = build()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **out)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        pass  # a read-only home: rebuild next time
    return out
