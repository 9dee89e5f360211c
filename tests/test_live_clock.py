"""The pacing clock of ``director run --live``: late ticks and lag, on a simulated
wall clock (no sleeping in the test)."""

from __future__ import annotations

from director.live import LiveClock


class FakeWall:
    def __init__(self):
        self.t = 100.0

    def clock(self):
        return self.t

    def sleep(self, s):
        self.t += s


def test_a_run_that_keeps_up_is_never_late_and_holds_the_story_rate():
    wall, said = FakeWall(), []
    c = LiveClock({"phone_ring"}, 0.04, say=said.append, clock=wall.clock,
                  sleep=wall.sleep)
    c.source()  # the first tick starts the clock
    for k in range(50):
        wall.t += 0.012  # a 12 ms tick
        c.pace((k + 1) * 0.04)
    s = c.stats()
    assert s["late_ticks"] == 0 and s["ticks"] == 50
    assert abs(s["tick_rate"] - 25.0) < 1e-6 and s["max_behind_ms"] == 0.0
    assert said == ["director: t =   0.0 s", "director: t =   1.0 s", "director: t =   2.0 s"]


def test_slow_ticks_are_counted_late_and_the_worst_lag_is_kept():
    wall = FakeWall()
    c = LiveClock(set(), 0.04, say=lambda m: None, clock=wall.clock, sleep=wall.sleep)
    c.source()
    for k in range(20):
        wall.t += 0.150 if k == 5 else 0.010  # one 150 ms tick (an eye render, say)
        c.pace((k + 1) * 0.04)
    s = c.stats()
    # 150 ms at tick 5: 110 ms behind, caught up after 4 ticks of 30 ms slack
    assert s["late_ticks"] == 3
    assert abs(s["max_behind_ms"] - 110.0) < 1e-6
    assert "3 more than one tick late" in c.summary()


def test_typed_events_outside_the_story_are_refused_with_a_message():
    said = []
    c = LiveClock({"phone_ring"}, 0.04, say=said.append)
    c.type("  phone_ring \n")
    c.type("phone_rnig\n")
    c.type("\n")
    assert c.source() == ["phone_ring"]
    assert len(said) == 1 and "phone_rnig" in said[0] and "phone_ring" in said[0]


def test_the_live_printer_names_an_events_arguments(capsys):
    """Audit (session 5): `--live` printed "event scene" without the scene's name."""
    from director.cli import live_printer

    live_printer({"t": 4.52, "event": "scene", "args": ["shop_walk"]})
    live_printer({"t": 22.84, "event": "line",
                   "args": ["jean", "Good evening. Just these, please. " * 3, "sara"]})
    live_printer({"t": 58.0, "event": "phone_ring", "args": []})
    err = capsys.readouterr().err.splitlines()
    assert err[0].endswith("event scene(shop_walk)")
    assert "event line(jean, Good evening." in err[1] and "…, sara)" in err[1]
    assert err[2].endswith("event phone_ring")
