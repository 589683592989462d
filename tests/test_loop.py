"""The cascade's transfer functions (python-control) against the simulated table, and ``xytable loop``."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from xytable.analysis import loop
from xytable.cli import main
from xytable.physics.params import Params
from xytable.report.loop import loop_report, measured_step_info, simulated_steps

GAINS = [
    {},  # the paper's: overdamped, no overshoot
    {"kp_per_s": 20.0},  # 4% overshoot
    {"kp_per_s": 35.0, "kv_rad_s": 60.0, "ti_s": 0.03},  # a set nobody tuned for
]


def _params(sensors: str, gains: dict, gains_y: dict | None = None) -> Params:
    p = Params().with_changes(controller={"sensors": sensors, **gains})
    return p if gains_y is None else p.with_changes(controller_y=gains_y)


@pytest.mark.parametrize("gains", GAINS)
@pytest.mark.parametrize("sensors", ["ideal", "encoder"])
def test_the_margins_predict_the_simulated_step_within_ten_percent(sensors, gains):
    """Overshoot and settling time of the closed loop's step, from the transfer function, against the table's.

    The transfer function is the exact discrete loop, so on the frictionless table with unquantized
    (ideal) or finely quantized (encoder) sensors the two agree far inside the 10% the issue asks.
    """
    report = loop_report(_params(sensors, gains), simulated_steps(_params(sensors, gains)))
    for name in "xy":
        model, sim = report["axes"][name]["step"], report["axes"][name]["simulated_step"]
        assert sim["settling_time_s"] == pytest.approx(model["settling_time_s"], rel=0.10)
        assert sim["overshoot_pct"] == pytest.approx(model["overshoot_pct"], rel=0.10, abs=0.1)


def test_per_axis_gains_give_each_axis_its_own_loop():
    p = _params("ideal", {}, {"kp_per_s": 30.0})
    report = loop_report(p, simulated_steps(p))
    x, y = report["axes"]["x"], report["axes"]["y"]
    assert x["step"]["overshoot_pct"] == pytest.approx(0.0, abs=0.01)
    assert y["step"]["overshoot_pct"] > 10.0
    assert y["simulated_step"]["overshoot_pct"] == pytest.approx(y["step"]["overshoot_pct"], rel=0.01)


def test_the_paper_sensors_limit_cycle_where_the_linear_loop_settles():
    """A finding, not a tolerance: the 0.25 mm position converter makes the frictionless table hunt by about
    one code around a step; the linear model, which has no quantizer, settles in 0.66 s."""
    p = _params("paper", {})
    (t, y), _ = simulated_steps(p)
    model = loop_report(p, [(t, y), (t, y)])["axes"]["x"]
    late = y[t > 1.0]
    assert model["step"]["settling_time_s"] < 0.7
    assert np.ptp(late) * model["simulated_step"]["step_m"] > 0.5 * p.controller.position_resolution_m


def _crossing(tf, lo, hi):
    return brentq(lambda w: abs(loop.frequency_response(tf, np.array([w]))[0]) - 1.0, lo, hi, xtol=1e-12)


@pytest.mark.parametrize("gains", GAINS)
def test_python_controls_margins_agree_with_a_root_found_crossover(gains):
    """python-control's margins against |L(e^{jwT})| = 1 solved by bracketing, and the phase read there."""
    tf = loop.axis_loop(_params("ideal", gains), 0)
    for attr, key in (("velocity_open", "velocity_loop"), ("position_open", "position_loop")):
        m = loop.analyse(_params("ideal", gains))["axes"]["x"][key]
        w = _crossing(getattr(tf, attr), 0.5 * m["crossover_rad_s"], 2.0 * m["crossover_rad_s"])
        phase = 180.0 + math.degrees(np.angle(loop.frequency_response(getattr(tf, attr), np.array([w]))[0]))
        assert m["crossover_rad_s"] == pytest.approx(w, rel=1e-6)
        assert m["phase_margin_deg"] == pytest.approx(phase, abs=1e-4)


@pytest.mark.parametrize("gains", [{"kv_rad_s": 5000.0}, {"ti_s": 1e-4}, {"kp_per_s": 3200.0}])
def test_unstable_gains_are_found_unstable(gains):
    doc = loop.analyse(_params("paper", gains))
    assert not doc["axes"]["x"]["stable"]
    assert doc["axes"]["x"]["largest_pole_radius"] > 1.0


def test_measured_step_info_reads_a_known_response():
    t = np.arange(4000) * 1e-3
    zeta, wn = 0.5, 10.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    info = measured_step_info(t, y)
    assert info["overshoot_pct"] == pytest.approx(100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-3)
    assert 0.6 < info["settling_time_s"] < 0.9  # 4 / (zeta wn) = 0.8 s is the envelope's estimate


def test_loop_command_writes_its_margins_and_figures(tmp_path, capsys):
    out = tmp_path / "loop"
    assert main(["loop", "--kp-y", "20", "--sensors", "encoder", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".xytable", "bode.png", "loop.json", "nyquist.png", "step.png"]
    doc = json.loads((out / "loop.json").read_text())
    assert doc["axes"]["x"]["velocity_loop"]["phase_margin_deg"] == pytest.approx(60.41, abs=0.01)
    assert doc["axes"]["y"]["kp_per_s"] == 20.0
    assert "stable" in capsys.readouterr().out


def test_loop_command_reports_an_unstable_loop_without_simulating_it(tmp_path, capsys):
    out = tmp_path / "loop"
    assert main(["loop", "--kv", "5000", "--out", str(out)]) == 0
    doc = json.loads((out / "loop.json").read_text())
    assert doc["axes"]["x"]["stable"] is False
    assert doc["axes"]["x"]["simulated_step"] is None
    assert doc["axes"]["x"]["velocity_loop"]["phase_margin_deg"] < 0
    assert "UNSTABLE" in capsys.readouterr().out
