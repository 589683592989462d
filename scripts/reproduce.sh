#!/usr/bin/env bash
# Set up (idempotent), then reproduce the paper's Section IV into out/reproduce.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/xytable reproduce --out "${1:-out/reproduce}"
