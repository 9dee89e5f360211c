"""The rooms' one-way doors (ARCHITECTURE.md): ``hpts`` and ``servo`` never
import ``director`` nor each other; only ``director`` may import both."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {
    "hpts": {"servo", "director"},
    "servo": {"hpts", "director"},
}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module.split(".")[0])
    return found


@pytest.mark.parametrize("room", sorted(FORBIDDEN))
def test_room_does_not_import_forbidden_rooms(room: str) -> None:
    files = sorted((ROOT / room).rglob("*.py"))
    assert files, f"{room}/ has no Python files"
    offenders = {
        str(f.relative_to(ROOT)): sorted(imported_packages(f) & FORBIDDEN[room]) for f in files
    }
    offenders = {k: v for k, v in offenders.items() if v}
    assert not offenders, f"one-way doors broken: {offenders}"


def test_top_level_layout_is_the_design_card() -> None:
    for name in ("pyproject.toml", "hpts", "servo", "director", "stories", "tests", "tools"):
        assert (ROOT / name).exists(), name
