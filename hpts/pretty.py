"""Pretty-printing: model expressions and actions back to ``.hpts`` source text.

:func:`format_expr` writes the fewest parentheses the grammar's precedence
needs, so that parsing its output gives back the same tree (checked by the
tests on every example file).  Precedence, loosest first (``grammar.lark``)::

    a if c else b  <  or  <  and  <  not  <  == != < <= > >= in  <  + -  <  * / %
      <  unary -  <  x[i]  x.f  f(..)  <  atoms

Durations were turned into seconds by the parser; :func:`format_duration`
writes them back with a unit (``2s``, ``0.5s``) for graphs and messages.
"""

from __future__ import annotations

import math
import re

from hpts.model import (
    Action,
    Assign,
    Binary,
    Call,
    Cond,
    Control,
    Do,
    Emit,
    Expr,
    Field,
    Index,
    InState,
    ListExpr,
    Literal,
    MapExpr,
    Name,
    Start,
    Unary,
)

_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")
_COND, _OR, _AND, _NOT, _CMP, _SUM, _PROD, _UNARY, _POSTFIX, _ATOM = range(1, 11)
_BINARY_LEVEL = {
    "or": _OR,
    "and": _AND,
    "+": _SUM,
    "-": _SUM,
    "*": _PROD,
    "/": _PROD,
    "%": _PROD,
    "==": _CMP,
    "!=": _CMP,
    "<": _CMP,
    "<=": _CMP,
    ">": _CMP,
    ">=": _CMP,
    "in": _CMP,
}
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t"}


def format_literal(value: object) -> str:
    if value is None:
        return "none"
    if value is True:
        return "true"
    if value is False:
        return "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "1e999" if value > 0 else ("-1e999" if value < 0 else "(0 * 1e999)")
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_ESCAPES.get(ch, ch) for ch in value) + '"'
    return repr(value)  # pragma: no cover - the parser builds only the above


def _level(e: Expr) -> int:
    if isinstance(e, Cond):
        return _COND
    if isinstance(e, Binary):
        return _BINARY_LEVEL.get(e.op, _CMP)
    if isinstance(e, Unary):
        return _NOT if e.op == "not" else _UNARY
    if isinstance(e, Literal) and isinstance(e.value, int | float) and e.value < 0:
        return _UNARY
    if isinstance(e, Index | Field | Call):
        return _POSTFIX
    return _ATOM


def _at(e: Expr, level: int) -> str:
    """``e`` written where the grammar needs precedence ``level`` or tighter."""
    text = format_expr(e)
    return f"({text})" if _level(e) < level else text


def _args(args: list[Expr], kwargs: dict[str, Expr]) -> str:
    parts = [format_expr(a) for a in args]
    parts += [f"{k}={format_expr(v)}" for k, v in kwargs.items()]
    return ", ".join(parts)


def format_expr(e: Expr | None) -> str:
    """An expression as source text (``""`` for ``None``)."""
    if e is None:
        return ""
    if isinstance(e, Literal):
        return format_literal(e.value)
    if isinstance(e, Name):
        return e.name
    if isinstance(e, ListExpr):
        return "[" + ", ".join(format_expr(i) for i in e.items) + "]"
    if isinstance(e, MapExpr):
        return "{" + ", ".join(f"{k if _NAME.fullmatch(k) else format_literal(k)}: "
                               f"{format_expr(v)}" for k, v in zip(e.keys, e.values)) + "}"
    if isinstance(e, InState):
        return f"in({e.state})"
    if isinstance(e, Unary):
        if e.op == "not":
            inner = e.operand
            if isinstance(inner, Binary) and inner.op == "in":
                return f"{_at(inner.left, _SUM)} not in {_at(inner.right, _SUM)}"
            return f"not {_at(inner, _NOT)}"
        return f"{e.op}{_at(e.operand, _UNARY)}"
    if isinstance(e, Binary):
        level = _BINARY_LEVEL.get(e.op, _CMP)
        if level == _CMP:  # comparisons do not chain: both sides one level tighter
            return f"{_at(e.left, _SUM)} {e.op} {_at(e.right, _SUM)}"
        return f"{_at(e.left, level)} {e.op} {_at(e.right, level + 1)}"
    if isinstance(e, Cond):
        return f"{_at(e.then, _OR)} if {_at(e.test, _OR)} else {_at(e.otherwise, _COND)}"
    if isinstance(e, Index):
        return f"{_at(e.target, _POSTFIX)}[{format_expr(e.index)}]"
    if isinstance(e, Field):
        return f"{_at(e.target, _POSTFIX)}.{e.name}"
    if isinstance(e, Call):
        return f"{e.func}({_args(e.args, e.kwargs)})"
    return f"<{type(e).__name__}>"  # pragma: no cover


def format_duration(e: Expr | None) -> str:
    """A duration in seconds written with its unit when it is a literal (``2s``,
    ``0.5s``); any other expression as source text."""
    if (
        isinstance(e, Literal)
        and isinstance(e.value, int | float)
        and not isinstance(e.value, bool)
    ):
        return f"{float(e.value):g}s"
    return format_expr(e)


def format_action(a: Action) -> str:
    """An action as source text (one line)."""
    if isinstance(a, Assign):
        return f"{format_expr(a.target)} = {format_expr(a.value)}"
    if isinstance(a, Start):
        text = f"start {a.machine}"
        if a.args or a.kwargs:
            text += f"({_args(a.args, a.kwargs)})"
        if a.priority is not None:
            text += f" priority {format_expr(a.priority)}"
        return f"{a.var} = {text}" if a.var else text
    if isinstance(a, Emit):
        text = f"emit {a.event}"
        if a.args:
            text += "(" + ", ".join(format_expr(x) for x in a.args) + ")"
        if a.to is not None:
            text += f" to {format_expr(a.to)}"
        return text
    if isinstance(a, Control):
        return f"{a.verb} {format_expr(a.target)}"
    if isinstance(a, Do):
        return format_expr(a.expr)
    return f"<{type(a).__name__}>"  # pragma: no cover


def format_actions(actions: list[Action]) -> str:
    return "; ".join(format_action(a) for a in actions)
