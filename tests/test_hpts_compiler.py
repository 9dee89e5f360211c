"""The hpts compiler: imports, every semantic check (all errors reported at
once, each at its place), inherited resources, and `hpts check`'s back end."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest

from hpts.compiler import check_files, compile_files, compile_source
from hpts.diagnostics import CompileError

DATA = Path(__file__).parent / "data" / "hpts"
EXAMPLES = [DATA / "observe_paintings.hpts", DATA / "two_regions.hpts", DATA / "common.hpts"]


def errors_of(text: str, primitives: set[str] | None = None, filename: str = "c.hpts"):
    with pytest.raises(CompileError) as info:
        compile_source(text, filename, primitives=primitives)
    return info.value.messages()


def has(messages: list[str], line: int, col: int, fragment: str) -> bool:
    return any(m.startswith(f"c.hpts:{line}:{col}: ") and fragment in m for m in messages)


def machine(body: str, header: str = "machine M", extra: str = "") -> str:
    """A machine text: ``body`` lines are indented one level under the header."""
    return header + "\n" + "".join("    " + ln + "\n" for ln in body.splitlines()) + extra


# --------------------------------------------------------------------------
# Clean programs
# --------------------------------------------------------------------------


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples_compile_without_warnings(path: Path) -> None:
    program = compile_files([path])
    assert program.warnings == []
    assert program.files[0] == str(path)


def test_inherited_resources_of_the_examples() -> None:
    p = compile_files([DATA / "two_regions.hpts", DATA / "observe_paintings.hpts"])
    obs = p.machines["ObservePaintings"].body.states
    assert {n: set(s.inherited) for n, s in obs.items()} == {
        "Init": set(),
        "Observe": {"viewpoint"},
        "Pause": set(),
        "End": set(),
    }
    top = p.machines["Surveillance"].body.states
    assert set(top["Patrol"].inherited) == {"legs", "vision"}  # a composite holds its regions'
    assert set(top["Alert"].inherited) == {"vision"}
    assert set(top["Report"].inherited) == set()
    legs, eyes = top["Patrol"].regions
    assert set(legs.states["Walking"].inherited) == {"legs"}
    assert set(eyes.states["Blink"].inherited) == set()


def test_inherited_is_the_closure_over_resource_using_successors() -> None:
    text = machine(
        "resources r, s, t\n"
        "initial state A uses r\n    -> B\n"
        "state B uses s\n    -> C\n    -> B2\n"
        "state B2 uses t\n    -> B\n"
        "state C\n    -> D\n"
        "state D uses t\n    -> E\n"
        "final state E\n"
    )
    states = compile_source(text, "c.hpts").machines["M"].body.states
    got = {n: set(s.inherited) for n, s in states.items()}
    assert got == {
        "A": {"r", "s", "t"},  # A -> B -> B2 (a cycle of resource states)
        "B": {"s", "t"},
        "B2": {"s", "t"},
        "C": set(),  # a state that uses nothing ends the chain: one can wait there
        "D": {"t"},
        "E": set(),
    }


# --------------------------------------------------------------------------
# Every check, at its place
# --------------------------------------------------------------------------

# (text, needle, fragment): the error must be reported where ``needle`` starts
# (its first occurrence, or the one after the ``@`` marker's count: "needle@2")
CHECKS = [
    (
        machine("var i = 0\nvar i = 1\ninitial state A"),
        "i = 1",
        "'i' is already declared at c.hpts:2:9",
    ),
    (machine("initial state A\nstate A"), "A@2", "state 'A' is already defined at c.hpts:2:19"),
    (
        machine("initial state A") + machine("initial state B"),
        "M@2",
        "machine 'M' is already defined at c.hpts:1:9",
    ),
    (machine("var x = 1\ninitial state A\n    on enter: x = y + 1"), "y + 1", "unknown name 'y'"),
    (
        machine("var count = 1\ninitial state A\n    on enter: count = cuont"),
        "cuont",
        "unknown name 'cuont' (did you mean 'count'?)",
    ),
    (machine("initial state A\n    on enter: z = 1"), "z = 1", "unknown variable 'z'"),
    (
        machine("resources viewpoint\ninitial state A\n    -> A when free(view)"),
        "view)",
        "'view' is not a resource of machine 'M' (its resources: viewpoint)",
    ),
    (
        machine("resources viewpoint\ninitial state A\n    -> A when viewpoint"),
        "viewpoint@2",
        "is a resource: test it with free(viewpoint)",
    ),
    (
        machine("var h = none\ninitial state A\n    on enter: h = start Nobody()"),
        "h = start",
        "unknown machine 'Nobody'",
    ),
    (
        machine("initial state A\n    -> A when len(1, 2) > 0"),
        "len",
        "len() takes 1 argument (2 given)",
    ),
    (
        machine("initial state A\n    -> A when random(3) > 0"),
        "random",
        "random() takes 0 arguments (1 given)",
    ),
    (
        machine("initial state A\n    -> A when clamp(1, 2) > 0"),
        "clamp",
        "clamp() takes 3 arguments (2 given)",
    ),
    (machine("initial state A\n    -> A when max() > 0"), "max", "max() takes at least 1 argument"),
    (
        machine("initial state A\n    -> A when len(x=[1]) > 0"),
        "len",
        "len() takes no named arguments",
    ),
    (machine('var x = "a" - 1\ninitial state A'), "- 1", "'-' needs numbers, not a string"),
    (machine("var x = len(3)\ninitial state A"), "3)", "len() needs a list or a string"),
    (
        machine("initial state A", header="machine M(l: list = 3)"),
        "3)",
        "'l' is declared list but its default is a number",
    ),
    (
        machine('var n: number = 0\ninitial state A\n    on enter: n = "x"'),
        '"x"',
        "'n' is declared number but this assigns a string",
    ),
    (machine('var x = 1 < "a"\ninitial state A'), "<", "cannot compare a number and a string"),
    (machine("var x = 1 in 3\ninitial state A"), "in 3", "'in' needs a list or a string"),
    (machine('var x = "ab" + 1\ninitial state A'), "+", "cannot add a string and a number"),
    (machine('var x = [1]["a"]\ninitial state A'), '"a"', "an index must be a number"),
    (machine("var x = 3[0]\ninitial state A"), "[0]", "cannot index a number"),
    (machine('var x = "s".done\ninitial state A'), "done", "a string has no fields"),
    (machine('var x = -"s"\ninitial state A'), "-", "'-' needs a number"),
    (machine('priority "high"\ninitial state A'), '"high"', "a priority must be a number"),
    (machine("state A\n    -> B\nstate B"), "M", "machine 'M' has no initial state"),
    (
        machine("initial state A\ninitial state B"),
        "B",
        "machine 'M' has two initial states: 'A' and 'B'",
    ),
    (
        machine("initial state A\n    region r\n        state X"),
        "r\n",
        "region 'r' of state 'A' has no initial state",
    ),
    (machine("initial state A\n    -> Nowhere"), "Nowhere", "unknown state 'Nowhere'"),
    (machine("initial state A\n    -> Bee\nstate Be"), "Bee", "(did you mean 'Be'?)"),
    (
        machine("initial state A\n    region P\n        initial state X\n    region Q\n"
                "        initial state Y\n    -> A, X\nstate B"),
        "X@2",
        "targets 'A' and 'X': one is inside the other",
    ),
    (
        machine("initial state A\n    -> B, C\nstate B\nstate C"),
        "C",
        "are in the same region",
    ),
    (machine("initial state A\n    -> B on done\nstate B"), "->", "is not a composite"),
    (machine("initial state A\n    -> resume B\nstate B"), "resume", "not a composite state"),
    (machine("initial state A\n    -> B when in(Bb)\nstate B"), "in(", "unknown state 'Bb'"),
    (
        machine("initial state A\n    -> B\nfinal state B\n    -> A"),
        "-> A",
        "final state 'B' cannot have outgoing transitions",
    ),
    (machine("initial state A uses r\n    -> A"), "r\n", "'uses r': 'r' is not a resource"),
    (
        machine("resources v\ninitial state A\nadaptation for w state P"),
        "w ",
        "'adaptation for w': 'w' is not a resource",
    ),
    (
        machine("initial state A for ..2s\n    -> A when true"),
        "A ",
        "has a maximum duration but no '-> STATE on timeout' transition",
    ),
    (
        machine("initial state A\n    -> A on timeout"),
        "-> A",
        "'on timeout' but state 'A' has no maximum duration",
    ),
    (
        machine("initial state A\n    -> resume"),
        "resume",
        "'-> resume' is only allowed in an adaptation state",
    ),
    (machine("initial state A\n    -> A after 0"), "0", "'after' must be positive (got 0)"),
    (machine("initial state A\n    -> A after -2s"), "-2s", "'after' must be positive (got -2)"),
    (machine("initial state A every 0s\n    -> A"), "0s", "a period ('every') must be positive"),
    (
        machine("initial state A for 3s..2s\n    -> A on timeout"),
        "3s",
        "the minimum duration (3 s) is larger than the maximum (2 s)",
    ),
    (machine("initial state A\n    -> A prefer 1.5"), "1.5", "a preference is between 0 and 1"),
    (
        machine("initial state A\n    on enter: f(event)"),
        "event",
        "'event' (the triggering event's arguments) is only defined in a transition with 'on",
    ),
    (machine("initial state A\n    -> A when event"), "event", "only defined in a transition"),
    (machine("initial state A\n    -> A when M"), "M@2", "'M' is a machine: launch it with"),
    (
        machine("var x = 0\ninitial state A\n    on enter: x()"),
        "x()",
        "'x' is a variable, not a function",
    ),
    (
        machine(
            "initial state A\n    region r\n        initial state X\n    region r\n"
            "        initial state Y"
        ),
        "r@2",
        "state 'A' has two regions named 'r'",
    ),
    (
        machine("initial state A\n    initial state X\n    region r\n        initial state Y"),
        "X",
        "has both 'region' blocks and states written directly in it",
    ),
    (
        machine("var h = none\ninitial state A\n    on enter: stop 3"),
        "3",
        "'stop' needs a child or task handle, not a number",
    ),
    (machine("var len = 1\ninitial state A"), "len", "'len' is a built-in name"),
    (
        machine("initial state A\n    on enter: emit e to 3"),
        "3",
        "'emit e to' needs a child machine handle, not a number",
    ),
    (
        machine('initial state A\n    -> A on go do emit e to "x"'),
        '"x"',
        "'emit e to' needs a child machine handle, not a string",
    ),
    (
        machine(
            "resources r\ninitial state W uses r\nadaptation state Ad uses r\n"
            "    -> resume when free(r)"
        ),
        "Ad",
        "adaptation state 'Ad' uses r, the resource it is entered to give up: a machine "
        "holding r could never be preempted",
    ),
    (
        machine(
            "resources r, s\ninitial state W uses r, s\nadaptation for s state Ps\n"
            "    region q\n        initial state Hold uses s\n    -> resume when free(s)"
        ),
        "Ps",
        "adaptation state 'Ps' uses s, the resource it is entered to give up",
    ),
    (
        machine("resources v\nvar v = 1\ninitial state A"),
        "v = 1",
        "'v' is both a resource and a variable",
    ),
]


def locate(text: str, needle: str) -> tuple[int, int]:
    """Line and column (1-based) of a needle in the text; ``needle@n`` = the nth one.
    Occurrences are counted as whole words when the needle is a word."""
    nth = 1
    if "@" in needle:
        needle, n = needle.rsplit("@", 1)
        nth = int(n)
    pattern = re.escape(needle)
    if re.fullmatch(r"\w+", needle):
        pattern = rf"\b{pattern}\b"
    elif re.match(r"\w", needle):
        pattern = rf"\b{pattern}"
    pos = [m.start() for m in re.finditer(pattern, text)][nth - 1]
    line = text.count("\n", 0, pos) + 1
    return line, pos - (text.rfind("\n", 0, pos) + 1) + 1


@pytest.mark.parametrize("text, needle, fragment", CHECKS, ids=[c[2][:40] for c in CHECKS])
def test_each_check_is_reported_at_its_place(text, needle, fragment) -> None:
    messages = errors_of(text)
    line, col = locate(text, needle)
    assert has(messages, line, col, fragment), (line, col, messages)


def test_all_errors_are_reported_at_once() -> None:
    text = machine(
        "resources viewpoint\n"
        "var i: number = 0\n"
        "initial state A uses view\n"  # line 4: unknown resource
        '    on enter: x = 1; i = "a"\n'  # line 5: unknown var, wrong type
        "    -> B when shot.done after -1 prefer 2\n"  # line 6: 3 errors, B unknown
        "    -> resume\n"  # line 7: resume outside adaptation
        "final state E\n"
        "    -> A\n"
    )  # line 9: final with a transition
    messages = errors_of(text)
    lines = [int(m.split(":")[1]) for m in messages]
    assert lines == sorted(lines)  # sorted by place
    expected = [
        (4, "'view' is not a resource"),
        (5, "unknown variable 'x'"),
        (5, "declared number but this assigns a string"),
        (6, "unknown state 'B'"),
        (6, "unknown name 'shot'"),
        (6, "'after' must be positive"),
        (6, "a preference is between 0 and 1"),
        (7, "'-> resume' is only allowed"),
        (9, "final state 'E' cannot have"),
    ]
    for line, fragment in expected:
        assert any(m.startswith(f"c.hpts:{line}:") and fragment in m for m in messages), (
            line,
            fragment,
            messages,
        )
    assert any("warning: state 'E' is unreachable" in m for m in messages)


def test_start_arguments_are_checked_against_the_child() -> None:
    child = (
        "machine Child(a, b = 2)\n    input speed = 1\n    output seen = 0\n    initial state S\n"
    )
    parent = machine(
        "var h = none\n"
        "initial state A\n"
        "    on enter: h = start Child(1, 2, 3)\n"  # line 4
        "    during: h = start Child(b=1)\n"  # line 5: a missing
        "    on exit: h = start Child(1, c=2)\n"  # line 6: no parameter c
        "    -> A when h.sen > 0 do h.sped = 2\n"  # line 7: typos on the handle
        "    -> A when h.seen > 0 and h.done do h.speed = 2; h.priority = 3\n",  # fine
        header="machine P",
    )
    text = child + parent
    messages = errors_of(text)
    for needle, fragment in (
        ("3)", "machine 'Child' takes 2 arguments (3 given)"),
        ("h = start Child(b", "missing argument 'a' for machine 'Child'"),
        ("2)\n@2", "machine 'Child' has no parameter 'c'"),
        ("sen ", "machine 'Child' has no output 'sen'"),
        ("sped", "machine 'Child' has no input 'sped'"),
    ):
        assert has(messages, *locate(text, needle), fragment), (needle, messages)
    assert any("(did you mean 'speed'?)" in m for m in messages)
    assert len(messages) == 5, messages  # the last transition is correct


def test_primitives_none_accepts_any_call_a_set_refuses_unknown_ones() -> None:
    text = machine("var s = none\ninitial state A\n    on enter: s = lok_at(1); print(s)")
    assert compile_source(text, "c.hpts").machines["M"]  # None: any call may be a primitive
    compile_source(text, "c.hpts", primitives={"lok_at", "print"})
    messages = errors_of(text, primitives={"look_at", "print"})
    line, col = locate(text, "lok_at")
    assert messages == [f"c.hpts:{line}:{col}: unknown function 'lok_at' (did you mean 'look_at'?)"]


def test_builtins_and_predicates_are_always_known() -> None:
    text = machine(
        "resources v\nvar x = 0\ninitial state A\n"
        "    on enter: x = clamp(uniform(0, 1), 0, 1) + len([1]) + round(1.5, 0)\n"
        "    -> A when free(v) and not wanted(v) and contains([1], x)"
    )
    compile_source(text, "c.hpts", primitives=set())


def test_unreachable_state_is_a_warning_not_an_error() -> None:
    text = machine("initial state A\nstate Lonely\nadaptation state P\n    -> resume")
    program = compile_source(text, "c.hpts")
    assert [w.headline() for w in program.warnings] == [
        "c.hpts:3:11: warning: state 'Lonely' is unreachable: no transition leads to it"
    ]
    # an adaptation state is entered by the scheduler: never "unreachable"


# --------------------------------------------------------------------------
# Files and imports
# --------------------------------------------------------------------------


def write(root: Path, rel: str, text: str | bytes) -> Path:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


LEAF = "machine {name}\n    initial state A\n"


def test_imports_relative_to_the_importing_file_each_file_once(tmp_path: Path) -> None:
    write(tmp_path, "lib/common.hpts", LEAF.format(name="Common"))
    write(tmp_path, "lib/a.hpts", 'import "common.hpts"\n' + LEAF.format(name="A"))
    write(tmp_path, "lib/sub/b.hpts", 'import "../common.hpts"\n' + LEAF.format(name="B"))
    root = write(
        tmp_path,
        "main.hpts",
        'import "lib/a.hpts"\nimport "lib/sub/b.hpts"\n' + LEAF.format(name="Main"),
    )
    program = compile_files([root])
    assert sorted(program.machines) == ["A", "B", "Common", "Main"]
    names = [Path(f).name for f in program.files]
    assert names == ["main.hpts", "a.hpts", "common.hpts", "b.hpts"]  # common read once
    assert set(program.sources) == set(program.files)


def test_import_errors_point_at_the_import(tmp_path: Path) -> None:
    write(tmp_path, "outside.hpts", LEAF.format(name="Out"))
    absolute = tmp_path / "outside.hpts"
    root = write(
        tmp_path,
        "room/main.hpts",
        'import "missing.hpts"\nimport "../outside.hpts"\n'
        f'import "{absolute}"\n' + LEAF.format(name="Main"),
    )
    with pytest.raises(CompileError) as info:
        compile_files([root])
    messages = info.value.messages()
    assert len(messages) == 3
    assert re.match(r".*main\.hpts:1:8: cannot read '.*missing\.hpts'", messages[0])
    assert re.match(r".*main\.hpts:2:8: import '\.\./outside\.hpts' leaves the folder", messages[1])
    assert re.match(r".*main\.hpts:3:8: import '/.*outside\.hpts' leaves the folder", messages[2])
    assert "Out" not in str(info.value)  # the outside file was never read


def test_import_cycle_is_reported(tmp_path: Path) -> None:
    write(tmp_path, "b.hpts", 'import "a.hpts"\n' + LEAF.format(name="B"))
    root = write(tmp_path, "a.hpts", 'import "b.hpts"\n' + LEAF.format(name="A"))
    with pytest.raises(CompileError) as info:
        compile_files([root])
    (message,) = info.value.messages()
    assert re.match(r".*b\.hpts:1:8: import cycle: .*a\.hpts -> .*b\.hpts -> .*a\.hpts", message)


def test_unreadable_and_non_utf8_files_are_clean_errors(tmp_path: Path) -> None:
    bad = write(tmp_path, "bad.hpts", b"machine M\n    initial state \xff\xfe\n")
    with pytest.raises(CompileError) as info:
        compile_files([bad])
    assert info.value.messages() == [f"{bad}:2:19: '{bad}' is not UTF-8 text (byte 0xff at line 2)"]
    with pytest.raises(CompileError) as info:
        compile_files([tmp_path / "nope.hpts"])
    assert "cannot read" in info.value.messages()[0]
    with pytest.raises(CompileError):
        compile_files([tmp_path])  # a folder


def test_syntax_errors_in_several_files_are_all_reported(tmp_path: Path) -> None:
    write(tmp_path, "b.hpts", "machine B\n    initial state\n")
    root = write(
        tmp_path, "a.hpts", 'import "b.hpts"\nmachine A\n    initial state A\n        -> \n'
    )
    with pytest.raises(CompileError) as info:
        compile_files([root])
    files = sorted(Path(d.loc.file).name for d in info.value.diagnostics)
    assert files == ["a.hpts", "b.hpts"]


def test_check_files_prints_report_and_returns_status(tmp_path: Path) -> None:
    good = write(tmp_path, "good.hpts", LEAF.format(name="G") + "    state Lonely\n")
    out = io.StringIO()
    assert check_files([good], out) == 0
    assert "warning: state 'Lonely' is unreachable" in out.getvalue()
    assert out.getvalue().rstrip().endswith("ok: 1 machine in 1 file, 1 warning")
    bad = write(tmp_path, "bad.hpts", "machine B\n    initial state A\n        -> C\n")
    out = io.StringIO()
    assert check_files([bad], out) == 1
    text = out.getvalue()
    assert f"{bad}:3:12: unknown state 'C'\n            -> C\n" in text
    assert text.rstrip().endswith("1 error, 0 warnings")


def test_a_handle_that_may_hold_a_task_is_not_checked_as_a_child() -> None:
    text = "machine Child\n    initial state S\n" + machine(
        "var h = none\ninitial state A\n"
        "    on enter: h = start Child()\n"
        "    on exit: h = look_at(1)\n"
        "    -> A when h.impossible",
        header="machine P",
    )
    assert compile_source(text, "c.hpts").machines["P"]


def test_duplicate_state_in_a_sub_region_is_reported_at_the_later_one() -> None:
    text = machine("initial state A\n    initial state X\n    -> X2\nstate X2\nstate X")
    messages = [m for m in errors_of(text) if "already defined" in m]
    (line, col), (l1, c1) = locate(text, "X@2"), locate(text, "X")
    assert messages == [
        f"c.hpts:{line}:{col}: state 'X' is already defined at c.hpts:{l1}:{c1} "
        "(state names are unique within a machine)"
    ]


def test_non_utf8_byte_column_counts_characters(tmp_path: Path) -> None:
    bad = write(tmp_path, "accents.hpts", 'machine M\n    var s = "é'.encode() + b'\xe8"\n')
    with pytest.raises(CompileError) as info:
        compile_files([bad])
    assert info.value.messages()[0].startswith(f"{bad}:2:15: ")  # after 'é', one character


def test_check_files_checks_each_file_as_its_own_program(tmp_path: Path) -> None:
    # two unrelated files may both define `Main`; a shared broken import is reported once
    write(tmp_path, "lib.hpts", "machine Lib\n    initial state A\n        -> Nowhere\n")
    a = write(tmp_path, "a.hpts", 'import "lib.hpts"\n' + LEAF.format(name="Main"))
    b = write(tmp_path, "b.hpts", 'import "lib.hpts"\n' + LEAF.format(name="Main"))
    out = io.StringIO()
    assert check_files([a, b], out) == 1
    text = out.getvalue()
    assert text.count("unknown state 'Nowhere'") == 1
    assert "already defined" not in text
    assert text.rstrip().endswith("1 error, 0 warnings")
    ok = write(tmp_path, "c.hpts", LEAF.format(name="Main"))
    out = io.StringIO()
    assert check_files([ok, write(tmp_path, "d.hpts", LEAF.format(name="Main"))], out) == 0
    assert out.getvalue().strip() == "ok: 2 machines in 2 files"


def test_an_adaptation_state_may_keep_the_resources_it_is_not_entered_for() -> None:
    # `adaptation for b` keeps a; a generic adaptation may use r when an `adaptation
    # for r` of the region handles the loss of r
    compile_source(machine(
        "resources a, b\ninitial state W uses a, b\n"
        "adaptation for a state PA\n    -> resume when free(a)\n"
        "adaptation for b state PB uses a\n    -> resume when free(b)"), "c.hpts")
    compile_source(machine(
        "resources r, s\ninitial state W uses r, s\n"
        "adaptation for r state PR\n    -> resume when free(r)\n"
        "adaptation state Any uses r\n    -> resume when free(s)"), "c.hpts")


def _nested(depth: int) -> str:
    """A machine whose innermost state is ``depth`` regions deep and calls ``look``."""
    lines = ["machine Deep", "    var x = none", "    initial state S"]
    ind = " " * 8
    for i in range(depth):
        lines += [f"{ind}region R{i}", f"{ind}    initial state S{i}"]
        ind += " " * 8
    lines += [f"{ind}on enter: x = look(1)", f"{ind}-> T after 0.1s", f"{ind[:-4]}state T"]
    return "\n".join(lines) + "\n"


def test_states_nest_at_most_64_regions_deep_and_such_a_machine_runs() -> None:
    from hpts.compiler import MAX_STATE_DEPTH
    from hpts.runtime import Runtime
    from hpts.stubhost import StubHost

    assert MAX_STATE_DEPTH == 64
    rt = Runtime(compile_source(_nested(64), "deep.hpts"), StubHost())
    h = rt.launch("Deep")
    rt.run(0.2)
    conf = h.configuration()
    assert len(conf) == 65 and list(conf.values())[-1] == "T"  # innermost moved on
    text = _nested(65)
    with pytest.raises(CompileError) as info:
        compile_source(text, "deep.hpts")
    (msg,) = info.value.messages()
    line = text.splitlines().index(" " * (8 + 8 * 64) + "region R64") + 1
    assert msg.startswith(f"deep.hpts:{line}:")
    assert "states nested too deeply (more than 64 levels of regions)" in msg


def test_hundreds_of_nested_regions_are_a_clean_error_everywhere(tmp_path: Path) -> None:
    # `check` used to accept 250 levels and `run` then died of RecursionError
    from hpts.cli import main

    src = tmp_path / "deep.hpts"
    src.write_text(_nested(250))
    out = io.StringIO()
    assert check_files([src], out) == 1
    assert "states nested too deeply" in out.getvalue()
    assert main(["run", str(src), "--machine", "Deep", "--duration", "0.1", "-q"]) == 1


def test_primitive_names_walks_any_depth_without_recursion() -> None:
    # the runtime collects the primitives a machine calls; 300 levels of regions (the
    # parser accepts them; the compiler refuses them later) must not hit the stack limit
    from hpts.expr import primitive_names
    from hpts.parser import parse_source

    pf = parse_source(_nested(300), "deep.hpts")
    (mach,) = pf.machines
    assert primitive_names(mach) == {"look"}
