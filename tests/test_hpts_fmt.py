"""``hpts fmt``: one layout, comments kept, meaning kept, idempotent -- on every
behaviour file of the repository and on a deliberately messy one."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hpts.cli import main
from hpts.fmt import format_source, meaning

ROOT = Path(__file__).resolve().parents[1]
# every behaviour file of the project -- not the fuzzer's findings (hostile inputs
# kept as regression cases, refused by the compiler on purpose)
LIBRARY = sorted(p for p in ROOT.glob("**/*.hpts") if ".venv" not in p.parts
                 and "node_modules" not in p.parts and "findings" not in p.parts)

MESSY = '''

# header comment
import   "x.hpts"
machine   Walker( body ,route:list,speed : number=1.0 )   # the walker
  resources legs,vision
  priority 2.0 if alarm else 0.5+speed/2
  var alarm=false
  var walk =none
  var xs = [ 1,-2 , 3 ]



      # a comment before Go, deeper than it
  initial   state Go uses legs for 1s..5s   every 500ms
     on enter:walk=follow( body,route , speed=speed*2 )  ;emit started( len(route) )to walk
     on exit:
          stop walk
          xs=xs+[-1]
     -> Stop on timeout
     -> Go when not(walk.done)and -speed < 0 prefer 0.5 do:
          alarm = true
  # comment between states
  final state Stop
  state Long
     on enter: walk = follow(body,
                     route,   # inner comment
                 speed = 2)
     -> Stop when walk.done and \\
          alarm
'''

EXPECTED = '''# header comment
import "x.hpts"
machine Walker(body, route: list, speed: number = 1.0)    # the walker
    resources legs, vision
    priority 2.0 if alarm else 0.5 + speed / 2
    var alarm = false
    var walk = none
    var xs = [1, -2, 3]

    # a comment before Go, deeper than it
    initial state Go uses legs for 1s..5s every 500ms
        on enter: walk = follow(body, route, speed=speed * 2); emit started(len(route)) to walk
        on exit:
            stop walk
            xs = xs + [-1]
        -> Stop on timeout
        -> Go when not (walk.done) and -speed < 0 prefer 0.5 do:
            alarm = true
    # comment between states
    final state Stop
    state Long
        on enter: walk = follow(body,
                        route,   # inner comment
                    speed = 2)
        -> Stop when walk.done and \\
             alarm
'''


def comments(text: str) -> list[str]:
    return re.findall(r"#[^\n]*", re.sub(r'"([^"\\\n]|\\.)*"', '""', text))


def test_library_files_are_a_fixed_point_with_meaning_and_comments_kept() -> None:
    assert len(LIBRARY) >= 10
    for path in LIBRARY:
        text = path.read_text(encoding="utf-8")
        once, errors = format_source(text, str(path))
        assert not errors and once is not None, path
        assert meaning(once)[0] == meaning(text)[0], path
        assert comments(once) == comments(text), path
        twice, _ = format_source(once, str(path))
        assert twice == once, f"{path}: formatting twice changed it"
        starts = ("machine", "state", "initial", "final", "var", "->", "on ", "region")
        assert all((len(ln) - len(ln.lstrip(" "))) % 4 == 0 for ln in once.splitlines()
                   if ln.lstrip().startswith(starts)), path


def test_messy_file_gets_the_house_layout() -> None:
    out, errors = format_source(MESSY, "messy.hpts")
    assert errors == []
    assert out == EXPECTED
    assert format_source(out, "messy.hpts")[0] == out
    assert meaning(out)[0] == meaning(MESSY)[0]
    assert comments(out) == comments(MESSY)


def test_cli_rewrites_in_place_and_check_reports(tmp_path: Path, capsys) -> None:
    f = tmp_path / "w.hpts"
    f.write_text(MESSY)
    assert main(["fmt", "--check", str(f)]) == 1
    assert f"would reformat {f}" in capsys.readouterr().out
    assert f.read_text() == MESSY  # --check changes nothing
    assert main(["fmt", str(f)]) == 0
    assert f"reformatted {f}" in capsys.readouterr().out
    assert f.read_text() == EXPECTED
    assert main(["fmt", "--check", str(f)]) == 0
    assert "0 files would be reformatted, 1 unchanged" in capsys.readouterr().err


def test_syntax_error_leaves_the_file_alone(tmp_path: Path, capsys) -> None:
    f = tmp_path / "bad.hpts"
    bad = "machine M\n    initial state A\n        -> \n"
    f.write_text(bad)
    assert main(["fmt", str(f)]) == 1
    err = capsys.readouterr().err
    assert f"{f}:3:" in err and "not formatted" in err and "Traceback" not in err
    assert f.read_text() == bad
    assert main(["fmt", str(tmp_path / "missing.hpts")]) == 2


@pytest.mark.parametrize("src, want", [
    ("machine M\n\tvar x = 1\n", None),  # tabs are refused by the parser: not formatted
    ('machine M\n  var s = "a  #  b"   # c\n', 'machine M\n    var s = "a  #  b"   # c\n'),
    ("machine M\n  var x = -(1 - -2)\n", "machine M\n    var x = -(1 - -2)\n"),
    ("machine M\n  initial state A for ..2s\n    -> A on timeout\n",
     "machine M\n    initial state A for ..2s\n        -> A on timeout\n"),
    ("machine M\n  var h = none\n  initial state A\n    on enter: h.priority=2;emit stop to h\n",
     "machine M\n    var h = none\n    initial state A\n"
     "        on enter: h.priority = 2; emit stop to h\n"),
])
def test_small_cases(src: str, want: str | None) -> None:
    out, errors = format_source(src, "s.hpts")
    assert out == want
    assert bool(errors) == (want is None)


def test_stdin_to_stdout_for_editors() -> None:
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-m", "hpts", "fmt", "-"], input=MESSY, text=True,
                         capture_output=True, env=env, cwd=ROOT, timeout=60)
    assert out.returncode == 0 and out.stdout == EXPECTED
    out = subprocess.run([sys.executable, "-m", "hpts", "fmt", "-"], input="machine M\n  ->\n",
                         text=True, capture_output=True, env=env, cwd=ROOT, timeout=60)
    assert out.returncode == 1 and out.stdout == "machine M\n  ->\n"  # left as it was
    assert "<stdin>:2:" in out.stderr


def test_a_layout_that_changes_the_meaning_is_never_written(tmp_path: Path, capsys,
                                                            monkeypatch) -> None:
    import hpts.fmt

    # a stand-in for a formatter bug: the layout renames a state
    monkeypatch.setattr(hpts.fmt, "layout", lambda text: text.replace("A", "B"))
    f = tmp_path / "m.hpts"
    src = "machine M\n  initial state A\n"
    f.write_text(src)
    assert main(["fmt", str(f)]) == 70
    assert f.read_text() == src
    assert "internal error:" in capsys.readouterr().err


STATECHART = """\
events  ping,call.ring
machine M
  events a , b.c
  var m = {who:"bob" , "n":2}
  var x = 0
  initial state P
    region L
      initial state L1
        -> L2 on call.*  when in( R1 ) and not in(R2) and x in ( [1] )
      final state L2
    region R
      initial state R1
        -> internal on b.c do x = x+1 ; emit call.ring( {who : m.who} )
      final state R2
    -> Q on done( L )
    -> L2 , R2 on a
  state Q
    -> resume   shallow P keep on ping
"""
STATECHART_FORMATTED = """\
events ping, call.ring
machine M
    events a, b.c
    var m = {who: "bob", "n": 2}
    var x = 0
    initial state P
        region L
            initial state L1
                -> L2 on call.* when in(R1) and not in(R2) and x in ([1])
            final state L2
        region R
            initial state R1
                -> internal on b.c do x = x + 1; emit call.ring({who: m.who})
            final state R2
        -> Q on done(L)
        -> L2, R2 on a
    state Q
        -> resume shallow P keep on ping
"""


def test_statechart_syntax_maps_patterns_history_in() -> None:
    out, errors = format_source(STATECHART, "s.hpts")
    assert errors == [] and out == STATECHART_FORMATTED
    assert format_source(out, "s.hpts")[0] == out
    assert meaning(out)[0] == meaning(STATECHART)[0]
