"""The safe expression language: model ASTs compiled into Python closures.

``compile_expr(expr, scope)`` turns a :mod:`hpts.model` expression into a
function ``f(ctx) -> value``; ``compile_actions(actions, scope)`` turns a list
of actions into ``f(ctx) -> None``.  There is no ``eval``/``exec`` anywhere:
every node becomes a small closure, names are resolved when the machine is
compiled, and only these operations exist:

* literals, lists, ``+ - * / %`` (``*`` only on numbers, so a behaviour file
  cannot build a gigantic string), comparisons, ``and or not`` (results are
  booleans), ``in``, ``a if c else b``;
* indexing of lists and strings by an integer, of :class:`Record` by a string;
* field access ``x.name`` **only** on values the runtime owns -- subclasses of
  :class:`RuntimeValue`: :class:`Record` (read-only mapping a host primitive may
  return), task handles (:mod:`hpts.host`), child machine handles
  (:mod:`hpts.runtime`).  Any other ``x.name`` is an error: a behaviour file
  from a stranger can never reach into a Python object;
* calls of the whitelisted built-ins (:data:`BUILTIN_NAMES`), of the resource
  predicates ``free(r)`` / ``wanted(r)`` and of host primitives (looked up by
  name in the host, never in Python).

Any failure while evaluating -- division by zero, bad index, unknown field,
type error, a host primitive raising -- becomes an :class:`HptsRuntimeError`
carrying the ``file:line:col`` of the expression, never a Python traceback.

The context object ``ctx`` (a machine instance of :mod:`hpts.runtime`) provides
``vars`` (current values), ``local`` (the writes of the action sequence being
run, read back by later actions of the same sequence), ``event_args``,
``rng`` and the methods ``write``, ``write_field``, ``call``, ``free``,
``wanted``, ``emit``, ``start``, ``control``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TypeGuard

from hpts import model as m
from hpts.budget import MAX_INT, MAX_SEQUENCE
from hpts.errors import HptsError

BUILTIN_NAMES = (
    "len min max abs round floor ceil sqrt clamp random uniform choice str num contains"
).split()
PREDICATES = ("free", "wanted")


class HptsRuntimeError(HptsError):
    """A behaviour failed while running: the message starts with ``file:line:col``.

    ``other`` is a second location when the error involves two places (two
    writes of one variable in one phase).
    """

    def __init__(self, message: str, loc: m.Loc | None = None, other: m.Loc | None = None):
        self.message = message
        self.loc = loc
        self.other = other
        text = f"{loc}: {message}" if loc is not None else message
        if other is not None:
            text += f" (other write at {other})"
        super().__init__(text)


class RuntimeValue:
    """Base of the values whose fields a behaviour may read (``x.name``)."""

    __slots__ = ()
    kind = "value"

    def hpts_field(self, name: str) -> object:  # pragma: no cover - overridden
        raise KeyError(name)


class Record(RuntimeValue, Mapping):
    """A read-only mapping a host primitive may return; ``r.key`` and ``r["key"]``."""

    __slots__ = ("_data",)
    _data: dict  # set once by __init__ (object.__setattr__: the record is read-only)
    kind = "record"

    def __init__(self, data: Mapping | None = None, **kwargs: object):
        d = dict(data or {})
        d.update(kwargs)
        object.__setattr__(self, "_data", d)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Record is read-only")

    def __getitem__(self, key: str) -> object:
        return self._data[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Record) and self._data == other._data

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Record({self._data!r})"

    def hpts_field(self, name: str) -> object:
        return self._data[name]


@dataclass
class Scope:
    """What names mean inside one machine (resolved at compile time)."""

    variables: set[str]
    resources: set[str] = field(default_factory=set)
    machines: set[str] = field(default_factory=set)
    allow_event: bool = False  # inside a transition's ``do``: ``event`` = the event's args


def describe(value: object) -> str:
    """A short type name for error messages."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "list"
    if isinstance(value, RuntimeValue):
        return value.kind
    return type(value).__name__


def truthy(value: object) -> bool:
    return bool(value)


def _is_num(v: object) -> TypeGuard[int | float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_size(v: object, loc: m.Loc) -> object:
    if isinstance(v, (str, list)) and len(v) > MAX_SEQUENCE:
        raise HptsRuntimeError(f"value too long ({len(v)} items; the resource budget allows "
                               f"{MAX_SEQUENCE})", loc)
    return v


def _int_ok(v: object, loc: m.Loc) -> object:
    """Integers are 64-bit (the resource budget): a larger result is an error."""
    if v.__class__ is int and not -MAX_INT - 1 <= v <= MAX_INT:
        raise HptsRuntimeError("integer overflow: the result is beyond 64 bits (the resource "
                               "budget; write 1.0 * x for a float)", loc)
    return v


def _finite(v: object, loc: m.Loc, what: str) -> object:
    if isinstance(v, float) and not math.isfinite(v):
        raise HptsRuntimeError(f"{what} is not a finite number", loc)
    return v


# --------------------------------------------------------------------------
# source text (for explanations and trace "why")
# --------------------------------------------------------------------------

_PREC = {"or": 1, "and": 2, "in": 4, "==": 4, "!=": 4, "<": 4, "<=": 4, ">": 4, ">=": 4,
         "+": 5, "-": 5, "*": 6, "/": 6, "%": 6}


def expr_text(e: m.Expr | None) -> str:
    """Render an expression back to (normalised) source text."""
    if e is None:
        return ""
    if isinstance(e, m.Literal):
        v = e.value
        if v is None:
            return "none"
        if v is True:
            return "true"
        if v is False:
            return "false"
        if isinstance(v, str):
            return '"' + v.replace('"', '\\"') + '"'
        if isinstance(v, float) and v.is_integer():
            return str(int(v)) if abs(v) < 1e15 else repr(v)
        return repr(v)
    if isinstance(e, m.ListExpr):
        return "[" + ", ".join(expr_text(i) for i in e.items) + "]"
    if isinstance(e, m.MapExpr):
        return "{" + ", ".join(f"{k}: {expr_text(v)}" for k, v in zip(e.keys, e.values)) + "}"
    if isinstance(e, m.InState):
        return f"in({e.state})"
    if isinstance(e, m.Name):
        return e.name
    if isinstance(e, m.Unary):
        inner = expr_text(e.operand)
        if isinstance(e.operand, (m.Binary, m.Cond)):
            inner = f"({inner})"
        return f"not {inner}" if e.op == "not" else f"-{inner}"
    if isinstance(e, m.Binary):
        p = _PREC.get(e.op, 3)

        def side(x: m.Expr, right: bool) -> str:
            t = expr_text(x)
            if isinstance(x, m.Cond) or (
                isinstance(x, m.Binary) and (_PREC.get(x.op, 3) < p or (right and _PREC.get(
                    x.op, 3) == p))
            ):
                return f"({t})"
            return t

        return f"{side(e.left, False)} {e.op} {side(e.right, True)}"
    if isinstance(e, m.Cond):
        return f"{expr_text(e.then)} if {expr_text(e.test)} else {expr_text(e.otherwise)}"
    if isinstance(e, m.Index):
        return f"{expr_text(e.target)}[{expr_text(e.index)}]"
    if isinstance(e, m.Field):
        return f"{expr_text(e.target)}.{e.name}"
    if isinstance(e, m.Call):
        args = [expr_text(a) for a in e.args] + [f"{k}={expr_text(v)}" for k, v in e.kwargs.items()]
        return f"{e.func}({', '.join(args)})"
    return "?"


def constant(e: m.Expr | None) -> tuple[bool, object]:
    """``(True, value)`` when ``e`` is a literal (or a negated numeric literal)."""
    if isinstance(e, m.Literal):
        return True, e.value
    if isinstance(e, m.Unary) and e.op == "-" and isinstance(e.operand, m.Literal):
        v = e.operand.value
        if _is_num(v):
            return True, -v
    return False, None


# --------------------------------------------------------------------------
# built-ins
# --------------------------------------------------------------------------


def _b_len(ctx, x):
    if isinstance(x, (str, list, Record)):
        return len(x)
    raise TypeError(f"len() of a {describe(x)}")


def _numbers(args):
    if len(args) == 1 and isinstance(args[0], list):
        args = args[0]
    if not args:
        raise ValueError("of an empty list")
    for a in args:
        if not _is_num(a):
            raise TypeError(f"of a {describe(a)}")
    return args


def _b_min(ctx, *args):
    return min(_numbers(args))


def _b_max(ctx, *args):
    return max(_numbers(args))


def _num_arg(x):
    if not _is_num(x):
        raise TypeError(f"expects a number, got a {describe(x)}")
    return x


def _b_abs(ctx, x):
    return abs(_num_arg(x))


def _b_round(ctx, x, n=0):
    _num_arg(x)
    if not isinstance(n, int) or isinstance(n, bool):
        raise TypeError("digits must be an integer")
    return round(x) if n == 0 else round(x, n)


def _b_floor(ctx, x):
    return math.floor(_num_arg(x))


def _b_ceil(ctx, x):
    return math.ceil(_num_arg(x))


def _b_sqrt(ctx, x):
    if _num_arg(x) < 0:
        raise ValueError(f"sqrt of a negative number ({x})")
    return math.sqrt(x)


def _b_clamp(ctx, x, lo, hi):
    _num_arg(x), _num_arg(lo), _num_arg(hi)
    if lo > hi:
        raise ValueError(f"clamp bounds reversed ({lo} > {hi})")
    return lo if x < lo else hi if x > hi else x


def _b_random(ctx):
    return float(ctx.rng.random())


def _b_uniform(ctx, a, b):
    _num_arg(a), _num_arg(b)
    return float(ctx.rng.uniform(a, b))


def _b_choice(ctx, seq):
    if not isinstance(seq, (list, str)):
        raise TypeError(f"choice() of a {describe(seq)}")
    if not seq:
        raise ValueError("choice() of an empty list")
    return seq[int(ctx.rng.integers(len(seq)))]


def _b_str(ctx, x):
    if x is None:
        return "none"
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float) and x.is_integer():
        return str(int(x))
    return str(x)


def _b_num(ctx, x):
    if _is_num(x):
        return x
    if isinstance(x, bool):
        return 1 if x else 0
    if isinstance(x, str):
        try:
            return int(x)
        except ValueError:
            v = float(x)
            if not math.isfinite(v):
                raise ValueError(f"not a finite number: {x!r}") from None
            return v
    raise TypeError(f"num() of a {describe(x)}")


def _b_contains(ctx, coll, x):
    if isinstance(coll, str):
        if not isinstance(x, str):
            raise TypeError("contains(string, x) needs a string x")
        return x in coll
    if isinstance(coll, (list, Record)):
        return x in coll
    raise TypeError(f"contains() on a {describe(coll)}")


BUILTINS: dict[str, Callable] = {
    "len": _b_len, "min": _b_min, "max": _b_max, "abs": _b_abs, "round": _b_round,
    "floor": _b_floor, "ceil": _b_ceil, "sqrt": _b_sqrt, "clamp": _b_clamp,
    "random": _b_random, "uniform": _b_uniform, "choice": _b_choice, "str": _b_str,
    "num": _b_num, "contains": _b_contains,
}
assert sorted(BUILTINS) == sorted(BUILTIN_NAMES)


# --------------------------------------------------------------------------
# expressions
# --------------------------------------------------------------------------


def _fail(loc: m.Loc, msg: str) -> HptsRuntimeError:
    return HptsRuntimeError(msg, loc)


def _read_var(name: str, loc: m.Loc):
    def get(c):
        loc_ = c.local
        if loc_ and name in loc_:
            return loc_[name]
        try:
            return c.vars[name]
        except KeyError:
            raise _fail(loc, f"variable {name!r} has no value") from None

    return get


def _arith(op: str, loc: m.Loc, fa, fb):
    if op == "+":

        def f(c):
            a, b = fa(c), fb(c)
            if _is_num(a) and _is_num(b):
                try:
                    r = a + b
                except OverflowError:  # an int too wide for a float (int + float)
                    raise _fail(loc, "sum is not a finite number") from None
                return _int_ok(_finite(r, loc, "sum"), loc)
            if type(a) is type(b) and type(a) in (str, list):
                if len(a) + len(b) > MAX_SEQUENCE:  # refused before it is built
                    raise _fail(loc, f"value too long ({len(a) + len(b)} items; the resource "
                                f"budget allows {MAX_SEQUENCE})")
                return a + b
            raise _fail(loc, f"cannot add a {describe(a)} and a {describe(b)}")
    elif op in ("-", "*"):

        def f(c):
            a, b = fa(c), fb(c)
            if _is_num(a) and _is_num(b):
                if op == "*" and a.__class__ is int and b.__class__ is int and a and b and (
                        abs(a).bit_length() + abs(b).bit_length() > 130):
                    raise _fail(loc, "integer overflow: the result is beyond 64 bits (the "
                                "resource budget)")  # refused before it is computed
                try:
                    r = a - b if op == "-" else a * b
                except OverflowError:  # an int too wide for a float (int x float)
                    raise _fail(loc, "result is not a finite number") from None
                return _int_ok(_finite(r, loc, "result"), loc)
            word = "subtract" if op == "-" else "multiply"
            raise _fail(loc, f"cannot {word} a {describe(a)} and a {describe(b)}")
    elif op in ("/", "%"):

        def f(c):
            a, b = fa(c), fb(c)
            if not (_is_num(a) and _is_num(b)):
                raise _fail(loc, f"cannot divide a {describe(a)} by a {describe(b)}")
            if b == 0:
                raise _fail(loc, "division by zero")
            try:
                r = a / b if op == "/" else a % b
            except OverflowError:  # an int too wide for a float
                raise _fail(loc, "result is not a finite number") from None
            return _int_ok(_finite(r, loc, "result"), loc)
    else:  # pragma: no cover - the grammar has no other operator
        raise _fail(loc, f"unknown operator {op!r}")
    return f


_CMP = {
    "<": lambda a, b: a < b, "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b, ">=": lambda a, b: a >= b,
}


def _compare(op: str, loc: m.Loc, fa, fb):
    if op == "==":
        return lambda c: _equal(fa(c), fb(c))
    if op == "!=":
        return lambda c: not _equal(fa(c), fb(c))
    cmp = _CMP[op]

    def f(c):
        a, b = fa(c), fb(c)
        if (_is_num(a) and _is_num(b)) or (isinstance(a, str) and isinstance(b, str)):
            return cmp(a, b)
        raise _fail(loc, f"cannot compare a {describe(a)} {op} a {describe(b)}")

    return f


def _equal(a: object, b: object) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    return a == b


def _index(loc: m.Loc, ft, fi):
    def f(c):
        t, i = ft(c), fi(c)
        if isinstance(t, (list, str)):
            if isinstance(i, float) and i.is_integer():
                i = int(i)
            if not isinstance(i, int) or isinstance(i, bool):
                raise _fail(loc, f"index must be an integer, got a {describe(i)}")
            if not -len(t) <= i < len(t):
                raise _fail(loc, f"index {i} out of range for a {describe(t)} of length {len(t)}")
            return t[i]
        if isinstance(t, Record):
            if not isinstance(i, str):
                raise _fail(loc, f"record key must be a string, got a {describe(i)}")
            if i not in t:
                raise _fail(loc, f"record has no key {i!r}")
            return t[i]
        raise _fail(loc, f"cannot index a {describe(t)}")

    return f


def _field(loc: m.Loc, ft, name: str, target_text: str):
    def f(c):
        t = ft(c)
        if isinstance(t, RuntimeValue):
            try:
                return t.hpts_field(name)
            except KeyError:
                raise _fail(loc, f"{target_text} ({t.kind}) has no field {name!r}") from None
        raise _fail(loc, f"cannot read field .{name} of {target_text} (a {describe(t)})")

    return f


def _builtin_call(loc: m.Loc, name: str, fargs, fkw):
    fn = BUILTINS[name]

    def f(c):
        args = [a(c) for a in fargs]
        kw = {k: v(c) for k, v in fkw.items()}
        try:
            return _int_ok(_check_size(fn(c, *args, **kw), loc), loc)
        except HptsRuntimeError:
            raise
        except (TypeError, ValueError, OverflowError) as exc:
            raise _fail(loc, f"{name}(): {exc}") from None

    return f


def compile_expr(e: m.Expr, scope: Scope) -> Callable:
    """Compile one expression into ``f(ctx) -> value`` (see module docstring)."""
    loc = e.loc
    if isinstance(e, m.Literal):
        v = e.value
        return lambda c: v
    if isinstance(e, m.ListExpr):
        items = [compile_expr(i, scope) for i in e.items]
        return lambda c: [i(c) for i in items]
    if isinstance(e, m.MapExpr):
        keys = list(e.keys)
        values = [compile_expr(v, scope) for v in e.values]
        return lambda c: Record(dict(zip(keys, [v(c) for v in values])))
    if isinstance(e, m.InState):
        st = e.state
        return lambda c: c.in_state(st)
    if isinstance(e, m.Name):
        n = e.name
        if n in scope.variables:
            return _read_var(n, loc)
        if n in scope.resources:
            return lambda c: n
        if n == "event" and scope.allow_event:
            return lambda c: list(c.event_args)
        raise _fail(loc, f"unknown name {n!r}")
    if isinstance(e, m.Unary):
        f = compile_expr(e.operand, scope)
        if e.op == "not":
            return lambda c: not f(c)

        def neg(c):
            v = f(c)
            if not _is_num(v):
                raise _fail(loc, f"cannot negate a {describe(v)}")
            return -v

        return neg
    if isinstance(e, m.Binary):
        fa, fb = compile_expr(e.left, scope), compile_expr(e.right, scope)
        op = e.op
        if op == "and":
            return lambda c: bool(fa(c)) and bool(fb(c))
        if op == "or":
            return lambda c: bool(fa(c)) or bool(fb(c))
        if op in ("+", "-", "*", "/", "%"):
            return _arith(op, loc, fa, fb)
        if op in ("==", "!=", "<", "<=", ">", ">="):
            return _compare(op, loc, fa, fb)
        if op == "in":

            def isin(c):
                a, b = fa(c), fb(c)
                if isinstance(b, str) and isinstance(a, str):
                    return a in b
                if isinstance(b, (list, Record)):
                    return a in b
                raise _fail(loc, f"cannot test membership in a {describe(b)}")

            return isin
        raise _fail(loc, f"unknown operator {op!r}")
    if isinstance(e, m.Cond):
        ft, fa, fb = (compile_expr(x, scope) for x in (e.test, e.then, e.otherwise))
        return lambda c: fa(c) if ft(c) else fb(c)
    if isinstance(e, m.Index):
        return _index(loc, compile_expr(e.target, scope), compile_expr(e.index, scope))
    if isinstance(e, m.Field):
        return _field(loc, compile_expr(e.target, scope), e.name, expr_text(e.target))
    if isinstance(e, m.Call):
        return _compile_call(e, scope)
    raise _fail(loc, f"unsupported expression {type(e).__name__}")


def _compile_call(e: m.Call, scope: Scope) -> Callable:
    loc, name = e.loc, e.func
    if name in PREDICATES:
        if len(e.args) != 1 or e.kwargs or not isinstance(e.args[0], m.Name):
            raise _fail(loc, f"{name}() takes one resource name")
        r = e.args[0].name
        if r not in scope.resources:
            raise _fail(loc, f"{name}({r}): {r!r} is not a declared resource")
        if name == "free":
            return lambda c: c.free(r)
        return lambda c: c.wanted(r)
    fargs = [compile_expr(a, scope) for a in e.args]
    fkw = {k: compile_expr(v, scope) for k, v in e.kwargs.items()}
    if name in BUILTINS:
        return _builtin_call(loc, name, fargs, fkw)

    def prim(c):
        args = [a(c) for a in fargs]
        kw = {k: v(c) for k, v in fkw.items()}
        return c.call(name, args, kw, loc)

    return prim


def primitive_names(e: object) -> set[str]:
    """Names of the host primitives called anywhere inside an expression/action (or a
    whole machine).  A loop with an explicit stack: no nesting depth can exhaust
    Python's recursion limit."""
    found: set[str] = set()
    todo = [e]
    model_types = (m.Expr, m.Action, m.Machine, m.Region, m.State, m.Transition, m.Var)
    while todo:
        x = todo.pop()
        if isinstance(x, m.Call) and x.func not in BUILTINS and x.func not in PREDICATES:
            found.add(x.func)
        if isinstance(x, model_types):
            todo.extend(vars(x).values())  # model dataclasses only
        elif isinstance(x, list):
            todo.extend(x)
        elif isinstance(x, dict):
            todo.extend(x.values())
    return found


# --------------------------------------------------------------------------
# actions
# --------------------------------------------------------------------------


def compile_action(a: m.Action, scope: Scope) -> Callable:
    loc = a.loc
    if isinstance(a, m.Assign):
        fv = compile_expr(a.value, scope)
        t = a.target
        if isinstance(t, m.Name):
            if t.name not in scope.variables:
                raise _fail(t.loc, f"cannot assign to unknown variable {t.name!r}")
            n = t.name
            return lambda c: c.write(n, fv(c), loc)
        if isinstance(t, m.Field):
            fh = compile_expr(t.target, scope)
            fname, text = t.name, expr_text(t.target)
            return lambda c: c.write_field(fh(c), fname, fv(c), loc, text)
        raise _fail(loc, "can only assign to a variable or a child's input/priority")
    if isinstance(a, m.Emit):
        fargs = [compile_expr(x, scope) for x in a.args]
        fto = compile_expr(a.to, scope) if a.to is not None else None
        ev = a.event
        if fto is None:
            return lambda c: c.emit(ev, [f(c) for f in fargs], None, loc)
        return lambda c: c.emit(ev, [f(c) for f in fargs], fto(c), loc, True)
    if isinstance(a, m.Start):
        if scope.machines and a.machine not in scope.machines:
            raise _fail(loc, f"unknown machine {a.machine!r}")
        if a.var is not None and a.var not in scope.variables:
            raise _fail(loc, f"cannot assign to unknown variable {a.var!r}")
        fargs = [compile_expr(x, scope) for x in a.args]
        fkw = {k: compile_expr(v, scope) for k, v in a.kwargs.items()}
        fp = compile_expr(a.priority, scope) if a.priority is not None else None
        var, mach = a.var, a.machine

        def start(c):
            h = c.start(mach, [f(c) for f in fargs], {k: f(c) for k, f in fkw.items()},
                        fp(c) if fp else None, loc)
            if var is not None:
                c.write(var, h, loc)

        return start
    if isinstance(a, m.Control):
        ft = compile_expr(a.target, scope)
        verb, text = a.verb, expr_text(a.target)
        return lambda c: c.control(verb, ft(c), loc, text)
    if isinstance(a, m.Do):
        f = compile_expr(a.expr, scope)

        def do(c):
            f(c)

        return do
    raise _fail(loc, f"unsupported action {type(a).__name__}")


def compile_actions(actions: list[m.Action], scope: Scope) -> Callable | None:
    """Compile an action list; ``None`` when empty (nothing to run)."""
    if not actions:
        return None
    fs = [compile_action(a, scope) for a in actions]
    if len(fs) == 1:
        return fs[0]

    def run(c):
        for f in fs:
            f(c)

    return run
