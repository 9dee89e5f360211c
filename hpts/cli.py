"""``hpts`` command line (placeholder until the runtime lands)."""

from __future__ import annotations


def main(argv: list[str] | None = None) -> int:
    print("hpts: not built yet")
    return 2
