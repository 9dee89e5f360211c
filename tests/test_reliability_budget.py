"""The story's resource budget (issue 14), module by module: YAML alias bombs and deep
nesting refused before any tree is built (``director.safe_yaml``), only regular files
read, NUL bytes and over-long names refused (``director.safe_io``), text panels and
images measured before a pixel is allocated (``director.limits``) -- each in well
under a second and a few MB."""

from __future__ import annotations

import os
import resource
import struct
import time
import zlib
from pathlib import Path

import pytest
import yaml
from helpers import returns_without_blocking

from director import limits, safe_io, safe_yaml

BOMB = "\n".join(
    [f"a0: &a0 [{', '.join(['lol'] * 9)}]"]
    + [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]) + "\n"


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def test_an_alias_bomb_is_refused_before_expansion() -> None:
    assert len(BOMB) < 700  # 9^9 = 387 M values once expanded
    before, t0 = rss_mb(), time.process_time()  # CPU time: not inflated by the load
    with pytest.raises(safe_yaml.YamlBudgetError, match="expands to more than 200000") as e:
        safe_yaml.check_budget(BOMB)
    assert time.process_time() - t0 < 2 and rss_mb() - before < 50
    assert e.value.line == 6  # the line where the count went over: 9^6 > 200 000


def test_merge_keys_count_what_they_merge() -> None:
    lines = ["m0: &m0 {k: 1, j: 2}"] + [
        f"m{i}: &m{i} {{<<: [*m{i - 1}, *m{i - 1}], x{i}: 1}}" for i in range(1, 25)]
    with pytest.raises(safe_yaml.YamlBudgetError, match="expands to more than"):
        safe_yaml.check_budget("\n".join(lines))


def test_a_small_story_with_aliases_passes_and_is_counted() -> None:
    text = "a: &p [1, 2, 3]\nb: *p\nc: {<<: {x: 1}, y: 2}\n"
    # root + (key a + list of 3) + (key b + the alias: the list again) + (key c + a
    # mapping of '<<', its mapping {x: 1}, 'y' and 2)
    assert safe_yaml.check_budget(text) == 1 + (1 + 4) + (1 + 4) + (1 + (1 + 1 + 3 + 1 + 1))
    assert safe_yaml.safe_load(text) == yaml.safe_load(text)


@pytest.mark.parametrize("text", ["[" * 900 + "]" * 900, "a:\n" + "".join(
    " " * i + "- \n" for i in range(1, 300)), "{a: " * 500 + "1" + "}" * 500])
def test_deep_nesting_is_a_clean_error_not_a_recursion_error(text: str) -> None:
    with pytest.raises(safe_yaml.YamlBudgetError, match="nested deeper than 64"):
        safe_yaml.check_budget(text)


def test_aliases_cannot_build_depth_either() -> None:
    lines = ["a0: &a0 " + "[" * 40 + "]" * 40] + [
        f"a{i}: &a{i} " + "[" * 39 + f"*a{i - 1}" + "]" * 39 for i in range(1, 5)]
    with pytest.raises(safe_yaml.YamlBudgetError, match="once its aliases"):
        safe_yaml.check_budget("\n".join(lines))


def test_giant_numbers_and_recursive_aliases() -> None:
    with pytest.raises(safe_yaml.YamlBudgetError, match="number literal longer"):
        safe_yaml.check_budget("seed: " + "9" * 5000)
    with pytest.raises(safe_yaml.YamlBudgetError, match="number literal longer"):
        safe_yaml.check_budget("seed: !!int '" + "9" * 5000 + "'")
    assert safe_yaml.check_budget("title: '" + "9" * 5000 + "'") == 3  # a text is fine
    # a recursive alias counts once: the story loader reports it (and cuts the loop)
    assert safe_yaml.check_budget("a: &a [1, *a]") == 5


@pytest.mark.parametrize("kind", ["fifo", "device", "dir"])
def test_only_regular_files_are_read(tmp_path: Path, kind: str) -> None:
    p = tmp_path / "x"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "dir":
        p.mkdir()
    else:
        p = Path("/dev/zero")
    with pytest.raises(safe_io.UnsafeFileError, match="not a regular file") as e:
        returns_without_blocking(safe_io.read_bytes, p, 1000)  # a FIFO opened would block
    assert e.value.filename == str(p)
    assert not safe_io.is_regular(p)


def test_names_with_nul_control_characters_or_too_long(tmp_path: Path) -> None:
    for name, why in [("a\0b", "NUL byte"), ("a\nb", "control characters"),
                      ("x" * 300, "longer than 255"), ("a/" * 3000, "longer than 4096")]:
        with pytest.raises(safe_io.UnsafeFileError, match=why):
            safe_io.read_text(tmp_path / name, 1000)
    big = tmp_path / "big"
    big.write_bytes(b"x" * 2000)
    with pytest.raises(safe_io.UnsafeFileError, match="larger than 1000 bytes"):
        safe_io.read_bytes(big, 1000)
    assert safe_io.read_bytes(big, 2000) == b"x" * 2000


def test_a_huge_text_panel_is_measured_not_drawn() -> None:
    before, t0 = rss_mb(), time.process_time()  # CPU time: not inflated by the load
    with pytest.raises(limits.BudgetError, match="M pixels\\); the limit is 16 M"):
        limits.text_panel_size("W" * 10_000, 512)  # would be a 6 GB texture
    assert time.process_time() - t0 < 5 and rss_mb() - before < 100
    with pytest.raises(limits.BudgetError, match="at most 20000"):
        limits.text_panel_size("W" * 20_001, 8)
    w, h = limits.text_panel_size("A small gallery\nby the director", 64)
    from director.world import text_image

    assert text_image("A small gallery\nby the director", 64).shape[:2] == (h, w)


def _png(path: Path, w: int, h: int, rows: int = 200) -> Path:
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(
            ">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    comp = zlib.compressobj(9)
    body = b"".join(comp.compress(b"\0" * (w + 1)) for _ in range(rows)) + comp.flush()
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0,
                                                                         0, 0, 0))
                     + chunk(b"IDAT", body) + chunk(b"IEND", b""))
    return path


def test_image_pixel_bound_reads_the_header_only(tmp_path: Path) -> None:
    bomb = _png(tmp_path / "bomb.png", 30_000, 30_000)
    assert bomb.stat().st_size < 200_000
    before, t0 = rss_mb(), time.process_time()  # CPU time: not inflated by the load
    with pytest.raises(limits.BudgetError, match="'bomb.png' is a decompression bomb"):
        limits.image_size(bomb)
    big = _png(tmp_path / "big.png", 10_000, 6_000)  # 60 M: over ours, under Pillow's
    with pytest.raises(limits.BudgetError, match="'big.png' is 10000 x 6000 pixels"):
        limits.image_size(big)
    assert time.process_time() - t0 < 2 and rss_mb() - before < 100
    assert limits.image_size(_png(tmp_path / "ok.png", 64, 32, rows=32)) == (64, 32)
    (tmp_path / "junk.png").write_bytes(b"not an image")
    with pytest.raises(limits.BudgetError, match="'junk.png' is not a readable image"):
        limits.image_size(tmp_path / "junk.png")
