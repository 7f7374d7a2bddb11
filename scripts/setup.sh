#!/usr/bin/env bash
# Creates .venv with the package and its test extras (idempotent), and the EGL libraries
# that offscreen rendering (`MUJOCO_GL=egl wallbot render`) needs on a machine without a display.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ldconfig -p 2>/dev/null | grep -q "libEGL.so.1"; then
  if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    (apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null) \
      || echo "setup: could not install the EGL libraries; rendering will be unavailable" >&2
  else
    echo "setup: install libegl1 libegl-mesa0 libgl1-mesa-dri (as root) to render offscreen" >&2
  fi
fi
[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]'
