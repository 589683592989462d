#!/usr/bin/env bash
# Set up (idempotent), lint, then the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MUJOCO_GL=osmesa
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/python -m pytest -q -n auto --dist worksteal  # one worker per core; a test stays whole on one
