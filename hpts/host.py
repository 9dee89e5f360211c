"""The host interface: everything hpts knows of the world around it.

A :class:`Host` (the 3D engine, or :class:`hpts.stubhost.StubHost` for
``hpts run``) registers

* **primitives** ``name -> callable(ctx, *args, **kwargs)`` that a behaviour calls
  like a function (``shot = look_at(camera, p, 2.0)``).  A primitive returns a
  plain value (number, string, bool, list, none), a :class:`~hpts.expr.Record`,
  or a :class:`TaskHandle` -- a long-running task whose ``status`` the host
  updates every tick (``running`` / ``done`` / ``impossible``; also ``stopped``
  after ``stop h``) and which transitions read (``-> Next when shot.done``);
* **event sources** ``callable(time) -> iterable of (name, args)`` polled at the
  start of every tick.

``ctx`` is a :class:`CallContext`: the current time, the calling machine's
unique name and the run's seeded random generator.  hpts knows nothing else of
the host: no cameras, no humanoids.  Host hooks called by the runtime:
:meth:`Host.begin_tick` (update tasks), :meth:`Host.poll` (events),
:meth:`Host.on_event` (every delivered event, e.g. for a stub to finish tasks).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from hpts.expr import RuntimeValue

RUNNING, DONE, IMPOSSIBLE, STOPPED = "running", "done", "impossible", "stopped"
STATUSES = (RUNNING, DONE, IMPOSSIBLE, STOPPED)


class TaskHandle(RuntimeValue):
    """A host task's handle: fields ``.done .impossible .running .status .error``.

    The host moves it with :meth:`finish` / :meth:`fail`; ``stop h`` in a
    behaviour calls :meth:`cancel` (which calls the host's ``on_cancel``).
    ``error`` is a number the host may set (e.g. the remaining image error).
    """

    __slots__ = ("name", "status", "error", "started", "on_cancel", "on_suspend", "suspended")
    kind = "task handle"

    def __init__(self, name: str, started: float = 0.0,
                 on_cancel: Callable[[TaskHandle], None] | None = None,
                 on_suspend: Callable[[TaskHandle, bool], None] | None = None):
        self.name = name
        self.status = RUNNING
        self.error = 0.0
        self.started = started
        self.on_cancel = on_cancel
        self.on_suspend = on_suspend
        self.suspended = False

    def hpts_field(self, name: str) -> object:
        if name == "done":
            return self.status == DONE
        if name == "impossible":
            return self.status == IMPOSSIBLE
        if name == "running":
            return self.status == RUNNING
        if name == "status":
            return self.status
        if name == "error":
            return self.error
        if name == "name":
            return self.name
        raise KeyError(name)

    def finish(self, error: float = 0.0) -> None:
        if self.status == RUNNING:
            self.status, self.error = DONE, error

    def fail(self, error: float = 0.0) -> None:
        if self.status == RUNNING:
            self.status, self.error = IMPOSSIBLE, error

    def cancel(self) -> None:
        if self.status == RUNNING:
            self.status = STOPPED
            if self.on_cancel is not None:
                self.on_cancel(self)

    def suspend(self, flag: bool) -> None:
        self.suspended = flag
        if self.on_suspend is not None:
            self.on_suspend(self, flag)

    def __repr__(self) -> str:
        return f"<task {self.name} {self.status}>"


@dataclass
class CallContext:
    """What a primitive learns about its caller."""

    time: float
    machine: str
    rng: object  # numpy.random.Generator of the run


class Host:
    """A registry of primitives and event sources (subclass or fill it)."""

    def __init__(self) -> None:
        self.primitives: dict[str, Callable] = {}
        self.sources: list[Callable[[float], Iterable]] = []

    def register(self, name: str, fn: Callable) -> None:
        """Register a primitive ``fn(ctx, *args, **kwargs)`` callable as ``name(...)``."""
        self.primitives[name] = fn

    def add_event_source(self, source: Callable[[float], Iterable]) -> None:
        """``source(time)`` returns the events ``(name, args)`` happening now."""
        self.sources.append(source)

    def has(self, name: str) -> bool:
        return name in self.primitives

    def lookup(self, name: str) -> Callable | None:
        return self.primitives.get(name)

    # hooks --------------------------------------------------------------
    def begin_tick(self, time: float, dt: float) -> None:
        """Called first in every tick: update task handles."""

    def poll(self, time: float) -> list[tuple[str, list]]:
        out: list[tuple[str, list]] = []
        for s in self.sources:
            for item in s(time) or ():
                if isinstance(item, str):
                    out.append((item, []))
                else:
                    name, args = item
                    out.append((name, list(args)))
        return out

    def on_event(self, name: str, args: list) -> None:
        """Called for every event delivered to the machines."""
