"""Outputs read back through the API: today's, a streamed run's, and files in xytable 0.2's layout (its trace's
arrays named without units, no stamps), which read with a DeprecationWarning naming what was mapped."""

import json
import warnings

import numpy as np
import pytest

import xytable
from xytable import InputError
from xytable.cli import main
from xytable.engine.trace import OLD_NAMES
from xytable.report.save import write_run


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A run on the twin, saved with every trace format, and its result."""
    result = xytable.run("circle", plant="analytic", duration_s=5.5, radius_m=0.06)
    out = tmp_path_factory.mktemp("load") / "run"
    xytable.save_run(result, out, figures=False, formats=("npz", "csv", "parquet"), scenario_toml="# s\n")
    return result, out


def _same(trace, result):
    for name in ("t_s", "pos_m", "vel_est_m_s", "u_r_n", "friction_n", "ref_m"):
        np.testing.assert_array_equal(getattr(trace, name), getattr(result.trace, name), err_msg=name)


def test_a_saved_run_reads_back_whole_without_a_warning(saved):
    result, out = saved
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = xytable.load_run(out)
    _same(back.trace, result)
    assert back.metrics["circular_deviation_m"] == result.metrics["circular_deviation_m"]
    assert back.stamp["schema_version"] >= 1 and back.scenario_toml == "# s\n"


@pytest.mark.parametrize("kept", ["trace.parquet", "trace.csv"])
def test_a_run_saved_as_a_table_reads_back_the_same_trace(saved, tmp_path, kept):
    result, out = saved
    only = tmp_path / "run"
    only.mkdir()
    for name in ("metrics.json", kept):
        (only / name).write_bytes((out / name).read_bytes())
    _same(xytable.load_run(only).trace, result)


def test_a_trace_and_metrics_in_the_0_2_layout_read_with_a_deprecation_warning(saved, tmp_path):
    """As xytable 0.2 wrote them: arrays without units, no vel_est or friction_state, no provenance, and
    metrics.json without schema_version."""
    result, out = saved
    old = tmp_path / "v02"
    old.mkdir()
    today = result.trace.as_dict()
    renamed = {
        old_name: today[new] for old_name, new in OLD_NAMES.items() if new not in ("vel_est_m_s", "friction_state")
    }
    np.savez_compressed(old / "trace.npz", **renamed)
    metrics = json.loads((out / "metrics.json").read_text())
    del metrics["schema_version"], metrics["provenance"]
    (old / "metrics.json").write_text(json.dumps(metrics))
    with pytest.warns(DeprecationWarning) as caught:
        back = xytable.load_run(old)
    messages = " ".join(str(w.message) for w in caught)
    assert "pos -> pos_m" in messages and "u_r -> u_r_n" in messages and "no schema_version" in messages
    assert all(w.filename == __file__ for w in caught)  # pointed at the caller's line
    np.testing.assert_array_equal(back.trace.pos_m, result.trace.pos_m)
    np.testing.assert_array_equal(back.trace.vel_est_m_s, result.trace.vel_meas_m_s)  # what the loop read then
    assert np.isnan(back.trace.friction_state).all() and back.stamp is None
    assert back.trace.pos is back.trace.pos_m  # the short names still read
    assert back.metrics["circular_deviation_m"] == result.metrics["circular_deviation_m"]


def test_a_streamed_run_reads_back_mapped(tmp_path):
    s = xytable.Scenario.from_names(path="circle", duration_s=5.5)  # streams on the MuJoCo plant
    streamed = xytable.run(s, record_to=tmp_path / "run" / "trace")
    write_run(streamed, tmp_path / "run", figures=False, formats=())  # as xytable run --stream does, staged
    back = xytable.load_run(tmp_path / "run")
    assert isinstance(back.trace.pos_m.base, np.memmap) or isinstance(back.trace.pos_m.base.base, np.memmap)
    np.testing.assert_array_equal(back.trace.pos_m, xytable.run(s).trace.pos_m)


def test_a_sweep_table_reads_back_today_s_and_without_a_stamp(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(
        'path.name = "steps"\nrun.duration_s = 4.0\nplant.model = "analytic"\n'
        '[sweep]\n"path.amplitude_m" = [0.005, 0.01]\n'
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "sw"), "--quiet", "--workers", "1"]) == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frame = xytable.load_sweep(tmp_path / "sw")
    assert list(frame["path.amplitude_m"]) == [0.005, 0.01] and frame.attrs["stamp"]["schema_version"] >= 1
    old = tmp_path / "v02"
    old.mkdir()
    (old / "results.csv").write_bytes((tmp_path / "sw" / "results.csv").read_bytes())
    with pytest.warns(DeprecationWarning, match="no schema_version"):
        table = xytable.load_sweep(old)
    assert list(table.columns) == list(frame.columns)


@pytest.mark.parametrize("make", ["missing", "file", "empty"])
def test_what_is_not_an_output_is_refused_by_name(tmp_path, make):
    target = tmp_path / "x"
    if make == "file":
        target.write_text("")
    elif make == "empty":
        target.mkdir()
    with pytest.raises(InputError, match=str(target)):
        xytable.load_run(target)
    with pytest.raises(InputError, match="takes a directory"):
        xytable.load_run(3)  # type: ignore[arg-type]
