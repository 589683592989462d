"""The converters, the PI law, the hold delay, and the cascade's stability margins against the simulated loop."""

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import xytable
from xytable.analysis.loop import cascade_margins
from xytable.control import nn_data
from xytable.control.servo import measure, servo_constants, servo_law, servo_words
from xytable.paths.base import Path
from xytable.physics.params import ControllerParams, Params

LIMIT = Params().force_limit_n


def axis(**kw):
    """One axis' servo gains and converters, as the step hands them to the kernels; mass 10 kg."""
    words = servo_words(ControllerParams(**kw), mass_kg=10.0, force_limit_n=LIMIT, screw_lead_m=0.02)
    return servo_constants(words, 0)[:2]


def read(x, v, s, ctx=None):
    """One reading of the sensors ``s`` (a context of the axis' servo words for the encoder's state)."""
    return measure(ctx if ctx is not None else [0.0] * 40, 0, x, v, s)


def test_converters_have_4096_levels_and_saturate():
    _, s = axis()
    xs = np.linspace(-1.0, 1.0, 200001)
    codes = {round(read(x, 0.0, s)[0] / 0.25e-3) for x in xs}
    assert len(codes) == 4096
    assert min(codes) == -2048 and max(codes) == 2047
    assert read(10.0, 100.0, s) == (pytest.approx(2047 * 0.25e-3), pytest.approx(2047 * 0.01))
    assert read(-10.0, -100.0, s) == (pytest.approx(-2048 * 0.25e-3), pytest.approx(-2048 * 0.01))
    assert ControllerParams().position_range_m == pytest.approx((-0.512, 0.51175))


def test_training_data_quantizes_like_the_loop():
    c = ControllerParams()
    v = np.random.default_rng(1).uniform(-25.0, 25.0, 5000)
    v[:4] = [0.005, -0.005, 0.015, 1e-9]  # exact half levels and near zero
    _, s = axis()
    assert_array_equal(nn_data.quantize(v, c), [read(0.0, x, s)[1] for x in v])


def test_pi_law_by_hand():
    g, _ = axis(sensors="ideal")
    u_r, u, integral = servo_law(1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, g)
    ev = 6.0 * 1e-3
    assert u == u_r == pytest.approx(10.0 * 40.0 * (ev + ev * 250e-6 / 0.04))
    assert integral == pytest.approx(ev * 250e-6)


def test_saturation_stops_the_integrator():
    g, _ = axis(sensors="ideal")
    integral = 0.0
    for _ in range(100):
        _, u, integral = servo_law(0.1, 0.0, 0.0, 0.0, 0.0, integral, g)
    assert u == pytest.approx(LIMIT)
    assert integral == 0.0
    # ... but it integrates again once the error would pull the force back out of the limit
    _, u, integral = servo_law(-0.1, 0.0, 0.0, 0.0, 0.0, integral, g)
    assert u == -LIMIT and integral == 0.0
    _, u, integral = servo_law(0.0, 0.0, 0.0, 0.01, 200.0, 0.0, g)  # compensator pushes + past the limit
    assert u == LIMIT and integral < 0.0


def test_measure_quantizes_both_converters_or_neither():
    (_, on), (_, off) = axis(), axis(sensors="ideal")
    assert read(0.12e-3, 0.0149, on) == (0.0, 0.01)
    assert read(0.13e-3, -0.0151, on) == (pytest.approx(0.25e-3), -0.02)
    assert read(0.12e-3, 0.0149, off) == (0.12e-3, 0.0149)


def test_the_encoder_counts_the_screw_and_differences_over_a_sample():
    """2^20 counts on a 20 mm lead: 19.07 nm steps; velocity is the difference of two readings over 250 us."""
    _, enc = axis(sensors="encoder")
    step = 0.02 / 2**20
    ctx = [0.0] * 40
    assert read(1e-3, 0.1, enc, ctx) == (pytest.approx(round(1e-3 / step) * step, abs=1e-15), 0.0)  # primes
    _, v1 = read(1e-3 + 25e-6, 0.1, enc, ctx)  # 0.1 m/s for one sample: 25 um
    assert v1 == pytest.approx(0.1, abs=step / 250e-6)
    _, filt = axis(sensors="encoder", velocity_filter_s=1e-3)
    ctx = [0.0] * 40
    read(0.0, 0.0, filt, ctx)
    _, v = read(25e-6, 0.1, filt, ctx)
    assert v == pytest.approx((1 - math.exp(-0.25)) * 0.1, rel=1e-3)  # one sample of a 1 ms filter


def test_velocity_feedforward_adds_the_reference_velocity():
    g, _ = axis(sensors="ideal", velocity_ff=0.5)
    u_r, _, _ = servo_law(0.0, 0.2, 0.0, 0.0, 0.0, 0.0, g)
    assert u_r == pytest.approx(10.0 * 40.0 * 0.1 * (1 + 250e-6 / 0.04))


def test_unknown_sensors_are_refused_with_the_choices():
    with pytest.raises(ValueError, match="paper, encoder, ideal"):
        ControllerParams(sensors="laser")


@dataclass(frozen=True)
class Jump(Path):
    """Both axes step by 1 mm at sample 1 (a path of the test's own)."""

    name: ClassVar[str] = "jump"
    doc: ClassVar[str] = "1 mm step at 250 us"
    period_s: float = 1.0

    def sample(self, t):
        pos = np.where(t[:, None] >= 250e-6 - 1e-12, 1e-3, 0.0) * np.ones((1, 2))
        return pos, np.zeros_like(pos), np.zeros_like(pos)


def test_hold_delays_the_command_by_exactly_one_sample():
    p = Params().with_changes(controller={"sensors": "ideal"})
    tr = xytable.run(Jump(), plant="analytic", params=p, duration_s=4 * 250e-6, metrics=False).trace
    assert tr.u_r[0, 0] == 0.0 and tr.u_r[1, 0] > 0.0  # computed at sample 1 ...
    assert tr.force[1, 0] == 0.0  # ... not applied during sample 1 ...
    assert tr.force[2, 0] == pytest.approx(tr.u_r[1, 0], rel=1e-12)  # ... but over sample 2


def test_cascade_margins_agree_with_the_closed_form_of_the_continuous_loop():
    """The continuous PI-on-a-mass loop with 1.5 samples of delay, solved by hand, is within 0.3% of the
    exact discrete loop's crossover and 0.2 degrees of its phase margin: the delay is the only difference."""
    m = cascade_margins(Params())
    c = Params().controller
    kv2 = c.kv_rad_s**2
    w_c = math.sqrt(0.5 * (kv2 + math.sqrt(kv2 * kv2 + 4.0 * kv2 / c.ti_s**2)))  # |L(jw)| = 1
    pm = 90.0 - math.degrees(math.atan(1.0 / (w_c * c.ti_s))) - math.degrees(w_c * 1.5 * c.sample_s)
    assert w_c == pytest.approx(45.6, abs=0.05)  # not Kv = 40: the integral adds gain
    assert m["crossover_rad_s"] == pytest.approx(w_c, rel=3e-3)
    assert m["phase_margin_deg"] == pytest.approx(pm, abs=0.2)


FRICTIONLESS = {k: 1e-9 for k in ("static_pos_n", "static_neg_n", "drop_pos_n", "drop_neg_n", "alpha_m_s")}


def _harmonic(t, y, w):
    """Complex amplitude of y at angular frequency w (least squares on cos, sin, offset)."""
    a = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    (c, s, _), *_ = np.linalg.lstsq(a, y, rcond=None)
    return complex(c, -s)


@pytest.mark.parametrize("gains", [{}, {"kv_rad_s": 80.0, "ti_s": 0.02}])
def test_margins_hold_on_the_simulated_loop(gains):
    """At the computed crossover the simulated velocity loop has gain 1 and the computed phase margin.

    The velocity loop's open-loop response is v_meas / e_v, with e_v = Kp (x_ref - x_meas) - v_meas the
    error its PI law acts on; a small circle at the crossover frequency excites it on the frictionless plant.
    """
    p = Params().with_changes(controller={"sensors": "ideal", **gains}, friction=FRICTIONLESS)
    m = cascade_margins(p)
    w = m["crossover_rad_s"]
    period = 2 * math.pi / w
    r = xytable.run("circle", params=p, radius_m=1e-3, frequency_hz=1 / period, duration_s=12 * period, metrics=False)
    tr, c = r.trace, p.controller
    sel = tr.t >= 6 * period
    t, v = tr.t[sel], tr.vel_meas[sel, 0]
    e = c.kp_per_s * (tr.ref[sel, 0] - tr.pos_meas[sel, 0]) - v
    loop = _harmonic(t, v, w) / _harmonic(t, e, w)
    assert abs(loop) == pytest.approx(1.0, abs=0.02)
    assert 180.0 + math.degrees(np.angle(loop)) == pytest.approx(m["phase_margin_deg"], abs=0.2)


@pytest.mark.parametrize(
    ("bad", "error"),
    [
        ({"kp_per_s": math.nan}, ValueError),
        ({"ti_s": -1.0}, ValueError),
        ({"adc_bits": 0}, ValueError),
        ({"kv_rad_s": True}, TypeError),
        ({"kp_per_s": "6"}, TypeError),
    ],
)
def test_bad_controller_parameters_are_refused_by_name(bad, error):
    with pytest.raises(error, match=next(iter(bad))):
        ControllerParams(**bad)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "circle", "--kp", "1e300"],
        ["run", "circle", "--kv-y", "7e305"],
        ["run", "circle", "--ti", "3e-309"],
        ["compare", "--kv", "1e299"],
        ["circular-test", "--kp", "9e301"],
        ["video", "circle", "--ti", "1e-200"],
        ["loop", "--kp", "1e303"],
        ["run", "circle", "--velocity-estimator", "kalman", "--estimator-force-noise-n", "3e33"],
        ["run", "circle", "--velocity-estimator", "kalman", "--estimator-force-noise-n", "2e-31"],
    ],
    ids=" ".join,
)
def test_gains_and_noise_near_the_float_limits_are_bad_input_named_by_option(tmp_path, capsys, argv):
    """Not "a bug in xytable" (LinAlgError, OverflowError) nor NaN in loop.json: refused, status 2, the option
    named, before any work, on every command that takes them."""
    from xytable.cli import main

    out = tmp_path / ("o.mp4" if argv[0] == "video" else "o")
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    option = next(a for a in argv[1:] if a.startswith("--") and a != "--velocity-estimator")
    assert f"{option} " in err and "bug" not in err and "Traceback" not in err, err
    assert not out.exists()
