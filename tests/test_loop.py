"""The cascade's transfer functions (python-control) against the simulated table, and ``xytable loop``."""

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.optimize import brentq

from xytable import FrictionLaw, offsets
from xytable.analysis import loop
from xytable.cli import main
from xytable.core.law import Fixed
from xytable.core.validate import InputError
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
    (ideal) or finely quantized (encoder) sensors the two agree far inside 10%.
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
    assert sorted(p.name for p in out.iterdir()) == [
        ".xytable",
        "bode.png",
        "disturbance.png",
        "loop.json",
        "nyquist.png",
        "step.png",
    ]
    doc = json.loads((out / "loop.json").read_text())
    assert doc["axes"]["x"]["velocity_loop"]["phase_margin_deg"] == pytest.approx(60.41, abs=0.01)
    assert doc["axes"]["y"]["kp_per_s"] == 20.0
    assert doc["schema_version"] == 1 and doc["provenance"]["sample_s"] == 250e-6
    assert "stable" in capsys.readouterr().out


def test_loop_command_reports_an_unstable_loop_without_simulating_it(tmp_path, capsys):
    out = tmp_path / "loop"
    assert main(["loop", "--kv", "5000", "--out", str(out)]) == 0
    doc = json.loads((out / "loop.json").read_text())
    assert doc["axes"]["x"]["stable"] is False
    assert doc["axes"]["x"]["simulated_step"] is None
    assert doc["axes"]["x"]["velocity_loop"]["phase_margin_deg"] < 0
    assert "UNSTABLE" in capsys.readouterr().out


@dataclass(frozen=True)
class ForceStep:
    """A force on the axis from a given physics step on: a test law, not friction."""

    force_n: float = 1.0
    from_step: float = 400.0


(FORCE, FROM_STEP) = offsets(ForceStep, "force_n", "from_step")


def force_step(ctx, p, s, v, f, x, m, dt):
    """Kernel: the friction law's force is -f_dist, so a +F step on the axis returns -F."""
    ctx[s] += 1.0
    return -ctx[p + FORCE] if ctx[s] > ctx[p + FROM_STEP] else 0.0


FORCE_STEP = FrictionLaw(name="force-step", kernel=force_step, params=ForceStep(), state_size=Fixed(1))


@pytest.mark.parametrize("plant", ["analytic", "mujoco"])
@pytest.mark.parametrize(
    "servo", [{}, {"velocity_estimator": "kalman", "estimator_disturbance": True}], ids=["measured", "kalman+d"]
)
def test_the_disturbance_response_is_the_simulated_tables_under_a_force_step(plant, servo):
    """python-control's f_dist -> x against the table itself: a 1 N force on X from sample 400 on, the
    reference held at zero, ideal sensors, no friction.  The two are one sampled model, so they agree to
    rounding (measured 5e-19 and 7e-19 m against a 48 um peak; with ideal sensors the filter follows the
    position exactly, so its loop is the measured one)."""
    from xytable import run
    from xytable.paths.logged import Logged

    p = Params().with_changes(controller={"sensors": "ideal", **servo})
    n = 4000
    path = Logged(x_m=np.zeros((n, 2)))
    # the Python engine: a new kernel would compile a callback per worker, and the engines are bit for bit alike
    tr = run(path, params=p, friction=(FORCE_STEP, "frictionless"), plant=plant, engine="python", metrics=False).trace
    x_loop = loop.axis_loop(p, "x")
    _, expected = loop.disturbance_step(x_loop, (n - 400) * p.controller.sample_s)
    got = tr.pos[400:, 0]
    assert np.max(np.abs(got - expected[: len(got)])) < 1e-9 * np.max(np.abs(expected))
    assert np.max(np.abs(expected)) > 40e-6  # the peak: tens of um per newton


def test_the_named_closed_loop_is_the_transfer_functions_and_names_its_signals():
    """Two implementations: the TF cascade's x_ref -> x and the state map's, on the unit circle."""
    lp = loop.axis_loop(Params(), "x")
    assert lp.closed.input_labels == ["x_ref", "f_dist"] and lp.closed.output_labels == ["x", "v", "u"]
    assert (lp.position_open.input_labels, lp.position_open.output_labels) == (["x_err"], ["x"])
    w = np.geomspace(0.1, 5000.0, 60)
    a = loop.frequency_response(lp.position_closed, w)
    b = loop.frequency_response(lp.closed["x", "x_ref"], w)
    assert np.max(np.abs(a - b) / np.abs(a)) < 1e-7  # the polynomial form's digits near z = 1
    assert loop.axis_loop(Params(), 1).axis == "y"
    with pytest.raises(InputError, match="axis must be 'x' or 'y'"):
        loop.axis_loop(Params(), "z")


def test_sensitivity_and_disk_margin_agree_with_their_definitions():
    """Ms is max |S|; the balanced SISO disk margin is 1 / max |S - 1/2| (Seiler, Packard and Gahinet, 2020),
    evaluated here directly; the -3 dB bandwidth of this cascade is near Kp."""
    lp = loop.axis_loop(Params(), "x")
    m = loop.sensitivity_margins(lp)
    w = np.geomspace(0.01, math.pi / lp.sample_s, 4000)
    s = loop.frequency_response(lp.sensitivity, w)
    assert m["ms"] == pytest.approx(np.max(np.abs(s)))
    assert m["disk_margin"] == pytest.approx(1.0 / np.max(np.abs(s - 0.5)), rel=1e-9)
    assert 1.0 < m["ms"] < 2.0 and m["disk_gain_margin_db"] > 6.0
    assert 0.8 * lp.controller.kp_per_s < m["bandwidth_rad_s"] < 1.3 * lp.controller.kp_per_s
