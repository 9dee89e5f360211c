"""The stub host of ``hpts run``: answers every primitive without a 3D engine.

This is a **stub**, on purpose and by name: it lets a behaviour run (and be
tested) with no camera, no character, no renderer.  Every primitive call, of
any name and any arguments, returns a :class:`~hpts.host.TaskHandle` that

* becomes ``done`` after ``task_time`` seconds (default 2 s, ``--task-time``);
* or follows a per-primitive rule (``--task NAME=RULE``): ``look_at=3s`` (done
  after 3 s), ``look_at=impossible`` (impossible at once),
  ``look_at=impossible@1.5s`` (impossible after 1.5 s), ``look_at=never``
  (runs until stopped);
* or is finished early by an event: ``task_done`` / ``task_impossible``
  (``--event task_done@4``) finish every running task, or only those of the
  primitives named in the event's arguments (``emit task_done("look_at")``).

Times are compared on the integer tick, so runs are deterministic.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass

from hpts.host import RUNNING, CallContext, Host, TaskHandle

DEFAULT_TASK_TIME = 2.0


@dataclass(frozen=True)
class TaskRule:
    outcome: str  # "done" | "impossible" | "never"
    after: float  # seconds


_DURATION = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*(ms|s|min)?\s*$")


def parse_duration(text: str) -> float:
    """``"2s"``, ``"500ms"``, ``"1.5min"`` or ``"3"`` -> seconds (ValueError otherwise)."""
    mt = _DURATION.match(text)
    if not mt:
        raise ValueError(f"not a duration: {text!r} (expected e.g. 2s, 500ms, 1.5min)")
    v = float(mt.group(1))
    unit = mt.group(2) or "s"
    return v / 1000.0 if unit == "ms" else v * 60.0 if unit == "min" else v


def parse_task_rule(text: str) -> tuple[str, TaskRule]:
    """``NAME=3s`` / ``NAME=impossible[@T]`` / ``NAME=never`` (ValueError otherwise)."""
    if "=" not in text:
        raise ValueError(f"bad --task {text!r}: expected NAME=3s, NAME=impossible[@T], NAME=never")
    name, rule = (s.strip() for s in text.split("=", 1))
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"bad --task {text!r}: {name!r} is not a primitive name")
    if rule == "never":
        return name, TaskRule("never", math.inf)
    if rule.startswith("impossible"):
        rest = rule[len("impossible"):]
        if not rest:
            return name, TaskRule("impossible", 0.0)
        if rest.startswith("@"):
            return name, TaskRule("impossible", parse_duration(rest[1:]))
        raise ValueError(f"bad --task {text!r}")
    if rule.startswith("done"):
        rule = rule[len("done"):].lstrip("@") or "0"
    return name, TaskRule("done", parse_duration(rule))


STUB_EVENTS = ("task_done", "task_impossible")  # the events the stub host itself listens to


class StubHost(Host):
    """Every primitive returns a task finishing after a set time (see module doc)."""

    def __init__(self, task_time: float = DEFAULT_TASK_TIME,
                 rules: dict[str, TaskRule] | None = None,
                 signatures: dict | None = None) -> None:
        super().__init__()
        # with a host's signatures (hpts.signatures, `hpts run --host`): exactly its
        # primitives, the same the checker knows; without: any name is a primitive
        self.signatures = ({p["name"]: p for p in signatures.get("primitives", [])}
                           if signatures is not None else None)
        if not (task_time >= 0 and math.isfinite(task_time)):
            raise ValueError(f"task time must be a finite number >= 0, got {task_time}")
        self.task_time = task_time
        self.rules = dict(rules or {})
        self.tasks: list[tuple[TaskHandle, TaskRule, int]] = []  # handle, rule, due tick
        # the last calls (time, machine, primitive, args), for tests and debugging
        self.calls: deque[tuple[float, str, str, tuple]] = deque(maxlen=10_000)
        self._tick = 0
        self._dt = 0.04

    def has(self, name: str) -> bool:
        return self.signatures is None or name in self.signatures or name in self.primitives

    def lookup(self, name: str):
        fn = self.primitives.get(name)
        if fn is not None:
            return fn

        def stub(ctx: CallContext, *args, **kwargs):
            return self._new_task(ctx, name, args)

        return stub

    def _new_task(self, ctx: CallContext, name: str, args: tuple) -> TaskHandle:
        rule = self.rules.get(name, TaskRule("done", self.task_time))
        h = TaskHandle(name, started=ctx.time)
        self.calls.append((ctx.time, ctx.machine, name, tuple(args)))
        if rule.outcome == "never":
            due = -1
        else:
            due = self._tick + max(0, math.ceil(rule.after / self._dt - 1e-9))
        self.tasks.append((h, rule, due))
        return h

    def begin_tick(self, time: float, dt: float) -> None:
        self._dt = dt
        self._tick = round(time / dt)
        keep = []
        for h, rule, due in self.tasks:
            if h.status != RUNNING:
                continue
            if due >= 0 and self._tick >= due:
                if rule.outcome == "impossible":
                    h.fail(1.0)
                else:
                    h.finish(0.0)
                continue
            keep.append((h, rule, due))
        self.tasks = keep

    def on_event(self, name: str, args: list) -> None:
        if name not in STUB_EVENTS:
            return
        names = {a for a in args if isinstance(a, str)}
        for h, _rule, _due in self.tasks:
            if h.status == RUNNING and (not names or h.name in names):
                if name == "task_done":
                    h.finish(0.0)
                else:
                    h.fail(1.0)
