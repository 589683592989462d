"""The command line answers at once: ``--version``, ``--help`` and a refusal of bad input import none of the
engines' packages.  Counted in imported modules, not timed: the machines are shared and noisy.

For scale, on the development machine: ``import numpy`` takes 0.10 s, ``mujoco`` 0.24 s, ``numba`` 0.46 s,
``matplotlib.pyplot`` 0.63 s and ``torch`` about 1.5 s; ``xytable --version`` 0.08 s and a refusal 0.4 s.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("mujoco", "numba", "matplotlib", "scipy", "pandas", "torch", "pint", "pyarrow", "control", "gymnasium", "ray")
MODULE_BUDGET = 450  # numpy and the law catalogues: about 400 modules today

PROBE = """
import json, sys
from xytable.cli import main
try:
    status = main(sys.argv[1:])
except SystemExit as exc:  # --help
    status = exc.code
print(json.dumps({"status": status, "modules": sorted(sys.modules)}), file=sys.stderr)
"""


def probe(*argv: str) -> tuple[int, list[str], str]:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=120)
    *message, last = out.stderr.strip().splitlines()
    report = json.loads(last)
    return report["status"], report["modules"], "\n".join(message)


def test_version_imports_nothing_of_the_package_s_work():
    status, modules, _ = probe("--version")
    assert status == 0
    assert "numpy" not in modules and not [m for m in modules if m.startswith("xytable.sim")]


REFUSALS = [
    ("--help",),
    ("run", "--help"),
    ("run", "circle", "--kp", "-2"),  # the option's own type
    ("run", "circle", "--radius", "0.31"),  # the scenario's travel check
    ("run", "circle", "--kp", "2e6"),  # the loop's stability check
    ("run", "circle", "--out", "/dev/null/run"),  # the output directory
    ("compare", "--compensator", "nn,nonesuch"),
    ("compare", "--require", "G<"),
    ("circular-test", "--from-csv", "/dev/null/log.csv", "--radius", "0.05"),
    ("identify", "--experiment", "stribeck", "--kv", "-1"),
    ("sweep", "/dev/null/spec.toml"),
    ("video", "circle", "--size", "3x3"),
    ("bench", "--duration", "0"),
    ("robustness", "--cases", "nonesuch"),
    ("reproduce", "--out", "/dev/null/r"),
    ("compare-plants", "--duration", "-1"),
    ("loop", "--ti", "0"),
    ("train", "--steps", "-1"),
]


@pytest.mark.parametrize("argv", REFUSALS, ids=" ".join)
def test_help_and_refusals_import_none_of_the_engines(argv):
    status, modules, message = probe(*argv)
    assert status == (0 if "--help" in argv else 2), message
    heavy = [m for m in HEAVY if m in modules]
    assert not heavy, f"{' '.join(argv)} imported {heavy}"
    assert len(modules) <= MODULE_BUDGET, f"{' '.join(argv)} imported {len(modules)} modules"
