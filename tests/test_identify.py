"""Friction identified from the Stribeck experiment and from logs, against the truth it was simulated with."""

import json
import re

import numpy as np
import pytest

from xytable import FrictionParams, Params
from xytable.analysis.identify import identify_axis, karnopp_params
from xytable.cli import main
from xytable.physics.karnopp import KARNOPP
from xytable.sim.experiment import run_stribeck

TRUTH = (  # X and Y differ, and so do their directions
    FrictionParams(
        static_pos_n=3.8,
        static_neg_n=3.2,
        drop_pos_n=2.1,
        drop_neg_n=1.6,
        stribeck_pos_m_s=0.2,
        stribeck_neg_m_s=0.12,
        viscous_pos_n_s_per_m=0.4,
        viscous_neg_n_s_per_m=0.7,
    ),
    FrictionParams(
        static_pos_n=2.9,
        static_neg_n=3.4,
        drop_pos_n=1.2,
        drop_neg_n=1.9,
        stribeck_pos_m_s=0.08,
        stribeck_neg_m_s=0.25,
        viscous_pos_n_s_per_m=0.9,
        viscous_neg_n_s_per_m=0.3,
    ),
)


@pytest.fixture(scope="module")
def encoder_run():
    params = Params().with_changes(controller={"sensors": "encoder"})
    return params, run_stribeck(params=params, friction=tuple(KARNOPP.with_params(p) for p in TRUTH)).trace


def test_the_slip_law_is_recovered_per_axis_and_direction(encoder_run):
    """Fs and dF within 3%, x_cr within 10%.  The viscous B is not (a finding): the 0.35 m/s plateaus that
    carry it settle within the stroke only just, so their forces are good to ~0.02 N, on a B v of 0.1-0.3 N;
    its 95% interval says so, and covers the truth."""
    params, tr = encoder_run
    for ax in (0, 1):
        res = identify_axis(tr.t, tr.pos_meas[:, ax], tr.force[:, ax], params.axis_mass_kg[ax])
        got, truth = karnopp_params(res), TRUTH[ax]
        for key, tol in (("static", 0.03), ("drop", 0.03), ("stribeck", 0.10)):
            for d in ("pos", "neg"):
                name = next(n for n in got if n.startswith(f"{key}_{d}"))
                assert got[name] == pytest.approx(getattr(truth, name), rel=tol), ("xy"[ax], name)
        for d, direction in (("pos", "positive"), ("neg", "negative")):
            b, ci = res[direction]["viscous_n_s_per_m"], res[direction]["ci95"]["viscous_n_s_per_m"]
            assert abs(b - getattr(truth, f"viscous_{d}_n_s_per_m")) <= ci, ("xy"[ax], d, b, ci)


def test_a_log_gives_what_the_experiment_gives_and_names_its_faults(encoder_run, tmp_path, capsys):
    params, tr = encoder_run
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack([tr.t, tr.pos_meas, tr.force]),
        delimiter=",",
        header="t,x_x,x_y,force_x,force_y",
        comments="",
    )
    out = tmp_path / "id"
    mass = ",".join(str(m) for m in params.axis_mass_kg)
    assert main(["identify", "--from-csv", str(log), "--mass-kg", mass, "--out", str(out)]) == 0
    doc = json.loads((out / "identified.json").read_text())
    direct = karnopp_params(identify_axis(tr.t, tr.pos_meas[:, 0], tr.force[:, 0], params.axis_mass_kg[0]))
    for k, v in direct.items():
        assert doc["axes"]["x"]["karnopp"][k] == pytest.approx(v, rel=1e-6)
    (read,) = doc["provenance"]["logs"]
    assert read["log"] == str(log) and len(read["sha256"]) == 64 and read["sample_s"] == pytest.approx(250e-6)
    assert {"identified.json", "stribeck.png", "plateaus.csv"} <= {p.name for p in out.iterdir()}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,x,force\n0,0,x\n", r"line 2, column 'force': 'x' is not a number"),
        ("t,x\n0,0\n0.001,1\n", r"line 1: x has no force or current column"),
        ("t,x,current\n0,0,1\n0.001,1,1\n", r"column 'current': current in A needs --kt"),
        ("s,x,force\n0,0,0\n0.001,0,0\n", r"line 1: no time column 't'"),
        ("t,x,force\n0,0\n", r"line 2: 2 fields, the header has 3"),
        ("t,x,force\n0,0,0,0\n", r"line 2: 4 fields, the header has 3"),
        ("t,x,force\n0,0,0\n0.001,1,0\n0.0005,2,0\n", r"line 4: time goes backwards"),
        ("t,x,force\n" + "".join(f"{i * 1e-3},0,0\n" for i in range(200)), r"the position never changes"),
    ],
)
def test_a_malformed_log_is_refused_with_line_and_column(tmp_path, capsys, text, message):
    import re

    (tmp_path / "log.csv").write_text(text)
    assert main(["identify", "--from-csv", str(tmp_path / "log.csv"), "--out", str(tmp_path / "o")]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_with_the_papers_sensors_the_law_is_refused_not_guessed(tmp_path, capsys):
    import re

    """Their 1 cm/s velocity code makes the axis stick and slip on the slow plateaus: the points do not
    determine the law, and the refusal says which parameters and how loosely, with nothing written."""
    out = tmp_path / "id"
    assert main(["identify", "--experiment", "stribeck", "--sensors", "paper", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "plateaus do not determine the slip law" in err and "95%" in err
    assert re.search(r"The cause is the paper's sensors: .* off the true law by up to [0-9.]+ N", err)
    assert "identify with --sensors encoder" in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--from-csv", "log.csv", "--kp", "8"], r"--kp does not apply to a log"),
        (["--from-csv", "log.csv", "--kt", "0.5"], r"--kt converts a current in A; no column read is in one"),
        (["--experiment", "stribeck", "--kt", "0.5"], r"--kt applies to a log's current columns"),
        (["--from-csv", "log.csv", "--export-reference", "ref.csv"], r"--export-reference applies to --experiment"),
    ],
)
def test_options_that_do_not_apply_are_refused(tmp_path, monkeypatch, capsys, argv, message):
    import re

    monkeypatch.chdir(tmp_path)
    (tmp_path / "log.csv").write_text("t,x,force\n0,0,0\n0.001,0,0\n")
    assert main(["identify", *argv, "--out", "o"]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_the_network_trains_on_the_identified_law(encoder_run, tmp_path, capsys):
    """`xytable train --friction identified.json`: the weights file records the identified law it learnt."""
    params, tr = encoder_run
    log = tmp_path / "log.csv"
    np.savetxt(
        log,
        np.column_stack([tr.t, tr.pos_meas, tr.force]),
        delimiter=",",
        header="t,x_x,x_y,force_x,force_y",
        comments="",
    )
    mass = ",".join(str(m) for m in params.axis_mass_kg)
    assert main(["identify", "--from-csv", str(log), "--mass-kg", mass, "--out", str(tmp_path / "id")]) == 0
    identified = tmp_path / "id" / "identified.json"
    weights = tmp_path / "nn.json"
    argv = ["train", "--quick", "--quiet", f"--friction={identified}", "--friction_axis=y", f"--out={weights}"]
    assert main(argv) == 0
    learnt = json.loads(weights.read_text())["friction"]
    assert learnt["law"] == "karnopp"
    for key, value in json.loads(identified.read_text())["axes"]["y"]["karnopp"].items():
        assert learnt[key] == value
    (tmp_path / "bad.json").write_text('{"law": "lugre"}')
    assert main(["train", "--quick", f"--friction={tmp_path / 'bad.json'}", f"--out={tmp_path / 'w.json'}"]) == 2
    assert "not an identified.json" in capsys.readouterr().err
    assert not (tmp_path / "w.json").exists()


def test_the_default_experiment_runs_with_an_encoder_and_succeeds(tmp_path, capsys):
    """``identify --experiment stribeck`` as a user first types it: an encoder unless --sensors says otherwise,
    the report says which, and Table 1's law comes back (Fs, dF within 3%, x_cr within 10%)."""
    out = tmp_path / "id"
    assert main(["identify", "--experiment", "stribeck", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "sensors: encoder" in printed
    # B is not pinned down by plateaus to 0.35 m/s (see above): the console says so, by name, with the interval
    for line in (ln for ln in printed.splitlines() if "viscous_" in ln):
        value, ci = (float(w) for w in re.findall(r"(\d+\.\d+) ± (\d+\.?\d*)", line)[0])
        assert "N s/m" in line and "not pinned down" in line and abs(value - 0.4) <= ci
    assert re.search(r"static_pos_n +3\.8\d* ± 0\.00\d+ N\n", printed)  # Fs is, to 0.1%
    doc = json.loads((out / "identified.json").read_text())
    assert doc["provenance"]["sensors"] == "encoder"
    truth = FrictionParams()
    for axis in doc["axes"].values():
        for key, tol in (("static", 0.03), ("drop", 0.03), ("stribeck", 0.10)):
            for d in ("pos", "neg"):
                name = next(n for n in axis["karnopp"] if n.startswith(f"{key}_{d}"))
                assert axis["karnopp"][name] == pytest.approx(getattr(truth, name), rel=tol), name


def test_the_circle_experiment_recovers_table_1_with_an_encoder(tmp_path, capsys):
    """The loop fit at 0.70 m/s, where the slip law's exponential has died out: Fs, dF and B within 3%, x_cr
    within 10%, and every value pinned down (its 95% interval within 10% of it)."""
    out = tmp_path / "id"
    assert main(["identify", "--experiment", "circle", "--sensors", "encoder", "--out", str(out), "--quiet"]) == 0
    assert "not pinned down" not in capsys.readouterr().out
    doc = json.loads((out / "identified.json").read_text())
    truth = FrictionParams()
    for axis in doc["axes"].values():
        for name, value in axis["karnopp"].items():
            tol = 0.10 if name.startswith("stribeck") else 0.03
            assert value == pytest.approx(getattr(truth, name), rel=tol), name
