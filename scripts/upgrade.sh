#!/usr/bin/env bash
# For maintainers: refresh requirements/lock.txt to the newest releases that pyproject.toml's ranges allow,
# print what changed, install it (scripts/setup.sh), then run the whole suite on it (scripts/test.sh).
# Commit the lock only if the suite passes; a failure is a finding against a new release.
#   --no-test: refresh and install only.
#   --keep: after a requirement was added to pyproject.toml: resolve it, keeping every pin that still fits.
set -euo pipefail
cd "$(dirname "$0")/.."
run_tests=1
upgrade=(--upgrade)
for arg in "$@"; do
  case "$arg" in
    --no-test) run_tests=0 ;;
    --keep) upgrade=() ;;
    *) echo "scripts/upgrade.sh: unknown option $arg (known: --no-test, --keep)" >&2; exit 2 ;;
  esac
done
bash scripts/setup.sh  # the pinned uv
LOCK=requirements/lock.txt
old=$(mktemp)
trap 'rm -f "$old"' EXIT
cp "$LOCK" "$old"
links=()
if [ -d /opt/wheels ]; then links=(--find-links /opt/wheels); fi  # the CPU torch wheel
# Every extra the tests, the docs and training use, for CPython 3.11 on x86-64 Linux (CI's machine).
UV_CUSTOM_COMPILE_COMMAND="bash scripts/upgrade.sh" .tools/bin/uv pip compile pyproject.toml "${upgrade[@]}" -q \
  --extra test --extra train --extra rl --extra ray --extra docs --generate-hashes --no-emit-find-links \
  --python-version 3.11 --python-platform x86_64-manylinux_2_28 "${links[@]}" -o "$LOCK"
pins() { grep -E '^[A-Za-z0-9._-]+==' "$1" | cut -d' ' -f1 | sort; }
changes=$(diff <(pins "$old") <(pins "$LOCK") | grep -E '^[<>]' || true)
if [ -z "$changes" ]; then
  echo "upgrade: no newer release within the ranges; $LOCK unchanged"
else
  echo "upgrade: $(grep -c '^>' <<<"$changes") pins changed in $LOCK (< old, > new):"
  echo "$changes"
fi
bash scripts/setup.sh
if [ "$run_tests" = 1 ]; then bash scripts/test.sh; fi
