"""The story format's JSON Schema (``stories/story.schema.json``) is generated from
the pydantic models of ``director/story.py`` and every shipped story validates."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest
import yaml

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
    if importlib.util.find_spec("jsonschema") is not None:
        import jsonschema

        data = yaml.safe_load(story.read_text(encoding="utf-8"))
        jsonschema.validate(data, json.loads(SCHEMA.read_text(encoding="utf-8")))
    s, problems = check_story(story)  # the pydantic models the schema comes from
    assert s is not None and not problems, problems
