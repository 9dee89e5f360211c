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
