"""``hpts check --host NAME|FILE.json`` (contract 1): primitive names, arity and
argument kinds, host events; the stub host offers the same primitives."""

from __future__ import annotations

from pathlib import Path

import pytest

from hpts.cli import main
from hpts.compiler import compile_source
from hpts.diagnostics import CompileError
from hpts.signatures import SignatureError, load_host, validate

HOST = str(Path(__file__).parent / "data" / "hosts" / "test_host.json")
LIBRARY = sorted(str(p) for p in (Path(__file__).resolve().parents[1] / "stories" /
                                  "behaviours").glob("*.hpts"))

BAD = """\
machine M(cam, who)
    events speak_start
    var h = none
    initial state A
        on enter: h = look_at(cam, who, "far")
        -> B on speek_start
    state B
        on enter: h = look_at(cam)
        -> C when h.done
    state C
        on enter: h = lok_at(cam, who); say(who, "hi", 3); say(who, text=1)
"""


def test_names_arity_kinds_and_events_are_checked(tmp_path: Path, capsys) -> None:
    f = tmp_path / "bad.hpts"
    f.write_text(BAD)
    assert main(["check", str(f), "--host", HOST]) == 1
    out = capsys.readouterr().out
    for line, col, text in [
        (5, 23, "look_at(): parameter 'distance' is a number, got a string"),
        (6, 17, "event 'speek_start' is listened to but not declared"),
        (6, 17, "did you mean 'speak_start'?"),
        (8, 23, "look_at() needs 'target'"),
        (11, 23, "unknown function 'lok_at' (did you mean 'look_at'?)"),
        (11, 41, "say() takes at most 2 arguments (3 given)"),
        (11, 60, "say(): parameter 'text' is a string, got a number"),
    ]:
        assert any(ln.startswith(f"{f}:{line}:{col}:") and text in ln
                   for ln in out.splitlines()), (line, col, text, out)


def test_without_host_any_call_passes(tmp_path: Path, capsys) -> None:
    f = tmp_path / "free.hpts"
    f.write_text("machine M\n    var h = none\n    initial state A\n"
                 "        on enter: h = anything(1, 2, 3)\n")
    assert main(["check", str(f)]) == 0


def test_host_events_count_as_declared() -> None:
    text = "machine M\n    events go\n    initial state A\n        -> B on speak_end\n    state B\n"
    with pytest.raises(CompileError):
        compile_source(text, "e.hpts")
    assert compile_source(text, "e.hpts", host=load_host(HOST))


def test_the_stub_host_offers_exactly_the_signatures(tmp_path: Path, capsys) -> None:
    f = tmp_path / "ok.hpts"
    f.write_text('machine M\n    var h = none\n    initial state A\n'
                 '        on enter: h = say("bob", "hi")\n        -> B when h.done\n'
                 '    state B\n')
    assert main(["run", str(f), "-m", "M", "-d", "3", "--host", HOST]) == 0
    assert "A -> B" in capsys.readouterr().out


def test_bad_host_specs_are_usage_errors(tmp_path: Path, capsys) -> None:
    f = tmp_path / "ok.hpts"
    f.write_text("machine M\n    initial state A\n")
    assert main(["check", str(f), "--host", "no_such_host"]) == 2
    assert "no such host" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text('{"primitives": [{"name": "x", "params": [{"name": "a", "kind": "colour"}]}]}')
    assert main(["check", str(f), "--host", str(bad)]) == 2
    assert "unknown kind 'colour'" in capsys.readouterr().err
    with pytest.raises(SignatureError):
        validate([1, 2])


def test_the_library_checks_against_the_director_host(capsys) -> None:
    assert main(["check", "--host", "director", *LIBRARY]) == 0
    assert "ok:" in capsys.readouterr().out


def test_a_literal_out_of_a_parameters_choices_is_an_error(tmp_path: Path, capsys) -> None:
    """The director declares enumerated parameters' ``choices`` (a shot size);
    ``hpts check --host director`` reports a literal out of them at the literal."""
    f = tmp_path / "film.hpts"
    f.write_text('machine Film(cam, who)\n    var s = none\n    initial state A\n'
                 '        on enter: s = shot(cam, who, "fulll", angle="eye")\n'
                 '        -> B after 1s\n    state B\n'
                 '        on enter: s = shot(cam, who, "full", angle="hihg")\n')
    assert main(["check", str(f), "--host", "director"]) == 1
    out = capsys.readouterr().out
    lines = f.read_text().splitlines()
    c4, c7 = lines[3].index('"fulll"') + 1, lines[6].index('"hihg"') + 1
    assert f"{f}:4:{c4}: shot(): unknown size 'fulll' (did you mean 'full'?); one of " \
        "extreme_close, close," in out, out
    assert f"{f}:7:{c7}: shot(): unknown angle 'hihg' (did you mean 'high'?)" in out, out
    f.write_text(f.read_text().replace("fulll", "full").replace("hihg", "high"))
    assert main(["check", str(f), "--host", "director"]) == 0
