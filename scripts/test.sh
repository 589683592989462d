#!/usr/bin/env bash
# Set up (idempotent: exactly requirements/lock.txt), lint, type-check, build the docs site, then the test suite.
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
echo "locked: $(.tools/bin/uv pip list --python .venv/bin/python --format freeze 2>/dev/null \
  | grep -iE '^(mujoco|numpy|numba|torch|scipy|pandas|gymnasium|mypy|ruff|pytest)==' | tr '\n' ' ')"
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy  # every module of the package: [tool.mypy] in pyproject.toml
# The compiled step once, before the workers start, so that they load it rather than each compile it.
.venv/bin/python -c "from xytable.engine import compiled; c = compiled.compiled(); \
print(f'compiled engine: {\"loaded\" if c.cached else \"compiled\"} in {c.cpu_s:.1f} s of CPU')"
if [ "$fast" = 1 ]; then
  .venv/bin/python -m pytest -q -n auto --dist worksteal -m "not slow"
else
  NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true .venv/bin/mkdocs build --strict --quiet
  # the site works offline: no page loads a script, a style sheet or a font from another host
  fetched=$(grep -rhoE '<(script|link)[^>]*>' site --include='*.html' | grep -E '(src|href)="https?://' \
    | grep -v 'rel="canonical"' | sort -u || true)
  if [ -n "$fetched" ]; then echo "scripts/test.sh: the site fetches from other hosts: $fetched" >&2; exit 1; fi
  # one worker per core; a test stays whole on one; the 15 slowest items are listed at the end, and every
  # item's time goes into tests/durations.json, from which the `slow` marker is derived (tests/conftest.py)
  .venv/bin/python -m pytest -q -n auto --dist worksteal --durations=15 --record-durations
fi
