"""The hpts grammar and parser: every construct of LANGUAGE.md parses into the
model an author expects, with locations; syntax errors read as sentences."""

from __future__ import annotations

import dataclasses
import re
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hpts.compiler import compile_source
from hpts.diagnostics import CompileError
from hpts.model import (
    RESUME,
    Assign,
    Binary,
    Call,
    Cond,
    Control,
    Do,
    Emit,
    Field,
    Index,
    ListExpr,
    Literal,
    Name,
    Start,
    Unary,
)
from hpts.parser import parse_source
from hpts.pretty import format_action, format_expr

DATA = Path(__file__).parent / "data" / "hpts"
OBSERVE = DATA / "observe_paintings.hpts"
TWO_REGIONS = DATA / "two_regions.hpts"


def where(path: Path, needle: str, nth: int = 0) -> tuple[int, int]:
    """(line, col) of the nth occurrence of ``needle`` in the file, counted here
    independently of the parser."""
    lines = path.read_text().splitlines()
    hits = [(i + 1, ln.index(needle) + 1) for i, ln in enumerate(lines) if needle in ln]
    return hits[nth]


def strip(x: object) -> object:
    """A model tree without locations, for structural comparison."""
    if dataclasses.is_dataclass(x):
        return (type(x).__name__,) + tuple(
            (f.name, strip(getattr(x, f.name))) for f in dataclasses.fields(x) if f.name != "loc"
        )
    if isinstance(x, list):
        return [strip(i) for i in x]
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items()}
    return x


def machine_of(text: str, name: str | None = None, filename: str = "t.hpts"):
    program = compile_source(text, filename)
    return program.machines[name] if name else next(iter(program.machines.values()))


def expr_of(src: str):
    """Parse one expression (as a variable default) and return its AST."""
    pf = parse_source(f"machine M\n    var x = {src}\n    initial state A\n", "e.hpts")
    assert not pf.diagnostics, [d.headline() for d in pf.diagnostics]
    return pf.machines[0].vars[0].default


def syntax_error(text: str, filename: str = "s.hpts") -> CompileError:
    with pytest.raises(CompileError) as info:
        compile_source(text, filename)
    return info.value


# --------------------------------------------------------------------------
# The thesis Fig 4.4 example, in detail
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def observe():
    return compile_source(OBSERVE.read_text(), str(OBSERVE))


def test_observe_header_params_declarations(observe) -> None:
    m = observe.machines["ObservePaintings"]
    assert [(p.name, p.type) for p in m.params] == [
        ("camera", None),
        ("paintings", "list"),
        ("distance", "number"),
    ]
    assert m.params[2].default == Literal(loc=m.params[2].default.loc, value=2.0)
    assert m.params[0].default is None
    assert m.resources == ["viewpoint"]
    assert format_expr(m.priority) == "1.0 + 0.1 * i"
    assert [(v.name, v.type, v.default.value) for v in m.inputs] == [("hurry", "bool", False)]
    assert [(v.name, v.type, v.default.value) for v in m.outputs] == [("current", "string", "")]
    assert [(v.name, v.default.value) for v in m.vars] == [("i", 0), ("shot", None)]
    assert isinstance(m.vars[0].default.value, int)  # indices stay integers
    assert (m.loc.line, m.loc.col) == where(OBSERVE, "ObservePaintings(")


def test_observe_states_flags_durations(observe) -> None:
    body = observe.machines["ObservePaintings"].body
    assert list(body.states) == ["Init", "Observe", "Pause", "End"]  # source order
    assert body.initial == "Init"
    init, obs, pause, end = body.states.values()
    assert init.initial and not init.final
    assert end.final and not end.transitions
    assert pause.adaptation and pause.adaptation_for == []
    assert obs.uses == ["viewpoint"]
    assert (obs.min_duration.value, obs.max_duration.value, obs.every.value) == (2.0, 10.0, 0.5)
    assert (obs.loc.line, obs.loc.col) == where(OBSERVE, "Observe uses")
    assert [format_action(a) for a in obs.entry] == [
        "shot = look_at(camera, paintings[i], distance)"
    ]
    assert [format_action(a) for a in obs.during] == ["current = paintings[i]"]
    assert isinstance(obs.exit[0], Control) and obs.exit[0].verb == "stop"


def test_observe_transitions_fields(observe) -> None:
    body = observe.machines["ObservePaintings"].body
    obs = body.states["Observe"]
    t1, t2, t3 = obs.transitions
    assert (t1.source, t1.target) == ("Observe", "Observe")
    assert format_expr(t1.guard) == "shot.done and i < len(paintings) - 1"
    assert [format_action(a) for a in t1.actions] == ["i = i + 1"]
    assert (t2.target, format_expr(t2.guard), t2.actions) == (
        "End",
        "shot.done or shot.impossible",
        [],
    )
    assert t3.timeout and t3.guard is None and t3.event is None
    assert format_action(t3.actions[0]) == "i = (i + 1) % len(paintings)"
    assert all(t.preference is None and t.after is None for t in obs.transitions)
    assert (t2.loc.line, t2.loc.col) == where(OBSERVE, "-> End")
    back = body.states["Pause"].transitions[0]
    assert back.target == RESUME
    assert strip(back.guard) == strip(Call(None, "free", [Name(None, "viewpoint")]))
    assert body.states["Init"].transitions[0].target == "Observe"


def test_observe_import_is_read(observe) -> None:
    assert observe.files == [str(OBSERVE), str(DATA / "common.hpts")]
    assert "Hold" in observe.machines
    hold = observe.machines["Hold"].body.states["Holding"]
    assert hold.min_duration is None and format_expr(hold.max_duration) == "seconds"
    assert hold.every.value == 0.25


# --------------------------------------------------------------------------
# Composite states, regions, every action form
# --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def surveillance():
    return compile_source(TWO_REGIONS.read_text(), str(TWO_REGIONS)).machines["Surveillance"]


def test_two_regions_composite(surveillance) -> None:
    m = surveillance
    assert m.resources == ["vision", "legs"]
    assert format_expr(m.priority) == "2.0 if alarm else 0.5 + confidence / 2"
    assert isinstance(m.priority, Cond)
    patrol = m.body.states["Patrol"]
    assert [r.name for r in patrol.regions] == ["legs", "eyes"]
    legs, eyes = patrol.regions
    assert (legs.initial, eyes.initial) == ("Walking", "Scanning")
    assert list(eyes.states) == ["Scanning", "Fixating", "Blink"]
    resting = legs.states["Resting"]
    assert resting.uninterruptible and resting.uses == ["legs"]
    assert (resting.min_duration.value, resting.max_duration.value) == (1.0, 3.0)
    assert eyes.states["Scanning"].every.value == pytest.approx(0.5)  # 500ms
    blink = eyes.states["Blink"]
    assert blink.adaptation and blink.adaptation_for == ["vision"]
    assert [t.target for t in patrol.transitions] == ["Alert"]
    line, col = where(TWO_REGIONS, "region legs")
    assert (legs.loc.line, legs.loc.col) == (line, col + len("region "))


def test_two_regions_actions_blocks_kwargs_emit_start(surveillance) -> None:
    patrol = surveillance.body.states["Patrol"]
    walk, emit = patrol.entry  # an indented block of actions
    assert isinstance(walk, Assign) and isinstance(walk.value, Call)
    assert walk.value.func == "follow" and walk.value.kwargs["speed"].value == 1.2
    assert isinstance(emit, Emit) and emit.event == "patrol_started"
    assert format_expr(emit.args[0]) == "len(route)" and format_expr(emit.to) == "hold"
    assert [format_action(a) for a in patrol.exit] == ["stop walk", "stop gaze"]
    alarm, start = patrol.transitions[0].actions
    assert patrol.transitions[0].event == "intruder"
    assert isinstance(start, Start)
    assert (start.var, start.machine, start.args) == ("hold", "Hold", [])
    assert start.kwargs["seconds"].value == 2 and start.priority.value == 3
    fix = patrol.regions[1].states["Fixating"]
    block = fix.transitions[0]  # `do:` followed by an indented block
    assert block.timeout and [format_action(a) for a in block.actions] == [
        "seen = seen + [k]",
        "k = k + 1",
    ]
    scan = patrol.regions[1].states["Scanning"].transitions[0]
    assert scan.event == "glimpse"
    assert format_expr(scan.guard) == "event[0] not in seen and confidence >= 0.5"
    assert isinstance(scan.guard.left, Unary) and scan.guard.left.operand.op == "in"
    walking = patrol.regions[0].states["Walking"].transitions[1]
    assert walking.after.value == 30.0 and walking.preference.value == 0.3


def test_single_region_shorthand_and_all_action_kinds() -> None:
    text = (
        "machine Child(a, b = 2)\n"
        "    input speed = 1\n"
        "    initial state S\n"
        "        -> T on go\n"
        "    final state T\n"
        "machine Parent\n"
        "    var h = none\n"
        "    var n = 0\n"
        "    initial state Busy\n"
        "        initial state One\n"
        "            on enter: h = start Child(1, b=3) priority 2; h.speed = 4\n"
        "            on exit:\n"
        "                suspend h\n"
        "                resume h\n"
        "                emit hello\n"
        '                emit bye(1, "x") to h\n'
        "                start Child(0)\n"
        '                log(n, level="info")\n'
        "                h.priority = n + 1\n"
        "            -> Two after 1.5min\n"
        "        state Two\n"
        "            -> One when not h.done\n"
        '        -> Done when h.state == "T"\n'
        "    final state Done\n"
    )
    m = machine_of(text, "Parent")
    busy = m.body.states["Busy"]
    assert [r.name for r in busy.regions] == ["Busy"]  # the single-region shorthand
    assert busy.regions[0].initial == "One"
    one = busy.regions[0].states["One"]
    start, assign = one.entry
    assert isinstance(start, Start) and start.var == "h" and start.priority.value == 2
    assert start.args[0].value == 1 and start.kwargs["b"].value == 3
    assert isinstance(assign.target, Field) and assign.target.name == "speed"
    kinds = [type(a).__name__ for a in one.exit]
    assert kinds == ["Control", "Control", "Emit", "Emit", "Start", "Do", "Assign"]
    assert [a.verb for a in one.exit[:2]] == ["suspend", "resume"]
    assert one.exit[4].var is None
    assert isinstance(one.exit[5], Do) and one.exit[5].expr.kwargs["level"].value == "info"
    assert one.transitions[0].after.value == 90.0


# --------------------------------------------------------------------------
# Expressions
# --------------------------------------------------------------------------


def test_every_expression_kind() -> None:
    e = expr_of('[1, 2.5, "s", true, false, none, -x, not y, a[0], h.done, f(1, k=2)]')
    assert isinstance(e, ListExpr)
    kinds = [type(i).__name__ for i in e.items]
    assert kinds == ["Literal"] * 6 + ["Unary", "Unary", "Index", "Field", "Call"]
    assert [i.value for i in e.items[:6]] == [1, 2.5, "s", True, False, None]


def test_operator_precedence() -> None:
    e = expr_of("a or b and not c == d + e * -f")
    assert isinstance(e, Binary) and e.op == "or"
    right = e.right
    assert right.op == "and" and isinstance(right.right, Unary) and right.right.op == "not"
    eq = right.right.operand
    assert eq.op == "==" and eq.right.op == "+" and eq.right.right.op == "*"
    assert isinstance(eq.right.right.right, Unary) and eq.right.right.right.op == "-"
    left_assoc = expr_of("10 - 3 - 2")
    assert left_assoc.left.op == "-" and left_assoc.right.value == 2
    cond = expr_of("1 if a else 2 if b else 3")
    assert isinstance(cond.otherwise, Cond)


def test_durations_become_seconds() -> None:
    for text, seconds in (("2s", 2.0), ("500ms", 0.5), ("1.5min", 90.0), ("0.25s", 0.25), ("3", 3)):
        assert expr_of(text).value == pytest.approx(seconds), text
    m = machine_of(
        "machine M\n    initial state A for ..5s\n        -> B on timeout\n    state B for 1s..\n"
    )
    a, b = m.body.states.values()
    assert (a.min_duration, a.max_duration.value) == (None, 5.0)
    assert (b.min_duration.value, b.max_duration) == (1.0, None)


@pytest.mark.parametrize(
    "src",
    [
        "(a + b) * c",
        "a - (b - c)",
        "a - b - c",
        "not (a and b)",
        "-(x + 1)",
        "a / (b * c)",
        "(1 if a else 2) if b else 3",
        "1 if a else 2 if b else 3",
        "[1, 2][0]",
        "x not in [1]",
        '"say \\"hi\\"\\n"',
        "f(a, speed=2)",
        "(a < b) == c",
        "h.done and not h.impossible",
        "-2",
        "a % -2",
        "not not a",
        "(a or b) and c",
    ],
)
def test_format_expr_round_trips(src: str) -> None:
    e = expr_of(src)
    assert format_expr(e) == src
    assert strip(expr_of(format_expr(e))) == strip(e)


NAMES = ["a", "b", "x", "speed", "paintings", "h"]
L0 = None


def _lit(v):
    return Literal(L0, v)


_leaves = st.one_of(
    st.integers(-(10**6), 10**6).map(_lit),
    st.floats(-1e9, 1e9, allow_nan=False, allow_infinity=False).map(_lit),
    st.text(
        st.characters(
            codec="utf-8", categories=["L", "N", "P", "Zs"], include_characters='\n\t"\\'
        ),
        max_size=6,
    ).map(_lit),
    st.sampled_from([True, False, None]).map(_lit),
    st.sampled_from(NAMES).map(lambda n: Name(L0, n)),
)


def _extend(sub):
    ops = ["+", "-", "*", "/", "%", "==", "!=", "<", "<=", ">", ">=", "and", "or", "in"]
    return st.one_of(
        st.builds(lambda o, a, b: Binary(L0, o, a, b), st.sampled_from(ops), sub, sub),
        st.builds(lambda a: Unary(L0, "not", a), sub),
        st.builds(
            lambda a: Unary(L0, "-", a),
            sub.filter(
                lambda e: (
                    not (
                        isinstance(e, Literal)
                        and isinstance(e.value, int | float)
                        and not isinstance(e.value, bool)
                        and e.value >= 0
                    )
                )
            ),
        ),
        st.builds(lambda t, a, b: Cond(L0, t, a, b), sub, sub, sub),
        st.builds(lambda a, i: Index(L0, a, i), sub, sub),
        st.builds(lambda a, f: Field(L0, a, f), sub, st.sampled_from(["done", "priority", "x"])),
        st.builds(
            lambda f, args, kw: Call(L0, f, args, kw),
            st.sampled_from(["f", "look_at"]),
            st.lists(sub, max_size=3),
            st.dictionaries(st.sampled_from(["speed", "k"]), sub, max_size=2),
        ),
        st.lists(sub, max_size=3).map(lambda items: ListExpr(L0, items)),
    )


expressions = st.recursive(_leaves, _extend, max_leaves=12)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(expressions)
def test_format_expr_round_trips_any_tree(e) -> None:
    """Whatever the tree, the printed text parses back to the same tree (graph
    labels and messages show exactly what the runtime evaluates)."""
    assert strip(expr_of(format_expr(e))) == strip(e)


def test_expressions_of_example_files_round_trip(observe, surveillance) -> None:
    machines = [*observe.machines.values(), surveillance]
    seen = 0
    for m in machines:
        exprs = [m.priority] + [v.default for v in [*m.params, *m.vars, *m.outputs]]
        todo = [m.body]
        while todo:
            r = todo.pop()
            for s in r.states.values():
                todo.extend(s.regions)
                for t in s.transitions:
                    exprs += [t.guard, t.after, t.preference]
        for e in exprs:
            if e is not None:
                assert strip(expr_of(format_expr(e))) == strip(e)
                seen += 1
    assert seen > 20


def test_keywords_are_names_where_only_a_name_fits() -> None:
    m = machine_of(
        "machine M\n    var h = none\n    var state = 1\n    initial state A\n"
        "        on enter: h.priority = state; emit timeout\n        -> A on stop\n"
    )
    a = m.body.states["A"]
    assert a.entry[0].target.name == "priority" and a.entry[1].event == "timeout"
    assert a.transitions[0].event == "stop"


def test_layout_crlf_comments_no_final_newline() -> None:
    text = (
        "# header comment\r\n\r\nmachine M   # trailing\r\n        # odd comment indent\r\n"
        "    initial state A\r\n\r\n        -> B   # to B\r\n    final state B"
    )
    m = machine_of(text)
    assert list(m.body.states) == ["A", "B"] and m.body.states["A"].transitions[0].target == "B"
    assert (m.body.states["B"].loc.line, m.body.states["B"].loc.col) == (8, 17)


def test_expression_may_span_lines_inside_brackets() -> None:
    m = machine_of("machine M\n    var l = [1,\n             2,\n  3]\n    initial state A\n")
    assert [i.value for i in m.vars[0].default.items] == [1, 2, 3]


# --------------------------------------------------------------------------
# Syntax errors, in words
# --------------------------------------------------------------------------

HEAD = "machine M\n    initial state A\n"


@pytest.mark.parametrize(
    "text, line, col, message",
    [
        (HEAD + "        ->\n", 3, 11, "expected a state name or 'resume' after '->'"),
        (HEAD + "        -> B when\n", 3, 18, "expected an expression after 'when'"),
        (HEAD + "            -> B\n   state C\n", 4, 4, "matches no enclosing block"),
        (
            "machine M\n    initial state A\n        -> A\n            -> A\n",
            4,
            13,
            "unexpected indentation",
        ),
        ("  machine M\n", 1, 3, "unexpected indentation"),
        ("machine M\n\tinitial state A\n", 2, 1, "tab in indentation"),
        (HEAD + "        on enter:\n        -> A\n", 4, 9, "expected actions after ':'"),
        (
            "machine M\n    initial state A for 2sec..3s\n",
            2,
            25,
            "'2sec' is not a number nor a duration",
        ),
        ("machine M\n    var x = 'a'\n", 2, 13, "double quotes"),
        ('machine M\n    var x = "abc\n', 2, 13, "unterminated string"),
        ("machine M\n    var x = (1 +\n    initial state A\n", 2, 13, "'(' is never closed"),
        (HEAD + "        -> A when a b\n", 3, 21, "two names in a row"),
        ("machine M\n    var x = a < b < c\n", 2, 19, "comparisons cannot be chained"),
        (HEAD + "        -> A when x = 1\n", 3, 21, "to compare two values write '=='"),
        ("machine M\n    var x = a && b\n", 2, 15, "write 'and'"),
        ("machine\n", 1, 8, "expected a machine name after 'machine'"),
        ("machine M\n    state\n", 2, 10, "expected a state name after 'state'"),
        (HEAD + "        -> A on\n", 3, 16,
         "expected an event name, 'done' or 'timeout' after 'on'"),
        (HEAD + "        on enter: a + b = 3\n", 3, 21, "only a variable"),
        (HEAD + "        on enter: 3\n", 3, 19, "this line does nothing"),
        (HEAD + "        -> A on x on y\n", 3, 22, "'on' is written twice"),
        (HEAD + "        -> A on x on timeout\n", 3, 19, "at most one 'on'"),
        ("machine M\n    initial initial state A\n", 2, 13, "'initial' is written twice"),
        ("machine M\n    var x: float = 1\n    initial state A\n", 2, 12, "unknown type 'float'"),
        (HEAD + "        on enter: f(a=1, 2)\n", 3, 26, "positional argument cannot follow"),
        ("machine M\n    priority {1}\n", 2, 15, "expected a name, '}' or a string after '{'"),
        ("machine M:\n    initial state A\n", 1, 10, "no ':' needed"),
        (HEAD + "        -> A if x\n", 3, 14, "a transition's guard is written 'when'"),
        (HEAD + "    region r\n", 3, 5, "a 'region' belongs inside a composite state"),
        (HEAD + "    -> A\n", 3, 5, "a transition belongs to a state"),
        (HEAD + "        emit go\n", 3, 9, "actions go after 'on enter:', 'during:', 'on exit:'"),
        ("state A\n", 1, 1, "only 'machine' and 'import' start a line at the top level"),
        ("machine M\n    var = 3\n", 2, 9, "expected a variable name after 'var'"),
        ("machine M\n    initial state A for 2s-6s\n", 2, 30, "a duration range is written"),
        (
            "machine M\n    initial state A\n        on entry: f()\n",
            3,
            12,
            "expected 'enter' or 'exit' after 'on', found 'entry'",
        ),
    ],
)
def test_syntax_errors_are_sentences_at_the_right_place(text, line, col, message) -> None:
    err = syntax_error(text)
    heads = err.messages()
    assert any(h.startswith(f"s.hpts:{line}:{col}: ") and message in h for h in heads), heads
    for h in heads:
        assert not re.search(r"\b_?[A-Z]{2,}(_[A-Z]+)*\b", h.split(": ", 1)[1]), h  # no token names


def test_error_report_shows_line_and_caret() -> None:
    err = syntax_error(HEAD + "        -> B when\n")
    report = str(err).splitlines()
    assert report[0] == "s.hpts:3:18: expected an expression after 'when', found end of line"
    assert report[1] == "            -> B when"
    assert report[2] == "    " + " " * 17 + "^"
    assert "Traceback" not in str(err)


def test_a_two_hundred_line_file_compiles_fast() -> None:
    """CPU time (other load does not count): 200 lines compile in under 30 ms,
    i.e. faster than 6 700 lines/s; the fast parser does it at about 20 000
    lines/s (10 ms; 107 ms with Lark alone before it)."""
    src = OBSERVE.read_text().replace('import "common.hpts"\n', "")
    parts, n = [], 0
    while sum(p.count("\n") for p in parts) < 200:
        parts.append(src.replace("ObservePaintings", f"Observe{n}"))
        n += 1
    text = "".join(parts)
    compile_source(text, "big.hpts")  # warm: the grammar is analysed once per process
    best = float("inf")
    for _ in range(5):  # CPU time of this process: other load on the machine does not count
        t0 = time.process_time()
        program = compile_source(text, "big.hpts")
        best = min(best, time.process_time() - t0)
    assert len(program.machines) == n
    assert best < 0.030, f"{best * 1000:.1f} ms for {text.count(chr(10))} lines"
