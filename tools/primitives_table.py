"""Write the primitive tables of ``stories/README.md`` from ``director.primitives``.

    .venv/bin/python tools/primitives_table.py [--check]

Each table sits between ``<!-- primitives:GROUP -->`` and ``<!-- /primitives -->``
(GROUP: camera, actor, object, light); only those blocks are rewritten.  With
``--check`` nothing is written: exit status 1 when a table is out of date.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from director.primitives import GROUPS, markdown_table  # noqa: E402

README = ROOT / "stories" / "README.md"
BLOCK = re.compile(r"(<!-- primitives:(\w+) -->\n)(.*?)(<!-- /primitives -->)", re.S)


def render(text: str) -> str:
    """``text`` with every primitive block replaced by its generated table."""
    seen = set()

    def fill(m: re.Match) -> str:
        group = m.group(2)
        if group not in GROUPS:
            raise SystemExit(f"{README}: unknown primitive group {group!r}")
        seen.add(group)
        return f"{m.group(1)}{markdown_table(group)}\n{m.group(4)}"

    out = BLOCK.sub(fill, text)
    missing = set(GROUPS) - seen
    if missing:
        raise SystemExit(f"{README}: no block for the primitive groups {sorted(missing)}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check; exit 1 when stale")
    a = ap.parse_args(argv)
    text = README.read_text(encoding="utf-8")
    new = render(text)
    if a.check:
        if new != text:
            print(f"{README}: primitive tables out of date; run tools/primitives_table.py",
                  file=sys.stderr)
            return 1
        return 0
    if new != text:
        README.write_text(new, encoding="utf-8")
        print(f"{README}: primitive tables rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
