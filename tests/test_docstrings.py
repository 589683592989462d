"""The public entry points' docstrings: their Examples run (stdlib doctest), and each has the numpydoc sections
the API reference renders (Parameters where it takes any, Returns for a function, Examples)."""

from __future__ import annotations

import doctest
import importlib
import inspect
import io
import itertools
import logging
import re
from typing import Any

import pytest

OBJECTS = (
    "xytable.sim.run.run",
    "xytable.sim.scenario.Scenario",
    "xytable.sim.scenario.Scenario.from_names",
    "xytable.sim.scenario.Scenario.from_toml",
    "xytable.sim.scenario.Scenario.replace",
    "xytable.sim.scenario.Scenario.to_toml",
    "xytable.sim.simulation.Simulation",
    "xytable.batch.run_batch",
    "xytable.core.law.FrictionLaw",
    "xytable.core.law.CompensatorLaw",
    "xytable.analysis.loop.analyse",
    "xytable.sim.circular_test.simulate",
    "xytable.analysis.identify.identify_axis",
    "xytable.analysis.identify.identify_pieces",
    "xytable.analysis.identify.karnopp_params",
    "xytable.analysis.identify.load_identified",
    "xytable.envs.table.XYTableEnv",
    "xytable.envs.vector.XYTableVectorEnv",
)


def _resolve(dotted: str) -> tuple[Any, Any]:
    """The object a dotted name names, and its module."""
    parts = dotted.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        obj = module
        for name in parts[cut:]:
            obj = getattr(obj, name)
        return obj, module
    raise LookupError(dotted)


def _sections(doc: str) -> set[str]:
    """The numpydoc section headers of a docstring: a title line underlined by dashes of its length."""
    return {
        a.strip()
        for a, b in itertools.pairwise(doc.splitlines())
        if a.strip() and re.fullmatch(r"-+", b.strip()) and len(b.strip()) == len(a.strip())
    }


def _takes_arguments(obj: Any) -> bool:
    params = [p for name, p in inspect.signature(obj).parameters.items() if name not in ("self", "cls")]
    return bool(params)


@pytest.mark.parametrize("dotted", OBJECTS)
def test_the_docstring_has_its_sections(dotted: str) -> None:
    obj, _ = _resolve(dotted)
    doc = inspect.getdoc(obj) or ""
    sections = _sections(doc)
    assert "Examples" in sections, f"{dotted}: no Examples section"
    if _takes_arguments(obj):
        assert "Parameters" in sections, f"{dotted}: no Parameters section"
    if not inspect.isclass(obj):
        assert "Returns" in sections, f"{dotted}: no Returns section"


@pytest.mark.parametrize("dotted", OBJECTS)
def test_the_examples_run(dotted: str) -> None:
    obj, module = _resolve(dotted)
    tests = doctest.DocTestFinder(recurse=False).find(obj, dotted, module=module, globs={})
    examples = [t for t in tests if t.examples]
    assert examples, f"{dotted}: no doctest examples"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    report = io.StringIO()
    for test in examples:
        runner.run(test, out=report.write)
    assert runner.failures == 0, report.getvalue()


@pytest.fixture(scope="module")
def package() -> Any:
    """xytable as mkdocstrings reads it (griffe, static), where the docs' tools are installed."""
    griffe = pytest.importorskip("griffe")
    return griffe.load("xytable", resolve_aliases=False)


@pytest.mark.parametrize("dotted", OBJECTS)
def test_mkdocstrings_reads_the_sections_without_a_warning(
    dotted: str, package: Any, caplog: pytest.LogCaptureFixture
) -> None:
    """griffe's numpy parser, as the API reference renders it: no parameter it cannot place, no bad section."""
    obj = package[dotted.removeprefix("xytable.")]
    with caplog.at_level(logging.WARNING, logger="griffe"):
        kinds = {section.kind.value for section in obj.docstring.parse("numpy")}
    warnings = [r.getMessage() for r in caplog.records if r.name.startswith("griffe")]
    assert not warnings, warnings
    assert "examples" in kinds, kinds
