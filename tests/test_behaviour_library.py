"""The thesis's automata (stories/behaviours/) run with the stub host, and their
traces show the thesis's behaviour."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hpts.cli import main as hpts_main

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / "stories" / "behaviours"


def run(tmp_path: Path, *argv: str) -> list[dict]:
    trace = tmp_path / "trace.jsonl"
    code = hpts_main([*argv, "--trace", str(trace)])
    assert code == 0
    return [json.loads(line) for line in trace.read_text().splitlines() if line.strip()]


def state_changes(trace: list[dict], machine: str) -> list[dict]:
    return [r for r in trace if "to" in r and machine in r.get("machine", "")]


def holders(trace: list[dict], resource: str) -> list[tuple[float, str | None]]:
    return [(r["t"], r["holder"]) for r in trace if r.get("resource") == resource]


def holder_at(changes: list[tuple[float, str | None]], t: float) -> str | None:
    current = None
    for when, who in changes:
        if when <= t:
            current = who
    return current


def test_every_library_file_compiles(capsys: pytest.CaptureFixture[str]) -> None:
    files = sorted(str(p) for p in LIB.glob("*.hpts"))
    assert len(files) >= 6
    assert hpts_main(["check", *files]) == 0


def test_director_competition_fig_5_11(tmp_path: Path) -> None:
    trace = run(
        tmp_path,
        "run",
        str(LIB / "director.hpts"),
        "--machine",
        "Director",
        "--duration",
        "30",
        "--event",
        "dialogue_start@5",
        "--event",
        "dialogue_end@15",
    )
    vp = holders(trace, "viewpoint")
    assert vp, "no viewpoint changes in the trace"
    # the room behaviour films until the dialogue starts
    for t in (1.0, 3.0, 4.9):
        assert "RoomFilming" in (holder_at(vp, t) or ""), (t, vp)
    # the dialogue holds the viewpoint from shortly after 5 until shortly after 15
    for t in (5.5, 8.0, 12.0, 14.9):
        assert "Dialogue" in (holder_at(vp, t) or ""), (t, vp)
    # and the room behaviour takes it back afterwards
    for t in (15.6, 20.0, 29.0):
        assert "RoomFilming" in (holder_at(vp, t) or ""), (t, vp)

    room = state_changes(trace, "RoomFilming")
    into_pause = [r for r in room if r["to"] == "Pause"]
    assert len(into_pause) == 1, room
    left = into_pause[0]["from"]
    assert 5.0 <= into_pause[0]["t"] <= 5.5
    out_of_pause = [r for r in room if r["from"] == "Pause"]
    assert out_of_pause and out_of_pause[0]["to"] == left, "did not resume the state it left"
    assert 15.0 <= out_of_pause[0]["t"] <= 15.5


def test_observe_paintings_fig_4_4_visits_each_painting_then_ends(tmp_path: Path) -> None:
    trace = run(
        tmp_path,
        "run",
        str(LIB / "observe_paintings.hpts"),
        "--machine",
        "ObservePaintings",
        "--arg",
        "camera=cam1",
        "--arg",
        'paintings=["a", "b", "c", "d"]',
        "--duration",
        "20",
    )
    changes = state_changes(trace, "ObservePaintings")
    entered_observe = [r for r in changes if r["to"] == "Observe"]
    assert len(entered_observe) == 4
    assert changes[-1]["to"] == "End"


def test_observe_paintings_fig_4_4_pauses_and_resumes_the_very_painting_left() -> None:
    # Fig 4.4's adaptation state: a stronger machine (tests/data/runtime/paintings_rival.hpts)
    # takes the viewpoint at 3 s, while the second painting is observed, and gives it
    # back at 6 s; ObservePaintings waits in Pause, then resumes Observe on that painting
    from hpts.compiler import compile_files
    from hpts.runtime import Runtime
    from hpts.stubhost import StubHost
    from hpts.trace import TraceMemory

    rival = Path(__file__).parent / "data" / "runtime" / "paintings_rival.hpts"
    host, mem = StubHost(task_time=2.0), TraceMemory()
    rt = Runtime(compile_files([LIB / "observe_paintings.hpts", rival]), host, dt=0.04,
                 listeners=[mem])
    rt.post("intrude", at=3.0)
    rt.post("leave", at=6.0)
    rt.launch("Gallery")
    obs = rt.handle("ObservePaintings#2")
    rt.run(3.0)  # up to 2.96 s: observing the second painting
    assert obs.state == "Observe" and obs.vars["i"] == 1
    rt.run(1.0)
    assert obs.state == "Pause" and obs.vars["i"] == 1  # the index is kept while paused
    rt.run(12.0)
    changes = [r for r in mem.states("ObservePaintings#2") if r["from"] is not None]
    (pause,) = [r for r in changes if r["to"] == "Pause"]
    assert pause["from"] == "Observe" and pause["t"] == pytest.approx(3.0)
    assert pause["why"] == "preempted: viewpoint taken by Intruder#3 (5.0 > 1.0)"
    (back,) = [r for r in changes if r["from"] == "Pause"]
    assert back["to"] == "Observe" and back["why"].startswith("resume")
    assert 6.0 <= back["t"] <= 6.1  # the tick after the intruder let go
    assert holder_at(mem.holders("viewpoint"), 4.5) == "Intruder#3"
    assert holder_at(mem.holders("viewpoint"), 7.0) == "ObservePaintings#2"
    # the camera's shots: a, b (interrupted), b again (resumed: entry re-run), c, d
    shots = [(round(t, 2), args[1]) for t, who, name, args in host.calls
             if name == "look_at_painting"]
    assert [p for _, p in shots] == ["a", "b", "b", "c", "d"]
    assert shots[2][0] == pytest.approx(back["t"])  # re-shot at the resumption
    assert obs.state == "End"


def test_dialogue_fig_5_9a_alternates_on_speaker_events(tmp_path: Path) -> None:
    trace = run(
        tmp_path,
        "run",
        str(LIB / "dialogue.hpts"),
        "--machine",
        "Dialogue",
        "--arg",
        "cam_a=a",
        "--arg",
        "cam_b=b",
        "--arg",
        "actor_a=jean",
        "--arg",
        "actor_b=sara",
        "--arg",
        "turn=100",
        "--duration",
        "10",
        "--event",
        "speaker_b@2",
        "--event",
        "speaker_a@6",
    )
    seq = [(r["t"], r["to"]) for r in state_changes(trace, "Dialogue") if r["from"]]
    targets = [s for _, s in seq]
    assert targets[:3] == ["FocusA", "FocusB", "FocusA"], seq
    assert 2.0 <= seq[1][0] <= 2.1 and 6.0 <= seq[2][0] <= 6.1


def glance_times(trace: list[dict]) -> list[float]:
    return [r["t"] for r in state_changes(trace, "Surveillance") if r["to"] == "Observation"]


def test_surveillance_fig_6_5_low_confidence_glances_more_often(tmp_path: Path) -> None:
    common = [
        "--machine",
        "Surveillance",
        "--arg",
        "actor=sara",
        "--task-time",
        "1",
        "--duration",
        "60",
    ]
    uneasy = run(
        tmp_path, "run", str(LIB / "surveillance.hpts"), *common, "--arg", "confidence=0.2"
    )
    calm = run(tmp_path, "run", str(LIB / "surveillance.hpts"), *common, "--arg", "confidence=0.9")
    g_uneasy, g_calm = glance_times(uneasy), glance_times(calm)
    period = (g_uneasy[-1] - g_uneasy[0]) / (len(g_uneasy) - 1)
    assert 2.5 <= period <= 3.5, period  # "about every 3 s" at confidence 0.2
    assert len(g_calm) < len(g_uneasy)


def test_saliency_fig_6_13_pause_releases_the_eyes_and_resumes(tmp_path: Path) -> None:
    trace = run(
        tmp_path,
        "run",
        str(LIB / "saliency.hpts"),
        "--machine",
        "Attention",
        "--duration",
        "20",
        "--event",
        "phone_ring@7",
    )
    sal = state_changes(trace, "SaliencyGaze")
    pauses = [r for r in sal if r["to"] == "Pause"]
    assert len(pauses) == 1 and 7.0 <= pauses[0]["t"] <= 7.2, sal
    resumed = [r for r in sal if r["from"] == "Pause"]
    assert resumed and resumed[0]["to"] == pauses[0]["from"]
    vision = holders(trace, "vision")
    assert "LookAtPhone" in (holder_at(vision, 7.5) or "")
    assert "SaliencyGaze" in (holder_at(vision, resumed[0]["t"] + 0.1) or "")
