#!/usr/bin/env bash
# Creates .venv and installs everything the project needs, on a fresh Debian or
# Ubuntu machine: the Mesa EGL libraries pyrender needs for headless rendering
# and Neovim (the editor tests/test_hpts_lsp_nvim.py drives),
# python3-venv when the interpreter cannot make a virtual environment (stock
# Debian ships python3 without ensurepip), then the Python distribution
# (editable) with the pinned versions of constraints.txt.
#
# Idempotent: run again with everything in place, it changes nothing and prints
# one line (the install is skipped while .venv/.installed is newer than
# pyproject.toml, constraints.txt and this script).
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"

need_debs=()
# neovim: the editor the language server's test drives (tests/test_hpts_lsp_nvim.py)
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libglu1-mesa neovim; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_debs+=("$pkg")
done
# `python -m venv` needs ensurepip, which Debian splits off into python3-venv
# (python3.X-venv for a non-default interpreter version)
venv_ok() { "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; }
if [ ! -x .venv/bin/python ] && ! venv_ok; then
  pyver="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
  need_debs+=(python3-venv)
  if apt-cache show "python${pyver}-venv" >/dev/null 2>&1; then
    need_debs+=("python${pyver}-venv")
  fi
fi
if [ ${#need_debs[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${need_debs[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_debs[@]}"
fi

# a .venv left without pip (a `python -m venv` that failed for want of ensurepip)
# is made again
if [ -x .venv/bin/python ] && ! .venv/bin/python -m pip --version >/dev/null 2>&1; then
  echo "setup: .venv has no pip (made without ensurepip?): making it again"
  rm -rf .venv
fi
if [ ! -x .venv/bin/python ]; then
  if ! venv_ok; then
    echo "setup: $PYTHON cannot create a virtual environment (no ensurepip);" \
         "install python3-venv for it" >&2
    exit 1
  fi
  "$PYTHON" -m venv .venv
fi

stamp=.venv/.installed
if [ -f "$stamp" ] && [ "$stamp" -nt pyproject.toml ] && [ "$stamp" -nt constraints.txt ] \
    && [ "$stamp" -nt tools/setup.sh ]; then
  echo "setup: ready (.venv, up to date)"
  exit 0
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -c constraints.txt -e '.[dev]'
# our own modules' bytecode, written once: with PYTHONDONTWRITEBYTECODE set in the
# shell (as on our CI machine) every command would otherwise compile ~120 modules
# again (~0.3 s of a story's first tick: 1.3 -> 1.0 s measured on the museum)
.venv/bin/python -m compileall -q -j 0 director hpts servo >/dev/null \
  || echo "setup: compileall failed (commands will compile their modules each time)"
# inkjs's compiler (Node), which keeps the stories' .ink dialogue and its compiled
# JSON in sync (tests/test_grocery_ink.py); skipped with a message when npm is absent
if command -v npm >/dev/null 2>&1; then
  (cd tools/ink && npm install --no-audit --no-fund --silent) \
    || echo "setup: npm install in tools/ink failed (the Ink sync test will be skipped)"
else
  echo "setup: no npm: the Ink source/JSON sync test will be skipped"
fi
touch "$stamp"
echo "setup: ready (.venv)"
