"""What every experiment of this folder shares: its command line, its output, its figures.

An experiment stays a script run alone (``python tools/experiments/x.py``) and a module
the tests load by file path; it puts this folder on ``sys.path`` and imports from here
(importing this module puts the repository root on ``sys.path``, for ``servo``):

* :func:`parser` — ``--out DIR`` (default ``runs/experiments/<name>``) and ``--json``;
  :func:`parse` — that command line read, the ``--out`` folder created;
* :func:`report` — the figure line(s), then with ``--json`` the metrics as the last line;
* :func:`public` — a result without its private ``_…`` entries (the histories to plot);
* :func:`pyplot` and :func:`save_figure` — matplotlib on the Agg backend, and the end of
  every figure (tight layout, saved, closed);
* :func:`sibling` — another experiment of this folder, loaded by file path.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def out_dir(text: str) -> Path:
    """``--out``'s type: a folder path; an existing file there is refused (argparse then
    exits 2 with the message, no traceback)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} exists and is not a folder")
    return path


def parser(doc: str, file: str) -> argparse.ArgumentParser:
    """The experiment's parser: described by the first line of ``doc``, ``--out`` defaulting
    to ``runs/experiments/<stem of file>``, ``--json``; add the experiment's own options."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--out", type=out_dir, default=Path("runs/experiments") / Path(file).stem)
    ap.add_argument("--json", action="store_true", help="print the metrics as JSON (last line)")
    return ap


def parse(doc: str, file: str, argv=None, quick: bool = False,
          duration: float | None = None) -> argparse.Namespace:
    """``argv`` read by :func:`parser`, the ``--out`` folder created.  With ``quick``, also
    ``--quick``: a short run with the same metrics keys and figures, for the command-line
    contract tests (not the thesis's numbers).  With ``duration`` (its default, s), also
    ``--duration``, refused (exit 2) unless finite and > 0."""
    ap = parser(doc, file)
    if quick:
        ap.add_argument("--quick", action="store_true",
                        help="a short run (same metrics and figures; for tests)")
    if duration is not None:
        ap.add_argument("--duration", type=float, default=duration, help="duration (s)")
    args = ap.parse_args(argv)
    if duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        ap.error(f"--duration must be a finite number of seconds > 0, got {args.duration}")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file on the way, no permission: a user mistake, exit 2
        ap.error(f"--out {args.out}: cannot create the folder ({exc.strerror})")
    return args


def report(metrics: dict, as_json: bool, figures=None) -> None:
    """Print ``figure: PATH`` (one path) or ``figures: A, B`` (a list), then, with
    ``as_json``, the metrics as one JSON object: always the last line printed."""
    if isinstance(figures, list | tuple):
        print("figures: " + ", ".join(str(p) for p in figures))
    elif figures is not None:
        print(f"figure: {figures}")
    if as_json:
        print(json.dumps(metrics))


def public(res: dict, **extra) -> dict:
    """``res`` without the entries whose key starts with ``_`` (kept for the figures),
    plus ``extra``."""
    return {k: v for k, v in res.items() if not k.startswith("_")} | extra


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display; imported when plotting)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: Path, dpi: int = 100, tight: bool = True) -> Path:
    """Lay ``fig`` out tightly (unless ``tight`` is false), save it to ``path``, close it."""
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


def sibling(name: str):
    """The experiment ``<name>.py`` of this folder, loaded (and registered) as ``_exp_<name>``."""
    spec = importlib.util.spec_from_file_location(f"_exp_{name}", HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod
