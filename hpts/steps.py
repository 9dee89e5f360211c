"""The named payloads of a tick and the record :meth:`Runtime.step` returns.

* :class:`Proposal` -- a fireable transition of one active region (phase 2);
* :class:`Preemption` -- the forced transition sending a holder to its
  adaptation state (phase 3);
* :class:`Move` -- what phase 4 executes: a proposal chosen by the scheduler,
  or a preemption;
* :class:`StepRecord` -- what happened in one tick (like sismic's
  ``MacroStep``): events consumed, transitions fired, states entered and
  exited, resources granted and preempted, launches and stops, variable
  writes.  The JSON-lines trace is written from it
  (:meth:`StepRecord.trace_records`).
"""

from __future__ import annotations

# longest text of a written value in the trace (``--trace-vars``); longer values
# are cut and marked, so a trace line stays small whatever a behaviour builds
TRACE_VALUE_CHARS = 200


class Proposal:
    """Transition ``tr`` of the active region ``slot`` (of machine ``inst``) is
    fireable, with preference ``pref`` and the triggering event's arguments
    ``args``.  A proposal the scheduler chooses is executed as it is: it is a
    :class:`Move` without ``forced``."""

    __slots__ = ("inst", "slot", "tr", "pref", "args")
    forced = None

    def __init__(self, slot, tr, pref: float, args) -> None:
        self.inst, self.slot, self.tr, self.pref, self.args = slot.inst, slot, tr, pref, args

    def __repr__(self) -> str:
        to = (self.tr.target.name if self.tr.target is not None else
              "internal" if self.tr.internal else "resume")
        return f"<proposal {self.tr.source.name} -> {to} pref {self.pref}>"


class Preemption:
    """``slot`` (in state ``source``) is sent to adaptation state ``target``;
    ``why`` is the trace's text (``preempted: b taken by High#3 (2.0 > 1.0)``)."""

    __slots__ = ("slot", "target", "source", "why")

    def __init__(self, slot, target, source, why: str = "") -> None:
        self.slot, self.target, self.source, self.why = slot, target, source, why


class Move:
    """One region change executed in phase 4 that is not a proposal: ``forced``
    (a :class:`Preemption`, ``tr`` None).  Phase 4 reads the same fields of a
    chosen :class:`Proposal` (``inst slot tr args``, ``forced`` None)."""

    __slots__ = ("inst", "slot", "tr", "args", "forced")

    def __init__(self, inst, slot, tr, args, forced: Preemption | None = None) -> None:
        self.inst, self.slot, self.tr, self.args, self.forced = inst, slot, tr, args, forced


# ------------------------------------------------------------------- records


class EventDelivered:
    __slots__ = ('t', 'name', 'args', 'to')

    def __init__(self, t, name, args, to=None) -> None:
        self.t = t
        self.name = name
        self.args = args
        self.to = to

    def trace(self) -> dict:
        rec = {"t": self.t, "event": self.name, "args": self.args}
        if self.to is not None:
            rec["to"] = self.to
        return rec


class Fired:
    """A region changed state: ``source`` -> ``target`` (``source`` None: entered
    with its parent or at launch)."""

    __slots__ = ("t", "machine", "source", "target", "why", "path")

    def __init__(self, t, machine, source, target, why, path=None) -> None:
        self.t, self.machine, self.source, self.target = t, machine, source, target
        self.why, self.path = why, path

    def trace(self) -> dict:
        rec = {"t": self.t, "machine": self.machine, "from": self.source, "to": self.target,
               "why": self.why}
        if self.path is not None:
            rec["path"] = self.path
        return rec


class Exited:
    __slots__ = ('t', 'machine', 'state')

    def __init__(self, t, machine, state) -> None:
        self.t = t
        self.machine = machine
        self.state = state

    def trace(self) -> None:
        return None  # the trace says it with the Fired record


class ResourceChange:
    __slots__ = ('t', 'resource', 'holder', 'before')

    def __init__(self, t, resource, holder, before) -> None:
        self.t = t
        self.resource = resource
        self.holder = holder
        self.before = before

    def trace(self) -> dict:
        return {"t": self.t, "resource": self.resource, "holder": self.holder}


class Launched:
    __slots__ = ('t', 'machine', 'machine_type', 'parent', 'resources')

    def __init__(self, t, machine, machine_type, parent, resources=None) -> None:
        self.t = t
        self.machine = machine
        self.machine_type = machine_type
        self.parent = parent
        self.resources = resources

    def trace(self) -> dict:
        rec = {"t": self.t, "launch": self.machine, "machine_type": self.machine_type,
               "parent": self.parent}
        if self.resources:
            rec["resources"] = self.resources
        return rec


class Waiting:
    __slots__ = ('t', 'machine', 'resources')

    def __init__(self, t, machine, resources) -> None:
        self.t = t
        self.machine = machine
        self.resources = resources

    def trace(self) -> dict:
        return {"t": self.t, "waiting": self.machine, "for": self.resources}


class Stopped:
    __slots__ = ('t', 'machine')

    def __init__(self, t, machine) -> None:
        self.t = t
        self.machine = machine

    def trace(self) -> dict:
        return {"t": self.t, "stop": self.machine}


class Write:
    __slots__ = ('t', 'machine', 'name', 'value')

    def __init__(self, t, machine, name, value) -> None:
        self.t = t
        self.machine = machine
        self.name = name
        self.value = value

    def trace(self) -> dict:
        from hpts.trace import clean_bounded

        return {"t": self.t, "write": self.machine, "var": self.name,
                "value": clean_bounded(self.value, TRACE_VALUE_CHARS)}


class StepRecord:
    """What happened in one tick, in the order it happened (``items``), with
    views by kind.  ``Runtime.step()`` returns it; ``Runtime.last_step`` keeps
    the last one.  (The runtime appends plain tuples ``(kind, fields...)``; the
    record objects are made when first asked for.)"""

    __slots__ = ("tick", "time", "raw", "_items")

    def __init__(self, tick: int, time: float, raw: list | None = None) -> None:
        self.tick, self.time = tick, time
        self.raw = raw if raw is not None else []
        self._items: list | None = None

    @property
    def items(self) -> list:
        if self._items is None or len(self._items) != len(self.raw):
            self._items = [x[0](*x[1:]) if type(x) is tuple else x for x in self.raw]
        return self._items

    def _of(self, kind) -> list:
        return [x for x in self.items if isinstance(x, kind)]

    @property
    def events(self) -> list[EventDelivered]:
        """Events consumed (delivered) at this tick."""
        return self._of(EventDelivered)

    @property
    def transitions(self) -> list[Fired]:
        """Transitions fired (one per region change; launches and regions entered
        with their parent have ``source`` None)."""
        return [x for x in self.items if isinstance(x, Fired) and x.source is not None]

    @property
    def entered(self) -> list[tuple[str, str]]:
        """``(machine, state)`` of every state entered, outermost first."""
        return [(x.machine, x.target) for x in self.items if isinstance(x, Fired)]

    @property
    def exited(self) -> list[tuple[str, str]]:
        """``(machine, state)`` of every state exited, innermost first."""
        return [(x.machine, x.state) for x in self.items if isinstance(x, Exited)]

    @property
    def granted(self) -> list[ResourceChange]:
        """Resources that changed holder (taken or released)."""
        return self._of(ResourceChange)

    @property
    def preempted(self) -> list[Fired]:
        """Forced transitions to adaptation states."""
        return [x for x in self.transitions if x.why.startswith("preempted")]

    @property
    def writes(self) -> list[Write]:
        """Variable writes applied at this tick (machine, name, value)."""
        return self._of(Write)

    @property
    def launched(self) -> list[Launched]:
        return self._of(Launched)

    @property
    def stopped(self) -> list[Stopped]:
        return self._of(Stopped)

    def trace_records(self, writes: bool = False):
        """The JSON-lines trace records of this tick, in order (variable writes
        only with ``writes=True``: ``hpts run --trace-vars``)."""
        for x in self.items:
            if not writes and isinstance(x, Write):
                continue
            rec = x.trace()
            if rec is not None:
                yield rec
