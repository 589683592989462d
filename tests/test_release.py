"""What a release needs: scripts/release.sh builds the sdist and the wheel, twine checks them, and the wheel,
installed into a fresh venv away from the checkout, runs a circle."""

import json
import subprocess
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_wheel_builds_checks_installs_and_runs_a_circle(tmp_path):
    out = subprocess.run(
        ["bash", "scripts/release.sh", "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("PASSED") == 2  # twine check --strict: the wheel and the sdist
    wheel = next((tmp_path / "dist").glob("xytable-*-py3-none-any.whl"))
    assert next((tmp_path / "dist").glob("xytable-*.tar.gz")).stat().st_size > 0
    names = zipfile.ZipFile(wheel).namelist()
    assert {"xytable/models/xytable.xml", "xytable/models/scene.xml", "xytable/train_script.py"} <= set(names)
    assert not [n for n in names if n.startswith(("tests/", "train/", ".hypothesis"))]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["provenance"]["xytable"] == wheel.name.split("-")[1]
    assert 250e-6 < metrics["circular_deviation_m"] < 400e-6  # the paper's table without compensation


def test_the_release_script_refuses_an_unknown_option():
    out = subprocess.run(["bash", "scripts/release.sh", "--publish"], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 2 and "--publish" in out.stderr
