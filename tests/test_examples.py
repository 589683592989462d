"""The scripts in examples/ run as a user runs them, with --quick, and say what they measured."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py"))


def test_the_examples_are_there():
    assert {"plot_trace.py", "compare_on_scenario.py", "identify_and_compensate.py", "train_policy.py"} <= set(SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_example_runs(script, tmp_path):
    env = dict(os.environ, MUJOCO_GL="osmesa")
    args = [sys.executable, str(EXAMPLES / script), "--quick"]
    if script != "train_policy.py":
        args += ["--out", str(tmp_path / "out")]
    done = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "G" in done.stdout or "samples" in done.stdout, done.stdout
