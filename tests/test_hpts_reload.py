"""Hot reload: a behaviour file edited while it runs is recompiled and swapped
at a tick boundary, states and variables kept by name; a broken edit keeps the
old version running and reports the diagnostics."""

from __future__ import annotations

import os
from pathlib import Path

from hpts.compiler import compile_files
from hpts.host import Host
from hpts.reload import Watcher
from hpts.runtime import Runtime
from hpts.trace import TraceMemory

V1 = """\
machine Loop
    var n = 0
    initial state A
        during: n = n + 1
        -> B on flip
    state B
        -> A on flip
"""

V2 = """\
machine Loop
    var n = 0
    var bonus = 100
    initial state A
        during: n = n + 1
        -> C on flip
    state B
        during: n = n + 10
        -> A on flip
    state C
"""

V3_NO_B = """\
machine Loop
    var n = 0
    initial state A
        -> A2 on flip
    state A2
"""

BROKEN = """\
machine Loop
    var n = 0
    initial state A
        -> Missing on flip
"""


def write(path: Path, text: str) -> None:
    before = path.stat().st_mtime_ns if path.exists() else 0
    path.write_text(text)
    os.utime(path, ns=(before + 10**9, before + 10**9))  # a visible change of mtime


def start(tmp_path: Path):
    f = tmp_path / "loop.hpts"
    write(f, V1)
    program = compile_files([str(f)])
    mem = TraceMemory()
    rt = Runtime(program, Host(), listeners=[mem])
    h = rt.launch("Loop", {})
    return f, rt, h, Watcher([str(f)], program), mem


def test_swap_keeps_state_and_variables_by_name(tmp_path: Path) -> None:
    f, rt, h, w, mem = start(tmp_path)
    rt.post("flip")
    rt.run(0.2)  # A -> B at t=0, then 4 more ticks in B (no during in V1's B)
    assert h.state == "B"
    n = h.vars["n"]
    assert w.poll(rt) is None  # nothing changed yet
    write(f, V2)
    res = w.poll(rt)
    assert res is not None and res.ok and res.changed == [str(f)]
    assert h.state == "B"  # kept by name
    assert h.vars["n"] == n and h.vars["bonus"] == 100  # kept, and the new var's default
    rt.step()
    assert h.vars["n"] == n + 10  # the new definition of B runs
    rt.post("flip")
    rt.run(0.08)
    rt.post("flip")
    rt.run(0.08)
    assert h.state == "C"  # A's new transition
    assert [r["reload"] for r in mem.records if "reload" in r] == ["ok"]


def test_a_state_that_disappeared_falls_back_to_the_initial_state(tmp_path: Path) -> None:
    f, rt, h, w, _ = start(tmp_path)
    rt.post("flip")
    rt.run(0.1)
    assert h.state == "B"
    write(f, V3_NO_B)
    res = w.poll(rt)
    assert res.ok and h.state == "A"
    assert any("state B is gone; entered A" in n for n in res.notes)


def test_a_broken_edit_keeps_the_old_version_running(tmp_path: Path) -> None:
    f, rt, h, w, _ = start(tmp_path)
    write(f, BROKEN)
    res = w.poll(rt)
    assert res is not None and not res.ok
    assert "loop.hpts:4:" in res.report and "Missing" in res.report
    assert w.poll(rt) is None  # reported once, not every tick
    rt.post("flip")
    rt.run(0.1)
    assert h.state == "B"  # the old machine still runs
    write(f, V2)  # fixed: now it swaps
    assert w.poll(rt).ok


def test_touch_without_change_does_not_reload(tmp_path: Path) -> None:
    f, rt, h, w, _ = start(tmp_path)
    write(f, V1)  # same bytes, new mtime
    assert w.poll(rt) is None


def test_cli_run_watch_flag_runs(tmp_path: Path, capsys) -> None:
    from hpts.cli import main

    f = tmp_path / "loop.hpts"
    write(f, V1)
    assert main(["run", str(f), "--machine", "Loop", "--duration", "0.4", "--watch",
                 "--event", "flip@0.2"]) == 0
    assert "Loop#1: A -> B  (on flip)" in capsys.readouterr().out


COMP1 = """\
machine Walk
    initial state Go
        region legs
            initial state L1
                -> L2 on step
            state L2
        region eyes
            initial state E1
                -> E2 on look
            state E2
"""

COMP2 = """\
machine Walk
    initial state Go
        region legs
            initial state L1
                -> L2 on step
            state L2
                -> L3 on step
            state L3
        region eyes
            initial state E0
            state E9
"""


def test_regions_of_a_composite_keep_their_states_by_name(tmp_path: Path) -> None:
    f = tmp_path / "walk.hpts"
    write(f, COMP1)
    program = compile_files([str(f)])
    rt = Runtime(program, Host())
    h = rt.launch("Walk", {})
    w = Watcher([str(f)], program)
    rt.post("step")
    rt.post("look")
    rt.step()
    assert h.configuration() == {"": "Go", "Go.legs": "L2", "Go.eyes": "E2"}
    write(f, COMP2)
    res = w.poll(rt)
    assert res.ok
    # legs keeps L2 (still exists); eyes lost E2 and restarts at its initial state
    assert h.configuration() == {"": "Go", "Go.legs": "L2", "Go.eyes": "E0"}
    assert any("state E2 is gone; entered E0" in n for n in res.notes)
    rt.post("step")
    rt.step()
    assert h.configuration()["Go.legs"] == "L3"


PAUSE1 = """\
machine Film
    resources R
    initial state Start
        -> Shot1
    state Shot1 uses R
        -> Shot2 on next
    state Shot2 uses R
    adaptation state Pause
        -> resume when free(R)

machine Boss
    resources R
    priority 5
    initial state Off
        -> On on take
    state On uses R
        -> Off on leave
"""


def test_a_machine_paused_during_a_reload_still_resumes_the_state_it_left(
        tmp_path: Path) -> None:
    f = tmp_path / "film.hpts"
    write(f, PAUSE1)
    program = compile_files([str(f)])
    rt = Runtime(program, Host())
    film = rt.launch("Film", {})
    rt.launch("Boss", {})
    w = Watcher([str(f)], program)
    rt.step()
    rt.post("next")
    rt.step()
    rt.post("take")
    rt.step()
    assert film.state == "Pause"
    write(f, PAUSE1.replace("-> Shot2 on next", "-> Shot2 on next2"))
    assert w.poll(rt).ok
    rt.post("leave")
    rt.run(0.12)
    assert film.state == "Shot2"
