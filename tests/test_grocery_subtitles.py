"""Subtitles from the dialogue's line events: .srt and burnt into frames."""

from __future__ import annotations

import json

import numpy as np

from director.subtitles import Subtitles


def _trace(tmp_path, lines):
    with (tmp_path / "trace.jsonl").open("w") as fh:
        for t, args in lines:
            fh.write(json.dumps({"t": t, "event": "line", "args": args}) + "\n")
        fh.write(json.dumps({"t": 9.0, "event": "scene", "args": ["x"]}) + "\n")
        fh.write('{"t": 9.5, "event": "li')  # a killed run's truncated last line
    return tmp_path


def test_srt_from_the_line_events_of_a_run(tmp_path):
    _trace(tmp_path, [(1.0, ["jean", "Hello?", "sara", "close", 1.2]),
                      (2.0, ["caller", "It's me.", "", "close", 1.5]),
                      (3661.25, ["sara", "Late.", "jean", "wide", 1.2])])
    subs = Subtitles.from_run(tmp_path)
    srt = subs.srt()
    assert srt.startswith("1\n00:00:01,000 --> 00:00:02,000\nJean: Hello?\n")  # cut at the next
    assert "2\n00:00:02,000 --> 00:00:03,500\n[on the phone] It's me.\n" in srt
    assert "3\n01:01:01,250 --> 01:01:02,450\nSara: Late.\n" in srt
    assert subs.at(1.5).text == "Hello?" and subs.at(5.0) is None


def test_a_stopped_dialogue_ends_its_subtitle(tmp_path):
    with (tmp_path / "trace.jsonl").open("w") as fh:
        fh.write(json.dumps({"t": 1.0, "event": "line",
                             "args": ["sara", "Not for me, I'll keep to juice.", "", "close",
                                      2.9]}) + "\n")
        fh.write(json.dumps({"t": 1.8, "event": "line_end", "args": []}) + "\n")
    subs = Subtitles.from_run(tmp_path)
    assert subs.at(1.5) is not None and subs.at(2.0) is None


def test_burnt_subtitles_change_only_the_bottom_of_the_frame(tmp_path):
    _trace(tmp_path, [(1.0, ["sara", "Cookies at this hour?", "jean", "close", 2.2])])
    subs = Subtitles.from_run(tmp_path)
    img = np.full((360, 640, 3), 90, np.uint8)
    out = subs.burn(img, 1.5)
    changed = np.any(out != img, axis=2)
    rows = np.where(changed.any(axis=1))[0]
    assert len(rows) and rows.min() > 360 * 0.7  # the band is at the bottom
    assert np.array_equal(subs.burn(img, 5.0), img)  # no cue, no change


def _drawn_by_pil(rgb, cue):
    """The cue drawn straight onto the frame with PIL (what burn did per frame before
    it rasterised a cue once)."""
    from PIL import Image, ImageDraw, ImageFont

    from director.subtitles import SPEAKER_COLOURS, wrap_text

    h, w = rgb.shape[:2]
    font = ImageFont.load_default(size=max(10, int(round(h * 0.05))))
    img = Image.fromarray(rgb)
    d = ImageDraw.Draw(img, "RGBA")
    text = wrap_text(d, cue.label(), font, int(w * 0.9))
    x0, y0, x1, y1 = d.multiline_textbbox((0, 0), text, font=font, align="center")
    x, y = (w - (x1 - x0)) // 2, h - (y1 - y0) - int(h * 0.06)
    d.rectangle((x - 8, y - 5, x + (x1 - x0) + 8, y + (y1 - y0) + 8), fill=(0, 0, 0, 150))
    d.multiline_text((x - x0, y - y0), text, font=font, align="center",
                     fill=SPEAKER_COLOURS.get(cue.speaker, (255, 255, 255)))
    return np.asarray(img)


def test_a_cue_rasterised_once_blends_as_drawn_on_every_frame(tmp_path):
    _trace(tmp_path, [(1.0, ["jean", "I work nights too. We keep the same hours, you and I.",
                             "sara", "close", 4.0])])
    subs = Subtitles.from_run(tmp_path)
    rng = np.random.default_rng(3)
    for _ in range(3):  # different frames, one rasterisation of the cue
        img = (rng.random((360, 640, 3)) * 255).astype(np.uint8)
        out = subs.burn(img, 2.0)
        ref = _drawn_by_pil(img, subs.at(2.0))
        assert np.abs(out.astype(int) - ref.astype(int)).max() <= 1
        assert (np.abs(out.astype(int) - img.astype(int)) > 40).sum() > 500  # text is there
    assert subs.rasterised == 1


def test_subtitles_burn_at_every_film_size(tmp_path):
    # `director replay RUN --size 320x180` crashed: Pillow's text box is fractional at
    # some font sizes and the patch was sliced with floats
    _trace(tmp_path, [(1.0, ["jean", "Good evening. Just these, please.", "sara", "close",
                             2.2]),
                      (4.0, ["caller", "It's your mother, darling. Are you eating properly?",
                             "", "close", 2.2])])
    subs = Subtitles.from_run(tmp_path)
    for w, h in ((320, 180), (160, 90), (480, 270), (1280, 720), (641, 361)):
        for t in (1.5, 4.5):
            img = np.full((h, w, 3), 90, np.uint8)
            out = subs.burn(img, t)
            rows = np.where(np.any(out != img, axis=2).any(axis=1))[0]
            assert len(rows) and rows.min() > h * 0.3 and rows.max() > h * 0.8, (w, h, t)


def test_a_sound_is_a_bracketed_cue_of_its_own():
    """The night grocery's ring (event sound): "[the phone rings]" in the .srt at its
    time, 2.5 s, not cut by the dialogue's line_end nor by a line said over it (the cut
    shows that line while both run)."""
    from director.subtitles import SOUND_SECONDS

    subs = Subtitles.from_events([
        (10.0, "line", ["sara", "Jean... I'm expecting a baby.", "jean", "close", 2.7]),
        (11.0, "sound", ["the phone rings"]),
        (11.04, "line_end", []),
        (12.0, "line", ["jean", "Let it ring.", "sara", "close", 1.5]),
    ])
    ring = next(c for c in subs.cues if c.speaker == "sound")
    assert (ring.start, ring.end) == (11.0, 11.0 + SOUND_SECONDS)
    assert subs.cues[0].end == 11.04  # the stopped line
    assert "00:00:11,000 --> 00:00:13,500\n[the phone rings]" in subs.srt()
    assert subs.at(11.5) is ring and subs.at(12.5).text == "Let it ring."
