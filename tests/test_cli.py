"""The command line: outputs, and bad input refused with status 2 and nothing written."""

import json
import math

import numpy as np
import pytest

import xytable
from xytable.cli import main
from xytable.engine.trace import OLD_NAMES, Trace


def test_run_writes_trace_metrics_and_figures(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "circle", "--compensator", "model", "--duration", "5.5", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"trace.npz", "metrics.json", "fig06_x_position.png", "fig07_xy_trajectory.png"} <= names
    tr = np.load(out / "trace.npz")
    n = len(tr["t_s"])
    assert n == 22000
    for f in ("ref_m", "pos_m", "vel_m_s", "pos_meas_m", "vel_meas_m_s", "u_r_n", "u_c_n", "friction_n"):
        assert tr[f].shape == (n, 2)
    assert set(OLD_NAMES.values()) == set(tr.files) - {"provenance"}  # units in the names; and what wrote it
    old = tmp_path / "old.npz"  # a trace.npz written before the units were in the names reads the same
    np.savez(old, **{k: tr[v] for k, v in OLD_NAMES.items()})
    with pytest.warns(DeprecationWarning, match="without units"):
        back = Trace.load(old)
    assert np.array_equal(back.pos_m, tr["pos_m"]) and np.array_equal(back.pos, tr["pos_m"])
    m = json.loads((out / "metrics.json").read_text())
    for key in ("rms_tracking_error_m", "max_tracking_error_m", "circular_deviation_m", "max_reversal_spike_m"):
        assert math.isfinite(m[key]) and m[key] > 0
    assert set(m["axes"]) == {"x", "y"}
    # the measured position is the true one quantized to 0.25 mm
    assert np.max(np.abs(tr["pos_meas_m"] - tr["pos_m"])) <= 0.125e-3 + 1e-12


def test_model_oracle_cuts_the_reversal_spike_by_40_percent():
    none = xytable.run("circle", compensator="none").metrics
    model = xytable.run("circle", compensator="model").metrics
    assert model["max_reversal_spike_m"] <= 0.6 * none["max_reversal_spike_m"]
    assert model["circular_deviation_m"] < none["circular_deviation_m"]


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["run", "circle", "--duration", "-1"], "duration"),
        (["run", "circle", "--duration", "nan"], "duration"),
        (["run", "ellipse"], "ellipse"),
        (["run", "circle", "--compensator", "magic"], "magic"),
        (["run", "circle", "--radius", "-0.1"], "radius"),
        (["run", "circle", "--kp", "nan"], "kp"),
        (["run", "steps", "--radius", "0.1"], "radius"),
        (["run", "circle", "--kp", "4000", "--duration", "1"], "unstable with kp 4000"),
        (["run", "circle", "--kv", "1650", "--kp", "40", "--duration", "6"], "limit cycle"),
        (["run", "circle", "--kv", "1650", "--kp", "40", "--duration", "6", "--engine", "python"], "limit cycle"),
        (["run", "circle", "--engine", "turbo"], "turbo"),
        (["run", "ellipse"], "choose one of circle, steps, square, diamond, eight"),
        (["run", "square", "--radius", "0.1"], "--radius does not apply to the square path"),
        (["run", "square", "--side", "-1"], "side"),
        (["run", "eight", "--feed", "0.1"], "--feed does not apply to the eight path"),
        (["run", "circle", "--compensator", "nn,none"], "one compensator"),
        (["run", "circle", "--weights", "w.json"], "only used with nn"),
        (["run", "circle", "--friction", "lugrey"], "lugrey"),
        (["run", "circle", "--friction-y", "lugrey"], "lugrey"),
        (["run", "circle", "--friction", "lugre", "--friction-param", "coulomb_n=5"], "coulomb_n"),
        (["run", "circle", "--friction", "lugre", "--friction-param", "stiffness_n_per_m=0"], "stiffness_n_per_m"),
        (["run", "circle", "--friction", "lugre", "--friction-param", "damping_n_s_per_m=1e6"], "unstable"),
        (["run", "circle", "--friction-param", "stiffness_n_per_m=1e5"], "static_neg_n"),  # not a karnopp field
        (["run", "circle", "--friction-param-x", "static_pos_n"], "NAME=VALUE"),
        (["run", "circle", "--friction-param", "static_pos_n=abc"], "static_pos_n"),
        (["run", "circle", "--friction-param", "drop_pos_n=5"], "drop"),
        (["run", "circle", "--friction", "mujoco-lugre", "--drift-pct", "-20"], "MuJoCo computes"),
        (["run", "circle", "--friction", "frictionloss", "--plant", "analytic"], "mujoco plant only"),
        (["run", "circle", "--ripple-pct", "120"], "ripple-pct"),
        (["run", "circle", "--drift-shape", "sine", "--drift-pct", "5"], "drift_shape"),
        (["run", "circle", "--friction-scale", "0"], "scale"),
        (["run", "circle", "--kp-y", "-3"], "kp-y"),
        (["robustness", "--cases", "karnopp,teflon"], "teflon"),
        (["run", "circle", "--compensator", "nn", "--model-params", "nominal"], "--model-params"),
    ],
)
def test_bad_input_exits_2_names_the_value_and_writes_nothing(tmp_path, capsys, argv, named):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main([*argv, "--out", str(out)]))
    assert exc.value.code == 2
    assert named in capsys.readouterr().err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []  # no temporary left behind either


def test_a_circle_too_short_for_its_metrics_is_refused_with_the_shortest_that_works(tmp_path, capsys):
    assert main(["run", "circle", "--duration", "1", "--out", str(tmp_path / "o"), "--plant", "analytic"]) == 2
    err = capsys.readouterr().err
    assert "duration 1 s is too short" in err and "shortest duration that works is 5.092 s" in err
    assert not (tmp_path / "o").exists()


def test_compare_plants_json(capsys):
    assert main(["compare-plants", "--json", "--duration", "1"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["max_position_deviation_m"] <= 1e-6 and rep["max_velocity_deviation_m_s"] <= 1e-6
    assert {"max_position_deviation_m", "max_velocity_deviation_m_s"} <= set(rep["fine_step"])
    assert not any(k.endswith("velocity_deviation_m") for k in (*rep, *rep["fine_step"]))  # one key, right unit


def test_a_failure_while_writing_leaves_nothing(tmp_path):
    from xytable.report.output import staged_output

    out = tmp_path / "out"
    with pytest.raises(RuntimeError), staged_output(out) as stage:
        (stage / "metrics.json").write_text("{}")
        raise RuntimeError("figure failed")
    assert list(tmp_path.iterdir()) == []
    with staged_output(out) as stage:
        (stage / "metrics.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == [".xytable", "metrics.json"]  # the marker --force reads


def test_both_engines_write_the_same_trace(tmp_path, capsys):
    for engine in ("fast", "python"):
        argv = ["run", "steps", "--compensator", "nn", "--duration", "1", "--engine", engine]
        assert main([*argv, "--out", str(tmp_path / engine)]) == 0
        assert f"({engine} engine)" in capsys.readouterr().out
    a, b = (np.load(tmp_path / e / "trace.npz") for e in ("fast", "python"))
    assert a.files == b.files
    for f in set(a.files) - {"provenance"}:  # which says the engine: another scenario digest
        np.testing.assert_array_equal(a[f], b[f], err_msg=f)


def test_run_with_another_plant_records_its_friction_and_gains(tmp_path):
    out = tmp_path / "run"
    argv = [
        "run",
        "circle",
        "--friction-x",
        "lugre",
        "--friction-param-y",
        "static_neg_n=3.0",
        "--kp-y",
        "7",
        "--drift-pct",
        "-10",
        "--drift-tau-s",
        "2",
        "--duration",
        "5.5",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    meta = json.loads((out / "metrics.json").read_text())
    run = meta.get("run", meta)
    assert run["friction"] == "lugre/karnopp"
    assert [s["kp_per_s"] for s in run["servo"]] == [6.0, 7.0]
    assert run["friction_params"][1]["static_neg_n"] == 3.0 and run["variation"]["drift_pct"] == -10.0
    z = Trace.load(out / "trace.npz").friction_state
    assert np.isfinite(z[:, 0]).all() and np.isnan(z[:, 1]).all()


def test_an_out_that_is_a_file_is_refused_before_any_work(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    for argv in (["run", "circle"], ["robustness"]):
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out", str(blocker)])
        assert exc.value.code == 2 and "not a directory" in capsys.readouterr().err


def test_robustness_writes_its_table_and_figure(tmp_path, capsys):
    out = tmp_path / "rob"
    assert main(["robustness", "--cases", "karnopp,lugre", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {".xytable", "robustness.json", "robustness.md", "robustness.png"}
    doc = json.loads((out / "robustness.json").read_text())
    assert doc["schema_version"] == 1 and doc["provenance"]["xytable"] == doc["xytable"] == xytable.__version__
    rows = {(r["plant"], r["compensator"]): r for r in doc["rows"]}
    assert len(rows) == 6
    for r in rows.values():
        assert all(r[k] is not None and r[k] > 0 for k in ("G_um", "spike_um", "settle_um"))
    # on the plant it was built for, the network cuts G by more than half; the table says so
    assert rows["karnopp", "nn"]["G_um"] < 0.5 * rows["karnopp", "none"]["G_um"]
    assert "| lugre |" in (out / "robustness.md").read_text() and "| lugre |" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "x", "y"),
    [
        (["--kp", "8"], (8.0, 40.0), (8.0, 40.0)),
        (["--kp-x", "8", "--kv-y", "50"], (8.0, 40.0), (6.0, 50.0)),
        (["--kp", "7", "--kp-y", "9"], (7.0, 40.0), (9.0, 40.0)),
    ],
)
def test_gains_per_axis_override_the_shared_ones(argv, x, y):
    from xytable.cli import build_parser
    from xytable.cli.plant_options import plant_from

    cx, cy = plant_from(build_parser().parse_args(["run", "circle", *argv])).params.axis_controllers
    assert (cx.kp_per_s, cx.kv_rad_s) == x and (cy.kp_per_s, cy.kv_rad_s) == y
