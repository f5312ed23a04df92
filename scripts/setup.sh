#!/usr/bin/env bash
# One-time set-up of a local virtual environment in .venv.
# CPU torch goes in first: otherwise stable-baselines3 pulls a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --upgrade pip >/dev/null
.venv/bin/python -m pip install "torch==2.13.0"
.venv/bin/python -m pip install -e ".[dev]"
touch .venv/.rover-rescue-installed
