"""The lock and the ranges agree: every pin of requirements/lock.txt lies inside pyproject.toml's ranges, and
the venv the tests run in is the lock (scripts/setup.sh syncs it)."""

from __future__ import annotations

import importlib.metadata
import re
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement

ROOT = Path(__file__).resolve().parent.parent
PINS = dict(re.findall(r"^([A-Za-z0-9._-]+)==(\S+)", (ROOT / "requirements/lock.txt").read_text(), re.M))


def norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = [Requirement(r) for r in project["dependencies"]]
    for extra in project["optional-dependencies"].values():
        reqs += [Requirement(r) for r in extra]
    return [r for r in reqs if norm(r.name) != "xytable"]


PINNED = {norm(k): v for k, v in PINS.items()}


@pytest.mark.parametrize("req", requirements(), ids=str)
def test_every_range_holds_its_locked_version(req):
    assert norm(req.name) in PINNED, f"{req.name} is not in the lock: run scripts/upgrade.sh"
    assert req.specifier.contains(PINNED[norm(req.name)], prereleases=True), (req, PINNED[norm(req.name)])


@pytest.mark.parametrize("name", ["numpy", "mujoco", "numba", "scipy", "pandas", "mypy", "pytest", "torch"])
def test_the_venv_is_the_lock(name):
    assert importlib.metadata.version(name) == PINNED[name]
