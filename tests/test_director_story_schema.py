"""The story format's JSON Schema (``stories/story.schema.json``) is generated from
the pydantic models of ``director/story.py`` and every shipped story validates."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jsonschema  # a dev dependency (pyproject.toml): the schema is really validated
import pytest
import yaml

from director.humanoid_agent import HUMAN_STATURE
from director.story import check_story, json_schema

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "stories" / "story.schema.json"
STORIES = sorted((ROOT / "stories").glob("*/story.yaml"))


def test_the_published_schema_is_the_generated_one():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import story_schema
    finally:
        sys.path.pop(0)
    assert SCHEMA.read_text(encoding="utf-8") == story_schema.text(), \
        "run tools/story_schema.py"
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    top = schema["properties"]
    assert schema["required"] == ["duration"] and schema["additionalProperties"] is False
    assert {"duration", "scene", "cameras", "actors", "behaviours", "timeline"} <= set(top)
    obj = schema["$defs"]["ObjectSpec"]["properties"]
    assert obj["type"]["enum"][:3] == ["box", "sphere", "cylinder"]
    assert obj["radius"]["object_types"] == ["sphere", "cylinder"]
    assert json_schema()["$schema"].endswith("2020-12/schema")


@pytest.mark.parametrize("story", STORIES, ids=[p.parent.name for p in STORIES])
def test_every_shipped_story_validates(story):
    assert STORIES
    data = yaml.safe_load(story.read_text(encoding="utf-8"))
    jsonschema.validate(data, json.loads(SCHEMA.read_text(encoding="utf-8")))
    s, problems = check_story(story)  # the pydantic models the schema comes from
    assert s is not None and not problems, problems


BASE = """\
duration: 2
scene:
  objects:
    - {name: floor, type: plane, size: [4, 4]}
actors:
  - {name: ana, position: [0, 0]}
"""
#: (a change to BASE, what the loader says): refused by the loader and the schema alike
REFUSED = [
    ("dt: 1.5\n", "too coarse a tick (at most 1 s)"),
    ("dt: 0\n", "must be > 0"),
    ("render: {msaa: 3}\n", "msaa must be 0, 2, 4 or 8"),
    ("render: {width: 8}\n", "must be in [16, 8192]"),
    ("seed: -1\n", "must be in [0,"),
    ("actors:\n  - {name: ana, params: {fov: 200}}\n", "fov: the eye's field of view"),
    ("actors:\n  - {name: ana, params: {attentive: 1}}\n", "attentive: true or false"),
    ("actors:\n  - {name: ana, params: {distractibility: 1.5}}\n", "must be a number in"),
    ("actors:\n  - {name: ana, params: {speed: -1}}\n", "walking speed must be a positive"),
    ("actors:\n  - {name: ana, params: {shyness: [1]}}\n", "expected a number, text or"),
    ("actors:\n  - {name: ana, height: 2.5}\n", "must be in [1.3, 2.1]"),
]


def _story(tmp_path: Path, change: str) -> tuple[dict, Path]:
    text = BASE.replace("actors:\n  - {name: ana, position: [0, 0]}\n", "") \
        if change.startswith("actors:") else BASE
    text += change
    path = tmp_path / "story.yaml"
    path.write_text(text, encoding="utf-8")
    return yaml.safe_load(text), path


@pytest.mark.parametrize("change,message", REFUSED, ids=[c.split(":")[0] + str(i)
                                                         for i, (c, _) in enumerate(REFUSED)])
def test_the_schema_refuses_what_the_loader_refuses(tmp_path, change, message):
    """The published schema and the loader agree: an editor validating against the
    schema flags what ``director run`` would refuse."""
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    data, path = _story(tmp_path, change)
    _, problems = check_story(path)
    assert any(message in str(p) for p in problems), problems
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, schema)
    # and the base story passes both
    data, path = _story(tmp_path, "")
    jsonschema.validate(data, schema)
    assert check_story(path)[1] == []


def test_the_schema_shows_the_defaults_the_loader_fills(tmp_path):
    """The defaults of keys that are None in the model until filled ("not given")
    are the ones the loader fills, not a ``null`` their type refuses."""
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    obj = schema["$defs"]["ObjectSpec"]["properties"]
    text = "duration: 2\nscene:\n  objects:\n    - {name: t, type: text, text: hi, width: 1}\n"
    path = tmp_path / "story.yaml"
    path.write_text(text, encoding="utf-8")
    story, problems = check_story(path)
    assert not problems, problems
    t = story.objects[0]
    assert obj["font_size"]["default"] == t.font_size == 64
    assert obj["text_color"]["default"] == list(t.text_color)
    assert (obj["scale"]["default"], obj["faces"]["default"]) == (1.0, 5000)
    assert schema["$defs"]["ActorSpec"]["properties"]["height"]["default"] == HUMAN_STATURE
    assert "default" not in obj["radius"] and "default" not in obj["height"]  # no one value
    # no `default: null` on a type refusing null, anywhere (the top level's properties
    # and the anyOf branches included: title, a resource's initial holder)
    nulls, todo = [], [("", schema)]
    while todo:
        path, o = todo.pop()
        if isinstance(o, dict):
            typ = o.get("type")
            if "default" in o and o["default"] is None and typ not in (None, "null") \
                    and not (isinstance(typ, list) and "null" in typ):
                nulls.append(path)
            todo += [(f"{path}/{k}", v) for k, v in o.items()]
        elif isinstance(o, list):
            todo += [(f"{path}[{i}]", v) for i, v in enumerate(o)]
    assert not nulls, nulls
    assert schema["properties"]["dt"]["maximum"] == 1
    assert schema["$defs"]["RenderSettings"]["properties"]["msaa"]["enum"] == [0, 2, 4, 8]
    params = schema["$defs"]["ActorSpec"]["properties"]["params"]
    assert {"fov", "eye_rate", "attentive", "interest", "speed"} <= set(params["properties"])
    # the readme's table says the same
    readme = (ROOT / "stories" / "README.md").read_text(encoding="utf-8")
    assert "`msaa` (4" in readme and "`font_size` (64)" in readme
