"""The resource budget: the limits that keep a behaviour from a stranger from
taking the machine down (documented in LANGUAGE.md, "The resource budget").

Every limit is checked *before* the thing is built (a sum of two lists is
refused from their lengths, a value is measured when it is stored), and each
violation is a clean error at the behaviour's ``file:line:col`` naming the
limit.  The numbers are written once, here.
"""

from __future__ import annotations

from hpts.errors import HptsError

MAX_INT = 2**63 - 1  # integers are 64-bit: |n| <= 9 223 372 036 854 775 807
MAX_SEQUENCE = 100_000  # longest list / string / map a value may be (elements)
MAX_VALUE_NODES = 100_000  # elements of a stored value, nested ones counted
MAX_VALUE_DEPTH = 64  # lists / maps nested in a stored value
MAX_LINE = 10_000  # characters of one source line
MAX_FILE = 1_000_000  # characters of one behaviour file (a few seconds to compile)
MAX_STATES = 10_000  # states of one file
MAX_TOKENS = 100_000  # words, numbers, strings, operators of a file (and of a program)
MAX_LITERAL_ITEMS = 10_000  # items of one list or map literal
MAX_STARTS_PER_TICK = 1_000  # machines started in one tick
MAX_INSTANCES = 100_000  # machine instances alive at once
MAX_EVENTS_PER_TICK = 10_000  # events delivered in one tick
MAX_TICKS = 10_000_000  # ticks of one `hpts run` (as the director's cap)
MAX_NAME = 255  # characters of a file name component (NAME_MAX)


class BudgetError(HptsError):
    """A limit of the resource budget was reached."""


_SCALARS = (int, float, bool, str, type(None))


def check_value(v: object) -> str | None:
    """Why ``v`` is too large to store (None: it fits): at most
    :data:`MAX_VALUE_NODES` elements counted through every nesting (a list
    holding the same list twice counts it twice -- what ``str``, ``==`` and the
    trace would walk) and :data:`MAX_VALUE_DEPTH` levels.  Stops as soon as a
    limit is passed, so checking a huge value costs no more than the limit."""
    if type(v) in _SCALARS:
        if type(v) is int and not -MAX_INT - 1 <= v <= MAX_INT:
            return "an integer beyond 64 bits"
        if type(v) is str and len(v) > MAX_SEQUENCE:
            return f"a string of more than {MAX_SEQUENCE} characters"
        return None
    todo = [(v, 0)]
    n = 0
    while todo:
        x, d = todo.pop()
        n += 1
        if n > MAX_VALUE_NODES:
            return f"a value of more than {MAX_VALUE_NODES} elements (nested ones counted)"
        if isinstance(x, list):
            items = x
        elif isinstance(x, dict) or (hasattr(x, "keys") and hasattr(x, "__getitem__")):
            try:
                items = [x[k] for k in x.keys()]
            except Exception:  # an opaque host value: not walked
                continue
        else:
            if type(x) is str and len(x) > MAX_SEQUENCE:
                return f"a string of more than {MAX_SEQUENCE} characters"
            if type(x) is int and not -MAX_INT - 1 <= x <= MAX_INT:
                return "an integer beyond 64 bits"
            continue
        if d >= MAX_VALUE_DEPTH:
            return f"a value nested more than {MAX_VALUE_DEPTH} levels deep"
        if len(items) > MAX_SEQUENCE:
            return f"a list or map of more than {MAX_SEQUENCE} elements"
        todo.extend((i, d + 1) for i in items)
    return None
