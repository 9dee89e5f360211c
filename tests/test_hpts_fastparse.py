"""The fast parser (hpts.fastparse) against the reference, Lark's LALR parser
(hpts.lalr): on every behaviour file of the repository, on tricky snippets
where a keyword is a name, and on mutated files, both give the same models,
positions and messages -- and the fast parser never accepts a file Lark
refuses."""

from __future__ import annotations

import random
import re
import time
from pathlib import Path

import pytest

from hpts import builder, fastparse, parser
from hpts.compiler import compile_source

ROOT = Path(__file__).resolve().parents[1]
FILES = sorted(p for p in ROOT.glob("**/*.hpts") if ".venv" not in p.parts)


def _norm(x: object) -> object:
    """A comparable image of a parse result: every field, private positions
    (``_uses_locs``, ``_target_loc``...) and tokens' text, type and place."""
    if type(x) in builder.TOKEN_TYPES:
        return ("tok", str(x), x.type, x.line, x.column)  # type: ignore[attr-defined]
    if x is None or isinstance(x, str | int | float | bool):
        return (type(x).__name__, x)
    if isinstance(x, list | tuple):
        return (type(x).__name__, [_norm(v) for v in x], _norm(getattr(x, "locs", None)))
    if isinstance(x, set | frozenset):
        return ("set", sorted(map(repr, x)))
    if isinstance(x, dict):
        return ("dict", [(k, _norm(v)) for k, v in x.items()])
    return (type(x).__name__, [(k, _norm(v)) for k, v in sorted(vars(x).items())])


def _refuse(text: str, b: builder.Builder) -> list:
    raise fastparse.Refused


def both(text: str, monkeypatch) -> tuple[builder.ParsedFile, builder.ParsedFile]:
    """(what parse_source gives, what it gives with Lark alone)."""
    fast = parser.parse_source(text, "f.hpts")
    with monkeypatch.context() as m:
        m.setattr(fastparse, "parse", _refuse)
        slow = parser.parse_source(text, "f.hpts")
    return fast, slow


def taken(text: str) -> bool:
    """Does the fast parser accept ``text`` (else Lark reads it)?"""
    try:
        fastparse.parse(text if text.endswith("\n") else text + "\n", builder.Builder("f"))
    except (fastparse.Refused, RecursionError):
        return False
    return True


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_behaviour_file_reads_the_same_and_fast(path: Path, monkeypatch) -> None:
    text = path.read_text()
    fast, slow = both(text, monkeypatch)
    assert _norm(fast) == _norm(slow)
    assert fast.machines and taken(text), "a valid file of the repository left to Lark"


TRICKY = [
    # a keyword where only a name fits is a name, as Lark's contextual lexer reads it
    "machine M\n    var c = none\n    initial state A\n        on enter: c.priority = 1\n",
    "machine M\n    initial state A\n        on enter: emit stop\n",
    "machine M\n    initial state A\n        -> resume deep done\n    state done\n",
    "machine M\n    initial state A\n        -> resume shallow deep keep on go\n",
    "machine M\n    var x = -not\n    initial state A\n",
    "machine M\n    initial state A\n        on enter: f(stop = 1, when = 2)\n",
    "machine M\n    initial state A\n        -> B on call.done when event.from == \"mum\"\n"
    "    state B\n",
    "machine M\n    initial state A\n        -> A, internal\n",
    "machine M\n    initial state A\n        -> internal on x.*\n",
    "machine M\n    initial state A\n        -> B on done(R) after 2s prefer 0.5 do:\n"
    "            x = 1\n"
    "            y = [1, 2,]; z = {a: 1, \"b c\": [in(A)],}\n",
    "machine M\n    var x = a if b else c if d else e\n    initial state A\n",
    "machine M\n    var x = not a == b and c not in d or -e * f[1].g % 2\n"
    "    initial state A\n",
    "machine M\n    initial state A for ..3s every 0.5s\n    state B for 1s.. uses r\n",
    "events a.b, c\nmachine M(x, y: number = 2,)\n    events d\n    resources r, s\n"
    "    priority 1 +\\\n      2\n    input i: bool = true   # comment\n\n"
    "    initial adaptation for r uninterruptible state A\n        region R\n"
    "            initial state C\n                on enter:\n"
    "                    h = start N(1, k = (2\n"
    "                        + 3)) priority 2\n                on exit: stop h; suspend h;\n",
    # the builder's own checks (two priorities, a clause twice, a bad assignment)
    "machine M\n    priority 1\n    priority 2\n    initial state A for 1s.. for 2s..\n"
    "        on enter: a + b = 1\n",
    # not for the fast parser: syntax errors, bad indentation, chained comparisons
    "machine M\n    initial state A\n        -> B when\n",
    "machine M\n    initial state A\n            -> B\n        -> A\n",
    "machine M\n    var x = a < b < c\n    initial state A\n",
    "  machine M\n",
    "machine M\n    initial state A\n        on enter: f(\n",
    "machine M\n    initial state A\n        -> B when a b\n",
]


@pytest.mark.parametrize("text", TRICKY)
def test_tricky_snippets_read_the_same(text: str, monkeypatch) -> None:
    fast, slow = both(text, monkeypatch)
    assert _norm(fast) == _norm(slow)
    assert [str(d) for d in fast.diagnostics] == [str(d) for d in slow.diagnostics]


def test_the_fast_parser_takes_valid_files_and_leaves_syntax_errors_to_lark() -> None:
    assert all(taken(t) for t in TRICKY[:15])
    assert not any(taken(t) for t in TRICKY[15:])


_PIECES = re.compile(r"\s+|\w+|->|\.\.|==|[^\w\s]")
_WORDS = ["state", "on", "not", "in", "resume", "deep", "internal", "done", "->", ",", ".",
          "(", ")", "=", "==", "if", "else", "emit", "start", "stop", "when", "do", ":", ";",
          "\n", "    ", "x", "1", "2s", '"s"', "[", "]", "{", "}", "*", "-", "for", "..",
          "true", "and", "#"]


def test_mutated_files_read_the_same(monkeypatch) -> None:
    """200 seeded one- or two-piece edits of the repository's files:
    the same result both ways (Lark's messages where the fast parser refuses)."""
    rng = random.Random(11)
    sources = [p.read_text() for p in FILES if len(p.read_text()) < 4000]
    taken_fast = 0
    for k in range(200):
        pieces = _PIECES.findall(sources[k % len(sources)])
        for _ in range(rng.randint(1, 2)):
            i = rng.randrange(len(pieces))
            r = rng.random()
            if r < 0.3:
                del pieces[i]
            elif r < 0.6:
                pieces[i] = rng.choice(_WORDS)
            else:
                pieces.insert(i, rng.choice(_WORDS) + " ")
        text = "".join(pieces)
        fast, slow = both(text, monkeypatch)
        assert _norm(fast) == _norm(slow), text
        taken_fast += taken(text)
    assert 10 < taken_fast < 190  # both paths were exercised


def test_a_large_file_compiles_many_times_faster_than_with_lark(monkeypatch) -> None:
    """The point of the fast parser, as a ratio measured side by side in CPU
    time (load-independent): a 1 000-line file compiles at least 4 times faster
    than through Lark (about 7 times on this machine)."""
    src = (ROOT / "tests/data/hpts/observe_paintings.hpts").read_text()
    src = src.replace('import "common.hpts"\n', "")
    text = "".join(src.replace("ObservePaintings", f"O{k}") for k in range(40))
    assert text.count("\n") >= 1000

    def best() -> float:
        compile_source(text, "big.hpts")
        out = float("inf")
        for _ in range(2):
            t0 = time.process_time()
            compile_source(text, "big.hpts")
            out = min(out, time.process_time() - t0)
        return out

    fast = best()
    with monkeypatch.context() as m:
        m.setattr(fastparse, "parse", _refuse)
        slow = best()
    assert slow / fast > 4, f"fast {fast * 1e3:.1f} ms, Lark {slow * 1e3:.1f} ms"
