"""Reading behaviour files safely: only regular files, clean names (the
resource budget of LANGUAGE.md)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from hpts.budget import MAX_NAME

__all__ = ["file_problem"]


def file_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot be read as a behaviour file (None: it can): a NUL byte or
    an over-long name, a missing file, or anything but a regular file (a FIFO, a
    device or a folder is refused at once: reading it could block for ever)."""
    text = str(path)
    if "\x00" in text:
        return "the file name contains a NUL byte"
    if any(len(part) > MAX_NAME for part in text.split(os.sep)):
        return f"a name in the path is longer than {MAX_NAME} characters"
    try:
        st = os.stat(text)
    except FileNotFoundError:
        return "no such file"
    except OSError as e:
        return e.strerror or type(e).__name__
    if not stat.S_ISREG(st.st_mode):
        kind = ("a folder" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        return f"not a regular file ({kind})" if kind != "not a regular file" else kind
    return None
