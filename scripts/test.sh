#!/usr/bin/env bash
# Set up (idempotent), lint, type-check, build the docs site, then the test suite.
#   --fast: the tests not marked slow (pytest -m "not slow"), and no site build.
set -euo pipefail
cd "$(dirname "$0")/.."
fast=0
for arg in "$@"; do
  case "$arg" in
    --fast) fast=1 ;;
    *) echo "scripts/test.sh: unknown option $arg (known: --fast)" >&2; exit 2 ;;
  esac
done
bash scripts/setup.sh
export MUJOCO_GL=osmesa
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy  # its files and settings: [tool.mypy] in pyproject.toml
if [ "$fast" = 1 ]; then
  .venv/bin/python -m pytest -q -n auto --dist worksteal -m "not slow"
else
  NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true .venv/bin/mkdocs build --strict --quiet
  .venv/bin/python -m pytest -q -n auto --dist worksteal  # one worker per core; a test stays whole on one
fi
