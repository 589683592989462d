"""Scenario files: a run from a TOML file, overridden on the command line, dumped complete, refused by line."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import xytable
from xytable.analysis.csv_log import read_path_csv
from xytable.cli import main
from xytable.sim.scenario_file import line_of
from xytable.sim.scenario_key import KINDS
from xytable.sim.scenario_keys import KEYS

BASE = """\
[path]
name = "circle"
radius_m = 0.05
frequency_hz = 1.0

[controller]
kp_per_s = 8.0

[compensator]
name = "nn"

[run]
duration_s = 4.5
"""


def _cli(*argv, cwd):
    return subprocess.run(
        [sys.executable, "-m", "xytable.cli", *argv], capture_output=True, text=True, cwd=cwd, timeout=300
    )


def test_a_run_from_a_file_equals_the_same_run_from_options(tmp_path):
    (tmp_path / "s.toml").write_text(BASE)
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--out", str(tmp_path / "a"), "--quiet"]) == 0
    argv = [
        "run",
        "circle",
        "--radius",
        "0.05",
        "--frequency",
        "1",
        "--kp",
        "8",
        "--compensator",
        "nn",
        "--duration",
        "4.5",
        "--out",
        str(tmp_path / "b"),
    ]
    assert main(argv) == 0
    a, b = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in "ab")
    assert a["provenance"].pop("scenario_file") == str(tmp_path / "s.toml")  # the one difference: where from
    assert a == b  # the scenario's digest included


def test_the_command_line_overrides_the_file_and_the_output_records_the_scenario(tmp_path):
    (tmp_path / "s.toml").write_text(BASE)
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--kp", "6", "--out", str(tmp_path / "o")]) == 0
    written = (tmp_path / "o" / "scenario.toml").read_text()
    assert "kp_per_s = 6.0" in written and 'name = "nn"' in written
    assert f'weights_digest = "{xytable.control.nn_weights.load_weights().digest}"' in written
    # the recorded file reruns the same run
    assert main(["run", "--config", str(tmp_path / "o" / "scenario.toml"), "--out", str(tmp_path / "p")]) == 0
    a, b = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in "op")
    assert a["provenance"].pop("scenario_file") == str(tmp_path / "s.toml")
    assert b["provenance"].pop("scenario_file") == str(tmp_path / "o" / "scenario.toml")
    assert a == b


def test_dump_config_prints_the_complete_file_with_defaults(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(BASE)
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--dump-config"]) == 0
    text = capsys.readouterr().out
    for key in (
        "kv_rad_s = 40.0",
        "ti_s = 0.04",
        'sensors = "paper"',
        'engine = "auto"',
        "duration_s = 4.5",
        "clockwise = false",
        "format = [",
        'friction = "karnopp"',
    ):
        assert key in text
    (tmp_path / "d.toml").write_text(text)
    assert main(["run", "--config", str(tmp_path / "d.toml"), "--dump-config"]) == 0
    assert capsys.readouterr().out == text  # a fixed point
    assert not (tmp_path / "out").exists()


BAD = [
    ("[path]\nname = 'circle'\nradius = 0.05\n", "s.toml:3: path.radius: unknown key; did you mean path.radius_m?"),
    ("[path]\nname = 'circle'\n[controler]\nkp_per_s = 6.0\n", "s.toml:4: controler.kp_per_s: unknown key; did you"),
    ("[path]\nname = 'circle'\n[controller]\nkp_per_s = '6'\n", "s.toml:4: controller.kp_per_s must be a finite"),
    ("[path]\nname = 'circle'\n[controller]\nkp_per_s = true\n", "s.toml:4: controller.kp_per_s must be a finite"),
    ("[path]\nname = 'circle'\n[controller]\n\nkp_per_s = -6.0\n", "s.toml:5: controller.kp_per_s must be positive"),
    ("[path]\nname = 'circle'\nradius_m = 0.3\n", "s.toml:3: path.radius_m: the circle reference reaches 0.3"),
    ("[path]\nname = 'circle'\n[run]\nduration_s = 1e9\n", "s.toml:4: run.duration_s: duration_s 1e+09 s is"),
    ("[path]\nname = 'circle'\n[outputs]\nformat = ['npz', 'xls']\n", "s.toml:4: outputs.format must be a list of"),
    ("[path\nname = 'circle'\n", "s.toml: not valid TOML"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_a_bad_scenario_is_refused_with_file_key_and_line(tmp_path, text, message):
    (tmp_path / "s.toml").write_text(text)
    proc = _cli("run", "--config", "s.toml", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]  # nothing written


def test_every_key_has_an_option_and_a_line():
    for dotted, key in KEYS.items():
        assert key.kind in KINDS, dotted
    text = "[plant.friction_params]\nstatic_pos_n = 4.0\n[plant]\nfriction = 'lugre'\n"
    assert line_of(text, "plant.friction_params") == 1 and line_of(text, "plant.friction") == 4


def test_the_trace_as_a_dataframe_and_the_csv_that_circular_test_reads_back(tmp_path):
    r = xytable.run("circle", compensator="nn", duration_s=6.0)
    frame = r.to_dataframe()
    assert len(frame) == len(r.trace.t)
    for col in ("t_s", "x_pos_m", "y_pos_m", "x_vel_meas_m_s", "y_friction_n", "x_u_c_n", "x_ref_acc_m_s2"):
        assert col in frame.columns
    assert np.array_equal(frame["y_friction_n"].to_numpy(), r.trace.friction[:, 1], equal_nan=True)
    out = tmp_path / "o"
    assert (
        main(
            [
                "run",
                "circle",
                "--compensator",
                "nn",
                "--duration",
                "6",
                "--format",
                "npz,csv,parquet",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert {"trace.npz", "trace.csv", "trace.parquet", "xy.csv", "scenario.toml"} <= {p.name for p in out.iterdir()}
    assert pd.read_parquet(out / "trace.parquet").equals(pd.read_csv(out / "trace.csv"))
    t, xy = read_path_csv(out / "xy.csv")
    steady = r.trace.t >= r.run_in.s  # xy.csv is what a ballbar records: after the run-in
    assert np.array_equal(xy, r.trace.pos[steady]) and np.array_equal(t, r.trace.t[steady])  # exact floats
    argv = ["circular-test", "--from-csv", str(out / "xy.csv"), "--radius", "0.1", "--out", str(tmp_path / "c")]
    assert main(argv) == 0
    report = json.loads((tmp_path / "c" / "report.json").read_text())
    assert report["ccw"]["circular_deviation_m"] == pytest.approx(r.metrics["circular_deviation_m"], rel=0.05)


@pytest.mark.parametrize("text", ["", "# only a comment\n\n"], ids=["empty", "comments"])
def test_an_empty_scenario_file_is_refused_naming_it(tmp_path, capsys, text):
    """A refused ``--dump-config > s.toml`` leaves an empty file, which would otherwise run the default scenario."""
    (tmp_path / "s.toml").write_text(text)
    assert main(["run", "--config", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 2
    assert f"{tmp_path / 's.toml'}: the scenario file is empty" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(xytable.InputError, match=r"s\.toml: the scenario file is empty"):
        xytable.Scenario.from_toml(text, file="s.toml")
