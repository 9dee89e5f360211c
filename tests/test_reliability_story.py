"""Hostile stories load as clean ``story.yaml:LINE:`` errors (issue 14), quickly and in
little memory: alias bombs in ``info`` / a behaviour's ``args`` / a timeline's
``args``, YAML nested 900 deep, a 10 KB text at ``font_size: 512`` (``--no-render``
included), a decompression-bomb painting, NaN and infinite arguments, durations
below one tick, control characters and NUL bytes in names and paths, FIFOs."""

from __future__ import annotations

import os
import resource
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest
from helpers import returns_without_blocking

from director.story import check_story

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "PYOPENGL_PLATFORM": "egl"}
BASE = """\
duration: 2.0
dt: 0.04
scene:
  objects:
    - {name: floor, type: plane, size: [10, 10]}
    - {name: ball, type: sphere, radius: 0.2, position: [1, 0, 0.2], info: {weight: 1}}
cameras:
  - {name: cam, position: [-3, 0, 1.5], look_at: [1, 0, 0.2]}
behaviours:
  - {name: look, file: b.hpts, machine: B, agent: cam, args: {target: ball, gain: 1.0}}
timeline:
  - {at: 1.0, event: ring, args: {who: x}}
interactive: [ring]
"""
BOMB = ("[" + ", ".join(["&a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
                        + [f"&a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)])
        + "]")


def child_cpu_s() -> float:
    """CPU seconds of the finished child processes (a subprocess's own cost, whatever
    the machine's load)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "b.hpts").write_text("machine B(camera, target, gain = 1.0)\n"
                                     "    initial state S\n"
                                     "        on enter: look_at(camera, target)\n")
    (tmp_path / "story.yaml").write_text(BASE)
    return tmp_path


def problems_of(folder: Path, text: str) -> list[str]:
    (folder / "story.yaml").write_text(text, encoding="utf-8")
    story, problems = check_story(folder / "story.yaml")
    assert (story is None) == bool(problems)
    return [str(p) for p in problems]


def one_problem(folder: Path, text: str, needle: str) -> str:
    probs = problems_of(folder, text)
    hit = [p for p in probs if needle in p]
    assert hit, probs
    assert all(p.startswith(f"{folder / 'story.yaml'}:") for p in probs)
    return hit[0]


def test_the_base_story_loads(folder: Path) -> None:
    assert problems_of(folder, BASE) == []


@pytest.mark.parametrize("where", ["info", "behaviour args", "timeline args"])
def test_alias_bombs_are_refused_unexpanded(folder: Path, where: str) -> None:
    if where == "info":
        text = BASE.replace("info: {weight: 1}", "info: {weight: " + BOMB + "}")
    elif where == "behaviour args":
        text = BASE.replace("gain: 1.0}", "gain: " + BOMB + "}")
    else:
        text = BASE.replace("args: {who: x}", "args: {who: " + BOMB + "}")
    assert len(text) - len(BASE) < 600
    before, t0 = rss_mb(), time.process_time()  # CPU time: not inflated by the load
    p = one_problem(folder, text, "expands to more than 200000 values")
    assert time.process_time() - t0 < 3 and rss_mb() - before < 50
    assert p.startswith(f"{folder / 'story.yaml'}:")


def test_yaml_nested_900_deep_is_a_clean_error(folder: Path) -> None:
    text = BASE.replace("info: {weight: 1}", "info: {weight: " + "[" * 900 + "]" * 900 + "}")
    one_problem(folder, text, "nested deeper than 64 levels")


def test_a_huge_text_panel_is_refused_at_load_even_without_rendering(folder: Path) -> None:
    text = BASE.replace("cameras:", "    - {name: credits, type: text, width: 2, font_size: 512,"
                        " text: " + "W" * 10_000 + "}\ncameras:")
    (folder / "story.yaml").write_text(text)
    c0 = child_cpu_s()
    code = ("import resource, sys\n"
            "resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))\n"
            "from director.cli import main\n"
            "sys.exit(main(sys.argv[1:]))\n")
    p = subprocess.run([sys.executable, "-c", code, "run", str(folder / "story.yaml"),
                        "--no-render", "--out", str(folder / "run")], capture_output=True,
                       text=True, timeout=300, cwd=ROOT, env=ENV)
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr[-2000:]
    assert "object 'credits': text:" in p.stderr and "the limit is 16 M" in p.stderr
    assert child_cpu_s() - c0 < 60 and not (folder / "run").exists()  # its CPU time


def _bomb_png(path: Path) -> None:
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(
            ">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    comp = zlib.compressobj(9)
    body = b"".join(comp.compress(b"\0" * 30_001) for _ in range(100)) + comp.flush()
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(
        ">IIBBBBB", 30_000, 30_000, 8, 0, 0, 0, 0)) + chunk(b"IDAT", body) + chunk(b"IEND", b""))


def test_a_decompression_bomb_painting_names_its_file(folder: Path) -> None:
    _bomb_png(folder / "bomb.png")
    text = BASE.replace("cameras:", "    - {name: p, type: painting, image: bomb.png, width: 1}"
                                    "\ncameras:")
    p = one_problem(folder, text, "'bomb.png' is a decompression bomb")
    assert "object 'p'.image" in p


@pytest.mark.parametrize("old, new, needle", [
    ("gain: 1.0}", "gain: .nan}", "behaviour 'look'.args: NaN or infinity (nan) at .gain"),
    ("args: {who: x}", "args: {who: [1, -.inf]}",
     "timeline[0].args: NaN or infinity (-inf) at .who[1]"),
    ("info: {weight: 1}", "info: {weight: .inf}",
     "object 'ball'.info: NaN or infinity (inf) at .weight"),
])
def test_nan_and_infinite_arguments_are_refused_at_load(folder: Path, old, new,
                                                        needle) -> None:
    one_problem(folder, BASE.replace(old, new), needle)


def test_a_duration_below_one_tick_is_refused(folder: Path) -> None:
    one_problem(folder, BASE.replace("duration: 2.0", "duration: 0.01"),
                "shorter than one tick")


@pytest.mark.parametrize("old, new, needle", [
    ("name: ball", 'name: "ba\\0ll"', "control character"),
    ("event: ring", 'event: "ri\\nng"', "control character"),
    ("interactive: [ring]", 'interactive: [ring, "a\\x07b"]', "control character"),
    ("file: b.hpts", 'file: "b\\0.hpts"', "NUL byte"),
    ("file: b.hpts", "file: " + "x" * 300 + ".hpts", "longer than 255"),
])
def test_control_characters_and_nul_bytes_are_clean_errors(folder: Path, old, new,
                                                           needle) -> None:
    one_problem(folder, BASE.replace(old, new), needle)


@pytest.mark.parametrize("what", ["behaviour", "painting"])
def test_a_fifo_named_by_a_story_is_refused_at_once(folder: Path, what: str) -> None:
    if what == "behaviour":
        os.mkfifo(folder / "f.hpts")
        text = BASE.replace("file: b.hpts", "file: f.hpts")
    else:
        os.mkfifo(folder / "f.png")
        text = BASE.replace("cameras:", "    - {name: p, type: painting, image: f.png, "
                                        "width: 1}\ncameras:")
    # a FIFO opened would block: the check must refuse it from its metadata
    returns_without_blocking(one_problem, folder, text,
                             "is a FIFO (named pipe), not a regular file")


def test_a_good_painting_still_loads(folder: Path) -> None:
    from PIL import Image

    Image.fromarray(np.full((30, 40, 3), 200, np.uint8)).save(folder / "ok.png")
    text = BASE.replace("cameras:", "    - {name: p, type: painting, image: ok.png, width: 1}"
                                    "\ncameras:")
    assert problems_of(folder, text) == []


@pytest.mark.parametrize("text, needle", [
    ('duration: 1\n!!int "": 3\n', "2: bad key:"),
    ("duration: 1\ntitle: !!float the museum\n", "2: bad value: could not convert"),
    ("duration: 1\n? !!float x\n: 1\n", "2: bad key:"),
    ("duration: 1\nx: !!timestamp 2020-13-45\n", "2: bad value: month must be in 1..12"),
    ("duration: 1\nscene:\n  objects:\n    - {name: p, type: painting, width: 1, "
     'image: "a\\0.png"}\n', "NUL byte"),
])
def test_values_a_tag_does_not_fit_are_clean_errors(folder: Path, text: str,
                                                    needle: str) -> None:
    """Found by the fuzzer (tools/fuzz, target story): these escaped as IndexError,
    ValueError and 'embedded null byte' tracebacks."""
    one_problem(folder, text, needle)
