#!/usr/bin/env bash
# Make a release: build the sdist and the wheel, check them (twine check --strict), install the wheel into a
# fresh venv (no checkout on its path; the dependencies at the lock's versions) and run a circle from it.
#   --out DIR: where dist/ and the trial venv go (default: a temporary directory, removed after)
#   --upload:  then publish both files to PyPI (twine upload; credentials from TWINE_USERNAME and
#              TWINE_PASSWORD, or ~/.pypirc).  Bump `version` in pyproject.toml and the CHANGELOG first.
set -euo pipefail
cd "$(dirname "$0")/.."
out="" upload=0
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=${2:?--out needs a directory}; shift ;;
    --upload) upload=1 ;;
    *) echo "scripts/release.sh: unknown option $1 (known: --out DIR, --upload)" >&2; exit 2 ;;
  esac
  shift
done
if [ -z "$out" ]; then
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
[ -x .tools/bin/uv ] || bash scripts/setup.sh  # the locked build, twine and uv
rm -rf "$out/dist" "$out/venv" "$out/run"
# no isolation: hatchling is in the lock, so the build needs no network and is the same on every machine
.venv/bin/python -m build --no-isolation --outdir "$out/dist" . >/dev/null
.venv/bin/twine check --strict "$out"/dist/*
.tools/bin/uv venv -q --python "$(.venv/bin/python -c 'import sys; print(sys.executable)')" "$out/venv"
links=()
if [ -d /opt/wheels ]; then links=(--find-links /opt/wheels); fi
.tools/bin/uv pip install -q --python "$out/venv/bin/python" "${links[@]}" "$out"/dist/*.whl \
  --constraint requirements/lock.txt
# from elsewhere than the checkout, so that it is the installed package that runs
(cd "$out" && MUJOCO_GL=osmesa venv/bin/xytable run circle --duration 5.5 --engine python --quiet --out run)
venv_py="$out/venv/bin/python"
where=$(cd "$out" && "$venv_py" -c 'import xytable; print(xytable.__file__)')
case "$where" in
  "$out"/venv/*) ;;
  *) echo "scripts/release.sh: the trial venv imported xytable from $where, not from the wheel" >&2; exit 1 ;;
esac
echo "release: $(cd "$out/dist" && ls | tr "\n" " ")built, checked, and a circle run from the installed wheel"
if [ "$upload" = 1 ]; then
  .venv/bin/twine upload "$out"/dist/*
else
  echo "release: bash scripts/release.sh --upload publishes them to PyPI"
fi
