"""Hot reload: edit a behaviour file while it runs (the original HPTS had an
interpreter for live edits).

A :class:`Watcher` remembers every source file of the running program (the
root files and their imports) by modification time, size and SHA-1.  Called
at a tick boundary (``watcher.poll(rt)``, e.g. as ``rt.run(d, on_tick=...)``),
it notices a changed file, recompiles the root files, and

* on success swaps the definitions into the runtime
  (:meth:`hpts.runtime.Runtime.swap_program`): every instance keeps its current
  states by name where they still exist (else its region's initial state) and
  its variables by name -- no entry action re-runs, timers restart;
* on a compile error keeps running the old version and reports the
  diagnostics (``file:line:col: message`` with the line and a caret).

The outcome is returned as a :class:`ReloadResult`, printed by ``hpts run
--watch``, and written to the trace as ``{"t": ..., "reload": "ok" | "error",
"files": [...], "notes": [...]}``.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from hpts.diagnostics import CompileError
from hpts.expr import HptsRuntimeError
from hpts.instances import Instance, Slot
from hpts.lowering import CMachine, CRegion, _cfg_states
from hpts.model import Program


@dataclass
class ReloadResult:
    ok: bool
    changed: list[str]
    notes: list[str] = field(default_factory=list)
    report: str = ""  # the compiler's diagnostics when not ok


def _stamp(path: str) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def _digest(path: str) -> str | None:
    try:
        return hashlib.sha1(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


class Watcher:
    """Watches a program's source files; recompiles and swaps on change."""

    def __init__(self, roots: Iterable[str | Path], program: Program,
                 compile_fn: Callable[[list[str]], Program] | None = None,
                 every: int = 1) -> None:
        if compile_fn is None:
            from hpts.compiler import compile_files as compile_fn
        self.roots = [str(r) for r in roots]
        self.compile_fn = compile_fn
        self.every = max(1, int(every))
        self._remember(program.files or self.roots)
        self.results: list[ReloadResult] = []

    def _remember(self, files: Iterable[str]) -> None:
        self.files = {str(f): (_stamp(str(f)), _digest(str(f))) for f in files}

    def changed_files(self) -> list[str]:
        """Files whose content differs from the last compiled version."""
        out = []
        for f, (stamp, digest) in self.files.items():
            now = _stamp(f)
            if now == stamp:
                continue
            if _digest(f) != digest:
                out.append(f)
            else:
                self.files[f] = (now, digest)  # touched, same bytes
        return out

    def poll(self, rt) -> ReloadResult | None:
        """Check the files (every ``every`` ticks); reload if one changed."""
        if rt.tick % self.every:
            return None
        changed = self.changed_files()
        if not changed:
            return None
        try:
            program = self.compile_fn(self.roots)
        except CompileError as e:
            res = ReloadResult(False, changed, report=str(e))
            # do not report the same broken version again
            for f in changed:
                self.files[f] = (_stamp(f), _digest(f))
        else:
            try:
                notes = rt.swap_program(program)
            except HptsRuntimeError as e:
                res = ReloadResult(False, changed, report=str(e))
                for f in changed:
                    self.files[f] = (_stamp(f), _digest(f))
            else:
                self._remember(program.files or self.roots)
                res = ReloadResult(True, changed, notes)
        self.results.append(res)
        if rt.listeners:
            rt._record({"t": rt.time, "reload": "ok" if res.ok else "error",
                        "files": res.changed, "notes": res.notes if res.ok else
                        res.report.splitlines()[:1]})
        return res


# ---------------------------------------------------------------- the swap

def swap_program(self, program: Program) -> list[str]:
    """Swap in new machine definitions at a tick boundary (see :mod:`hpts.reload`).

    Each instance keeps its current states by name where they still exist
    (else the region's initial state) and its variables by name (new ones
    get their defaults).  Returns notes about what could not be kept.
    """
    if self._in_step:
        raise RuntimeError("swap_program is only allowed between ticks")
    new = {name: CMachine(mach, program, self.dt) for name, mach in program.machines.items()}
    missing = sorted({p for cm in new.values() for p in cm.primitives if not self.host.has(p)})
    if missing:
        raise HptsRuntimeError(f"the host has no primitive {', '.join(missing)}")
    notes: list[str] = []
    t = self.tick
    bound: dict[tuple, CMachine] = {}
    for inst in self.instances:  # bound compilations first: a clash changes nothing
        if inst.cm.bind and inst.cm.name in new:
            self._bound_machine(new[inst.cm.name].model, program, inst.cm.bind, bound)
    for inst in self.instances:
        cm = new.get(inst.cm.name)
        if cm is None:
            notes.append(f"{inst.name}: machine {inst.cm.name} is gone; kept the old one")
            continue
        if inst.cm.bind:  # a bound instance keeps its bindings
            cm = self._bound_machine(cm.model, program, inst.cm.bind, bound)
        if inst.stopped or inst.top is None:
            inst.cm = cm
            continue
        old_cfg = _names_cfg(inst.top.config())
        old_history = {path: _names_cfg(cfg) for path, cfg in inst.history.items()}
        for s in list(inst.top.walk()):
            self._unregister(s)
            for r in s.state.uses:
                self._release(inst, r)
            s.alive = False
        inst.cm = cm
        inst.prio_tick = -1
        for spec, f in cm.defaults:
            if spec.name not in inst.vars:
                inst.local.clear()
                inst.vars[spec.name] = f(inst) if f is not None else None
        for name in [k for k in inst.vars if k not in cm.scope.variables]:
            del inst.vars[name]
        cfg = _resolve_cfg(cm.top, old_cfg, notes, inst.name)
        entered = {id(s): s for s in _cfg_states(cfg)}
        inst.top = Slot(inst, cm.top, None)
        _rebuild(self, inst, inst.top, cfg, t, entered)
        inst.history = {}
        regions = {r.path: r for r in cm.regions}
        for path, named in old_history.items():  # remembered states, by name too
            if path in regions and named[0] in regions[path].states:
                inst.history[path] = _resolve_cfg(regions[path], named, [], inst.name)
        inst.finished = inst.top.state.final
    self.machines.update(new)
    self._unpark_all()  # new definitions, new priorities: every region evaluated again
    self._patterns = self._patterns or any(tr.prefix is not None for cm in new.values()
                                           for st in cm.states for tr in st.transitions)
    self._bound_cms = bound
    self.program = program
    for _i, _n in self._buf:
        _i.pending.clear()
    self._buf.clear()
    self._emit_resources()
    self._hand_over()
    return notes


def _rebuild(self, inst: Instance, slot: Slot, cfg, t: int, entered) -> None:
    """Re-create a slot tree without running entry actions (hot reload)."""
    st, subs = cfg
    slot.state, slot.entered, slot.ev_tick = st, t, -1
    slot.min_t = st.min_c or 0
    slot.max_t = st.max_c
    slot.after = [0] * len(st.transitions) if any(
        tr.after_f is not None for tr in st.transitions) else None
    slot.every_t = st.every_c or 0
    slot.next_during = t
    for r in st.uses:
        h = self.holders.get(r)
        if h is not None and h is not inst:
            continue  # cannot take it: the state runs without it until it changes
        self._acquire(inst, r, t)
    self._register(slot, t)
    slot.subs = []
    for reg, sub in zip(st.regions, subs):
        child = Slot(inst, reg, slot)
        slot.subs.append(child)
        _rebuild(self, inst, child, sub, t, entered)


def _names_cfg(cfg):
    st, subs = cfg
    return (st.name, {s[0].region.name: _names_cfg(s) for s in subs})


def _resolve_cfg(region: CRegion, named, notes: list, who: str):
    name, subs = named
    st = region.states.get(name)
    if st is None:
        notes.append(f"{who}: state {name} is gone; entered {region.initial.name}")
        return region.initial.init_cfg
    out = []
    for reg in st.regions:
        if reg.name in subs:
            out.append(_resolve_cfg(reg, subs[reg.name], notes, who))
        else:
            out.append(reg.initial.init_cfg)
    return (st, tuple(out))

