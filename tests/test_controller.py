"""The converters, the PI law, the hold delay, and the cascade's stability."""

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from xytable import nn_data
from xytable.controller import AxisServo, NoCompensator, measure, servo_law
from xytable.loop import ServoDriver
from xytable.params import ControllerParams, Params, cascade_margins
from xytable.plant import AnalyticPlant
from xytable.sim import make_loop


def test_converters_have_4096_levels_and_saturate():
    s = _servo().sensors
    xs = np.linspace(-1.0, 1.0, 200001)
    codes = {round(measure(x, 0.0, s)[0] / 0.25e-3) for x in xs}
    assert len(codes) == 4096
    assert min(codes) == -2048 and max(codes) == 2047
    assert measure(10.0, 100.0, s) == (pytest.approx(2047 * 0.25e-3), pytest.approx(2047 * 0.01))
    assert measure(-10.0, -100.0, s) == (pytest.approx(-2048 * 0.25e-3), pytest.approx(-2048 * 0.01))
    assert ControllerParams().position_range_m == pytest.approx((-0.512, 0.51175))


def test_training_data_quantizes_like_the_loop():
    c = ControllerParams()
    v = np.random.default_rng(1).uniform(-25.0, 25.0, 5000)
    v[:4] = [0.005, -0.005, 0.015, 1e-9]  # exact half levels and near zero
    s = _servo().sensors
    assert_array_equal(nn_data.quantize(v, c), [measure(0.0, x, s)[1] for x in v])


def _servo(**kw):
    p = Params()
    return AxisServo(
        params=ControllerParams(**kw), mass_kg=10.0, force_limit_n=p.force_limit_n, compensator=NoCompensator()
    )


def test_pi_law_by_hand():
    s = _servo(quantize=False)
    u_r, u, integral = servo_law(1e-3, 0.0, 0.0, 0.0, 0.0, s.gains)
    ev = 6.0 * 1e-3
    assert u == u_r == pytest.approx(10.0 * 40.0 * (ev + ev * 250e-6 / 0.04))
    assert integral == pytest.approx(ev * 250e-6)


def test_saturation_stops_the_integrator():
    s = _servo(quantize=False)
    integral = 0.0
    for _ in range(100):
        _, u, integral = servo_law(0.1, 0.0, 0.0, integral, 0.0, s.gains)
    assert u == pytest.approx(Params().force_limit_n)
    assert integral == 0.0
    # ... but it integrates again once the error would pull the force back out of the limit
    _, u, integral = servo_law(-0.1, 0.0, 0.0, integral, 0.0, s.gains)
    assert u == -Params().force_limit_n and integral == 0.0
    _, u, integral = servo_law(0.0, 0.0, 0.01, 0.0, 200.0, s.gains)  # compensator pushes + past the limit
    assert u == Params().force_limit_n and integral < 0.0


def test_measure_quantizes_both_converters_or_neither():
    on, off = _servo().sensors, _servo(quantize=False).sensors
    assert measure(0.12e-3, 0.0149, on) == (0.0, 0.01)
    assert measure(0.13e-3, -0.0151, on) == (pytest.approx(0.25e-3), -0.02)
    assert measure(0.12e-3, 0.0149, off) == (0.12e-3, 0.0149)


def test_hold_delays_the_command_by_exactly_one_sample():
    p = Params().with_changes(controller={"quantize": False})
    plant = AnalyticPlant(p)
    ref = np.zeros((4, 2))
    ref[1:] = 1e-3  # the reference steps at sample 1
    axes = tuple(
        AxisServo(params=p.controller, mass_kg=m, force_limit_n=p.force_limit_n, compensator=NoCompensator())
        for m in p.axis_mass_kg
    )
    loop = make_loop(plant, ServoDriver(axes=axes, ref=ref), 4)
    plant.run(loop, (0.0, 0.0))
    tr = loop.trace
    assert tr.u_r[0, 0] == 0.0 and tr.u_r[1, 0] > 0.0  # computed at sample 1 ...
    assert tr.force[1, 0] == 0.0  # ... not applied during sample 1 ...
    assert tr.force[2, 0] == pytest.approx(tr.u_r[1, 0], rel=1e-12)  # ... but over sample 2


def test_cascade_is_stable_and_well_damped():
    m = cascade_margins(Params())
    assert m["phase_margin_deg"] > 45
    assert m["outer_damping_ratio"] > 0.7


@pytest.mark.parametrize("bad", [{"kp_per_s": math.nan}, {"ti_s": -1.0}, {"adc_bits": 0}])
def test_bad_controller_parameters_are_refused_by_name(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        ControllerParams(**bad)
