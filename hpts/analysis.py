"""Static analysis of compiled programs for a host: which machine parameters (and
which string literals) reach which primitive parameters -- traced through the
machines' variables, their children's inputs and the machines they start
(:class:`NameFlow`) -- and which resources a machine may hold.

A host (the director) uses it to check, when a story is loaded, the arguments its
behaviours are launched with -- long before a run would fail at the call.  hpts
knows nothing of the host's world: the host passes its primitive signatures, as
``{primitive: [(parameter, kind or None), ...]}`` (:func:`param_kinds` builds that
from the host-signatures dict of ``hpts check --host``); a kind is any label the
host chooses (None: a parameter whose value is not checked).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from hpts import model as hm

#: primitive -> its parameters in order, each (name, kind or None)
ParamKinds = Mapping[str, Sequence[tuple[str, Any]]]


def param_kinds(signatures: Mapping[str, Any], key: str = "kind",
                kinds: Iterable[str] | None = None) -> dict[str, list[tuple[str, Any]]]:
    """``{primitive: [(param, kind or None)]}`` from a host-signatures dict
    (``{"primitives": [{"name", "params": [{"name", "kind"}]}]}``): the kind is read
    from each parameter's ``key``; with ``kinds``, the others become None."""
    keep = None if kinds is None else set(kinds)
    out: dict[str, list[tuple[str, Any]]] = {}
    for p in signatures.get("primitives", []):
        params = []
        for q in p.get("params", []):
            k = q.get(key)
            params.append((q["name"], k if keep is None or k in keep else None))
        out[p["name"]] = params
    return out


def _kinds(k) -> set:
    return set(k) if isinstance(k, (set, frozenset)) else {k}


@dataclass(frozen=True)
class NameLiteral:
    """A string literal of a behaviour file that reaches a primitive parameter of a
    kind: written as the primitive's argument (``look_at(cam, "jean")``), as the
    argument of a ``start`` whose parameter reaches one, as a child's input
    (``h.who = "jean"``), as an event's argument (``emit attend("jean", "cup")``),
    or as a parameter's default (``param`` is then that parameter: the default only
    counts when no value is given for it)."""

    machine: str
    loc: hm.Loc
    value: str
    kinds: frozenset  # every kind it may be used as (NameFlow.params)
    param: str | None = None
    must: frozenset = frozenset()  # the kinds it is used as directly (NameFlow.must)


#: an expression and the event of the transition it is in (what ``event`` means)
_At = tuple[hm.Expr, "str | None"]


@dataclass
class _Facts:
    """What one machine does with values, gathered once from its model."""

    inputs: set[str]
    outputs: set[str]
    assigns: list[tuple[str, _At]]  # v = e (a declaration's default or an action)
    calls: list[tuple[_At, set]]  # an argument of a primitive parameter of kinds
    starts: list[tuple[str, str, _At]]  # (child, child's parameter, argument)
    feeds: list[tuple[str, str, _At]]  # h.input = e: (handle, input, e)
    emits: list[tuple[str, int, _At]]  # emit E(.., e, ..): (E, position, e)
    handles: dict[str, set[str]]  # h -> the machines `h = start M(..)` launches
    bound: list[tuple[str, set[str]]]  # each start: (child, the parameters it gives)


@dataclass
class _Refs:
    """What a value may be: names of the machine, ``h.field`` reads, ``event[i]`` of
    the transition's event, string literals."""

    names: set[str]
    fields: set[tuple[str, str]]
    events: set[tuple[str, int]]
    lits: list[hm.Literal]


def _values(at: _At, prims: ParamKinds) -> _Refs:
    """The names, child fields, event arguments and string literals whose value the
    value of an expression may be, or hold as an element: ``x``, ``x[i]``, ``a if
    c else b``, ``[a, b]``, ``l + [x]``, ``choice(l)``, ``h.out``, ``event[1]``.
    Anything computed (``"cam_" + x``, ``str(x)``, ``event[0].who``) is a new value:
    not followed (a check must not blame a parameter for what it is made into)."""
    expr, ev = at
    out = _Refs(set(), set(), set(), [])
    todo = [expr]
    while todo:
        e = todo.pop()
        if isinstance(e, hm.Name):
            out.names.add(e.name)
        elif isinstance(e, hm.Field):
            if isinstance(e.target, hm.Name):
                out.fields.add((e.target.name, e.name))
        elif isinstance(e, hm.Literal):
            if isinstance(e.value, str):
                out.lits.append(e)
        elif isinstance(e, hm.Index):
            if isinstance(e.target, hm.Name) and e.target.name == "event":
                if ev is not None and isinstance(e.index, hm.Literal) \
                        and type(e.index.value) is int:
                    out.events.add((ev, e.index.value))
            elif not isinstance(e.target, hm.Literal):  # "abc"[0]: a character
                todo.append(e.target)
        elif isinstance(e, hm.Cond):
            todo += [e.then, e.otherwise]
        elif isinstance(e, hm.ListExpr):
            todo += e.items
        elif isinstance(e, hm.Binary) and e.op == "+" and (
                isinstance(e.left, hm.ListExpr) or isinstance(e.right, hm.ListExpr)):
            todo += [e.left, e.right]  # a list concatenation: every element kept
        elif isinstance(e, hm.Call) and e.func == "choice" and e.func not in prims \
                and e.args:
            todo.append(e.args[0])
    out.lits.sort(key=lambda x: (x.loc.line, x.loc.col))
    return out


def _matches(pattern: str, event: str) -> bool:
    """Does ``on pattern`` receive ``emit event`` (``call.*``: ``call``, ``call.x``)?"""
    if pattern.endswith(".*"):
        stem = pattern[:-2]
        return event == stem or event.startswith(stem + ".")
    return pattern == event


def _facts(program: hm.Program, mach: hm.Machine, prims: ParamKinds) -> _Facts:
    f = _Facts(inputs={p.name for p in mach.inputs}, outputs={p.name for p in mach.outputs},
               assigns=[], calls=[], starts=[], feeds=[], emits=[], handles={}, bound=[])
    for v in [*mach.params, *mach.inputs, *mach.outputs, *mach.vars]:
        if v.default is not None:
            f.assigns.append((v.name, (v.default, None)))

    def bind(params: Sequence[str], args, kwargs, each) -> set[str]:
        given = set()
        for i, a in enumerate(args):
            if i < len(params):
                each(params[i], a)
                given.add(params[i])
        for k, a in kwargs.items():
            if k in params:
                each(k, a)
                given.add(k)
        return given

    # (node, the event of the transition it is in)
    stack: list[tuple[Any, str | None]] = [
        (getattr(mach, fld), None) for fld in mach.__dataclass_fields__
        if fld not in ("params", "inputs", "outputs", "vars")]
    stack += [(v.default, None) for v in [*mach.params, *mach.inputs, *mach.outputs,
                                          *mach.vars]]
    while stack:
        n, ev = stack.pop()
        if isinstance(n, hm.Transition):
            ev = n.event
        if isinstance(n, hm.Call) and n.func in prims:
            ps = dict(prims[n.func])
            bind(list(ps), n.args, n.kwargs,
                 lambda p, a, ps=ps, ev=ev: f.calls.append(((a, ev), _kinds(ps[p]) - {None})))
        elif isinstance(n, hm.Start) and n.machine in program.machines:
            child = program.machines[n.machine]
            given = bind([c.name for c in child.params], n.args, n.kwargs,
                         lambda p, a, m=n.machine, ev=ev: f.starts.append((m, p, (a, ev))))
            f.bound.append((n.machine, given))
            if n.var is not None:
                f.handles.setdefault(n.var, set()).add(n.machine)
        elif isinstance(n, hm.Assign):
            t = n.target
            if isinstance(t, hm.Name):
                f.assigns.append((t.name, (n.value, ev)))
            elif isinstance(t, hm.Field) and isinstance(t.target, hm.Name):
                f.feeds.append((t.target.name, t.name, (n.value, ev)))
        elif isinstance(n, hm.Emit):
            f.emits.extend((n.event, i, (a, ev)) for i, a in enumerate(n.args))
        if isinstance(n, (list, tuple)):
            stack.extend((x, ev) for x in n)
        elif isinstance(n, dict):
            stack.extend((x, ev) for x in n.values())
        elif hasattr(n, "__dataclass_fields__") and not isinstance(n, hm.Loc):
            stack.extend((getattr(n, fld), ev) for fld in n.__dataclass_fields__)
    return f


class NameFlow:
    """Which values of a program's machines reach a primitive parameter of a kind.

    A flow-insensitive backward dataflow over every machine at once: a name used
    (itself, as an element, as a branch of ``a if c else b``: :func:`_values`) as the
    argument of a primitive parameter of kind K needs K; a name assigned to a
    variable needing K -- by its declaration (``var t = paintings[i]``) or by any
    action anywhere in the machine (``t = subject``) -- needs K too, transitively
    (chains of aliases); an argument of ``start M(..)`` needs what M's parameter
    needs, a value written to a child's input (``h.who = x``, h assigned ``start
    M``) what that input needs, a child's output read (``t = h.current``) what its
    reader needs (so the child's values written to it do), and an event's argument
    (``emit attend(actor, x)``) what the machines receiving it (``on attend``,
    ``on attend.*``) do with it (``t = event[1]``).  Conservative: a variable
    assigned from several names passes its kinds to each of them, a machine's
    parameter needs what any of its launchers' uses need (not one context per
    launch), an event's argument what any receiver of the program does with it.
    Iterated to the fixpoint (machines starting each other, recursively
    included).

    Beside every kind a value *may* be used as (:meth:`params`), the kinds it is
    used as *directly* (:meth:`must`): written in a primitive's argument (``x``,
    ``x[i]``, ``a if c else x``, ...), or in a ``start``'s argument for a parameter
    the child uses directly -- what the value certainly must name when the call is
    reached, where a kind reached through a variable may belong to another of the
    values the variable holds (``arg = event[1]`` for two events, then
    ``look_at(a, arg)`` in one state and ``search(a, arg)`` in another).  The
    literals collected (:meth:`literals`) are all written at their call, start or
    emit: their ``must`` is the kinds of that place's direct uses."""

    def __init__(self, program: hm.Program, prims: ParamKinds):
        self.program = program
        self.prims = prims
        self.facts = {name: _facts(program, m, prims) for name, m in program.machines.items()}
        self.need: dict[str, dict[str, set]] = {name: {} for name in program.machines}
        self.direct: dict[str, dict[str, set]] = {name: {} for name in program.machines}
        #: (the event a transition receives, argument position) -> kinds
        self.event_need: dict[tuple[str, int], set] = {}
        changed = True
        while changed:
            changed = False
            for name, f in self.facts.items():
                changed |= self._pass(name, f)

    def _child_need(self, f: _Facts, handle: str, inp: str) -> set:
        out: set = set()
        for m in f.handles.get(handle, ()):
            if inp in self.facts[m].inputs:
                out |= self.need[m].get(inp, set())
        return out

    def _emit_need(self, event: str, i: int) -> set:
        out: set = set()
        for (pattern, j), kinds in self.event_need.items():
            if j == i and _matches(pattern, event):
                out |= kinds
        return out

    def _pass(self, name: str, f: _Facts) -> bool:
        need = self.need[name]
        changed = False

        def add(at: _At, kinds: set, direct: set | None = None) -> None:
            nonlocal changed
            if not kinds:
                return
            refs = _values(at, self.prims)
            wants: list[tuple[dict, Any, set]] = []
            if direct:  # the names written at the call itself
                wants += [(self.direct[name], n, direct) for n in refs.names]
            wants += [(need, n, kinds) for n in refs.names]
            wants += [(self.need[m], out, kinds) for h, out in refs.fields
                      for m in f.handles.get(h, ()) if out in self.facts[m].outputs]
            wants += [(self.event_need, key, kinds) for key in refs.events]
            for where, key, ks in wants:
                have = where.setdefault(key, set())
                if not ks <= have:
                    have |= ks
                    changed = True

        for at, kinds in f.calls:
            add(at, kinds, kinds)
        for m, p, at in f.starts:
            add(at, self.need[m].get(p, set()), self.direct[m].get(p, set()))
        for h, inp, at in f.feeds:
            add(at, self._child_need(f, h, inp))
        for ev, i, at in f.emits:
            add(at, self._emit_need(ev, i))
        for v, at in f.assigns:
            add(at, need.get(v, set()))
        return changed

    def params(self, machine: str) -> dict[str, set]:
        """The parameters of ``machine`` whose value reaches a primitive parameter
        of a kind, with those kinds."""
        if machine not in self.program.machines:
            return {}
        need = self.need[machine]
        return {p.name: set(need[p.name]) for p in self.program.machines[machine].params
                if need.get(p.name)}

    def must(self, machine: str) -> dict[str, set]:
        """The parameters of ``machine`` used directly (itself or as an element) as
        a primitive parameter of a kind, with those kinds (see the class)."""
        if machine not in self.program.machines:
            return {}
        direct = self.direct[machine]
        return {p.name: set(direct[p.name]) for p in self.program.machines[machine].params
                if direct.get(p.name)}

    def literals(self, machine: str) -> list[NameLiteral]:
        """The string literals that reach a primitive parameter of a kind in
        ``machine`` and the machines it may start (transitively), in source order;
        a child's parameter default only when some ``start`` of it leaves that
        parameter out."""
        reach = _reachable(self.program, machine)
        omitted: dict[str, set[str]] = {}
        for m in reach:
            for child, given in self.facts[m].bound:
                params = {c.name for c in self.program.machines[child].params}
                omitted.setdefault(child, set()).update(params - given)
        out: list[NameLiteral] = []

        def lits(m: str, at: _At, kinds: set, param: str | None = None,
                 direct: set | None = None) -> None:
            if kinds:
                out.extend(NameLiteral(m, x.loc, str(x.value), frozenset(kinds), param,
                                       frozenset(direct or ()))
                           for x in _values(at, self.prims).lits)

        for m in reach:
            f, need = self.facts[m], self.need[m]
            for at, kinds in f.calls:
                lits(m, at, kinds, direct=kinds)
            for child, p, at in f.starts:
                lits(m, at, self.need[child].get(p, set()),
                     direct=self.direct[child].get(p, set()))
            for h, inp, at in f.feeds:
                lits(m, at, self._child_need(f, h, inp))
            for ev, i, at in f.emits:
                lits(m, at, self._emit_need(ev, i))
            for v in self.program.machines[m].params:
                if v.default is not None and (m == machine or v.name in omitted.get(m, ())):
                    lits(m, (v.default, None), need.get(v.name, set()), v.name,
                         self.direct[m].get(v.name, set()))
        uniq = {(x.loc.file, x.loc.line, x.loc.col, x.value): x for x in out}
        return [uniq[k] for k in sorted(uniq)]


def machine_name_params(program: hm.Program, machine: str,
                        prims: ParamKinds) -> dict[str, set]:
    """The parameters of ``machine`` whose value reaches a primitive parameter of a
    (non-None) kind, with those kinds: directly or as an element
    (``paintings[i]``), through the machine's variables (:class:`NameFlow`) and
    through the machines it starts (a parameter passed to several places gets
    every kind)."""
    return NameFlow(program, prims).params(machine)


def _reachable(program: hm.Program, machine: str) -> list[str]:
    out: list[str] = []
    todo, seen = [machine], set()
    while todo:
        name = todo.pop(0)
        if name in seen or name not in program.machines:
            continue
        seen.add(name)
        out.append(name)
        todo.extend(started_machines(program.machines[name]))
    return out


def machine_resources(program: hm.Program, machine: str) -> dict[str, str]:
    """Every resource a machine may hold -- its own and those of the machines it may
    start, transitively -- mapped to the first machine using it."""
    out: dict[str, str] = {}
    for name in _reachable(program, machine):
        mach = program.machines[name]
        for r in list(mach.resources) + _uses(mach.body):
            out.setdefault(r, name)
    return out


def _uses(region) -> list[str]:
    out: list[str] = []
    if region is not None:
        for st in region.states.values():
            out.extend(st.uses)
            for sub in st.regions:
                out.extend(_uses(sub))
    return out


def started_machines(node) -> list[str]:
    """Names of the machines a model node starts (``start M()``), in source order."""
    out: list[str] = []
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, hm.Start):
            out.append(n.machine)
        if isinstance(n, (list, tuple)):
            stack.extend(reversed(n))
        elif isinstance(n, dict):
            stack.extend(reversed(list(n.values())))
        elif hasattr(n, "__dataclass_fields__"):
            stack.extend(reversed([getattr(n, f) for f in n.__dataclass_fields__]))
    return out
