"""Write ``stories/story.schema.json``, the JSON Schema of story files, from the
pydantic models of ``director/story.py`` (the one declaration of the format).

    .venv/bin/python tools/story_schema.py [--check]

Editors use it to complete and check story files (e.g. a first line
``# yaml-language-server: $schema=../story.schema.json``).  With ``--check``
nothing is written: exit status 1 when the file is out of date.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from director.story import json_schema  # noqa: E402

SCHEMA = ROOT / "stories" / "story.schema.json"


def text() -> str:
    return json.dumps(json_schema(), indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check; exit 1 when stale")
    a = ap.parse_args(argv)
    new = text()
    old = SCHEMA.read_text(encoding="utf-8") if SCHEMA.is_file() else ""
    if a.check:
        if new != old:
            print(f"{SCHEMA}: out of date; run tools/story_schema.py", file=sys.stderr)
            return 1
        return 0
    if new != old:
        SCHEMA.write_text(new, encoding="utf-8")
        print(f"{SCHEMA}: written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
