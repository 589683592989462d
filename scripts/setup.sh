#!/usr/bin/env bash
# All set-up on a fresh Debian machine: OSMesa for offscreen rendering, the venv, the packages.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libosmesa6 >/dev/null
fi
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install -q torch==2.13.0   # first: the CPU wheel, so nothing pulls a CUDA build
.venv/bin/pip install -q -e ".[test,train]"
