"""Static analysis of compiled programs for a host: which machine parameters reach
which primitive parameters, which resources a machine may hold.

A host (the director) uses it to check, when a story is loaded, the arguments its
behaviours are launched with -- long before a run would fail at the call.  hpts
knows nothing of the host's world: the host passes its primitive signatures, as
``{primitive: [(parameter, kind or None), ...]}`` (:func:`param_kinds` builds that
from the host-signatures dict of ``hpts check --host``); a kind is any label the
host chooses (None: a parameter whose value is not checked).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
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


def machine_name_params(program: hm.Program, machine: str, prims: ParamKinds,
                        _seen: set[str] | None = None) -> dict[str, set]:
    """The parameters of ``machine`` whose value reaches a primitive parameter of a
    (non-None) kind, with those kinds: those the machine passes (itself, or an
    element of it: ``paintings[i]``) to such a parameter, directly or through the
    machines it starts (a parameter passed to several places gets every kind)."""
    seen = set() if _seen is None else _seen
    if machine in seen or machine not in program.machines:
        return {}
    seen.add(machine)
    mach = program.machines[machine]
    own = {p.name for p in mach.params}
    out: dict[str, set] = {}

    def param_of(e):
        if isinstance(e, hm.Name) and e.name in own:
            return e.name
        if isinstance(e, hm.Index) and isinstance(e.target, hm.Name) and e.target.name in own:
            return e.target.name
        return None

    def bind(params: Sequence[tuple[str, Any]], args, kwargs):
        names = [n for n, _ in params]
        for i, a in enumerate(args):
            p = param_of(a)
            if p is not None and i < len(params) and params[i][1]:
                out.setdefault(p, set()).update(_kinds(params[i][1]))
        for k, a in kwargs.items():
            p = param_of(a)
            if p is not None and k in names and params[names.index(k)][1]:
                out.setdefault(p, set()).update(_kinds(params[names.index(k)][1]))

    stack: list[Any] = [mach.body, [p.default for p in mach.params if p.default is not None]]
    stack += [getattr(mach, f) for f in mach.__dataclass_fields__ if f not in ("body",
                                                                                "params")]
    while stack:
        n = stack.pop()
        if isinstance(n, hm.Call) and n.func in prims:
            bind(prims[n.func], n.args, n.kwargs)
        elif isinstance(n, hm.Start) and n.machine in program.machines:
            child = program.machines[n.machine]
            sub = machine_name_params(program, n.machine, prims, seen)
            bind([(c.name, sub.get(c.name)) for c in child.params], n.args, n.kwargs)
        if isinstance(n, (list, tuple)):
            stack.extend(n)
        elif isinstance(n, dict):
            stack.extend(n.values())
        elif hasattr(n, "__dataclass_fields__") and not isinstance(n, hm.Loc):
            stack.extend(getattr(n, f) for f in n.__dataclass_fields__)
    return out


def machine_resources(program: hm.Program, machine: str) -> dict[str, str]:
    """Every resource a machine may hold -- its own and those of the machines it may
    start, transitively -- mapped to the first machine using it."""
    out: dict[str, str] = {}
    todo, seen = [machine], set()
    while todo:
        name = todo.pop(0)
        if name in seen or name not in program.machines:
            continue
        seen.add(name)
        mach = program.machines[name]
        for r in list(mach.resources) + _uses(mach.body):
            out.setdefault(r, name)
        todo.extend(started_machines(mach))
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
