"""Sensor models and velocity estimators as declared records: the built-in ones keep the numbers they had as
constants, a user's own is one file that runs on both engines bit for bit, and callers ask the records, not
the names.

The user's records are in ``tests/plugins/xytable_demo_plugin.py`` (a 16-bit converter and an alpha-beta
tracker); ``tests/test_plugins.py`` installs them as entry points."""

import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import xytable
from xytable import ESTIMATORS, SENSORS, Estimator, InputError, Params, Sensor
from xytable.analysis.stability import force_per_code_n
from xytable.cli import main
from xytable.control.dob import DOB, for_run
from xytable.physics.params import ControllerParams

ROOT = Path(__file__).resolve().parent.parent
PLUGINS = Path(__file__).parent / "plugins"
FILE = PLUGINS / "xytable_demo_plugin.py"
ADC16, ALPHA_BETA = f"{FILE}:DEMO_ADC16", f"{FILE}:DEMO_ALPHA_BETA"
LEAD_M = 0.020


def _servo(**controller):
    return Params().with_changes(controller=controller)


def test_the_built_in_records_keep_the_numbers_they_had_as_constants():
    """The values the names stood for before the records (params.DEFAULT_BANDWIDTH_HZ, dob.BANDWIDTH_BY_SENSORS,
    compare.DEFAULT_REPEATS, the servo's sensor codes and the estimator kinds)."""
    paper, encoder, ideal = (SENSORS.get(n) for n in ("paper", "encoder", "ideal"))
    assert [s.observer_bandwidth_hz for s in (paper, encoder, ideal)] == [25.0, 400.0, 400.0]
    assert [s.dob_bandwidth_hz for s in (paper, encoder, ideal)] == [3.0, 100.0, 100.0]
    assert [s.repeats for s in (paper, encoder, ideal)] == [8, 1, 1]
    assert [s.reading for s in (ideal, paper, encoder)] == [0.0, 1.0, 2.0]
    assert [ESTIMATORS.get(n).code for n in ("measured", "observer", "kalman")] == [0.0, 1.0, 2.0]
    c = ControllerParams()
    assert paper.code_range(c) == (-2048, 2047) and paper.converter_codes(c) == (0.25e-3, 0.01)
    assert encoder.position_code_m(c, LEAD_M) == LEAD_M / 2**20 and ideal.position_code_m(c, LEAD_M) == 0.0
    assert encoder.velocity_code_m_s(c, LEAD_M) == LEAD_M / 2**20 / 250e-6


def test_the_names_are_asked_of_the_records_nowhere_compared():
    """No module of the package compares a sensor's or an estimator's name (what a user's record would miss)."""
    pattern = re.compile(r'== "(paper|encoder|ideal|measured|observer|kalman)"')
    files = sorted((ROOT / "xytable").rglob("*.py"))
    found = [f"{p}:{i}" for p in files for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert found == []


@pytest.mark.parametrize("ref", [ADC16, "xytable_demo_plugin:DEMO_ADC16"], ids=["file", "module"])
@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_a_users_sensor_runs_on_both_engines_bit_for_bit(ref, plant, monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))
    p = _servo(sensors=ref)
    a, b = (
        xytable.run("circle", params=p, plant=plant, engine=e, compensator="nn", duration_s=1.0, metrics=False)
        for e in ("python", "fast")
    )
    assert b.engine == "fast" and np.array_equal(a.trace.pos_m, b.trace.pos_m)
    assert np.array_equal(a.trace.vel_meas_m_s, b.trace.vel_meas_m_s)
    steps = np.diff(np.unique(b.trace.pos_meas_m[:, 0]))
    assert np.allclose(steps / (0.25e-3 / 16), np.round(steps / (0.25e-3 / 16)))  # its own 15.6 um code
    assert np.any(np.abs(steps) < 0.25e-3)  # finer than the paper's
    paper = xytable.run("circle", plant=plant, compensator="nn", duration_s=1.0, metrics=False)
    assert not np.array_equal(paper.trace.pos_m, b.trace.pos_m)


def test_callers_read_a_users_sensor_from_its_record():
    c = ControllerParams(sensors=ADC16)
    assert c.sensor.bits == 16 and c.observer_bandwidth_hz == 100.0
    assert c.position_code_m(LEAD_M) == 0.25e-3 / 16 and c.velocity_code_m_s(LEAD_M) == 0.01 / 16
    assert c.position_range_m == (-32768 * 0.25e-3 / 16, 32767 * 0.25e-3 / 16)
    p = Params(controller=c)
    assert force_per_code_n(c, p.axis_mass_kg[0], LEAD_M) == pytest.approx(p.axis_mass_kg[0] * 40.0 * 0.01 / 16)
    run = SimpleNamespace(servo=c, mass_kg=p.axis_mass_kg[0])  # what a law's for_run reads of the run
    assert for_run(DOB, run).params.bandwidth_hz == 12.0  # the record's, not the paper's 3 Hz


def test_a_users_estimator_runs_on_both_engines_bit_for_bit():
    p = _servo(sensors="encoder", velocity_estimator=ALPHA_BETA)
    a, b = (
        xytable.run("circle", params=p, engine=e, compensator="feedforward", duration_s=1.0, metrics=False)
        for e in ("python", "fast")
    )
    assert np.array_equal(a.trace.pos_m, b.trace.pos_m) and np.array_equal(a.trace.vel_est_m_s, b.trace.vel_est_m_s)
    assert not np.array_equal(a.trace.vel_est_m_s, a.trace.vel_meas_m_s)  # the loop read the tracker
    with pytest.raises(InputError, match="estimator_bandwidth_hz 5 Hz sets the observer's poles; the "):
        ControllerParams(velocity_estimator=ALPHA_BETA, estimator_bandwidth_hz=5.0)  # it takes no fields


def test_a_scenario_file_names_the_users_sensor_and_an_edit_is_another_run(tmp_path):
    s = xytable.Scenario.from_names("circle", **{"controller.sensors": ADC16, "run.duration_s": 6.0})
    text = s.to_toml()
    assert f'sensors = "{ADC16}"' in text and xytable.Scenario.from_toml(text).digest() == s.digest()
    copy = tmp_path / "mine.py"
    copy.write_text(FILE.read_text())
    first = xytable.Scenario.from_names("circle", **{"controller.sensors": f"{copy}:DEMO_ADC16"}).digest()
    edited = tmp_path / "edited"
    edited.mkdir()
    (edited / "mine.py").write_text(FILE.read_text().replace("dob_bandwidth_hz=12.0", "dob_bandwidth_hz=13.0"))
    assert (
        xytable.Scenario.from_names("circle", **{"controller.sensors": f"{edited / 'mine.py'}:DEMO_ADC16"}).digest()
        != first
    )


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: ControllerParams(sensors=f"{FILE}:NOT_A_LAW"), r"is an int, not an xytable.physics.sensors.Sensor"),
        (lambda: ControllerParams(sensors="encodr"), r"unknown sensors 'encodr' \(did you mean 'encoder'\?\)"),
        (lambda: ControllerParams(velocity_estimator=f"{FILE}:DEMO_ADC16"), r"not an xytable.physics.estimators"),
        (lambda: Sensor("s", 3.0, 1.0, 1.0), r"Sensor 's': reading 3.0 is none of"),
        (lambda: Sensor("s", 1.0, 1.0, 1.0, bits=40), r"bits must be a whole number in 2..32, got 40"),
        (lambda: Estimator("e", None, code=1.0), r"code 0 is the one without gains"),
        (lambda: Estimator("e", np.zeros, fields=("bandwidth",)), r"'bandwidth' is none of estimator_bandwidth_hz"),
        (
            lambda: xytable.run("circle", params=_servo(velocity_estimator=f"{FILE}:WRONG_GAINS"), duration_s=0.1),
            r"its gains must be two vectors of 2 \(the state x, v\), got shapes \(5,\) and \(5,\)",
        ),
        (
            lambda: xytable.run("circle", params=_servo(velocity_estimator=f"{FILE}:RAISING_GAINS"), duration_s=0.1),
            r"RAISING_GAINS': its gains raised ZeroDivisionError: division by zero",
        ),
    ],
    ids=["not-a-sensor", "typo", "not-an-estimator", "reading", "bits", "code", "field", "gains", "raises"],
)
def test_a_bad_record_is_refused_by_name(make, message):
    with pytest.raises(InputError, match=message):
        make()


def test_the_cli_runs_a_users_sensor_by_file_and_refuses_a_typo(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "circle", "--sensors", ADC16, "--duration", "6", "--out", str(out), "--quiet"]) == 0
    assert f'sensors = "{ADC16}"' in (out / "scenario.toml").read_text()
    assert main(["run", "circle", "--sensors", "encodr", "--out", str(tmp_path / "b")]) == 2
    assert "did you mean 'encoder'" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_a_users_sensor_is_found_again_in_a_fresh_process(tmp_path):
    """What a sweep's worker does: the servo carries the reference, the worker imports the file again."""
    import pickle

    (tmp_path / "p.pkl").write_bytes(pickle.dumps(ControllerParams(sensors=ADC16)))
    code = "import pickle, sys; c = pickle.loads(open(sys.argv[1], 'rb').read()); print(c.sensor.bits)"
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "p.pkl")], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "16", out.stderr


def test_training_data_read_a_users_converter_at_its_own_code():
    """The network's inputs are what the loop reads: a 16-bit velocity converter's codes, not the paper's."""
    from xytable.control.nn_data import quantize

    v = np.linspace(-0.05, 0.05, 1001)
    code = 0.01 / 16
    assert np.array_equal(quantize(v, ControllerParams(sensors=ADC16)), np.floor(v / code + 0.5) * code)
    assert np.array_equal(quantize(v, ControllerParams()), np.floor(v / 0.01 + 0.5) * 0.01)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Sensor("s", Sensor.READ_CONVERTERS, 1.0, 1.0, bits=14.5), r"bits must be a whole number in 2..32"),
        (lambda: Sensor("s", Sensor.READ_COUNTS, 1.0, 1.0, counts_per_rev=1.5), r"counts_per_rev must be a whole"),
        (lambda: Sensor("s", Sensor.READ_COUNTS, 1.0, 1.0, bits=14), r"bits does not apply to a reading of encoder"),
        (lambda: Sensor("s", Sensor.READ_TRUE, 1.0, 1.0, counts_per_rev=8), r"counts_per_rev does not apply"),
        (lambda: ControllerParams(sensors=SENSORS.get("encoder")), r"sensors takes a sensor model's name .*not Sensor"),
    ],
    ids=["bits-float", "counts-float", "bits-on-counts", "counts-on-true", "record-not-name"],
)
def test_a_field_that_cannot_apply_is_refused(make, message):
    with pytest.raises(InputError, match=message):
        make()


def test_a_runs_record_gives_the_codes_its_sensor_read():
    r = xytable.run("circle", params=_servo(sensors=ADC16), plant="analytic", duration_s=0.1, metrics=False)
    servo = r.describe()["servo"][0]
    assert servo["position_code_m"] == 0.25e-3 / 16 and servo["velocity_code_m_s"] == 0.01 / 16
