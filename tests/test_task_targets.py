"""Every recorded task names its target (the place / actor / object its primitive was
asked to act on): the recording says *what* a camera pursued, not only how well."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYOPENGL_PLATFORM": "egl", "PYTHONPATH": str(ROOT)}


def test_every_task_of_a_run_records_its_target(tmp_path):
    from director.primitives import PRIMITIVES
    from director.recording import Recording

    r = subprocess.run([sys.executable, "-m", "director.cli", "run",
                        str(ROOT / "stories/museum"), "--no-render", "--duration", "3",
                        "--out", str(tmp_path / "run")], env=ENV, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rec = Recording.open(tmp_path / "run" / "recording")
    seen: dict[str, object] = {}
    for i in range(len(rec)):
        for task in rec.meta_at(i)["tasks"].values():
            prim = task["primitive"]
            p = PRIMITIVES.get(prim)
            wants = p is not None and any(q.kind in ("place", "actor", "object")
                                          for q in p.params)
            if wants:
                assert task.get("target"), (prim, task)
                seen[prim] = task["target"]
    # the museum's follow camera frames the visitor; the room cameras film paintings
    assert seen.get("shot") == "visitor", seen
    paintings = {"lilies", "sunflowers", "dancers", "pearl"}
    assert seen.get("look_at_painting") in paintings, seen
