"""The safe expression language: values, built-ins, errors with locations, and
no way into Python objects."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from hpts import expr as ex
from hpts import model as m
from hpts.compiler import compile_source
from hpts.expr import HptsRuntimeError, Record
from hpts.host import Host
from hpts.runtime import Runtime


class Secret:
    password = "hunter2"

    def __repr__(self) -> str:
        return "<Secret>"


def host() -> Host:
    h = Host()
    h.register("secret", lambda ctx: Secret())
    h.register("rec", lambda ctx, **kw: Record(kw))
    return h


def value(expression: str, seed: int = 0, **params):
    """Evaluate ``expression`` in a machine entry action; params are parameters."""
    plist = ", ".join(params)
    src = textwrap.dedent(f"""
        machine E({plist})
            var out = none
            initial state S
                on enter: out = {expression}
        """)
    rt = Runtime(compile_source(src, "e.hpts"), host(), seed=seed)
    return rt.launch("E", params).vars["out"]


@pytest.mark.parametrize("text, expected", [
    ("1 + 2 * 3", 7),
    ("(1 + 2) * 3", 9),
    ("7 % 3 + 10 / 4", 3.5),
    ("-a + 1", -1),
    ('"ab" + "cd"', "abcd"),
    ("[1, 2] + [3]", [1, 2, 3]),
    ("a < 3 and not (a == 5)", True),
    ("false or a >= 2", True),
    ('"b" in ["a", "b"]', True),
    ("10 if a > 1 else 20", 10),
    ("xs[1] + xs[-1]", 60),
    ("len(xs) + min(xs) + max(3, 9)", 3 + 10 + 9),
    ("clamp(a * 10, 0, 5)", 5),
    ("round(2.567, 2)", 2.57),
    ("floor(2.7) + ceil(2.1)", 5),
    ("sqrt(16) + abs(-2)", 6.0),
    ('num("3.5") + num("2")', 5.5),
    ("str(true) + str(3.0)", "true3"),
    ('contains("camera", "me")', True),
    ("1 == true", False),  # numbers and booleans are never equal
])
def test_expression_values(text: str, expected) -> None:
    assert value(text, a=2, xs=[10, 20, 40]) == expected


def test_records_from_primitives_read_by_field() -> None:
    assert value('rec(x=3, name="cam").name') == "cam"


def test_random_draws_come_from_the_seeded_generator() -> None:
    a = [value("[random(), uniform(2, 3), choice([1, 2, 3, 4, 5, 6])]", seed=s) for s in (1, 1, 2)]
    assert a[0] == a[1] and a[0] != a[2]
    assert 0 <= a[0][0] < 1 and 2 <= a[0][1] <= 3 and a[0][2] in range(1, 7)


ERRORS = [
    ("a / b", "division by zero"),
    ("a % b", "division by zero"),
    ("xs[5]", "index 5 out of range for a list of length 3"),
    ("xs[s]", "index must be an integer, got a string"),
    ("s - a", "cannot subtract a string and a number"),
    ("s * 100000", "cannot multiply a string and a number"),
    ("a.done", "cannot read field .done of a (a number)"),
    ("secret().password", "cannot read field .password of secret() (a Secret)"),
    ("s.__class__", "cannot read field .__class__ of s (a string)"),
    ('rec(x=1).y', "has no field 'y'"),
    ("sqrt(a - 10)", "sqrt of a negative number"),
    ("choice(empty)", "choice() of an empty list"),
    ("a < s", "cannot compare a number < a string"),
    ('num("nan")', "not a finite number"),
    ("a * 1e308 * 10", "result is not a finite number"),
]


@pytest.mark.parametrize("text, message", ERRORS)
def test_runtime_errors_are_clean_and_located(text: str, message: str) -> None:
    with pytest.raises(HptsRuntimeError) as e:
        value(text, a=2, b=0, xs=[1, 2, 3], s="x", empty=[])
    assert message in str(e.value)
    assert re.match(r"e\.hpts:5:\d+: ", str(e.value)), str(e.value)


def test_host_failure_becomes_a_located_runtime_error() -> None:
    h = host()

    def broken(ctx):
        raise KeyError("boom")

    h.register("broken", broken)
    src = "machine E\n    var o = none\n    initial state S\n        on enter: o = broken()\n"
    rt = Runtime(compile_source(src, "e.hpts"), h)
    with pytest.raises(HptsRuntimeError, match=r"e\.hpts:4:\d+: primitive broken\(\) failed"):
        rt.launch("E", {})


def test_expr_text_renders_guards_back() -> None:
    L = m.Loc("x", 1, 1)
    e = m.Binary(L, "and", m.Field(L, m.Name(L, "shot"), "done"),
                 m.Binary(L, "<", m.Name(L, "i"), m.Binary(L, "-", m.Call(L, "len", [
                     m.Name(L, "ps")]), m.Literal(L, 1))))
    assert ex.expr_text(e) == "shot.done and i < len(ps) - 1"
    e2 = m.Binary(L, "*", m.Binary(L, "+", m.Name(L, "a"), m.Name(L, "b")), m.Literal(L, 2.0))
    assert ex.expr_text(e2) == "(a + b) * 2"


def test_unknown_names_are_refused_when_compiling() -> None:
    L = m.Loc("x", 3, 7)
    with pytest.raises(HptsRuntimeError, match=r"x:3:7: unknown name 'os'"):
        ex.compile_expr(m.Field(L, m.Name(L, "os"), "system"), ex.Scope({"a"}))


def test_no_eval_or_exec_in_the_expression_engine() -> None:
    code = Path(ex.__file__).read_text()
    assert not re.search(r"\b(eval|exec|compile|__import__|getattr)\s*\(", code)


def test_record_is_read_only() -> None:
    r = Record({"a": 1})
    with pytest.raises(TypeError):
        r["a"] = 2  # type: ignore[index]
    with pytest.raises(AttributeError):
        r.a = 2  # type: ignore[attr-defined]
    assert r.hpts_field("a") == 1 and dict(r) == {"a": 1}


def test_primitive_results_become_behaviour_values() -> None:
    import numpy as np

    h = host()
    h.register("vec", lambda ctx: np.array([1.5, 2.5]))
    h.register("count", lambda ctx: np.int64(3))
    h.register("bad", lambda ctx: float("nan"))
    h.register("pair", lambda ctx: {"a": (1, 2)})
    src = ("machine E\n    var o = none\n    initial state S\n"
           "        on enter: o = [vec()[1] + count(), pair().a]\n"
           "        -> T when bad() > 0\n    state T\n")
    rt = Runtime(compile_source(src, "e.hpts"), h)
    hd = rt.launch("E", {})
    assert hd.vars["o"] == [5.5, [1, 2]]
    with pytest.raises(HptsRuntimeError, match=r"e\.hpts:5:\d+: primitive bad\(\) returned nan"):
        rt.step()
