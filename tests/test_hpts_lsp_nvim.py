"""``hpts lsp`` in a real editor: Neovim, headless, with its own LSP client
(``tools/editors/nvim_check.lua``) -- diagnostics land in ``vim.diagnostic``,
hover, definition, completion and formatting are answered through Neovim's
``buf_request_sync``.  Needs the ``nvim`` program (Debian's ``neovim``); on a
machine without it there is no editor to test against."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NVIM = shutil.which("nvim")
pytestmark = pytest.mark.skipif(NVIM is None, reason="Neovim (nvim) is not installed")

SOURCE = """\
machine Shoot(cam, actor)
    resources viewpoint
    events speak_start
    var shot = none

    initial state Frame uses viewpoint
        on enter: shot = look_at(cam, actor)
        -> Hold when shot.done
    state Hold
          -> Frame on speek_start
"""


def nvim(path: Path, line: int, col: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), HPTS_CHECK_LINE=str(line),
               HPTS_CHECK_COL=str(col),
               HPTS_LSP_CMD=f"{sys.executable} -m hpts lsp --host director")
    p = subprocess.run([NVIM, "--headless", "-u", "NONE", "-i", "NONE", "-c",
                        f"luafile {ROOT / 'tools/editors/nvim_check.lua'}", str(path)],
                       env=env, cwd=path.parent, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_neovim_shows_the_servers_answers(tmp_path: Path) -> None:
    f = tmp_path / "main.hpts"
    f.write_text(SOURCE)
    # on 'Hold' of '-> Hold when shot.done' (0-based line 7)
    got = nvim(f, 7, 12)
    assert got["client"] == "hpts"
    # the misspelt event, at its line and column, with the hint
    assert [(d["lnum"], d["col"], d["severity"]) for d in got["diagnostics"]] == [(9, 22, 1)]
    assert "did you mean 'speak_start'" in got["diagnostics"][0]["message"]
    # go to definition: the state Hold (line 8)
    assert got["definition"] == [{"uri": f.as_uri(), "line": 8}]
    assert {"Frame", "Hold"} <= set(got["completion"])
    assert "-> Frame on speek_start" in got["hover"]
    # formatting: the over-indented transition comes back to 8 spaces
    assert "\n        -> Frame on speek_start\n" in got["formatted"]
    # on 'look_at(': the director's documentation of the primitive
    got = nvim(f, 6, 27)
    assert "look_at" in got["hover"] and "camera" in got["hover"]
