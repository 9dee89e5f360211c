"""Writing frames: MP4 (H.264 through imageio-ffmpeg), animated GIF, or PNG frames.

:func:`open_video` picks the writer from the output name -- ``film.mp4``,
``film.gif``, or a folder name without suffix (``frames/`` -> ``frame_00000.png``,
...) -- and streams frames (H x W x 3 uint8, all the same size) without holding
the film in memory.  MP4 needs even sizes (yuv420p): odd frames are padded by
one black row/column.  ``fps`` is frames per second of the output.

MP4 frames are handed to ffmpeg (libx264, its own process) by a background thread
through a short queue (``threaded=True``, the default): writing a 640x360 frame
into ffmpeg's pipe blocks until ffmpeg has read it, and that wait now overlaps the
rendering of the next frame (2 cores: Python + llvmpipe on one side, x264 on the
other).  The frames reach ffmpeg in order, so the file is the same byte for byte;
an encoder failure is raised by the next ``append`` or by ``close``.

Nothing half-written: frames go to a temporary sibling of the output --
``film.partial.mp4``, ``film.partial.gif``, ``frames.partial/`` -- renamed to the
output name by :meth:`FrameWriter.close` once complete (an atomic ``os.replace``).
An error (an encoder failure, a full disk, an exception in the ``with`` block) removes
the temporary and leaves any previous output untouched; a render killed outright
(``kill -9``) leaves at most ``*.partial.*``, never a ``film.mp4`` that looks complete.
Write errors name the output's path (``OSError.filename``).  imageio-ffmpeg does not
look at ffmpeg's exit status: :meth:`FrameWriter.close` does, and checks the MP4's
boxes (:func:`mp4_problem`), so a film a full disk cut short is an ``OSError``, never
a ``film.mp4``.
"""

from __future__ import annotations

import errno
import math
import os
import queue
import shutil
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from director.errors import DirectorError

VIDEO_SUFFIXES = (".mp4", ".gif")
#: frames per second a writer accepts (a GIF frame lasts at most 655.35 s)
FPS_RANGE = (0.01, 1000.0)


def partial_path(path: str | Path) -> Path:
    """The temporary name frames are written under before ``path`` is complete:
    ``film.mp4`` -> ``film.partial.mp4``, ``frames`` -> ``frames.partial``."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def mp4_problem(path: str | Path) -> str | None:
    """Why the MP4 file at ``path`` is not complete (None: it is): its top-level
    boxes (ISO/IEC 14496-12 section 4.2: 32-bit size, 4-byte type; size 1: a
    64-bit size follows; size 0: to the end) must tile the file exactly and hold
    the ``moov`` box ffmpeg writes last."""
    try:
        with open(path, "rb") as f:
            end = os.fstat(f.fileno()).st_size
            pos, kinds = 0, set()
            while pos < end:
                f.seek(pos)
                head = f.read(16)
                if len(head) < 8:
                    return f"a box header cut at byte {pos}"
                size, kind = int.from_bytes(head[:4], "big"), head[4:8]
                if size == 1:
                    if len(head) < 16:
                        return f"a box header cut at byte {pos}"
                    size = int.from_bytes(head[8:16], "big")
                elif size == 0:
                    size = end - pos
                if size < 8 or pos + size > end:
                    return f"the '{kind.decode('latin-1')}' box at byte {pos} runs past the end"
                kinds.add(kind)
                pos += size
    except OSError as e:
        return e.strerror or str(e)
    if b"moov" not in kinds:
        return "no 'moov' box (the encoder did not finish)"
    return None


class VideoError(DirectorError, ValueError):
    """Bad output name, bad frame, or the encoder failed."""


def _check_frame(frame, size: tuple[int, int] | None) -> np.ndarray:
    a = np.asarray(frame)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype != np.uint8:
        raise VideoError(f"a frame must be an H x W x 3 uint8 image, got {a.dtype} {a.shape}")
    a = np.ascontiguousarray(a[:, :, :3])
    if size is not None and a.shape[:2] != size:
        raise VideoError(f"frame size {a.shape[1]}x{a.shape[0]} differs from the first "
                         f"frame's {size[1]}x{size[0]}")
    return a


class FrameWriter:
    """Streams frames to ``path`` (see the module docstring); a context manager."""

    def __init__(self, path: str | Path, fps: float = 25.0, quality: int = 7,
                 threaded: bool = True):
        self.path = Path(path)
        self.threaded = bool(threaded)
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        lo, hi = FPS_RANGE
        if not (isinstance(fps, int | float) and math.isfinite(fps) and lo <= fps <= hi):
            raise VideoError(f"fps must be in [{lo:g}, {hi:g}], got {fps}")
        self.fps = float(fps)
        self.quality = quality
        self.kind = self.path.suffix.lower() if self.path.suffix else "png"
        if self.kind not in (*VIDEO_SUFFIXES, "png"):
            raise VideoError(f"{self.path}: write .mp4, .gif, or a folder for PNG frames")
        self.count = 0
        self._size: tuple[int, int] | None = None
        self._mp4: Any = None  # the imageio-ffmpeg writer generator, once opened
        self._gif: list = []
        self.tmp = partial_path(self.path)
        self.closed = False
        if self.kind == "png" and self.path.exists() and not self.path.is_dir():
            raise VideoError(f"{self.path}: exists and is not a folder for PNG frames")
        if self.kind != "png" and self.path.is_dir():
            raise VideoError(f"{self.path}: is a folder, not a film file")
        self._remove_tmp()
        if self.kind == "png":
            self.tmp.mkdir(parents=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def append(self, frame) -> None:
        a = _check_frame(frame, self._size)
        self._size = a.shape[:2]
        if self.kind == ".mp4":
            self._append_mp4(a)
        elif self.kind == ".gif":
            from PIL import Image

            self._gif.append(Image.fromarray(a).quantize(
                colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
        else:
            from PIL import Image

            Image.fromarray(a).save(self.tmp / f"frame_{self.count:05d}.png")
        self.count += 1

    def _append_mp4(self, a: np.ndarray) -> None:
        h, w = a.shape[:2]
        ph, pw = h + h % 2, w + w % 2
        if (ph, pw) != (h, w):
            a = np.pad(a, ((0, ph - h), (0, pw - w), (0, 0)))
        if self._mp4 is None:
            import imageio_ffmpeg

            self._mp4 = imageio_ffmpeg.write_frames(
                str(self.tmp), (pw, ph), fps=self.fps, codec="libx264", pix_fmt_in="rgb24",
                pix_fmt_out="yuv420p", quality=self.quality, macro_block_size=1,
                ffmpeg_log_level="error")
            self._mp4.send(None)
            if self.threaded:
                self._queue = queue.Queue(maxsize=2)
                self._thread = threading.Thread(target=self._pump, name="mp4-writer",
                                                daemon=True)
                self._thread.start()
        a = np.ascontiguousarray(a)
        if self._queue is None:
            self._mp4.send(a)
            return
        self._raise_encoder_error()
        self._queue.put(a)

    def _pump(self) -> None:
        """The writer thread: frames from the queue to ffmpeg, in order; None ends."""
        while True:
            a = self._queue.get()
            if a is None:
                return
            if self._error is not None:
                continue  # drain: append() raises the error
            try:
                self._mp4.send(a)
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
                self._error = exc

    def _raise_encoder_error(self) -> None:
        if self._error is not None:
            exc, self._error = self._error, None
            if isinstance(exc, OSError):  # a write error: an OSError naming the output
                raise OSError(exc.errno or errno.EIO, f"the MP4 encoder failed: "
                              f"{exc.strerror or exc}", str(self.path)) from exc
            raise VideoError(f"{self.path}: the MP4 encoder failed: {exc}") from exc

    def _stop_encoder(self) -> None:
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
            self._queue = None
        if self._mp4 is not None:
            mp4, self._mp4 = self._mp4, None
            # imageio-ffmpeg's generator never looks at ffmpeg's exit status: keep
            # its process to ask (a full disk makes ffmpeg stop with an error)
            frame = mp4.gi_frame
            proc = frame.f_locals.get("p") if frame is not None else None
            try:
                mp4.close()
            except Exception as exc:  # noqa: BLE001 - ffmpeg failed at the end (disk full)
                self._error = self._error or exc
            rc = proc.poll() if proc is not None else 0
            if self._error is None and rc != 0:
                how = f"exit status {rc}" if rc > 0 else f"signal {-rc}"
                self._error = OSError(errno.EIO, f"ffmpeg stopped with {how} (a full disk or "
                                      "a file size limit?)")
            if self._error is None and self.count:
                why = mp4_problem(self.tmp)
                if why is not None:
                    self._error = OSError(errno.EIO, f"the encoded file is incomplete: {why}")

    def _remove_tmp(self) -> None:
        try:
            if self.tmp.is_dir() and not self.tmp.is_symlink():
                shutil.rmtree(self.tmp)
            elif self.tmp.exists() or self.tmp.is_symlink():
                self.tmp.unlink()
        except OSError:
            pass

    def close(self) -> None:
        """Finish the output and give it its name (module docstring); on any failure
        the temporary is removed and the error raised (naming the output)."""
        if self.closed:
            return
        self.closed = True
        try:
            self._stop_encoder()
            self._raise_encoder_error()
            if self._gif:
                first, rest = self._gif[0], self._gif[1:]
                first.save(self.tmp, format="GIF", save_all=True, append_images=rest, loop=0,
                           duration=int(round(1000 / self.fps)), optimize=False, disposal=1)
                self._gif = []
            if self.count == 0:
                return
            self._finish()
        except OSError as exc:
            self._remove_tmp()
            raise OSError(exc.errno or errno.EIO, exc.strerror or str(exc),
                          str(self.path)) from None
        except BaseException:
            self._remove_tmp()
            raise
        finally:
            if self.count == 0:
                self._remove_tmp()

    def _finish(self) -> None:
        if self.kind != "png":
            os.replace(self.tmp, self.path)
            return
        self.path.mkdir(parents=True, exist_ok=True)
        for old in self.path.glob("frame_*.png"):
            old.unlink()
        for new in sorted(self.tmp.iterdir()):
            os.replace(new, self.path / new.name)
        self.tmp.rmdir()

    def abort(self) -> None:
        """Stop writing: the temporary is removed, the output (if any) left as it was."""
        if self.closed:
            return
        self.closed = True
        try:
            self._stop_encoder()
        finally:
            self._gif = []
            self._remove_tmp()

    def __enter__(self) -> FrameWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def open_video(path: str | Path, fps: float = 25.0) -> FrameWriter:
    return FrameWriter(path, fps)


def write_video(path: str | Path, frames: Iterable, fps: float = 25.0) -> int:
    """Write all ``frames`` to ``path``; returns the number of frames written."""
    with FrameWriter(path, fps) as w:
        for f in frames:
            w.append(f)
    if w.count == 0:
        raise VideoError(f"{path}: no frames to write")
    return w.count


def read_video(path: str | Path) -> list[np.ndarray]:
    """Frames of an MP4/GIF file or a PNG folder (for checks and tests)."""
    path = Path(path)
    if path.is_dir():
        from PIL import Image

        return [np.asarray(Image.open(p).convert("RGB"))
                for p in sorted(path.glob("frame_*.png"))]
    if path.suffix.lower() == ".gif":
        from PIL import Image, ImageSequence

        with Image.open(path) as im:  # Pillow merges identical frames: expand them back
            frames = [(np.asarray(f.convert("RGB")), f.info.get("duration", 0) or 0)
                      for f in ImageSequence.Iterator(im)]
        base = min((d for _, d in frames if d > 0), default=0)
        out = []
        for a, d in frames:
            out.extend([a] * (max(1, int(round(d / base))) if base else 1))
        return out
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return [np.frombuffer(b, dtype=np.uint8).reshape(h, w, 3).copy() for b in gen]


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise VideoError(f"--size must be WIDTHxHEIGHT (e.g. 640x360), got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise VideoError(f"--size {text}: width and height must be in [16, 4096]")
    return w, h
