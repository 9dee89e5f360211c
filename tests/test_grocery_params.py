"""Story parameters: declared in story.yaml, set with `director run --param`, clean errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from director.story import StoryError, load_story
from director.story_params import ParamError, parse_assignments, resolve, specs

ROOT = Path(__file__).resolve().parents[1]
GROCERY = ROOT / "stories" / "night_grocery"


def _cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "director.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin",
                               "PYOPENGL_PLATFORM": "egl"})


def test_the_night_grocery_declares_its_parameters_with_defaults():
    story = load_story(GROCERY / "story.yaml")
    p = specs(story)
    assert {"sara_pregnant", "mistress", "jean_shy", "sara_shy"} <= set(p)
    assert p["sara_pregnant"].type == "bool" and p["mistress"].type == "bool"
    assert (p["jean_shy"].min, p["jean_shy"].max) == (0, 1)
    vals = resolve(p, {})
    assert vals["mistress"] is False and 0 <= vals["sara_shy"] <= 1


def test_values_from_the_command_line_are_parsed_and_checked():
    p = specs(load_story(GROCERY / "story.yaml"))
    vals = resolve(p, parse_assignments(["mistress=true", "jean_shy=0.7", "sara_pregnant=no"]))
    assert vals["mistress"] is True and vals["jean_shy"] == 0.7 and vals["sara_pregnant"] is False
    with pytest.raises(ParamError, match="unknown parameter 'mistres'.*did you mean 'mistress'"):
        resolve(p, {"mistres": "true"})
    with pytest.raises(ParamError, match="jean_shy: 1.5 is out of range \\[0, 1\\]"):
        resolve(p, {"jean_shy": "1.5"})
    with pytest.raises(ParamError, match="mistress: expected true or false, got 'maybe'"):
        resolve(p, {"mistress": "maybe"})
    with pytest.raises(ParamError, match="expected a number"):
        resolve(p, {"sara_shy": "very"})
    with pytest.raises(ParamError, match="expected NAME=VALUE"):
        parse_assignments(["mistress"])


def test_cli_bad_params_and_events_are_clean_errors_with_status_2():
    r = _cli("run", str(GROCERY), "--no-render", "--param", "pregnant=true")
    assert r.returncode == 2, r.stderr
    assert "unknown parameter 'pregnant'" in r.stderr and "Traceback" not in r.stderr
    r = _cli("run", str(GROCERY), "--no-render", "--event", "phone_ring@soon")
    assert r.returncode == 2 and "expected NAME@SECONDS" in r.stderr
    r = _cli("run", str(GROCERY), "--no-render", "--event", "phone_ring@999")
    assert r.returncode == 2 and "outside the story" in r.stderr
    r = _cli("run", str(GROCERY), "--param", "help")
    assert r.returncode == 0 and "sara_pregnant (bool" in r.stdout and "jean_shy" in r.stdout


def test_bad_declarations_are_story_errors_with_their_line(tmp_path):
    (tmp_path / "story.yaml").write_text(
        "duration: 1\n"
        "parameters:\n"
        "  a: {type: bool, default: 3}\n"
        "  b: {type: colour, default: red}\n"
        "  c: {type: number, default: 0.5, min: 0, max: 1, dok: x}\n")
    with pytest.raises(StoryError) as ei:
        load_story(tmp_path / "story.yaml")
    text = str(ei.value)
    assert "story.yaml:3: parameters.a: default: expected true or false, got 3" in text
    assert "story.yaml:4: parameters.b.type: unknown parameter type 'colour'; one of bool" in text
    assert "story.yaml:5: parameters.c: unknown key 'dok'" in text
