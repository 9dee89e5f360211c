"""Subtitles of a run: the dialogue lines it spoke, as an ``.srt`` and burnt in the cut.

The Ink player (``say`` in :mod:`director.scenario_prims`) posts one hpts event per
line as it starts, ``line(speaker, text, look, shot, duration)``; the run's trace
(``trace.jsonl``) keeps every event with its time.  :meth:`Subtitles.from_run`
reads them back into cues (start, end, speaker, text): a cue lasts the line's
speaking time, and ends early when the next line starts or when the dialogue is
stopped (the event ``line_end``, e.g. the phone interrupting it).  ``director run`` writes
``film.srt`` beside the film (SubRip: index, ``HH:MM:SS,mmm --> HH:MM:SS,mmm``,
text, blank line) and the director's cut draws the current cue at the bottom of
the image (white text on a translucent dark band, the speaker's name first; a
voice on the phone in italics-like brackets).  A sound the story wants seen (the
event ``sound(text[, duration])``, e.g. the night grocery's ``sound("the phone
rings")``) is a cue of its own, in brackets: ``[the phone rings]`` (``SOUND_SECONDS``
unless the event gives its duration).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

SPEAKER_COLOURS = {"jean": (150, 190, 255), "sara": (255, 160, 180), "caller": (230, 230, 150),
                   "sound": (235, 235, 235)}
#: how long a ``sound`` cue stays on screen when its event gives no duration (s)
SOUND_SECONDS = 2.5


@dataclass
class Cue:
    start: float
    end: float
    speaker: str
    text: str

    def label(self) -> str:
        if self.speaker == "caller":
            return f"[on the phone] {self.text}"
        if self.speaker == "sound":
            return f"[{self.text}]"
        return f"{self.speaker.capitalize()}: {self.text}"


def _srt_time(t: float) -> str:
    ms = int(round(max(t, 0.0) * 1000))
    h, ms = divmod(ms, 3_600_000)
    m, ms = divmod(ms, 60_000)
    s, ms = divmod(ms, 1000)
    return f"{h:02d}:{m:02d}:{s:02d},{ms:03d}"


class Subtitles:
    def __init__(self, cues: list[Cue]):
        self.cues = sorted(cues, key=lambda c: c.start)
        # a line ends when the next line starts; a sound cue is its own track (a line
        # said over the ring does not cut it from the .srt: the burnt-in cut shows the
        # line, the latest cue, while both run)
        for track in ([c for c in self.cues if c.speaker != "sound"],
                      [c for c in self.cues if c.speaker == "sound"]):
            for a, b in zip(track[:-1], track[1:]):
                a.end = min(a.end, b.start)
        self._font: tuple[int, Any] | None = None  # (pixel size, Pillow font)
        #: (x, y, alpha, colour) of a cue's band at a frame size, drawn once
        self._patches: dict[tuple[int, int, int], tuple[int, int, np.ndarray, np.ndarray]] = {}

    @classmethod
    def from_events(cls, events) -> Subtitles:
        """From ``(t, name, args)`` triples (``line``, ``line_end`` and ``sound`` events)."""
        cues: list[Cue] = []
        for t, name, args in events:
            if name == "sound" and isinstance(args, list) and args:
                try:
                    dur = float(args[1]) if len(args) > 1 else SOUND_SECONDS
                except (TypeError, ValueError):
                    dur = SOUND_SECONDS
                cues.append(Cue(float(t), float(t) + dur, "sound", str(args[0])))
                continue
            if name == "line_end":  # the dialogue was stopped: its current line ends
                said = [c for c in cues if c.speaker != "sound"]
                if said and said[-1].end > float(t):
                    said[-1].end = float(t)
                continue
            if name != "line" or not isinstance(args, list) or len(args) < 5:
                continue
            speaker, text, _look, _shot, dur = args[:5]
            try:
                dur = float(dur)
            except (TypeError, ValueError):
                continue
            cues.append(Cue(float(t), float(t) + dur, str(speaker), str(text)))
        return cls(cues)

    @classmethod
    def from_run(cls, folder: str | Path) -> Subtitles:
        path = Path(folder) / "trace.jsonl"
        events = []
        if path.is_file():
            with path.open(encoding="utf-8") as fh:
                for raw in fh:
                    try:
                        rec = json.loads(raw)
                    except ValueError:
                        continue  # a truncated last line of a killed run
                    if isinstance(rec, dict) and rec.get("event") in ("line", "line_end", "sound"):
                        events.append((rec.get("t", 0.0), rec["event"], rec.get("args")))
        return cls.from_events(events)

    def at(self, t: float) -> Cue | None:
        now = [c for c in self.cues if c.start <= t + 1e-9 < c.end]
        return max(now, key=lambda c: (c.start, c.speaker != "sound")) if now else None

    def srt(self) -> str:
        out = []
        for k, c in enumerate(self.cues, 1):
            out.append(f"{k}\n{_srt_time(c.start)} --> {_srt_time(c.end)}\n{c.label()}\n")
        return "\n".join(out)

    def write_srt(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(self.srt(), encoding="utf-8")
        return path

    def burn(self, rgb: np.ndarray, t: float) -> np.ndarray:
        """The frame with the cue of time ``t`` drawn at the bottom (unchanged if none).

        A cue is rasterised once per frame size (:meth:`_patch`), then blended into
        every frame it covers: drawing the text with PIL for each frame cost ~5 ms of
        CPU, an eighth of a 25 fps frame (tests/test_grocery_subtitles.py)."""
        cue = self.at(t)
        if cue is None:
            return rgb
        h, w = rgb.shape[:2]
        x, y, A, C = self._patch(cue, w, h)
        ph, pw = A.shape[:2]
        out = np.array(rgb, dtype=np.uint8, copy=True)
        reg = out[y:y + ph, x:x + pw].astype(np.float32)
        out[y:y + ph, x:x + pw] = np.clip(reg * (1.0 - A) + C + 0.5, 0, 255).astype(np.uint8)
        return out

    def _patch(self, cue, w: int, h: int):
        """(x, y, alpha, premultiplied colour) of a cue's box and text at a frame size:
        drawn once on black and once on white, the two give the layer's alpha and its
        colour exactly (the drawing is ``bg (1 - A) + C`` for any background)."""
        key = (id(cue), w, h)
        cache = self._patches
        if key in cache:
            return cache[key]
        from PIL import Image, ImageDraw, ImageFont

        size = max(10, int(round(h * 0.05)))
        if self._font is None or self._font[0] != size:
            self._font = (size, ImageFont.load_default(size=size))
        font = self._font[1]
        layers = []
        box: tuple[int, int, int, int] | None = None
        for bg in (0, 255):
            img = Image.new("RGB", (w, h), (bg, bg, bg))
            d = ImageDraw.Draw(img, "RGBA")
            text = wrap_text(d, cue.label(), font, int(w * 0.9))
            # Pillow gives float boxes at some font sizes: whole pixels for the slices
            x0, y0, x1, y1 = (int(math.floor(v)) if k < 2 else int(math.ceil(v)) for k, v in
                              enumerate(d.multiline_textbbox((0, 0), text, font=font,
                                                             align="center")))
            tw, th = x1 - x0, y1 - y0
            x = (w - tw) // 2
            y = h - th - int(h * 0.06)
            d.rectangle((x - 8, y - 5, x + tw + 8, y + th + 8), fill=(0, 0, 0, 150))
            colour = SPEAKER_COLOURS.get(cue.speaker, (255, 255, 255))
            d.multiline_text((x - x0, y - y0), text, font=font, align="center", fill=colour)
            layers.append(np.asarray(img, dtype=np.float32))
            box = (max(0, x - 8), max(0, y - 5), min(w, x + tw + 9), min(h, y + th + 9))
        assert box is not None  # two layers drawn
        bx0, by0, bx1, by1 = box
        black, white = (a[by0:by1, bx0:bx1] for a in layers)
        A = np.clip(1.0 - (white - black) / 255.0, 0.0, 1.0)
        cache[key] = (bx0, by0, A, black)
        return cache[key]

    @property
    def rasterised(self) -> int:
        """How many cue bands have been drawn (each cue once per frame size, then
        composited from the cache)."""
        return len(self._patches)


def wrap_text(draw, text: str, font, width: int) -> str:
    """``text`` broken into lines at spaces, each at most ``width`` pixels wide in
    ``font`` (a longer word keeps its own line), joined by newlines."""
    words, lines, cur = text.split(), [], ""
    for wd in words:
        trial = f"{cur} {wd}".strip()
        if cur and draw.textlength(trial, font=font) > width:
            lines.append(cur)
            cur = wd
        else:
            cur = trial
    if cur:
        lines.append(cur)
    return "\n".join(lines)
