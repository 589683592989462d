"""Every output says what it is: its schema version, the versions that made it and, for a run or a scenario, the
scenario's digest, its file and the sample (:mod:`xytable.core.provenance`); and a CSV's names carry their units,
while the names without them, as xytable wrote them before, still read."""

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import xytable
from xytable.analysis import drive_log
from xytable.analysis.csv_log import read_path_csv
from xytable.cli import main
from xytable.cli.identify import EXPERIMENT_LOG_HEADER
from xytable.core.provenance import PARQUET_KEY, SCHEMA_VERSION, read_stamp, versions
from xytable.engine.trace import Trace
from xytable.report.save import save_run
from xytable.sim.scenario import Scenario

FILE = '[path]\nname = "steps"\n[plant]\nmodel = "analytic"\n[run]\nduration_s = 1.0\n'
SAMPLE_S = 250e-6


def _says(stamp, digest=None, file=None):
    """A stamp names the layout, every version, and (given) the scenario's digest and file, and the sample."""
    assert stamp["schema_version"] == SCHEMA_VERSION == 1
    p = stamp["provenance"]
    assert {k: p[k] for k in ("xytable", "mujoco", "numba", "numpy", "python")} == versions()
    assert p["xytable"] == xytable.__version__ and p["sample_s"] == SAMPLE_S
    assert p.get("scenario_digest") == digest and p.get("scenario_file") == file


def test_a_runs_json_parquet_and_npz_name_the_run_the_same_bytes_each_time(tmp_path):
    s = Scenario.from_toml(FILE, file="s.toml")
    r = xytable.run(s)
    kw = {
        "figures": False,
        "formats": ("npz", "csv", "parquet"),
        "scenario_toml": s.to_toml(),
        "scenario_file": "s.toml",
    }
    out = save_run(r, tmp_path / "a", **kw)
    for name in ("metrics.json", "trace.npz", "trace.parquet"):
        _says(read_stamp(out / name), s.digest(), "s.toml")
    metrics = json.loads((out / "metrics.json").read_text())
    keys = list(metrics)
    assert (keys[0], keys[-1]) == ("schema_version", "provenance")
    with np.load(out / "trace.npz") as z:  # a 0-d unicode array: no pickle needed
        assert z["provenance"].shape == () and json.loads(str(z["provenance"])) == read_stamp(out / "trace.parquet")
    assert np.array_equal(Trace.load(out / "trace.npz").pos_m, r.trace.pos_m)  # the readers skip it
    assert b"pandas" in pq.read_schema(out / "trace.parquet").metadata  # pandas' own kept beside ours
    assert pd.read_parquet(out / "trace.parquet").equals(pd.read_csv(out / "trace.csv"))
    assert Scenario.from_toml((out / "scenario.toml").read_text()).digest() == s.digest()
    assert (out / "xy.csv").read_text().startswith("t_s,x_m,y_m\n")
    again = save_run(r, tmp_path / "b", **kw)  # no date anywhere: the same run writes the same bytes
    for name in ("metrics.json", "trace.npz", "trace.parquet", "trace.csv", "xy.csv"):
        assert (out / name).read_bytes() == (again / name).read_bytes(), name


def test_a_streamed_trace_names_its_columns_and_its_run(tmp_path):
    s = Scenario.from_names("circle", duration_s=0.5, metrics=False)
    xytable.run(s, record_to=tmp_path / "trace")
    doc = json.loads((tmp_path / "trace" / "columns.json").read_text())
    _says(doc, s.digest())
    assert doc["record.npy"][:2] == ["t_s", "x_pos_m"]


def test_a_sweeps_json_table_and_cache_name_the_spec(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(FILE + '[sweep]\n"controller.kp_per_s" = [6.0, 8.0]\n')
    assert main(["sweep", str(spec), "--workers", "1", "--out", str(tmp_path / "o"), "--quiet"]) == 0
    base = Scenario.from_toml(FILE)  # the points' base: the spec without its [sweep]
    for name in ("sweep.json", "results.parquet"):
        _says(read_stamp(tmp_path / "o" / name), base.digest(), str(spec))
    assert json.loads(pq.read_schema(tmp_path / "o" / "results.parquet").metadata[PARQUET_KEY])["schema_version"] == 1
    points = {base.replace(**{"controller.kp_per_s": kp}).digest() for kp in (6.0, 8.0)}
    entries = {p.stem: json.loads(p.read_text()) for p in (tmp_path / "o" / "cache").glob("*.json")}
    assert set(entries) == points
    for digest, entry in entries.items():
        _says(entry, digest)


CIRCLE_T = np.arange(300) * 0.01
CIRCLE = 0.1 * np.column_stack([np.cos(np.pi * CIRCLE_T), np.sin(np.pi * CIRCLE_T)])


def _csv(path, header, columns):
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="", fmt="%.17g")
    return path


def test_a_path_reads_by_its_names_with_units_first_and_by_those_without(tmp_path):
    new = read_path_csv(_csv(tmp_path / "new.csv", "t_s,x_m,y_m", [CIRCLE_T, CIRCLE]))
    old = read_path_csv(_csv(tmp_path / "old.csv", "t,x,y", [CIRCLE_T, CIRCLE]))
    assert all(np.array_equal(a, b) for a, b in zip(new, old, strict=True))
    zeros = np.zeros((len(CIRCLE_T), 3))
    both = read_path_csv(_csv(tmp_path / "both.csv", "t,x,y,t_s,x_m,y_m", [zeros, CIRCLE_T, CIRCLE]))
    assert np.array_equal(both[1], CIRCLE)  # the names with units win
    with pytest.raises(ValueError, match=r"missing column 'y_m' .*t_s,x_m,y_m, or t \(or time\), x, y"):
        read_path_csv(_csv(tmp_path / "short.csv", "t_s,x_m,z", [CIRCLE_T, CIRCLE]))


def test_identifys_log_reads_by_trace_names_and_by_its_old_ones(tmp_path):
    rows = [np.arange(400) * SAMPLE_S, *np.random.default_rng(0).normal(size=(6, 400))]
    roles = ("t", "x_x", "x_y", "force_x", "force_y", "ref_x", "ref_y")
    new = drive_log.read_log(_csv(tmp_path / "new.csv", EXPERIMENT_LOG_HEADER, rows), drive_log.LogSpec(), roles)
    old = drive_log.read_log(
        _csv(tmp_path / "old.csv", "t,x_x,x_y,force_x,force_y,ref_x,ref_y", rows), drive_log.LogSpec(), roles
    )
    assert new.report["columns"] == dict(zip(roles, EXPERIMENT_LOG_HEADER.split(","), strict=True))
    assert all(np.array_equal(new.data[r], old.data[r]) for r in roles)
    both = drive_log.read_log(
        _csv(tmp_path / "both.csv", "t,x_x," + EXPERIMENT_LOG_HEADER, [rows[0], rows[1], *rows]),
        drive_log.LogSpec(),
        roles,
    )
    assert both.report["columns"]["x_x"] == "x_pos_meas_m"
    mapped = drive_log.LogSpec(columns={"x_x": "x_x"})  # --columns wins over xytable's names
    assert drive_log.read_log(tmp_path / "both.csv", mapped, roles).report["columns"]["x_x"] == "x_x"
