"""The primitive registry (``director.primitives``): one declaration per primitive
feeds the bridge, the story's load-time name checks, the host signatures of ``hpts
check --host director`` and the tables of ``stories/README.md``."""

from __future__ import annotations

import json
import shutil
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest

from director import primitives as prims
from director.bridge import Bridge
from director.primitives import KINDS, PRIMITIVES, P, host_signatures, primitive
from director.story import check_story
from director.world import World

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_DIR = Path(__file__).parent / "data" / "stories" / "sample"


def test_host_signatures_follow_the_contract():
    sig = host_signatures()
    assert json.loads(json.dumps(sig)) == sig  # JSON-able as is
    assert sig["host"] == "director"
    assert [e["name"] for e in sig["events"]] == ["cut_refused", "max_shot", "bad_shot"]
    assert all(e["doc"] for e in sig["events"])
    by_name = {p["name"]: p for p in sig["primitives"]}
    assert len(by_name) == len(sig["primitives"]) == len(PRIMITIVES) >= 21
    for p in sig["primitives"]:
        assert set(p) == {"name", "doc", "params", "handle"}
        assert p["doc"] and p["handle"] is not None
        for q in p["params"]:
            assert q["kind"] in KINDS and set(q) <= {"name", "kind", "doc", "default",
                                                     "choices"}
            assert all(isinstance(c, str) for c in q.get("choices", []))
    look_at = by_name["look_at"]
    assert [(q["name"], q["kind"], "default" in q) for q in look_at["params"]] == [
        ("camera", "camera", False), ("target", "place", False), ("eye", "place", True)]
    assert look_at["params"][2]["default"] is None
    assert {"status", "error"} <= set(look_at["handle"])
    dist = next(q for q in by_name["look_from"]["params"] if q["name"] == "distance")
    assert dist == {"name": "distance", "kind": "number", "doc": "m from the target",
                    "default": 3.0}
    assert by_name["show"]["handle"] == []  # returns none
    assert "fixations" in by_name["saliency_map"]["handle"]
    assert "Done: at once." in look_at["doc"]
    # an enumerated parameter lists its values; a light is a kind of its own
    size = next(q for q in by_name["shot"]["params"] if q["name"] == "size")
    assert size["choices"] == ["extreme_close", "close", "medium_close", "medium",
                               "medium_long", "full", "long"] and size["kind"] == "string"
    assert [q["kind"] for q in by_name["light_target"]["params"]][:1] == ["light"]
    assert by_name["master"]["params"][0]["kind"] == "camera"


def test_hpts_finds_the_signatures_through_the_entry_point():
    (ep,) = [e for e in entry_points(group="hpts.hosts") if e.name == "director"]
    assert ep.load()() == host_signatures()


def test_the_bridge_registers_every_declared_primitive():
    bridge = Bridge(World(), {}, {})
    assert set(bridge.primitives) == set(PRIMITIVES)


def test_a_declaration_that_does_not_match_its_function_fails_at_import():
    with pytest.raises(TypeError, match="declared parameters"):
        @primitive(P("camera", "camera"), group="camera", done="-", impossible="-")
        def wrong(b, ctx, camera, target):  # 'target' not declared
            return None
    assert "wrong" not in PRIMITIVES
    with pytest.raises(ValueError, match="unknown kind"):
        P("x", "colour")
    with pytest.raises(ValueError, match="unknown names"):
        P("x", "string", names="colour")
    with pytest.raises(ValueError, match="names and choices"):
        P("x", "string", names="camera", choices=prims.HANDS)


def test_every_enumerated_parameter_declares_its_choices():
    """Each choice the functions validate at run time is the declared one: a value
    out of it fails at the call with the same words as the load check."""
    from director.errors import BridgeError

    ch = prims.choice_kinds()
    assert set(ch) == {"shot size", "shot angle", "shot side", "thirds placement", "hand",
                       "eyelid preset", "lighting criterion"}
    with pytest.raises(BridgeError, match=r"unknown shot size 'fulll' \(did you mean "
                                          r"'full'\?\); shot sizes: extreme_close"):
        prims.check_choice("fulll", prims.SHOT_SIZES)
    kinds = prims.name_kinds()
    assert dict(kinds["shot"])["thirds"] == "thirds placement"
    assert dict(kinds["pick"])["hand"] == "hand"
    assert dict(kinds["light_target"]) == {"light": "light", "target": "object",
                                           "criterion": "lighting criterion",
                                           "camera": "camera"}
    table = prims.markdown_table("camera")
    assert "(`size`: `extreme_close`, `close`," in table


def test_adding_a_primitive_is_one_declaration(tmp_path):
    """One decorated function: the bridge registers it, the host signatures list it,
    the README table shows it, and a story handing it an undeclared camera name
    fails to load -- with nothing else edited."""

    @primitive(P("camera", "camera", "the camera to probe"), P("gain", "number", "a gain"),
               group="camera", done="at once", impossible="never")
    def probe_shot(b, ctx, camera, gain=2.0):
        """probe the camera (a test primitive)"""
        b.camera_agent(camera)
        return None

    try:
        assert "probe_shot" in Bridge(World(), {}, {}).primitives
        sig = {p["name"]: p for p in host_signatures()["primitives"]}["probe_shot"]
        assert sig["params"][1] == {"name": "gain", "kind": "number", "doc": "a gain",
                                    "default": 2.0}
        assert "| `probe_shot(camera, gain=2.0)` | probe the camera (a test primitive) |" \
            in prims.markdown_table("camera")
        folder = tmp_path / "story"
        shutil.copytree(SAMPLE_DIR, folder)
        (folder / "behaviours" / "probe.hpts").write_text(
            "machine Probe(cam)\n    initial state A\n        on enter: probe_shot(cam)\n")
        text = (SAMPLE_DIR / "story.yaml").read_text().replace(
            "resources:\n", "  - name: probe\n    file: behaviours/probe.hpts\n"
            "    machine: Probe\n    args: {cam: cam_frnt}\n\nresources:\n", 1)
        (folder / "story.yaml").write_text(text)
        _, problems = check_story(folder / "story.yaml")
        assert any("behaviour 'probe'.args.cam: unknown camera 'cam_frnt'" in str(p)
                   and "did you mean 'cam_front'" in str(p) for p in problems), problems
    finally:
        del PRIMITIVES["probe_shot"]


def test_the_readme_tables_are_the_generated_ones():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import primitives_table
    finally:
        sys.path.pop(0)
    text = primitives_table.README.read_text(encoding="utf-8")
    assert primitives_table.render(text) == text, "run tools/primitives_table.py"
    for name in PRIMITIVES:
        assert f"`{name}(" in text
