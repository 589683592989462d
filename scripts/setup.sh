#!/usr/bin/env bash
# All set-up on a fresh Debian machine: OSMesa for offscreen rendering, the venv, and exactly the packages of
# requirements/lock.txt (hashed; scripts/upgrade.sh refreshes it), then the package itself, editable.
# uv installs the lock: it checks every hash, installs in seconds, and `uv pip sync` removes what the lock
# does not name, so the venv is the lock whatever was in it before.
set -euo pipefail
cd "$(dirname "$0")/.."
UV_VERSION=0.13.15
LOCK=requirements/lock.txt
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libosmesa6 >/dev/null
fi
fresh=0
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
  fresh=1
fi
# uv lives beside the venv, not in it: the lock does not name it, so a sync would remove it.
if [ "$(.tools/bin/uv --version 2>/dev/null | cut -d' ' -f2)" != "$UV_VERSION" ]; then
  .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade --target .tools "uv==$UV_VERSION" \
    2> >(grep -v "^WARNING: Location" >&2)
fi
uv=(.tools/bin/uv pip)
py=(--python .venv/bin/python)
# The CPU torch wheel (torch==2.13.0+cpu in the lock) is a local file on these machines, not on the index.
links=()
if [ -d /opt/wheels ]; then links=(--find-links /opt/wheels); fi
plan=$("${uv[@]}" sync "${py[@]}" --dry-run --require-hashes "${links[@]}" "$LOCK" 2>&1 | grep -E '^ [-+~] ' | grep -v ' xytable' || true)
if [ "$fresh" = 1 ]; then
  echo "setup: a new .venv: installing the $(grep -c '^ +' <<<"$plan" || true) packages of $LOCK"
elif [ -n "$plan" ]; then
  echo "setup: the venv had drifted from $LOCK; syncing it ($(grep -c . <<<"$plan") changes):"
  head -n 20 <<<"$plan"
fi
"${uv[@]}" sync -q "${py[@]}" --require-hashes "${links[@]}" "$LOCK"
"${uv[@]}" install -q "${py[@]}" --no-deps -e .
