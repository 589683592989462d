#!/usr/bin/env bash
# Build the docs site and look at one page in a real browser: headless Chromium (Debian's `chromium`,
# installed here if missing) takes a screenshot of the served API reference, and the check reads its
# size and counts its non-blank pixels.  Exit 0 if the page rendered, 1 if not.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null; then
  if [ "$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
fi
export MUJOCO_GL=osmesa NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true
.venv/bin/mkdocs build --strict --quiet
work=$(mktemp -d)
trap 'kill "$server" 2>/dev/null || true; rm -rf "$work"' EXIT
port=$(.venv/bin/python -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
.venv/bin/python -m http.server "$port" --bind 127.0.0.1 --directory site >/dev/null 2>&1 &
server=$!
for _ in $(seq 50); do curl -sf "http://127.0.0.1:$port/" >/dev/null && break; sleep 0.1; done
# the flags that keep Chromium off the network this machine does not reach
chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
  --disable-component-update --disable-sync --user-data-dir="$work/profile" --hide-scrollbars \
  --window-size=1280,900 --screenshot="$work/page.png" "http://127.0.0.1:$port/reference/api/" >/dev/null 2>&1
mkdir -p out && cp "$work/page.png" out/site_screenshot.png
.venv/bin/python - "$work/page.png" <<'PY'
import sys

import numpy as np
from PIL import Image

img = np.asarray(Image.open(sys.argv[1]).convert("RGB")).astype(int)
height, width, _ = img.shape
background = np.median(img.reshape(-1, 3), axis=0)
ink = np.abs(img - background).sum(axis=2) > 60  # pixels far from the page's background: text, rules, the bar
share = ink.mean()
print(f"screenshot {width}x{height} px, {share:.1%} of its pixels non-blank -> out/site_screenshot.png")
if (width, height) != (1280, 900) or not 0.02 <= share <= 0.6:
    sys.exit("the page did not render: a blank or wrong-sized screenshot")
PY
