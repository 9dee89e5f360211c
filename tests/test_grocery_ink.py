"""The night grocery's Ink dialogue: source and JSON in sync, tags, variables, endings."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from director.ink_dialogue import InkError, InkScript, parse_tags, speaking_time

ROOT = Path(__file__).resolve().parents[1]
DIALOGUE = ROOT / "stories" / "night_grocery" / "dialogue"
INK, JSON = DIALOGUE / "night_grocery.ink", DIALOGUE / "night_grocery.json"
COMPILER = ROOT / "tools" / "ink" / "node_modules" / "inkjs" / "bin" / "inkjs-compiler.js"


def _why_no_compiler() -> str | None:
    if shutil.which("node") is None:
        return "Node.js is not installed: the .ink/.json sync needs inkjs's compiler"
    if not COMPILER.is_file():
        return "inkjs is not installed: run `npm install` in tools/ink"
    return None


@pytest.mark.skipif(_why_no_compiler() is not None, reason=str(_why_no_compiler()))
def test_the_shipped_json_is_the_compiled_ink_source(tmp_path):
    out = tmp_path / "out.json"
    subprocess.run(["node", str(COMPILER), str(INK), "-o", str(out)], check=True,
                   capture_output=True, timeout=120)
    fresh = json.loads(out.read_text(encoding="utf-8-sig"))
    shipped = json.loads(JSON.read_text(encoding="utf-8-sig"))
    assert fresh == shipped, ("stories/night_grocery/dialogue/night_grocery.json is stale: "
                              "run tools/ink/compile.sh on the .ink")


def _script(**params):
    return InkScript(JSON, params)


def test_tags_are_stage_directions():
    kn = _script(sara_shy=0.9).play("shop_talk")
    first = kn.lines[0]
    assert (first.speaker, first.look, first.shot) == ("jean", "sara", "wide")
    assert first.text == "Good evening. Just these, please."
    assert {ln.speaker for ln in kn.lines} == {"jean", "sara"}
    waits = [ln.wait for ln in kn.lines]
    assert 1.2 in waits  # "#wait: 1.2" on Jean's question


def test_shyness_changes_where_sara_looks():
    shy = _script(sara_shy=0.9).play("shop_talk")
    bold = _script(sara_shy=0.2).play("shop_talk")
    assert shy.lines[3].look == "till" and bold.lines[3].look == "jean"
    assert shy.lines[3].text != bold.lines[3].text


def test_parameters_bound_to_ink_globals_change_the_ending():
    a = _script(sara_pregnant=True, mistress=False)
    a.play("home_chat")
    assert a.play("ending").ending == "family"
    b = _script(sara_pregnant=False, mistress=False)
    b.play("home_chat")
    assert b.play("ending").ending == "quiet_evening"
    c = _script(sara_pregnant=True, mistress=True)
    c.play("home_chat")
    c.play("home_phone")
    assert c.get("sara_doubts") is True
    assert c.play("ending").ending == "doubt"
    assert set(c.bound) == {"sara_pregnant", "mistress"}


def test_speaking_time_follows_the_text_length():
    assert speaking_time("Hello?") == pytest.approx(1.2)  # the minimum
    long = "You said you'd leave her. I'm not waiting any longer."
    assert speaking_time(long) == pytest.approx(0.8 + len(long) / 15)
    kn = _script().play("shop_talk")
    assert kn.duration == pytest.approx(sum(ln.duration + ln.wait for ln in kn.lines))


def test_bad_tags_and_knots_are_clean_errors():
    with pytest.raises(InkError, match="unknown stage direction #colour: red"):
        parse_tags(["colour: red"], "x.ink: knot k, line 1")
    with pytest.raises(InkError, match="not a number"):
        parse_tags(["wait: soon"], "w")
    with pytest.raises(InkError, match="one of close, wide"):
        parse_tags(["shot: extreme"], "w")
    with pytest.raises(InkError, match="no knot 'shop_tak' \\(did you mean 'shop_talk'"):
        _script().play("shop_tak")
    with pytest.raises(InkError, match="no Ink variable"):
        _script().set("nope", 1)


def test_the_confrontation_ending_says_why_and_the_shop_never_closes():
    """Audit (session 5): the `confrontation` ending (the mistress asked for Jean at the
    shop, nobody called at home) had no line: Sara now says why she leaves.  And the
    shop's wrong number no longer says "we close at six" under the "OPEN 24/7" sign."""
    s = _script(mistress=True, sara_pregnant=False)
    s.play("shop_phone")
    s.play("home_chat")
    end = s.play("ending")
    assert end.ending == "confrontation"
    assert [ln.speaker for ln in end.lines] == ["sara"] and "she" in end.lines[0].text
    calm = _script(mistress=False).play("shop_phone")
    assert not any("close" in ln.text for ln in calm.lines)
    # the other endings stay tags only (the scenario's closing beats say the rest)
    quiet = _script(sara_pregnant=False)
    quiet.play("home_chat")
    assert quiet.play("ending").lines == []


def test_a_ring_once_the_ending_is_decided_is_let_ring():
    kn = _script().play("let_it_ring")
    assert [ln.speaker for ln in kn.lines] == ["jean"]


def test_a_deferred_knot_changes_its_variables_as_its_lines_are_said():
    """The engine's ``say`` plays a knot deferred: its ``~ x = ...`` take effect once
    the line before them has been said (a knot cut short leaves the rest unsaid)."""
    s = _script(sara_pregnant=True)
    kn = s.play("home_chat", deferred=True)
    assert s.get("told_baby") is False  # nothing said yet
    baby = next(i for i, ln in enumerate(kn.lines) if "expecting a baby" in ln.text)
    assert kn.lines[baby].then == {"told_baby": True}
    assert all(not ln.then for i, ln in enumerate(kn.lines) if i != baby)
    s.apply(kn.lines[baby].then)
    assert s.get("told_baby") is True
    # played at once (not deferred): the knot counts as said
    t = _script(sara_pregnant=True)
    t.play("home_chat")
    assert t.get("told_baby") is True


def test_a_misspelt_knot_is_refused_when_the_story_loads(tmp_path):
    """``say("shop_tlak")`` in a behaviour file is a load error at the literal's
    FILE:LINE:COL with the knots listed (the run used to fail at the call, minutes into
    the story); a story without a dialogue saying a knot is told so; the shipped story
    loads."""
    from director.story import StoryError, load_story

    load_story(ROOT / "stories" / "night_grocery" / "story.yaml")
    story = tmp_path / "ng"
    shutil.copytree(ROOT / "stories" / "night_grocery", story)
    scenario = story / "behaviours" / "scenario.hpts"
    text = scenario.read_text()
    line = next(i for i, s in enumerate(text.splitlines(), 1) if 'say("shop_talk")' in s)
    col = text.splitlines()[line - 1].index('"shop_talk"') + 1
    scenario.write_text(text.replace('say("shop_talk")', 'say("shop_tlak")', 1))
    with pytest.raises(StoryError) as exc:
        load_story(story / "story.yaml")
    msg = str(exc.value)
    assert f"scenario.hpts:{line}:{col}: unknown knot 'shop_tlak' (did you mean " \
           "'shop_talk'?); knots: after_call, answering_machine, ending" in msg
    shutil.rmtree(story / "dialogue")
    with pytest.raises(StoryError, match="unknown knot 'shop_tlak': this story has no "
                                         r"Ink dialogue \(no dialogue/\*\.json"):
        load_story(story / "story.yaml")
