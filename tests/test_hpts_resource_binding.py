"""Resource bindings per launched instance (``Runtime.launch(..., resources=...)``):
one behaviour file, written with ``uses vision``, gives every agent its own eyes."""

from __future__ import annotations

import textwrap

import pytest

from hpts.compiler import compile_source
from hpts.expr import HptsRuntimeError
from hpts.runtime import Runtime
from hpts.trace import TraceMemory

GAZE = """\
machine Gaze
    resources vision
    initial state Idle
        -> Look
    state Look uses vision
    adaptation state Pause
        -> resume when free(vision)

machine Probe
    resources vision
    var was_free = none
    initial state Ask
        during: was_free = free(vision)

machine Person
    var g = none
    initial state Run
        on enter: g = start Gaze()
"""


def program(src: str = GAZE):
    return compile_source(textwrap.dedent(src), "gaze.hpts")


def state(h) -> str:
    return h.state


def test_two_actors_hold_their_own_vision_at_the_same_time():
    rt = Runtime(program())
    sara = rt.launch("Gaze", resources={"vision": "sara.vision"})
    jean = rt.launch("Gaze", resources={"vision": "jean.vision"})
    rt.run(0.2)
    assert (state(sara), state(jean)) == ("Look", "Look")
    assert {r: h.name for r, h in rt.holders.items()} == {
        "sara.vision": sara.name, "jean.vision": jean.name}
    assert "vision" not in rt.holders  # the written name is nobody's resource


def test_within_one_actor_two_behaviours_compete_for_its_vision():
    rt = Runtime(program())
    weak = rt.launch("Gaze", priority=1.0, resources={"vision": "sara.vision"})
    other = rt.launch("Gaze", priority=1.0, resources={"vision": "jean.vision"})
    rt.run(0.2)
    strong = rt.launch("Gaze", priority=2.0, resources={"vision": "sara.vision"})
    rt.run(0.2)
    # the stronger one took sara's eyes; the weaker waits in its adaptation state;
    # jean, who has nothing to do with it, kept looking
    assert rt.holders["sara.vision"].name == strong.name
    assert (state(strong), state(weak), state(other)) == ("Look", "Pause", "Look")
    rt.stop(strong)
    rt.run(0.2)
    assert state(weak) == "Look" and rt.holders["sara.vision"].name == weak.name


def test_free_asks_about_the_bound_resource():
    rt = Runtime(program())
    rt.launch("Gaze", priority=2.0, resources={"vision": "sara.vision"})
    rt.run(0.1)
    mine = rt.launch("Probe", priority=1.0, resources={"vision": "sara.vision"})
    elsewhere = rt.launch("Probe", priority=1.0, resources={"vision": "jean.vision"})
    rt.run(0.1)
    assert mine.vars["was_free"] is False  # a stronger machine holds sara's eyes
    assert elsewhere.vars["was_free"] is True  # jean's are free


def test_started_children_inherit_their_parents_bindings():
    mem = TraceMemory()
    rt = Runtime(program(), listeners=[mem])
    rt.launch("Person", resources={"vision": "sara.vision"})
    rt.launch("Person", resources={"vision": "jean.vision"})
    rt.run(0.2)
    holders = {r: h.name.split("#")[0] for r, h in rt.holders.items()}
    assert holders == {"sara.vision": "Gaze", "jean.vision": "Gaze"}
    parents = {h.parent.name for h in rt.holders.values()}
    assert len(parents) == 2  # each Person's own child
    launches = [r for r in mem.records if "launch" in r and r["machine_type"] == "Gaze"]
    assert [r["resources"] for r in launches] == [{"vision": "sara.vision"},
                                                  {"vision": "jean.vision"}]


def test_without_bindings_the_written_names_compete_as_before():
    rt = Runtime(program())
    a = rt.launch("Gaze", priority=1.0)
    rt.run(0.1)
    b = rt.launch("Gaze", priority=2.0)
    rt.run(0.2)
    assert rt.holders["vision"].name == b.name and state(a) == "Pause"


def test_bad_bindings_are_clear_errors():
    rt = Runtime(program())
    with pytest.raises(HptsRuntimeError, match="resources must map resource names"):
        rt.launch("Gaze", resources={"vision": 3})
    with pytest.raises(HptsRuntimeError, match="resources must map resource names"):
        rt.launch("Gaze", resources=["vision"])
    two = program("""\
        machine Both
            resources eyes, hands
            initial state S uses eyes, hands
        """)
    rt = Runtime(two)
    with pytest.raises(HptsRuntimeError, match=r"eyes and hands are both bound to 'x'"):
        rt.launch("Both", resources={"eyes": "x", "hands": "x"})
    rt.launch("Both", resources={"eyes": "x"})  # distinct after binding: fine
    assert set(rt.holders) == {"x", "hands"}


def test_a_hot_reload_keeps_each_instances_bindings():
    mem = TraceMemory()
    rt = Runtime(program(), listeners=[mem])
    sara = rt.launch("Gaze", resources={"vision": "sara.vision"})
    jean = rt.launch("Gaze", resources={"vision": "jean.vision"})
    rt.run(0.2)
    notes = rt.swap_program(program(GAZE.replace("    state Look uses vision\n",
                                                 "    state Look uses vision\n"
                                                 "        -> Idle on reset\n")))
    assert notes == []
    assert {r: h.name for r, h in rt.holders.items()} == {
        "sara.vision": sara.name, "jean.vision": jean.name}
    rt.post("reset")
    rt.run(0.2)  # the new transition runs, each on its own resource
    for h in (sara, jean):
        assert any(r["from"] == "Look" and r["to"] == "Idle" and "reset" in r["why"]
                   for r in mem.states(h.name)), mem.states(h.name)
    assert (state(sara), state(jean)) == ("Look", "Look")
    assert set(rt.holders) == {"sara.vision", "jean.vision"}
