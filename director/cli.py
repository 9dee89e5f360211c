"""``director`` command line (the engine lands with its own issue)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print(
        "director: the engine (story runs, replay) is not built yet; "
        "use `hpts run` for behaviour files",
        file=sys.stderr,
    )
    return 2
