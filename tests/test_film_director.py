"""The director's storyboard mode (a shot list in the story YAML, played by
``@behaviours/storyboard.hpts``) on a real run of the dialogue set, and clean
``story.yaml:line`` errors for bad storyboard entries."""

from __future__ import annotations

import pytest
from helpers import ROOT

from director.engine import Engine
from director.report import analyse
from director.story import StoryError, load_story

BOARD = """storyboard:
  - {at: 0, camera: cam_two, subject: jean, other: sara, size: full}
  - {at: 3, camera: cam_a, subject: sara, size: medium_close, side: left}
  - {at: 6, camera: cam_b, subject: jean, size: medium_close, side: right}
  - {at: 9, camera: cam_two, subject: jean, other: sara, size: full, transition: blend}
"""


def _story(tmp_path, board: str, duration: float = 12.0):
    folder = tmp_path / "story"
    (folder / "behaviours").mkdir(parents=True)
    src = (ROOT / "stories/dialogue/story.yaml").read_text(encoding="utf-8")
    (folder / "behaviours" / "talk.hpts").write_text(
        (ROOT / "stories/dialogue/behaviours/talk.hpts").read_text(encoding="utf-8"))
    a, b = src.index("\nbehaviours:\n"), src.index("  - name: jean_looks")
    head = src[:a] + "\nbehaviours:\n" + src[b:src.index("\ntimeline:\n")]
    head = head.replace("duration: 20.0", f"duration: {duration}")
    (folder / "story.yaml").write_text(head + "\n" + board, encoding="utf-8")
    return folder / "story.yaml"


def test_the_storyboard_is_played_shot_by_shot(tmp_path):
    out = tmp_path / "run"
    Engine(load_story(_story(tmp_path, BOARD)), bodies=False).run(out)
    rep = analyse(out)
    got = [(s["camera"], s["subject"], round(s["start"], 2), s["transition"])
           for s in rep["shots"]]
    assert got == [("cam_two", "jean+sara", 0.0, "cut"), ("cam_a", "sara", 3.0, "cut"),
                   ("cam_b", "jean", 6.0, "cut"), ("cam_two", "jean+sara", 9.0, "blend")]
    assert [s["size"] for s in rep["shots"][1:3]] == ["medium_close", "medium_close"]
    assert rep["line_of_action_violations"] == 0 and rep["dead_air_s"] == 0.0


def test_a_storyboard_shot_across_the_line_is_refused(tmp_path):
    # sara from her other side: the cut at 3 s would cross the line of the pair
    board = BOARD.replace("size: medium_close, side: left", "size: medium_close, side: right")
    out = tmp_path / "run"
    eng = Engine(load_story(_story(tmp_path, board)), duration=5.0, bodies=False)
    eng.run(out)
    assert [s["camera"] for s in analyse(out)["shots"]] == ["cam_two"]
    assert eng.refusals and eng.refusals[0][1:] == ("cam_a", "line of action")


BAD = [
    ("{at: 0, camera: cam_nope, subject: jean}", "unknown camera 'cam_nope'"),
    ("{at: 0, camera: cam_a, subject: table}", "unknown actor 'table'"),
    ("{at: 0, camera: cam_a, subject: jean, size: huge}", "unknown shot size 'huge'"),
    ("{at: 0, camera: cam_a, subject: jean, transition: wipe}", "unknown transition 'wipe'"),
    ("{at: 0, camera: cam_a, subject: jean, other: jean}", "two different actors"),
    ("{at: 2, camera: cam_a, subject: jean}\n  - {at: 1, camera: cam_b, subject: sara}",
     "must be in time order"),
]


@pytest.mark.parametrize("entry,needle", BAD)
def test_bad_storyboard_entries_are_story_line_errors(tmp_path, entry, needle):
    path = _story(tmp_path, f"storyboard:\n  - {entry}\n")
    with pytest.raises(StoryError) as exc:
        load_story(path)
    msg = str(exc.value)
    assert needle in msg and "story.yaml:" in msg, msg


def test_the_film_director_raises_priorities_from_story_facts(tmp_path):
    """FilmDirector (@behaviours/director.hpts) with the stub host: the room filming,
    then a room entrance, a dramatic event (a forced close-up above everything), a
    dialogue, and the room behaviour resuming after it."""
    import json

    from hpts.cli import main as hpts_main

    trace = tmp_path / "trace.jsonl"
    args = ["run", str(ROOT / "stories/behaviours/director.hpts"), "--machine",
            "FilmDirector", "--duration", "30", "--trace", str(trace)]
    for k, v in (("cam_room", "room"), ("cam_a", "a"), ("cam_b", "b"), ("cam_two", "two"),
                 ("actor1", "jean"), ("actor2", "sara"), ("cam_drama", "drama")):
        args += ["--arg", f"{k}={v}"]
    for e in ("room_enter@7", "dramatic.crash@12", "dialogue_start@18", "dialogue_end@25"):
        args += ["--event", e]
    assert hpts_main(args) == 0
    recs = [json.loads(x) for x in trace.read_text().splitlines() if x.strip()]
    vp = [(r["t"], r["holder"]) for r in recs if r.get("resource") == "viewpoint"]

    def at(t):
        cur = None
        for when, who in vp:
            if when <= t:
                cur = who
        return cur or ""

    for t in (2.0, 8.0, 11.5):
        assert "RoomFilming" in at(t), (t, vp)
    for t in (12.5, 14.5):
        assert "DramaticCloseUp" in at(t), (t, vp)
    assert "RoomFilming" in at(16.0), vp  # back, resumed
    for t in (19.0, 24.5):
        assert "DialogueScene" in at(t), (t, vp)
    assert "RoomFilming" in at(27.0), vp
    states = [(r["t"], r["to"]) for r in recs if "FilmDirector" in r.get("machine", "")
              and "to" in r]
    assert [s for _t, s in states][:6] == ["Launch", "Calm", "Entrance", "Calm", "Drama",
                                          "Calm"]
