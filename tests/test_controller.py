"""Quantizers, the hold delay, and the cascade's step-level behaviour."""

import math

import numpy as np
import pytest

from xytable.controller import AxisServo, NoCompensator, Quantizer
from xytable.loop import ServoDriver, Trace
from xytable.params import ControllerParams, Params, cascade_margins


def test_quantizer_has_4096_levels_and_saturates():
    q = Quantizer(0.25e-3, 12)
    assert q.levels == 4096
    xs = np.linspace(-1.0, 1.0, 200001)
    codes = {q.code(x) for x in xs}
    assert len(codes) == 4096
    assert min(codes) == -2048 and max(codes) == 2047
    assert q(10.0) == pytest.approx(2047 * 0.25e-3)
    assert q(-10.0) == pytest.approx(-2048 * 0.25e-3)
    assert q(0.12e-3) == 0.0 and q(0.13e-3) == pytest.approx(0.25e-3)  # rounds to nearest level
    assert ControllerParams().position_range_m == pytest.approx((-0.512, 0.51175))


def test_quantizer_disabled_passes_through():
    assert Quantizer(0.01, 12, enabled=False)(0.123456) == 0.123456


def _servo(**kw):
    p = Params()
    return AxisServo(
        params=ControllerParams(**kw), mass_kg=10.0, force_limit_n=p.force_limit_n, compensator=NoCompensator()
    )


def test_pi_law_by_hand():
    s = _servo(quantize=False)
    u = s.update(x_ref=1e-3, x=0.0, v=0.0)
    ev = 6.0 * 1e-3
    assert u == pytest.approx(10.0 * 40.0 * (ev + ev * 250e-6 / 0.04))
    assert s.integral_m == pytest.approx(ev * 250e-6)


def test_saturation_stops_the_integrator():
    s = _servo(quantize=False)
    for _ in range(100):
        u = s.update(x_ref=0.1, x=0.0, v=0.0)
    assert u == pytest.approx(Params().force_limit_n)
    assert s.integral_m == 0.0


def test_hold_delays_the_command_by_exactly_one_sample():
    ax = [_servo(quantize=False) for _ in range(2)]
    ref = np.zeros((3, 2))
    ref[1] = 1e-3
    drv = ServoDriver(axes=tuple(ax), ref=ref)
    tr = Trace.empty(3)
    assert drv.command(0) == (0.0, 0.0)
    drv.observe(0, (0.0, 0.0), (0.0, 0.0), tr)
    assert drv.command(1) == (0.0, 0.0)  # reference zero at sample 0
    drv.observe(1, (0.0, 0.0), (0.0, 0.0), tr)
    f = drv.command(2)  # computed at sample 1 from the 1 mm step, applied at sample 2
    assert f[0] > 0 and f[0] == tr.u_r[1, 0]


def test_cascade_is_stable_and_well_damped():
    m = cascade_margins(Params())
    assert m["phase_margin_deg"] > 45
    assert m["outer_damping_ratio"] > 0.7


@pytest.mark.parametrize("bad", [{"kp_per_s": math.nan}, {"ti_s": -1.0}, {"adc_bits": 0}])
def test_bad_controller_parameters_are_refused_by_name(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        ControllerParams(**bad)
