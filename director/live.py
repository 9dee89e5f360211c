"""Real-time play (``director run --live``): the events a user types, and the pacing
clock that holds the simulation to the wall clock and measures how well it holds.

The simulation steps at the story's fixed ``dt`` (25 ticks a second at 40 ms); in a
live run :meth:`LiveClock.pace` is called after every tick with the simulated time
reached and sleeps until the wall clock has caught up.  A tick that ends after its
wall-clock deadline is **late**: the run then lags behind real time (the user sees a
typed ``phone_ring`` answered later than one tick).  :meth:`LiveClock.stats` gives the
tick rate held, the late ticks (more than one tick behind) and the worst lag;
``director run --live`` prints them at the end and ``tools/bench/engine_bench.py
--live`` measures them on the street and the night grocery with the phone typed in.

The clock starts at the first tick (the first call of :meth:`source`, made by the
engine before it steps tick 0), not when the story is loaded: loading the humanoid
and compiling the behaviours take no simulated time.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable


class LiveClock:
    """The user-event source and the pacing of a live run.

    ``known``: the story's interactive events (others typed are refused with a
    message); ``dt``: the simulation tick (s); ``say``: where messages go (stderr);
    ``show_every``: print the simulated time every that many simulated seconds (0:
    never); ``clock`` / ``sleep``: the wall clock (tests give a simulated one)."""

    def __init__(self, known: Iterable[str], dt: float,
                 say: Callable[[str], None] | None = None, show_every: float = 1.0,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep):
        self.known = set(known)
        self.dt = float(dt)
        self.say = say or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.show_every = float(show_every)
        self.queue: queue.Queue[str] = queue.Queue()
        self.start: float | None = None
        self._shown = -1
        self.ticks = 0
        self.late = 0  # ticks that ended more than one tick after their deadline
        self.max_behind = 0.0  # s
        self.end: float | None = None
        self._clock, self._sleep = clock, sleep

    # -- input ------------------------------------------------------------------------
    def read_stdin(self) -> None:
        """Read typed event names from standard input in a daemon thread."""

        def reader():
            for line in sys.stdin:
                self.type(line)

        threading.Thread(target=reader, daemon=True, name="live-stdin").start()

    def type(self, line: str) -> None:
        """One line typed by the user (at most 1 000 characters are read)."""
        name = line.strip()[:1000]
        if name:
            self.queue.put(name)

    def source(self) -> list[str]:
        """The events typed since the last tick (the engine's ``event_source``)."""
        if self.start is None:
            self.start = self._clock()
        out = []
        while True:
            try:
                name = self.queue.get_nowait()
            except queue.Empty:
                return out
            if name not in self.known:  # the story declares what a user may trigger
                self.say(f"director: unknown event {name!r}; the story's interactive "
                         f"events: {', '.join(sorted(self.known)) or 'none'}")
                continue
            out.append(name)

    # -- pacing -------------------------------------------------------------------------
    def pace(self, sim_t: float) -> None:
        """After a tick reaching ``sim_t``: sleep until the wall clock has caught up,
        counting the tick late if it ended more than one tick after its deadline."""
        now = self._clock()
        if self.start is None:
            self.start = now
        lag = sim_t - (now - self.start)  # > 0: ahead of real time
        self.ticks += 1
        if -lag > self.max_behind:
            self.max_behind = -lag
        if -lag > self.dt:
            self.late += 1
        if lag > 0:
            self._sleep(lag)
        self.end = self._clock()
        if self.show_every > 0 and int(sim_t / self.show_every + 1e-9) > self._shown:
            self._shown = int(sim_t / self.show_every + 1e-9)
            self.say(f"director: t = {sim_t:5.1f} s")

    def stats(self) -> dict:
        """``ticks``, ``tick_rate`` (ticks per wall second held, the story's rate when
        the run keeps up), ``late_ticks``, ``max_behind_ms``."""
        wall = (self.end or 0.0) - (self.start or 0.0)
        return {"ticks": self.ticks, "tick_rate": self.ticks / wall if wall > 0 else 0.0,
                "target_rate": 1.0 / self.dt, "late_ticks": self.late,
                "max_behind_ms": 1000.0 * self.max_behind}

    def summary(self) -> str:
        s = self.stats()
        return (f"director: live: {s['ticks']} ticks at {s['tick_rate']:.1f} per second "
                f"(the story's rate {s['target_rate']:g}), {s['late_ticks']} more than one "
                f"tick late, at worst {s['max_behind_ms']:.0f} ms behind real time")
