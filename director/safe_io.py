"""Reading a user's files safely: regular files only, bounded sizes, clean errors.

Every file the director reads on a user's behalf (a story, the behaviour files,
images and meshes it names, an events file, a run folder's recording) goes through
this module, so that a stranger's input cannot

- **block for ever**: a FIFO, a character device (``/dev/zero``, a tty), a socket or
  a directory where a file is expected is refused *at once*, naming its path, before
  any byte is read (``os.stat`` first; then the file is opened ``O_NONBLOCK`` and
  checked again with ``fstat``, so a path swapped between the two checks is caught);
- **exhaust memory**: reads are capped (``max_bytes``), the cap checked while
  reading, never after a whole device has been slurped;
- **escape as a traceback**: a NUL byte or an over-long name (more than
  :data:`MAX_COMPONENT` bytes per path component, :data:`MAX_PATH` in all) is a
  clean error instead of Python's ``ValueError: embedded null byte`` or
  ``ENAMETOOLONG``.

Errors are :class:`UnsafeFileError`, an :class:`OSError` whose ``strerror`` is the
human message and ``filename`` the path, so callers that already report
``OSError`` as ``cannot read PATH: REASON`` report these the same way.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from director.errors import DirectorError

#: longest path component (bytes, UTF-8), as most file systems (NAME_MAX)
MAX_COMPONENT = 255
#: longest path (bytes, UTF-8), as Linux (PATH_MAX)
MAX_PATH = 4096


class UnsafeFileError(DirectorError, OSError):
    """A path that names no regular file, or a name that cannot be a path."""

    def __init__(self, path, message: str, code: int = errno.EINVAL):
        super().__init__(code, message, str(path))

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}"


def kind_of(mode: int) -> str:
    """What a ``st_mode`` names, in words (for error messages)."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def name_problem(name: str | os.PathLike) -> str | None:
    """Why ``name`` cannot be a file name (NUL byte, control character, too long),
    or None when it can."""
    s = os.fspath(name)
    if isinstance(s, bytes):
        s = s.decode("utf-8", "surrogateescape")
    if "\0" in s:
        return "a file name cannot contain a NUL byte"
    if any(ord(c) < 32 or ord(c) == 127 for c in s):
        return "a file name cannot contain control characters"
    try:
        raw = s.encode("utf-8", "surrogateescape")
    except UnicodeEncodeError:
        return "a file name must be valid text"
    if len(raw) > MAX_PATH:
        return f"path longer than {MAX_PATH} bytes"
    if any(len(part) > MAX_COMPONENT for part in raw.split(b"/")):
        return f"a path component is longer than {MAX_COMPONENT} bytes"
    return None


def check_name(name: str | os.PathLike) -> Path:
    """``name`` as a :class:`Path`, or :class:`UnsafeFileError` (see :func:`name_problem`)."""
    why = name_problem(name)
    if why is not None:
        shown = repr(os.fspath(name))
        if len(shown) > 80:
            shown = shown[:77] + "..."
        raise UnsafeFileError(shown, why, errno.ENAMETOOLONG if "longer" in why else
                              errno.EINVAL)
    return Path(name)


def regular_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` is not a readable regular file (missing, a FIFO, a directory...),
    or None.  Never opens the file, never blocks."""
    why = name_problem(path)
    if why is not None:
        return why
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "no such file"
    except OSError as exc:
        return exc.strerror or str(exc)
    if not stat.S_ISREG(st.st_mode):
        return f"is {kind_of(st.st_mode)}, not a regular file"
    return None


def is_regular(path: str | os.PathLike) -> bool:
    """True when ``path`` (after symbolic links) is a regular file (no NUL, not too long)."""
    return regular_problem(path) is None


def check_regular(path: str | os.PathLike) -> Path:
    """``path`` when it is a regular file, else :class:`UnsafeFileError` naming it."""
    p = check_name(path)
    why = regular_problem(p)
    if why is not None:
        code = errno.ENOENT if why == "no such file" else (
            errno.EISDIR if "directory" in why else errno.EINVAL)
        raise UnsafeFileError(p, why, code)
    return p


def read_bytes(path: str | os.PathLike, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` bytes, read without ever
    blocking on a FIFO or a device (see the module docstring)."""
    p = check_regular(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | \
        getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise UnsafeFileError(p, exc.strerror or str(exc), exc.errno or errno.EIO) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):  # swapped since the stat
            raise UnsafeFileError(p, f"is {kind_of(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise UnsafeFileError(p, f"file larger than {max_bytes} bytes "
                                     f"({st.st_size} bytes)", errno.EFBIG)
        chunks = []
        total = 0
        while True:
            b = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
            if total > max_bytes:  # it grew while we read it
                raise UnsafeFileError(p, f"file larger than {max_bytes} bytes", errno.EFBIG)
        return b"".join(chunks)
    except UnsafeFileError:
        raise
    except OSError as exc:
        raise UnsafeFileError(p, exc.strerror or str(exc), exc.errno or errno.EIO) from None
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike, max_bytes: int) -> str:
    """The UTF-8 text of a regular file (see :func:`read_bytes`)."""
    raw = read_bytes(path, max_bytes)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UnsafeFileError(path, f"not UTF-8 text (byte {exc.start})") from None


__all__ = ["UnsafeFileError", "MAX_COMPONENT", "MAX_PATH", "name_problem", "check_name",
           "regular_problem", "is_regular", "check_regular", "read_bytes", "read_text",
           "kind_of"]
