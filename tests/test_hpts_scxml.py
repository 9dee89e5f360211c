"""``hpts import-scxml``: SCXML documents (tests/data/scxml) converted, then the
converted machine run by ``hpts run``; the states it visits are those SCXML's
semantics visit for the same events.  Everything outside the subset is refused
with ``FILE.scxml:line: <element> is not supported: why``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hpts.cli import main

DATA = Path(__file__).parent / "data" / "scxml"


def convert(tmp_path: Path, name: str) -> Path:
    out = tmp_path / (Path(name).stem + ".hpts")
    assert main(["import-scxml", str(DATA / name), "-o", str(out)]) == 0
    assert main(["check", str(out)]) == 0
    return out


def visits(tmp_path: Path, hpts: Path, machine: str, events: list[str], duration: float = 1.0,
           dt: float = 0.1) -> list[tuple[float, str, str]]:
    """Run the machine; (t, region path, state entered) for every state change."""
    trace = tmp_path / "trace.jsonl"
    args = ["run", str(hpts), "-m", machine, "-d", str(duration), "--dt", str(dt), "-q",
            "--trace", str(trace)]
    for e in events:
        args += ["--event", e]
    assert main(args) == 0
    recs = [json.loads(line) for line in trace.read_text().splitlines()]
    return [(r["t"], r.get("path", r["machine"]), r["to"]) for r in recs if "to" in r]


def entered(v: list[tuple[float, str, str]]) -> list[str]:
    return [s for _, _, s in v]


def refusal(tmp_path: Path, body: str, capsys, head: str | None = None) -> str:
    doc = tmp_path / "doc.scxml"
    doc.write_text(head or ('<?xml version="1.0"?>\n<scxml xmlns="http://www.w3.org/2005/07/'
                            'scxml" version="1.0">\n') + body + "\n</scxml>\n")
    assert main(["import-scxml", str(doc), "-o", str(tmp_path / "doc.hpts")]) == 1
    assert not (tmp_path / "doc.hpts").exists()
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


# ------------------------------------------------------------------ behaviour


def test_atomic_states_guard_counter_final(tmp_path: Path) -> None:
    hp = convert(tmp_path, "basic.scxml")
    v = visits(tmp_path, hp, "Basic", ["start@0.1", "finish@0.2", "pause@0.3", "start@0.4",
                                       "finish@0.5", "start@0.7"])
    # finish@0.2 is refused by its guard (count == 1); the second entry of
    # running makes count 2; done is final: start@0.7 changes nothing
    assert entered(v) == ["idle", "running", "paused", "running", "done"]
    assert v[-1][0] == 0.5


def test_compound_parent_transition_and_raised_event(tmp_path: Path) -> None:
    hp = convert(tmp_path, "compound.scxml")
    v = visits(tmp_path, hp, "Compound", ["power@0.1", "up@0.2", "power@0.3", "power@0.6"])
    # `on` enters its initial child low; power leaves `on` from high (the
    # compound's own transition); on's onexit raises powered_down: off -> standby
    assert entered(v) == ["off", "on_", "low", "high", "off", "standby", "on_", "low"]
    assert ("Compound#1/on_.on_", "high") == v[3][1:]


def test_parallel_regions_and_leaving_the_parallel(tmp_path: Path) -> None:
    hp = convert(tmp_path, "parallel.scxml")
    v = visits(tmp_path, hp, "Parallel", ["tick@0.1", "tick@0.2", "noise@0.3"])
    light = [s for _, p, s in v if p.endswith("light.light")]
    sound = [s for _, p, s in v if p.endswith("sound.sound")]
    assert light == ["red", "green", "red"]  # tick only moves the light region
    assert sound == ["quiet", "loud"]
    # loud's onentry raises alarm: the parallel's transition leaves both regions
    assert v[-1][1:] == ("Parallel#1", "stopped")
    assert v[-1][0] == pytest.approx(0.4)  # the raised event is taken one tick later


def test_initial_element_eventless_multi_event_self_transition(tmp_path: Path) -> None:
    hp = convert(tmp_path, "counting.scxml")
    text = hp.read_text()
    assert 'var label = "start"' in text  # <data> content as its value
    v = visits(tmp_path, hp, "Counting", ["next@0.1", "more@0.3", "next@0.5", "reset@0.8",
                                          "next@0.9"], duration=1.2)
    # "next more": either event moves a -> b and counts; b goes back to a while
    # n < 3 without an event, to the final child `enough` at n == 3
    assert entered(v) == ["counting", "a", "b", "a", "b", "a", "b", "enough",
                          # reset: the external self-transition exits and re-enters
                          # counting (onentry resets n), its initial child again
                          "counting", "a", "b", "a"]
    assert [t for t, _, s in v if s == "enough"] == [pytest.approx(0.6)]


def test_send_and_raise_to_self(tmp_path: Path) -> None:
    hp = convert(tmp_path, "send.scxml")
    v = visits(tmp_path, hp, "Send", ["go@0.3"])
    assert entered(v) == ["one", "two", "three", "four", "end"]


def test_delayed_send_arrives_after_the_sender_left(tmp_path: Path) -> None:
    hp = convert(tmp_path, "delayed.scxml")
    assert "# event 'timeout' is named timeout_" in hp.read_text()
    v = visits(tmp_path, hp, "Delayed", [], duration=1.5)
    main_states = [(t, s) for t, p, s in v if p == "Delayed#1"]
    # ping (300 ms) moves s0 -> s1; timeout (1 s), sent from s0, arrives in s1:
    # pass, not fail; each delayed event lands one tick after its delay
    assert main_states == [(0.0, "s0"), (pytest.approx(0.4), "s1"), (pytest.approx(1.1), "pass")]


def test_output_to_stdout_and_names_kept_readable(capsys) -> None:
    assert main(["import-scxml", str(DATA / "compound.scxml")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# converted from compound.scxml")
    assert "# state 'on' is named on_" in out  # a keyword gets an underscore
    assert "    initial state off\n" in out


def test_expressions_of_the_ecmascript_subset() -> None:
    from hpts.scxml import ExprError, convert_expr

    names = {"a": "a", "b": "b"}
    assert convert_expr("a === 1 && !(b > 2) || a != 'x'", names) == \
        'a == 1 and not b > 2 or a != "x"'
    assert convert_expr("(a + 1) * -2 % 3", names) == "(a + 1) * -2 % 3"
    assert convert_expr("[1, 2.5, null, true]", names) == "[1, 2.5, none, true]"
    assert convert_expr("a.who[0] == b", names) == "a.who[0] == b"
    assert convert_expr("In('s.1') && !In('p')", names, states={"s.1": "s_1", "p": "p"}) == \
        "in(s_1) and not in(p)"
    assert convert_expr("_event.data.n + 1", names, event_ok=True) == "event[0].n + 1"
    for bad, why in (("f(1)", "function calls"), ("a.length()", "function calls"),
                     ("c + 1", "'c' is not a <data>"), ("In('zz')", "no state 'zz'"),
                     ("_event.data", "only in a transition with an event"),
                     ("_event.name", "_event.name is not supported"),
                     ("a ? 1 : 2", "'?:'"), ("a = 2", "assignment"), ("1e999", "finite")):
        with pytest.raises(ExprError, match=re.escape(why)):
            convert_expr(bad, names)


# ------------------------------------------------------------------ refusals


@pytest.mark.parametrize("body, expected", [
    ('<state id="a"><history id="h" type="deep"><transition target="a2"/></history>'
     '<state id="a1"/><state id="a2"/></state>',
     ":3: the default target 'a2' of <history id='h'> is not supported: hpts resumes a "
     "state never left in its initial configuration (here a1 of 'a')"),
    ('<state id="c"><state id="a"><history id="h"/><state id="a1"/></state></state>'
     '<state id="b"><transition event="e" target="h"/></state>',
     ":3: the transition from 'b' to the history 'h' is not supported: hpts resumes 'a' "
     "only from its own region"),
    ('<state id="a"><transition event="*" target="a"/></state>',
     ':3: event="*" is not supported: hpts has no pattern matching every event'),
    ('<state id="a"><transition event="error.execution" target="a"/></state>',
     ":3: the event 'error.execution' is not supported: hpts reports a runtime error"),
    ('<state id="a"><transition event="call.1x" target="a"/></state>',
     ":3: the event 'call.1x' is not supported: each part of an event name must be an "
     "identifier"),
    ('<state id="a"><onentry><script>x = 1</script></onentry></state>',
     ":3: <script> is not supported: scripts are not run"),
    ('<state id="a"><invoke type="http" src="x"/></state>',
     ":3: <invoke> is not supported"),
    ('<state id="a"><onentry><send event="e" delayexpr="d"/></onentry></state>',
     ":3: <send delayexpr='d'> is not supported: a delay must be a constant"),
    ('<state id="a"><onentry><send event="e" delay="soon"/></onentry></state>',
     ":3: <send> delay 'soon' is not a time"),
    ('<datamodel><data id="x" expr="1"/></datamodel>\n<state id="a">'
     '<transition cond="In(\'zz\')" target="a"/></state>',
     ":4: cond \"In('zz')\" is not supported: In('zz'): no state 'zz'"),
    ('<state id="a"><state id="h1"/><history id="h"/></state><state id="b">'
     '<transition event="e" target="a h"/></state>',
     ":3: target='a h' is not supported: a history is resumed alone"),
    ('<state id="a"><onentry><if cond="true"><raise event="e"/></if></onentry></state>',
     ":3: <if> is not supported: conditional executable content"),
    ('<state id="a"><onentry><cancel sendidexpr="x"/></onentry></state>',
     ":3: <cancel sendidexpr> is not supported: the id must be a constant"),
    ('<state id="a"><state id="a1"/><transition event="e" type="internal" target="a1"/>'
     '</state>',
     ':3: type="internal" with a target inside the source is not supported'),
    ('<state id="a"><state id="a1"/><final id="f"/></state><state id="b">'
     '<transition event="done.state.a" target="b"/></state>',
     ":3: done.state.ID is not supported: hpts sees completion as a condition"),
    ('<datamodel><data id="x" expr="0"/></datamodel>\n<state id="a"><onentry>'
     '<assign location="x" expr="_event.data"/></onentry></state>',
     ":4: <assign> '_event.data' is not supported: _event.data is read only in a "
     "transition with an event"),
    ('<datamodel><data id="x" expr="0"/></datamodel>\n<parallel id="p"><state id="r">'
     '<onentry><assign location="x" expr="1"/></onentry></state><state id="s"><onentry>'
     '<assign location="x" expr="2"/></onentry></state></parallel>',
     ":4: <onentry> assigning 'x' in both 'r' and 's' is not supported"),
    ('<state id="a"><onentry><send event="e" target="http://example.com/"/></onentry></state>',
     ":3: <send> target='http://example.com/' is not supported"),
    ('<state id="a"><transition event="e" target="nowhere"/></state>',
     ":3: the target 'nowhere' does not exist"),
    ('<state id="a" xmlns:conf="http://www.w3.org/2005/scxml-conformance">'
     '<transition conf:targetpass=""/></state>',
     ":3: the attribute {http://www.w3.org/2005/scxml-conformance}targetpass is not "
     "supported"),
    ('<state id="a" initial="h"><history id="h"/><state id="a1"/></state>',
     ":3: initial='h' is not supported: a history is a transition's target"),
])
def test_refused_constructs_name_element_and_line(tmp_path: Path, capsys, body: str,
                                                  expected: str) -> None:
    err = refusal(tmp_path, body, capsys)
    assert f"doc.scxml{expected}" in err, err
    assert "was not converted" in err


def test_every_problem_reported_at_once(tmp_path: Path, capsys) -> None:
    err = refusal(tmp_path, '<state id="a"><invoke/></state>\n'
                  '<state id="b"><onentry><script/></onentry></state>', capsys)
    assert "doc.scxml:3: <invoke>" in err and "doc.scxml:4: <script>" in err
    assert "2 problems" in err


def test_unsafe_and_malformed_xml_refused(tmp_path: Path, capsys) -> None:
    bomb = ('<?xml version="1.0"?>\n<!DOCTYPE scxml [\n <!ENTITY a "aaaaaaaaaa">\n'
            ' <!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">\n]>\n'
            '<scxml xmlns="http://www.w3.org/2005/07/scxml"><state id="s">&b;</state></scxml>\n')
    err = refusal(tmp_path, "", capsys, head=bomb)
    assert "doc.scxml:2: a DOCTYPE is not supported" in err
    external = ('<?xml version="1.0"?>\n<!DOCTYPE scxml SYSTEM "file:///etc/passwd">\n'
                '<scxml xmlns="http://www.w3.org/2005/07/scxml"/>')
    err = refusal(tmp_path, "", capsys, head=external)
    assert "DOCTYPE is not supported" in err and "root:" not in err
    err = refusal(tmp_path, "", capsys, head='<scxml xmlns="http://www.w3.org/2005/07/scxml">'
                  '\n<state id="a">\n</scxml>')
    assert "doc.scxml:3: not well-formed XML: mismatched tag" in err
    err = refusal(tmp_path, "", capsys, head='<?xml version="1.0"?>\n<html/>')
    assert "doc.scxml:2: the root element is <html>, expected <scxml>" in err


def test_missing_file_is_a_usage_error(tmp_path: Path, capsys) -> None:
    assert main(["import-scxml", str(tmp_path / "none.scxml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_ids_that_are_not_hpts_names_are_renamed(tmp_path: Path) -> None:
    hp = convert(tmp_path, "names.scxml")
    text = hp.read_text()
    assert "machine Machine\n" in text and "var len_ = 1" in text
    assert "# state 's.2' is named s_2" in text and "# state '2x' is named s_2x" in text
    # events named like keywords stay events (`on do`, `on if`, `emit do`)
    v = visits(tmp_path, hp, "Machine", ["enter@0.1", "stop@0.2", "if@0.4"], duration=0.6)
    assert entered(v) == ["final_", "s_2", "s_3", "s_2x", "final_"]  # state_ == 2 + 1 + 3


def test_document_order_false_cond_and_one_event_for_every_region(tmp_path: Path) -> None:
    hp = convert(tmp_path, "priority.scxml")
    v = visits(tmp_path, hp, "Priority", ["e@0.1", "back@0.2", "e@0.3", "split@0.4",
                                          "go@0.6"])
    # x == 0: the first transition's cond is false, the second (not the third) fires;
    # back in s with x == 1 the first fires
    assert entered(v)[:4] == ["s", "t2", "s", "t1"]
    assert "t3" not in entered(v)
    # go moves both regions of the parallel state in the same step
    moved = [(t, s) for t, _, s in v if s in ("l2", "r2")]
    assert sorted(moved) == [(0.6, "l2"), (0.6, "r2")]


# ------------------------------------------------------------------ fuzzing

_IDS = ["a", "b", "c", "p", "on", "s.1"]
_EVENTS = ["e", "f", "e", "f", "e f", "e.*", "done.state.a", "*", ""]
_EXPRS = ["x + 1", "x > 1", "x + 1", "x > 1", "true", "'s'", "x ==", "In('a')", "[x, 2]"]


_CHILDREN = {  # what may come inside what (mostly valid SCXML, with some mistakes)
    "top": ["state", "state", "parallel", "final"],
    "state": ["state", "state", "final", "parallel", "transition", "transition", "onentry",
              "onexit", "history", "initial"],
    "parallel": ["state", "state", "transition", "onentry", "onexit"],
    "final": ["onentry", "onexit"],
    "transition": ["assign", "raise", "send", "log"],
    "onentry": ["assign", "raise", "send", "log", "if"],
    "onexit": ["assign", "raise", "send"],
    "initial": ["transition"],
}


@st.composite
def _element(draw, parent: str = "top", depth: int = 0) -> str:
    tag = draw(st.sampled_from(_CHILDREN[parent]))
    attrs = {}
    if tag in ("state", "parallel", "final", "history") and draw(st.integers(0, 4)):
        attrs["id"] = draw(st.sampled_from(_IDS))
    if tag == "transition":
        for k, vals in (("event", _EVENTS), ("target", _IDS + _IDS + ["a b", "zz"]),
                        ("cond", _EXPRS), ("type", ["internal", "external"])):
            if draw(st.integers(0, 2)) if k in ("event", "target") else not draw(st.integers(0, 3)):
                attrs[k] = draw(st.sampled_from(vals))
    if tag == "assign":
        attrs["location"] = draw(st.sampled_from(["x", "x", "y", "x.f"]))
        attrs["expr"] = draw(st.sampled_from(_EXPRS))
    if tag in ("raise", "send"):
        attrs["event"] = draw(st.sampled_from(_EVENTS))
        if not draw(st.integers(0, 3)):
            attrs[draw(st.sampled_from(["delay", "target", "namelist"]))] = "#_internal"
    if tag == "state" and not draw(st.integers(0, 3)):
        attrs["initial"] = draw(st.sampled_from(_IDS))
    kids = []
    if tag in _CHILDREN and depth < 3:
        kids = draw(st.lists(_element(tag, depth + 1), max_size=3))
    text = "".join(f' {k}="{v}"' for k, v in attrs.items())
    return f"<{tag}{text}>{''.join(kids)}</{tag}>"


@settings(max_examples=100, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_element(), min_size=1, max_size=4))
def test_any_document_converts_or_is_refused_cleanly(children: list[str]) -> None:
    from hpts.compiler import compile_source
    from hpts.diagnostics import CompileError
    from hpts.scxml import ScxmlError, convert_text

    doc = ('<scxml xmlns="http://www.w3.org/2005/07/scxml" version="1.0">'
           '<datamodel><data id="x" expr="0"/></datamodel>' + "".join(children) + "</scxml>")
    try:
        text = convert_text(doc.encode(), "f.scxml")
    except ScxmlError as e:
        assert e.problems and all(re.match(r"f\.scxml:\d+: \S", p) for p in e.problems), e
        return
    try:
        compile_source(text, "f.hpts")
    except CompileError as e:  # a converted document always compiles
        pytest.fail(f"{doc}\n{text}\n{e}")


def test_cancel_of_a_delayed_send(tmp_path: Path) -> None:
    hp = convert(tmp_path, "cancel.scxml")
    # cancelled at 0.2 s: `late` never comes, `check` (1 s) leads to pass
    v = visits(tmp_path, hp, "Cancel", ["stop_it@0.2"], duration=1.5)
    assert [s for _, p, s in v if p == "Cancel#1"] == ["s0", "s1", "pass"]
    # not cancelled: `late` (500 ms) comes first
    v = visits(tmp_path, hp, "Cancel", [], duration=1.5)
    assert [(t, s) for t, p, s in v if p == "Cancel#1"][-1] == (pytest.approx(0.6), "fail")


def writes(tmp_path: Path, hpts: Path, machine: str, events: list[str], var: str,
           duration: float = 1.0) -> list[tuple[float, object]]:
    trace = tmp_path / "vars.jsonl"
    args = ["run", str(hpts), "-m", machine, "-d", str(duration), "--dt", "0.1", "-q",
            "--trace-vars", "--trace", str(trace)]
    for e in events:
        args += ["--event", e]
    assert main(args) == 0
    recs = [json.loads(line) for line in trace.read_text().splitlines()]
    return [(r["t"], r["value"]) for r in recs if r.get("var") == var]


def test_cross_level_nested_and_multiple_targets_targetless(tmp_path: Path) -> None:
    hp = convert(tmp_path, "crosslevel.scxml")
    events = ["tick@0.1", "tick@0.2", "hangup@0.3", "ring@0.4", "answer@0.5", "hangup@0.6",
              "both@0.7"]
    v = visits(tmp_path, hp, "Cross", events)
    top = [(t, s) for t, p, s in v if p == "Cross#1"]
    # hangup leaves busy from inside dialling; ring enters line at its non-initial
    # ringing; answer goes back into busy's dialling; both enters p at l2 and r2
    assert [s for _, s in top] == ["busy", "idle", "line", "busy", "idle", "p"]
    assert ("Cross#1/line.line", "ringing") in [(p, s) for _, p, s in v]
    assert [s for t, p, s in v if t == 0.7 and p != "Cross#1"] == \
        ["left", "l2", "right", "r2"]
    # the targetless transition counts without leaving dialling (busy's onentry ran
    # once until answer re-entered it)
    assert writes(tmp_path, hp, "Cross", events, "ticks") == [(0.1, 1), (0.2, 2)]
    assert writes(tmp_path, hp, "Cross", events, "entries") == [(0.0, 1), (0.5, 2)]


def test_shallow_and_deep_history(tmp_path: Path) -> None:
    hp = convert(tmp_path, "history.scxml")
    assert "-> resume shallow work on back_shallow.*" in hp.read_text()
    v = visits(tmp_path, hp, "History", ["next@0.1", "next@0.2", "call@0.3", "back_deep@0.4",
                                         "call@0.5", "back_shallow@0.6", "call@0.7",
                                         "back_deep@0.8"])
    after = {t: [s for tt, _, s in v if tt == t] for t in (0.4, 0.6, 0.8)}
    assert after[0.4] == ["work", "b", "b2"]  # deep: down to b2
    assert after[0.6] == ["work", "b", "b1"]  # shallow: b, which starts at b1
    assert after[0.8] == ["work", "b", "b1"]  # deep: the configuration left at 0.7


def test_completion_of_a_compound_and_of_a_parallel_state(tmp_path: Path) -> None:
    hp = convert(tmp_path, "done.scxml")
    v = visits(tmp_path, hp, "Done", ["go@0.1", "l@0.4", "r@0.6"])
    top = [(t, s) for t, p, s in v if p == "Done#1"]
    # done.state.task once step2 (final) is entered; done.state.both once both
    # regions are final -- each seen one tick after the final state was entered
    assert top == [(0.0, "task"), (pytest.approx(0.2), "both"), (pytest.approx(0.7), "end")]
    v = visits(tmp_path, hp, "Done", ["go@0.1", "l@0.4"])
    assert "end" not in entered(v)  # one region done is not enough


def test_event_data_in_and_dotted_events(tmp_path: Path) -> None:
    hp = convert(tmp_path, "data.scxml")
    events = ["call@0.1", "report@0.4", "sum@0.6"]
    # the raised call.ring carries {caller: "bob"}; `call` also matches call.* events
    assert writes(tmp_path, hp, "Data", events, "who") == [(pytest.approx(0.2), "bob")]
    # In('ringing') in the other region; namelist data then <content> data
    v = visits(tmp_path, hp, "Data", events)
    assert ("noticed" in entered(v))
    assert writes(tmp_path, hp, "Data", events, "total") == [(pytest.approx(0.5), 2),
                                                            (pytest.approx(0.7), 22)]


def test_inner_transition_wins_over_the_outer_one(tmp_path: Path, capsys) -> None:
    doc = tmp_path / "conflict.scxml"
    doc.write_text('<scxml xmlns="http://www.w3.org/2005/07/scxml" version="1.0" '
                   'name="Conflict">\n<state id="outer">\n<state id="inner">\n'
                   '<transition event="e" target="inner2"/>\n</state>\n<state id="inner2"/>\n'
                   '<transition event="e" target="away"/>\n</state>\n<state id="away"/>\n'
                   "</scxml>\n")
    out = tmp_path / "conflict.hpts"
    assert main(["import-scxml", str(doc), "-o", str(out)]) == 0
    v = visits(tmp_path, out, "Conflict", ["e@0.1", "e@0.2"])
    # SCXML: the first e is taken by inner (the descendant), the second by outer
    assert entered(v) == ["outer", "inner", "inner2", "away"]


def test_targeting_a_parallel_child_from_inside_re_enters_the_parallel(tmp_path: Path) -> None:
    doc = tmp_path / "rt.scxml"
    doc.write_text(
        '<scxml xmlns="http://www.w3.org/2005/07/scxml" version="1.0" name="Rt">\n'
        '<parallel id="p">\n'
        '<state id="c"><state id="c1"><transition event="e" target="c2"/></state>'
        '<state id="c2"><transition event="reset" target="c"/></state></state>\n'
        '<state id="d"><state id="d1"><transition event="f" target="d2"/></state>'
        '<state id="d2"/></state>\n</parallel>\n</scxml>\n')
    out = tmp_path / "rt.hpts"
    assert main(["import-scxml", str(doc), "-o", str(out)]) == 0
    v = visits(tmp_path, out, "Rt", ["e@0.1", "f@0.2", "reset@0.3"], duration=0.5)
    # SCXML: the transition's domain is above the parallel state (c's parent is not
    # compound): p is exited and re-entered, d back at d1 too
    assert [s for t, _, s in v if t == pytest.approx(0.3)] == ["p", "c", "c1", "d", "d1"]
