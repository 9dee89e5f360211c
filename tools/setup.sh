#!/usr/bin/env bash
# Creates .venv and installs everything the project needs, on a fresh Debian
# machine: the Mesa EGL libraries pyrender needs for headless rendering, then
# the Python distribution (editable) with the pinned versions of constraints.txt.
set -euo pipefail
cd "$(dirname "$0")/.."

need_debs=()
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri libglu1-mesa; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need_debs+=("$pkg")
done
if [ ${#need_debs[@]} -gt 0 ]; then
  echo "setup: installing Debian packages for headless rendering: ${need_debs[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_debs[@]}"
fi

PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -c constraints.txt -e '.[dev]'
touch .venv/.installed
echo "setup: ready (.venv)"
