"""hpts.analysis: which parameters of a machine reach a host primitive's parameter of a
kind -- directly, as an element, through the machine's variables (declarations,
assignments anywhere, chains), through the machines it starts and their inputs -- and
which string literals do.  The kinds are opaque labels of the host (here a painter's
``colour`` and ``shape``): hpts knows nothing of cameras."""

from __future__ import annotations

from pathlib import Path

from hpts.analysis import NameFlow, machine_name_params
from hpts.compiler import compile_files

#: a made-up host: paint(colour, amount), draw(shape, colour), wait(s) (no kind)
PRIMS = {"paint": [("brush", "colour"), ("amount", None)],
         "draw": [("outline", "shape"), ("fill", "colour")],
         "wait": [("seconds", None)]}


def program(tmp_path: Path, text: str):
    f = tmp_path / "m.hpts"
    f.write_text(text, encoding="utf-8")
    return compile_files([f])


def test_direct_and_element_uses(tmp_path):
    prog = program(tmp_path, """\
machine M(c, shapes: list, n: number = 1.0, unused = "x")
    initial state A
        on enter: paint(c, n); draw(shapes[0], c); wait(n)
""")
    assert machine_name_params(prog, "M", PRIMS) == {"c": {"colour"}, "shapes": {"shape"}}
    assert machine_name_params(prog, "Nope", PRIMS) == {}


def test_values_through_variables(tmp_path):
    """A declaration's default, an assignment in any action (a transition's, a
    state's exit), chains of aliases, both branches of ``if else``, a list built and
    indexed, a list concatenation, ``choice``: the kinds reach the parameters."""
    prog = program(tmp_path, """\
machine M(a, b, shapes: list, c1, c2, pool: list, extra, d, e)
    var first = shapes[0]
    var t = none
    var u = none
    var w = none
    var l = []
    var k = none
    var z = none
    initial state A
        on enter: paint(t); draw(first, w)
        on exit: k = choice(pool)
        -> B do t = u; z = [c1] + l
    state B
        on enter: u = a if b == 1 else c2; w = [extra, c1][1]; paint(k); draw(z[0])
        -> A do l = l + [d]
    final state C
        on enter: paint(none); paint(str(e)); paint("x" + e)
""")
    got = machine_name_params(prog, "M", PRIMS)
    assert got == {"a": {"colour"}, "c2": {"colour"}, "shapes": {"shape"},
                   "extra": {"colour"}, "c1": {"colour", "shape"}, "pool": {"colour"},
                   "d": {"shape"}}
    # b is only compared; e only ever made into another value (not followed)
    assert "b" not in got and "e" not in got


def test_a_variable_assigned_from_several_parameters_passes_every_kind(tmp_path):
    prog = program(tmp_path, """\
machine M(x, y)
    var v = x
    initial state A
        on enter: paint(v)
        -> B do v = y
    state B
        on enter: draw(v)
""")
    assert machine_name_params(prog, "M", PRIMS) == {"x": {"colour", "shape"},
                                                      "y": {"colour", "shape"}}


def test_through_started_machines_their_inputs_and_recursion(tmp_path):
    """A child started twice (or by two machines) gives its kinds to each start; a
    value written to a child's input (``h.fill = x``) reaches what the input does;
    a child's output read by the parent needs what the parent does with it
    (``k.state`` is no output: nothing); machines starting each other reach the
    fixpoint."""
    prog = program(tmp_path, """\
machine Child(p, q = "none")
    input fill: string = ""
    var mine = none
    initial state A
        on enter: mine = q; draw(p, fill); paint(mine)

machine Other(r)
    var h = none
    initial state A
        on enter: h = start Child(r)

machine Echo(e)
    output current = e
    initial state A

machine Top(a, b, c, f, g2)
    var h = none
    var g = none
    var k = none
    var seen = none
    initial state A
        on enter: h = start Child(a); g = start Other(b); h.fill = f; k = start Echo(g2)
        during: seen = k.current; draw(seen); paint(k.state)
        -> B
    state B
        on enter: h = start Child(c, q=c)

machine Ping(x)
    var h = none
    initial state A
        on enter: h = start Pong(x)

machine Pong(y)
    var h = none
    initial state A
        on enter: h = start Ping(y); paint(y)
""")
    flow = NameFlow(prog, PRIMS)
    assert flow.params("Child") == {"p": {"shape"}, "q": {"colour"}}
    assert flow.params("Other") == {"r": {"shape"}}
    assert flow.params("Top") == {"a": {"shape"}, "b": {"shape"}, "c": {"shape", "colour"},
                                  "f": {"colour"}, "g2": {"shape"}}
    assert flow.params("Echo") == {"e": {"shape"}}  # read back through its output
    assert flow.params("Ping") == {"x": {"colour"}} == {"x": flow.params("Pong")["y"]}


def test_string_literals_reaching_a_kind(tmp_path):
    """Literals written as a primitive's argument, as a started machine's argument,
    as a child's input, or as a default of a parameter no start gives -- in the
    launched machine and the machines it may start, not in others."""
    prog = program(tmp_path, """\
machine Child(p, q = "teal")
    input fill: string = "placeholder"
    initial state A
        on enter: draw(p, fill); paint(q)

machine Top(a = "red")
    var h = none
    var v = "not followed"
    initial state A
        on enter: paint(a); paint(v); h = start Child("circle"); h.fill = "blue"
        -> B
    state B
        on enter: draw("square" if a == "red" else ["star"][0], "gre" + "en"); wait("1")

machine Elsewhere
    initial state A
        on enter: paint("purple")
""")
    flow = NameFlow(prog, PRIMS)
    got = [(x.machine, x.loc.line, x.value, set(x.kinds), x.param)
           for x in flow.literals("Top")]
    assert got == [
        ("Child", 1, "teal", {"colour"}, "q"),
        ("Top", 6, "red", {"colour"}, "a"),
        ("Top", 10, "circle", {"shape"}, None),
        ("Top", 10, "blue", {"colour"}, None),
        ("Top", 13, "square", {"shape"}, None),
        ("Top", 13, "star", {"shape"}, None),
    ]
    lit = flow.literals("Top")[2]
    assert str(lit.loc).endswith(f"m.hpts:10:{lit.loc.col}") and lit.loc.col > 1
    assert [x.value for x in flow.literals("Elsewhere")] == ["purple"]
    # a child's default given by every start of it is not used
    prog = program(tmp_path, """\
machine Child(p, q = "teal")
    initial state A
        on enter: draw(p, q)

machine Top
    var h = none
    initial state A
        on enter: h = start Child("circle", "red")
""")
    assert [x.value for x in NameFlow(prog, PRIMS).literals("Top")] == ["circle", "red"]


def test_event_arguments_and_direct_uses(tmp_path):
    """An event's argument (``emit mark(x, "c")``) needs what its receivers (``on
    mark``, ``on mark.*``) do with ``event[i]``; ``must`` keeps only the kinds of the
    names written at the call (a variable holding several values may lead each to
    another use: ``arg`` below is a colour for one event, a shape for the other)."""
    prog = program(tmp_path, """\
machine Sender(a, b, c)
    initial state A
        on enter: emit mark(a, "teal"); emit mark.big(b); emit other(c); paint(c)

machine Receiver(r)
    var arg = none
    var cue = ""
    initial state A
        -> B on mark do arg = event[1]; cue = "paint"
        -> B on shape do arg = event[0]; cue = "draw"
        -> A on mark.* do r = event[0]
    state B
        -> C when cue == "paint"
        -> D when cue == "draw"
    state C
        on enter: paint(arg); draw(r)
    state D
        on enter: draw(arg, r)
""")
    flow = NameFlow(prog, PRIMS)
    assert flow.params("Sender") == {"a": {"shape", "colour"}, "b": {"shape", "colour"},
                                     "c": {"colour"}}
    assert flow.must("Sender") == {"c": {"colour"}} and flow.must("Nope") == {}
    assert flow.must("Receiver") == {"r": {"shape", "colour"}} == flow.params("Receiver")
    (teal,) = flow.literals("Sender")
    assert (teal.value, set(teal.kinds), set(teal.must)) == ("teal", {"colour", "shape"},
                                                               set())
