#!/usr/bin/env bash
# Sets everything up on a fresh machine and runs the main job: the quick design sweep.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/wallbot sweep sweeps/quick.toml "$@"
