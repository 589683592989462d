"""The API checks what the CLI checks, with the same exceptions and messages that name the argument."""

import numpy as np
import pytest

import xytable
from xytable import InputError, InputTypeError
from xytable.batch import run_batch

SHORT = {"plant": "analytic", "duration_s": 0.05, "metrics": False}


def test_a_streamed_run_needs_a_new_or_empty_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match=r"record_to '' is empty"):
        xytable.run("circle", duration_s=0.05, metrics=False, record_to="")
    (tmp_path / "theirs").mkdir()
    (tmp_path / "theirs" / "notes.txt").write_text("kept")
    with pytest.raises(InputError, match=r"already holds notes\.txt"):
        xytable.run("circle", duration_s=0.05, metrics=False, record_to=tmp_path / "theirs")
    with pytest.raises(InputTypeError, match="record_to must be a directory's path, got int"):
        xytable.run("circle", duration_s=0.05, metrics=False, record_to=7)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["theirs"]  # nothing streamed into the cwd


def test_save_run_refuses_a_format_before_it_writes_anything(tmp_path):
    r = xytable.run("circle", **SHORT)
    with pytest.raises(InputError, match=r"unknown format 'hdf5'"):
        xytable.save_run(r, tmp_path / "a", formats=["npz", "hdf5"], figures=False)
    with pytest.raises(InputTypeError, match=r"formats must be a list of npz, csv, parquet, got 'npz'"):
        xytable.save_run(r, tmp_path / "b", formats="npz", figures=False)  # not "n", "p", "z"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [("path.radius_m", np.float32(0.04), 0.04), ("run.seed", np.int64(9), 9), ("path.clockwise", np.True_, True)],
)
def test_numpy_scalars_are_taken_as_the_numbers_they_are(key, value, expected):
    s = xytable.Scenario.from_names(**SHORT).replace(**{key: value})
    assert s.values()[key] == pytest.approx(expected) and type(s.values()[key]) is type(expected)


@pytest.mark.parametrize(("text", "named"), [(None, "NoneType"), (b"[path]\n", "bytes: decode it"), (3, "int")])
def test_from_toml_names_what_it_was_given(text, named):
    with pytest.raises(InputTypeError, match=rf"takes a scenario file's text \(str\), got {named}"):
        xytable.Scenario.from_toml(text)


def test_the_path_is_given_once_and_booleans_are_booleans():
    with pytest.raises(InputTypeError, match=r"give the path once: run\('circle'\) or run\(path='steps'\)"):
        xytable.run("circle", path="steps", **SHORT)
    assert xytable.run(path="steps", **SHORT).path.name == "steps"
    with pytest.raises(InputError, match="metrics must be bool, got str"):
        xytable.run("circle", plant="analytic", duration_s=0.05, metrics="no")


def test_run_batch_names_a_scenario_given_alone_and_a_bad_bound():
    s = xytable.Scenario.from_names(**SHORT)
    with pytest.raises(InputTypeError, match=r"a list of Scenarios, got a Scenario: give \[scenario\]"):
        run_batch(s)
    for bound in (-1, 0, True, 2.5):
        with pytest.raises(InputError, match=r"max_runs \(--max-runs\) must be a positive whole number"):
            run_batch([s], max_runs=bound)


def test_a_kernel_the_engines_cannot_call_is_refused_where_the_law_is_made():
    """Not after 14 s of compiling, inside the engine: its arity against what the engines pass."""
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        gain: float = 1.0

    with pytest.raises(InputTypeError, match=r"takes 2 arguments, not the 4 a compensator kernel is called with"):
        xytable.CompensatorLaw(name="two", kernel=lambda ctx, p: 0.0, params=P())
    with pytest.raises(InputTypeError, match=r"kernel\(ctx, p, s, v_m_s, f_applied_n, x_m, mass_kg, dt_s\)"):
        xytable.FrictionLaw(name="short", kernel=lambda ctx, p, s, v: 0.0, params=P())
    ok = xytable.CompensatorLaw(name="any", kernel=lambda ctx, *rest: 0.0, params=P())  # *args takes them all
    assert ok.name == "any"


def test_result_takes_a_bool_for_its_metrics():
    sim = xytable.Simulation(**SHORT)
    sim.step_samples(10)
    with pytest.raises(InputTypeError, match=r"result\(metrics=...\) must be True or False, got 'no'"):
        sim.result(metrics="no")
    sim.close()


def test_a_user_module_that_raises_anything_at_import_is_bad_input(tmp_path, monkeypatch, capsys):
    """GeneratorExit too (it is a BaseException): a one-line refusal, status 2, not a traceback."""
    from xytable.cli import main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "odd.py").write_text("raise GeneratorExit('from the module')\n")
    assert main(["run", "circle", "--compensator", "odd.py:LAW", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "importing odd.py raised GeneratorExit: from the module" in err and "Traceback" not in err
