"""Friction that differs and changes, and servo gains per axis: each with a known answer."""

import math

import numpy as np
import pytest

import xytable
from xytable import FrictionParams, Params, run_open_loop
from xytable.physics.karnopp import KARNOPP, slip_force_array
from xytable.physics.lugre import LUGRE
from xytable.physics.variation import Variation

DT = 250e-6
N = 4000


def forces(fx, fy, n=N):
    return np.stack([np.full(n, fx), np.full(n, fy)], axis=1)


def test_different_laws_and_levels_per_axis():
    """3 N on both axes: X, with Fs = 2.5 N, breaks away; Y, with the paper's 3.8 N, stays exactly put."""
    weak = KARNOPP.with_params(static_pos_n=2.5, static_neg_n=2.5)
    tr = run_open_loop(forces(3.0, 3.0), friction=(weak, "karnopp"))
    assert tr.pos[-1, 0] > 1e-3 and np.all(tr.pos[:, 1] == 0.0)
    tr = run_open_loop(forces(3.0, 3.0), friction=("karnopp", LUGRE))
    assert np.all(tr.pos[:, 0] == 0.0) and 0 < tr.pos[-1, 1] < 1e-4  # LuGre: presliding only
    assert np.isnan(tr.friction_state[:, 0]).all() and np.isfinite(tr.friction_state[:, 1]).all()


def test_asymmetric_levels():
    """Fs+ = 3.8 N, Fs- = 2.5 N: +3 N holds, -3 N slides."""
    asym = KARNOPP.with_params(static_neg_n=2.5)
    tr = run_open_loop(forces(3.0, -3.0), friction=asym)
    assert np.all(tr.pos[:, 0] == 0.0) and tr.pos[-1, 1] < -1e-3


def sliding_friction(variation, n=N):
    """X driven by 6 N (sliding from the first ms); returns t, x, v and the recorded friction."""
    tr = run_open_loop(forces(6.0, 0.0, n), friction="karnopp", variation=variation)
    return tr.t, tr.pos[:, 0], tr.vel[:, 0], tr.friction[:, 0]


NOMINAL = FrictionParams()


def level_part(v, p=NOMINAL):
    """The slip law without its viscous term: the part the levels scale (v > 0)."""
    return slip_force_array(v, p) - p.viscous_pos_n_s_per_m * v


@pytest.mark.parametrize("shape", ["exp", "ramp"])
def test_drift_scales_the_levels_by_its_warm_up(shape):
    var = Variation(drift_pct=-20.0, drift_tau_s=0.5, drift_shape=shape, drift_t0_s=0.1)
    t, _, v, f = sliding_friction(var)
    age = 0.1 + t
    w = 1 - np.exp(-age / 0.5) if shape == "exp" else np.minimum(age / 0.5, 1.0)
    sliding = v > FrictionParams().alpha_m_s
    expected = (1 - 0.2 * w) * level_part(v) + 0.4 * v
    assert sliding[-1000:].all()
    np.testing.assert_allclose(f[sliding], expected[sliding], rtol=1e-12)
    assert f[-1] < 0.85 * level_part(v[-1]) + 0.4 * v[-1]  # it did drift: about 20% less at the end


def test_ripple_follows_the_position_with_the_screw_lead():
    var = Variation(ripple_pct=10.0)
    assert var.ripple_wavelength_m == Params().table.screw_lead_m
    _, x, v, f = sliding_friction(var)
    sliding = v > FrictionParams().alpha_m_s
    expected = (1 + 0.1 * np.sin(2 * math.pi * x / 0.02)) * level_part(v) + 0.4 * v
    np.testing.assert_allclose(f[sliding], expected[sliding], rtol=1e-12)
    assert x[-1] > 0.02  # more than one wavelength travelled, so the whole ripple is seen


def test_scale_and_a_seeded_spread():
    base = sliding_friction(None)[3]
    scaled = sliding_friction(Variation(scale=1.2))
    np.testing.assert_allclose(
        scaled[3][scaled[2] > 0.001], (1.2 * level_part(scaled[2]) + 0.4 * scaled[2])[scaled[2] > 0.001], rtol=1e-12
    )
    a = run_open_loop(forces(4.0, 4.0), variation=Variation(spread_pct=10, seed=7))
    b = run_open_loop(forces(4.0, 4.0), variation=Variation(spread_pct=10, seed=7))
    c = run_open_loop(forces(4.0, 4.0), variation=Variation(spread_pct=10, seed=8))
    assert np.array_equal(a.pos, b.pos) and not np.array_equal(a.pos, c.pos)
    fx, fy = Variation(spread_pct=10, seed=7).factors()
    draws = np.random.default_rng(7).standard_normal(2)
    assert (fx, fy) == pytest.approx(tuple(1 + 0.1 * draws))
    assert not np.array_equal(base, scaled[3])


def test_drift_works_on_the_lugre_law_too_and_both_engines_agree():
    var = Variation(drift_pct=-20.0, drift_tau_s=0.2, ripple_pct=5.0)
    runs = [
        xytable.run("circle", friction="lugre", variation=var, duration_s=1.0, engine=e, metrics=False)
        for e in ("python", "fast")
    ]
    assert np.array_equal(runs[0].trace.pos, runs[1].trace.pos)
    assert np.array_equal(runs[0].trace.friction_state, runs[1].trace.friction_state, equal_nan=True)


@pytest.mark.parametrize(
    "bad",
    [
        {"drift_pct": -100.0},
        {"ripple_pct": 100.0},
        {"scale": 0.0},
        {"drift_shape": "sine"},
        {"seed": -1},
        {"spread_pct": 50.0},
        {"drift_tau_s": float("nan")},
    ],
)
def test_bad_variations_are_refused_with_their_names(bad):
    name = next(iter(bad))
    with pytest.raises(ValueError, match=rf"Variation\.{name}"):
        Variation(**bad)


def cascade_position_gain(w, c):
    """|X/X_ref| at w of the linear cascade (P around PI with 1.5 samples of delay)."""
    s = 1j * w
    loop = (c.kv_rad_s / s) * (1 + 1 / (s * c.ti_s)) * np.exp(-1.5 * c.sample_s * s)
    inner = loop / (1 + loop)
    return abs(c.kp_per_s * inner / (s + c.kp_per_s * inner))


def test_per_axis_gains_make_the_circle_an_ellipse_of_the_linear_cascades_axes():
    """Kp 6 on X and 12 on Y, no friction, ideal sensors: each axis follows R |X/X_ref| of its own loop."""
    frictionless = {k: 1e-9 for k in ("static_pos_n", "static_neg_n", "drop_pos_n", "drop_neg_n", "alpha_m_s")}
    p = Params().with_changes(controller={"sensors": "ideal"}, friction=frictionless)
    p = p.with_changes(controller_y={"kp_per_s": 12.0})
    assert p.axis_controllers[0].kp_per_s == 6.0 and p.axis_controllers[1].kp_per_s == 12.0
    r = xytable.run("circle", params=p, radius_m=0.02, frequency_hz=1.0, duration_s=4.0)
    steady = r.trace.t >= 2.0
    w = 2 * math.pi
    for axis in range(2):
        amp = np.ptp(r.trace.pos[steady, axis]) / 2
        assert amp == pytest.approx(0.02 * cascade_position_gain(w, p.axis_controllers[axis]), rel=0.003)
    assert np.ptp(r.trace.pos[steady, 1]) > np.ptp(r.trace.pos[steady, 0]) * 1.02  # an ellipse, not a circle


def test_axes_share_the_clock_and_the_converters():
    with pytest.raises(ValueError, match=r"controller_y\.sample_s"):
        Params().with_changes(controller_y={"sample_s": 500e-6})
