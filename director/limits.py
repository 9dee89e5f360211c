"""The story's resource budget: what a story may ask the director to allocate.

Every limit is checked when the story is **loaded** -- before a pixel is allocated,
so ``director run --no-render`` of a hostile story fails in milliseconds with
``story.yaml:LINE: ...`` instead of allocating gigabytes:

======================  ==========================  ====================================
what                    limit                       checked by
======================  ==========================  ====================================
story file              2 MB                        ``director.story`` (``MAX_BYTES``)
YAML after aliases      200 000 nodes, depth 64     :mod:`director.safe_yaml`
number literals         100 characters              :mod:`director.safe_yaml`
text panel texture      :data:`MAX_TEXT_PIXELS`     :func:`text_panel_size` (measured
                        (16 M pixels), ``text``     with the font, nothing drawn)
                        :data:`MAX_TEXT_CHARS`
painting image          :data:`MAX_IMAGE_PIXELS`    :func:`image_size` (the file's
                        (50 M pixels)               header only: a decompression bomb
                                                    is refused unread)
asset files             :data:`MAX_ASSET_BYTES`     :func:`check_asset`, regular files
                        (200 MB)                    only (:mod:`director.safe_io`)
ticks per run           10 000 000                  ``director.story`` (``MAX_TICKS``)
======================  ==========================  ====================================

``stories/README.md`` (Mistakes and safety) lists the same table for authors.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

from director import safe_io
from director.errors import DirectorError

#: pixels of a text panel's texture (16 M: 4096 x 4096)
MAX_TEXT_PIXELS = 16_000_000
#: characters of a text panel
MAX_TEXT_CHARS = 20_000
#: pixels of a painting's image (50 M: a 8 000 x 6 000 photograph passes)
MAX_IMAGE_PIXELS = 50_000_000
#: bytes of an image or mesh file a story names
MAX_ASSET_BYTES = 200_000_000
#: the margin :func:`director.world.text_image` puts round the text (pixels)
TEXT_MARGIN_PX = 24


class BudgetError(DirectorError, ValueError):
    """Over a limit of the budget (a clean, one-line message naming the limit)."""


def text_panel_size(text: str, font_px: int, margin_px: int = TEXT_MARGIN_PX
                    ) -> tuple[int, int]:
    """(width, height) in pixels of the texture :func:`director.world.text_image` would
    draw, measured with the same font and layout without drawing it; a
    :class:`BudgetError` over :data:`MAX_TEXT_CHARS` or :data:`MAX_TEXT_PIXELS`."""
    if len(text) > MAX_TEXT_CHARS:
        raise BudgetError(f"the text has {len(text)} characters; a text panel holds at "
                          f"most {MAX_TEXT_CHARS}")
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default(size=font_px)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), text, font=font, align="center")
    w, h = int(x1 - x0) + 2 * margin_px, int(y1 - y0) + 2 * margin_px
    w = (w + 3) // 4 * 4  # as text_image: rows of 4k bytes (OpenGL's unpack alignment)
    if w * h > MAX_TEXT_PIXELS:
        raise BudgetError(f"the text at font_size {font_px} needs a {w} x {h} pixel texture "
                          f"({w * h / 1e6:.0f} M pixels); the limit is "
                          f"{MAX_TEXT_PIXELS / 1e6:.0f} M: use a smaller font_size or "
                          "less text")
    return w, h


def check_asset(path: str | os.PathLike) -> Path:
    """``path`` when it is a regular file of at most :data:`MAX_ASSET_BYTES`."""
    p = safe_io.check_regular(path)
    size = os.stat(p).st_size
    if size > MAX_ASSET_BYTES:
        raise BudgetError(f"'{p.name}' is {size / 1e6:.0f} MB; an asset is at most "
                          f"{MAX_ASSET_BYTES / 1e6:.0f} MB")
    return p


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) of an image file, read from its header only (nothing decoded);
    a :class:`BudgetError` over :data:`MAX_IMAGE_PIXELS` -- a decompression bomb (a
    100 KB PNG of 30 000 x 30 000 pixels) is refused before any pixel is decoded --
    or when the file is not a readable image."""
    from PIL import Image, UnidentifiedImageError

    p = check_asset(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(p) as im:
                w, h = im.size
                if w * h <= MAX_IMAGE_PIXELS:
                    im.verify()
    except Image.DecompressionBombError:
        raise BudgetError(f"'{p.name}' is a decompression bomb (more than "
                          f"{Image.MAX_IMAGE_PIXELS * 2 / 1e6:.0f} M pixels); an image is at "
                          f"most {MAX_IMAGE_PIXELS / 1e6:.0f} M pixels") from None
    except (OSError, UnidentifiedImageError, SyntaxError, ValueError) as exc:
        raise BudgetError(f"'{p.name}' is not a readable image ({exc})") from None
    if w * h > MAX_IMAGE_PIXELS:
        raise BudgetError(f"'{p.name}' is {w} x {h} pixels ({w * h / 1e6:.0f} M); an image "
                          f"is at most {MAX_IMAGE_PIXELS / 1e6:.0f} M pixels")
    return w, h


def nonfinite(value, where: str = "") -> str | None:
    """The place (``where.key[2]``) of the first NaN or infinity inside a plain value
    (the free data a story hands to behaviours: ``args``, ``info``, ``params``), or
    None.  A NaN argument would fail at run time, seconds later and far from its line."""
    stack = [(value, where)]
    while stack:
        v, at = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            return at or "the value"
        if isinstance(v, dict):
            stack.extend((x, f"{at}.{k}" if at else str(k)) for k, x in reversed(v.items()))
        elif isinstance(v, list | tuple):
            stack.extend((x, f"{at}[{i}]") for i, x in reversed(list(enumerate(v))))
    return None


def control_character(text: str) -> str | None:
    """The first control character of a name (``\\x00``, ``\\n``...), or None."""
    for c in text:
        if ord(c) < 32 or 127 <= ord(c) < 160:
            return repr(c)
    return None


__all__ = ["nonfinite", "control_character", "BudgetError", "MAX_TEXT_PIXELS",
           "MAX_TEXT_CHARS", "MAX_IMAGE_PIXELS", "MAX_ASSET_BYTES", "text_panel_size",
           "image_size", "check_asset"]
