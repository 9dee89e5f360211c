"""Fuzzing the front end with mutated example files: whatever an author's
editor leaves in a file, compiling it gives either a Program or a clean
CompileError whose every message reads ``file:line:col: ...`` -- never any
other exception, never a traceback."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hpts.compiler import compile_files, compile_source
from hpts.diagnostics import CompileError
from hpts.model import Program

DATA = Path(__file__).parent / "data" / "hpts"
EXAMPLES = sorted(DATA.glob("*.hpts"))
SOURCES = {p: p.read_text() for p in EXAMPLES}
HEADLINE = re.compile(r"^(?P<file>[^\n]+?):\d+:\d+: \S")
# characters an editor (or a cat) may leave behind
NOISE = list("\t \n()[]{}\"'#:;.,=<>-+*/%!&|\\@$~^`0123456789") + [
    "->",
    "..",
    "\r",
    "\x00",
    "é",
    "\u00a0",
    "\ufeff",
    "state",
    "initial ",
    "region ",
    "on ",
    "do ",
    "when ",
    "if ",
    "else",
    "resume",
    "start ",
    "emit ",
    "2s",
    "500ms",
    "    ",
]


@st.composite
def mutated(draw):
    path = draw(st.sampled_from(EXAMPLES))
    text = SOURCES[path]
    for _ in range(draw(st.integers(1, 4))):
        lines = text.split("\n")
        kind = draw(
            st.sampled_from(
                [
                    "del_char",
                    "dup_char",
                    "swap_chars",
                    "insert",
                    "del_line",
                    "dup_line",
                    "swap_lines",
                    "indent",
                    "dedent",
                ]
            )
        )
        if kind in ("del_char", "dup_char", "swap_chars", "insert") and text:
            i = draw(st.integers(0, len(text) - 1))
            if kind == "del_char":
                text = text[:i] + text[i + 1 :]
            elif kind == "dup_char":
                text = text[:i] + text[i] + text[i:]
            elif kind == "swap_chars" and i + 1 < len(text):
                text = text[:i] + text[i + 1] + text[i] + text[i + 2 :]
            else:
                text = text[:i] + draw(st.sampled_from(NOISE)) + text[i:]
        elif lines:
            j = draw(st.integers(0, len(lines) - 1))
            if kind == "del_line":
                del lines[j]
            elif kind == "dup_line":
                lines.insert(j, lines[j])
            elif kind == "swap_lines" and j + 1 < len(lines):
                lines[j], lines[j + 1] = lines[j + 1], lines[j]
            elif kind == "indent":
                lines[j] = " " * draw(st.integers(1, 4)) + lines[j]
            elif kind == "dedent":
                lines[j] = lines[j][draw(st.integers(1, 4)) :]
            text = "\n".join(lines)
    return path, text


def assert_clean(outcome: object, files: set[str]) -> None:
    if isinstance(outcome, Program):
        return
    assert isinstance(outcome, CompileError)
    assert outcome.diagnostics, "a CompileError must say something"
    for message in outcome.messages():
        m = HEADLINE.match(message)
        assert m and m.group("file") in files, message
    assert "Traceback" not in str(outcome)


@settings(
    max_examples=400,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(mutated())
def test_mutated_sources_compile_or_fail_cleanly(case) -> None:
    path, text = case
    try:
        outcome: object = compile_source(text, str(path))
    except CompileError as e:
        outcome = e
    assert_clean(outcome, {str(p) for p in EXAMPLES})


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(st.binary(max_size=300), st.sampled_from(EXAMPLES))
def test_arbitrary_bytes_in_a_file_fail_cleanly(tmp_path_factory, data: bytes, path: Path) -> None:
    folder = tmp_path_factory.mktemp("fuzz")
    target = folder / "f.hpts"
    cut = len(data) % (len(SOURCES[path]) + 1)
    target.write_bytes(SOURCES[path].encode()[:cut] + data)
    try:
        outcome: object = compile_files([target])
    except CompileError as e:
        outcome = e
    assert_clean(outcome, {str(target), str(folder / "common.hpts")})


def test_pathological_inputs_fail_cleanly() -> None:
    deep = "machine M\n    var x = " + "(" * 5000 + "1" + ")" * 5000 + "\n    initial state A\n"
    nested = "machine M\n" + "".join(
        " " * (4 * (i + 1)) + f"initial state S{i}\n" for i in range(300)
    )
    chains = [
        "machine M\n    var x = " + op.join(["1"] * 600) + "\n    initial state A\n"
        for op in (" + ", " and ", " if true else ")
    ]
    chains.append("machine M\n    var x = " + "not " * 600 + "1\n    initial state A\n")
    # (600, not 3000: a longer line is refused before parsing by the resource budget)
    for text in (deep, *chains):
        with pytest.raises(CompileError) as info:
            compile_source(text, "p.hpts")
        assert_clean(info.value, {"p.hpts"})
        assert "nested too deeply" in info.value.messages()[0]
    # 300 levels of sub-states parse (no recursion limit in the way) and are refused by
    # the compiler's nesting limit (64 levels of regions) with a clean error
    with pytest.raises(CompileError) as info:
        compile_source(nested, "p.hpts")
    assert_clean(info.value, {"p.hpts"})
    assert "states nested too deeply (more than 64 levels" in info.value.messages()[0]
    ok = "machine M\n" + "".join(
        " " * (4 * (i + 1)) + f"initial state S{i}\n" for i in range(65)
    )
    assert len(compile_source(ok, "p.hpts").machines["M"].body.states) == 1
    for text in ("", "\n\n", "#", "machine", "\x00", "\ufeffmachine M\n    initial state A\n"):
        try:
            outcome: object = compile_source(text, "p.hpts")
        except CompileError as e:
            outcome = e
        assert_clean(outcome, {"p.hpts"})
