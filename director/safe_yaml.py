"""The YAML budget of a story: bounded nodes after alias expansion, bounded depth.

PyYAML's safe loader runs no code, but a few hundred bytes of YAML can still take
the machine down:

- **alias bombs** -- ``a: &a [x, x, x, x, x, x, x, x, x]``, ``b: &b [*a, *a, ...]``,
  nine levels deep: 577 bytes that expand to 10^9 values once a loader (or any code
  walking the tree: ``dict(...)``, ``json.dumps``, a behaviour's ``args``) follows
  the aliases.  Merge keys (``<<: [*a, *a]``) multiply the same way;
- **deep nesting** -- ``[[[[...]]]]`` 900 levels deep overflows the recursive
  composer (``RecursionError``, or a C stack overflow with libyaml);
- **giant numbers** -- a 5 000-digit integer makes ``int()`` raise.

:func:`check_budget` walks the YAML *event* stream once (libyaml's parser when
available: iterative, linear, never builds the tree) and counts, for every node,
its size **after alias expansion** -- an alias counts as the whole subtree of its
anchor, a merge key as the mappings it merges -- and its depth (an alias's depth
below the alias).  It stops at the first limit exceeded, with the line:

=====================  =========================  =======================================
limit                  default                    error (``story.yaml:LINE: ...``)
=====================  =========================  =======================================
nodes after aliases    :data:`MAX_NODES` 200 000  ``the YAML expands to more than ...``
nesting depth          :data:`MAX_DEPTH` 64       ``YAML nested deeper than 64 levels``
number literal         :data:`MAX_NUMBER_CHARS`   ``number literal longer than ...``
=====================  =========================  =======================================

So the tree that is built afterwards (:func:`compose`, or the story loader's own
composer) is known to be small and shallow.  ``stories/README.md`` (Mistakes and
safety) lists these limits.
"""

from __future__ import annotations

import re

import yaml

from director.errors import DirectorError

#: scalars + collections a story may hold once every alias is expanded
MAX_NODES = 200_000
#: nesting depth of mappings and lists (a story needs about 8)
MAX_DEPTH = 64
#: characters of a number written in the file (int() refuses 4 300 digits)
MAX_NUMBER_CHARS = 100

_NUMBERISH = re.compile(r"[-+]?[0-9.]")
_Parser = getattr(yaml, "CSafeLoader", None) or yaml.SafeLoader


class YamlBudgetError(DirectorError):
    """A YAML text over its budget: ``line`` (1-based) and ``message``."""

    def __init__(self, line: int, message: str):
        super().__init__(f"line {line}: {message}")
        self.line = line
        self.message = message


def _line(ev) -> int:
    mark = getattr(ev, "start_mark", None)
    return mark.line + 1 if mark is not None else 1


def check_budget(text: str, max_nodes: int = MAX_NODES, max_depth: int = MAX_DEPTH) -> int:
    """Raise :class:`YamlBudgetError` when ``text`` expands to more than
    ``max_nodes`` nodes or nests deeper than ``max_depth``; returns the expanded
    node count.  YAML syntax errors propagate as PyYAML's ``MarkedYAMLError``."""
    loader = _Parser(text)
    resolver = yaml.SafeLoader.__new__(yaml.SafeLoader)  # only for resolve(): no state
    yaml.resolver.Resolver.__init__(resolver)
    # one frame per open collection: [anchor, nodes so far, deepest below it]
    stack: list[list] = [[None, 0, 0]]
    anchors: dict[str, tuple[int, int]] = {}  # anchor -> (nodes, depth) once closed
    open_anchors: set[str] = set()
    try:
        while loader.check_event():
            ev = loader.get_event()
            if isinstance(ev, (yaml.StreamStartEvent, yaml.StreamEndEvent,
                               yaml.DocumentStartEvent, yaml.DocumentEndEvent)):
                continue
            if isinstance(ev, yaml.AliasEvent):
                if ev.anchor in open_anchors:  # recursive: the loader reports (and cuts) it
                    _add(stack, 1, 0, ev, max_nodes, max_depth)
                    continue
                if ev.anchor not in anchors:
                    raise YamlBudgetError(_line(ev), f"unknown YAML alias *{ev.anchor}")
                n, d = anchors[ev.anchor]
                _add(stack, n, d, ev, max_nodes, max_depth)
            elif isinstance(ev, yaml.ScalarEvent):
                if len(ev.value) > MAX_NUMBER_CHARS and _number_tag(ev, resolver):
                    raise YamlBudgetError(_line(ev), f"number literal longer than "
                                                     f"{MAX_NUMBER_CHARS} characters")
                _add(stack, 1, 0, ev, max_nodes, max_depth)
                if ev.anchor is not None:
                    anchors[ev.anchor] = (1, 0)
            elif isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                if len(stack) > max_depth:
                    raise YamlBudgetError(_line(ev), f"YAML nested deeper than {max_depth} "
                                                     f"levels")
                stack.append([ev.anchor, 1, 0, ev])
                if ev.anchor is not None:
                    open_anchors.add(ev.anchor)
            elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                anchor, n, d, start = stack.pop()
                if anchor is not None:
                    open_anchors.discard(anchor)
                    anchors[anchor] = (n, d + 1)
                _add(stack, n, d + 1, start, max_nodes, max_depth)
    finally:
        loader.dispose()
    return stack[0][1]


_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")


def _number_tag(ev, resolver) -> bool:
    """Whether a scalar event will be constructed as an int or a float."""
    if ev.tag not in (None, "!"):
        return ev.tag in _NUMBER_TAGS
    if ev.style or not _NUMBERISH.match(ev.value):
        return False  # quoted: a string
    return resolver.resolve(yaml.ScalarNode, ev.value, ev.implicit) in _NUMBER_TAGS


def _add(stack, n: int, d: int, ev, max_nodes: int, max_depth: int) -> None:
    """Add a finished child of ``n`` nodes and depth ``d`` to the open collection."""
    top = stack[-1]
    top[1] += n
    top[2] = max(top[2], d)
    total = sum(f[1] for f in stack)  # every open collection's nodes so far
    if total > max_nodes:
        raise YamlBudgetError(_line(ev), f"the YAML expands to more than {max_nodes} values "
                                         f"once its aliases (*name) are followed; a story "
                                         f"may hold at most {max_nodes}")
    if len(stack) - 1 + d > max_depth:
        raise YamlBudgetError(_line(ev), f"YAML nested deeper than {max_depth} levels "
                                         f"once its aliases (*name) are followed")


def compose(text: str) -> yaml.Node | None:
    """The node tree of one YAML document (SafeLoader), after :func:`check_budget`."""
    check_budget(text)
    loader = yaml.SafeLoader(text)
    try:
        return loader.get_single_node()
    finally:
        loader.dispose()


def safe_load(text: str):
    """``yaml.safe_load`` within the budget (for small YAML files other than stories)."""
    check_budget(text)
    return yaml.safe_load(text)


__all__ = ["MAX_NODES", "MAX_DEPTH", "MAX_NUMBER_CHARS", "YamlBudgetError", "check_budget",
           "compose", "safe_load"]
