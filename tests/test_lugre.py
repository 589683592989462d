"""The LuGre plant law: its four phenomena, each with a number, and its refusals.

The velocity-driven tests call the kernel on its own, with a context of just
its words; the force-driven ones run the axis open loop on a plant.
"""

import math

import numpy as np
import pytest

from xytable import Params, TableParams, run_open_loop
from xytable.engine.plants import AnalyticPlant
from xytable.physics.karnopp import slip_force_array
from xytable.physics.lugre import LUGRE, LuGreParams, bristle_damping_ratio, lugre_force, lugre_steady_state
from xytable.physics.params import FrictionParams

DT = 250e-6
P = LuGreParams()
M_X, M_Y = Params().axis_mass_kg


def drive(v_of_t, law=LUGRE, dt=DT):
    """Friction force and bristle state under a prescribed velocity history (m/s per step)."""
    ctx = law.param_words() + law.state_words()
    s = len(law.param_words())
    out = np.empty(len(v_of_t))
    for k, v in enumerate(v_of_t):
        out[k] = lugre_force(ctx, 0, s, float(v), 0.0, 0.0, 1.0, dt)
    return out


def test_defaults_are_the_papers_slip_curve_and_a_well_damped_bristle():
    v = np.concatenate([-np.logspace(-4, 0, 50), np.logspace(-4, 0, 50)])
    np.testing.assert_allclose(lugre_steady_state(v, P), slip_force_array(v, FrictionParams()), rtol=1e-12)
    assert 1e5 <= P.stiffness_n_per_m <= 1e6
    assert 0.7 <= bristle_damping_ratio(P, M_X) <= 1.0 and 0.7 <= bristle_damping_ratio(P, M_Y) <= 1.0


@pytest.mark.parametrize("v", [-0.8, -0.05, -0.002, 0.001, 0.02, 0.2, 1.0])
def test_steady_state_force_is_g_plus_viscous_within_half_a_percent(v):
    tau_s = P.static_n / (P.stiffness_n_per_m * abs(v))  # the bristle's relaxation time at this speed
    force = drive(np.full(int(40 * tau_s / DT) + 10, v))[-1]
    expected = lugre_steady_state(v, P)
    assert abs(force - expected) <= 0.005 * abs(expected)
    assert force == pytest.approx(expected, rel=1e-9)  # the exact bristle update makes it exact


def ramp_hold(peak_n, n_ramp, n_hold):
    """0 -> peak over n_ramp samples, hold, back to 0, hold: on the X axis."""
    up = np.linspace(0.0, peak_n, n_ramp)
    f = np.concatenate([up, np.full(n_hold, peak_n), up[::-1], np.zeros(n_hold)])
    return np.stack([f, np.zeros_like(f)], axis=1)


@pytest.mark.parametrize("fraction", [0.1, 0.3])
def test_presliding_is_elastic_about_f_over_sigma0_and_returns(fraction):
    """Quasi-static presliding: dz/dx = 1 - sigma0 z / Fs, so under F the axis moves
    x = -(Fs/sigma0) ln(1 - F/Fs), F/sigma0 for small F; unloading leaves -(Fs/sigma0) ln(1 - (F/Fs)^2)."""
    force = fraction * P.static_n
    tr = run_open_loop(ramp_hold(force, 2000, 2000), friction="lugre")  # 0.5 s ramps, 0.5 s holds
    x = tr.pos[:, 0]
    held, left = x[3900], x[-1]  # end of the hold under load, and after the force is gone
    reach = P.static_n / P.stiffness_n_per_m  # 38 um
    assert held == pytest.approx(-reach * math.log(1 - fraction), rel=0.03)
    assert force / P.stiffness_n_per_m <= held <= 1.2 * force / P.stiffness_n_per_m  # about F/sigma0
    assert left == pytest.approx(-reach * math.log(1 - fraction**2), rel=0.05)
    assert abs(left) <= 0.3 * held  # most returns: 10% of the deflection remains at 0.1 Fs, 26% at 0.3 Fs
    assert np.all(np.abs(tr.vel[:, 0]) < 1e-3)  # and it never slid


def loop_width(law, hz, mean=0.1, amp=0.08):
    """F(rising) - F(falling) at the mean velocity of v = mean + amp sin(2 pi hz t), N."""
    t = np.arange(int(3 / hz / DT)) * DT
    v = mean + amp * np.sin(2 * math.pi * hz * t)  # 2 to 18 cm/s: sliding, never through zero
    force = drive(v, law)
    last = (t >= 1.75 / hz) & (t < 2.75 / hz)  # a period past the start, both mean crossings inside
    near = last & (np.abs(v - mean) < 0.002 * amp / 0.08)
    rising = np.cos(2 * math.pi * hz * t) > 0
    return force[near & rising].mean() - force[near & ~rising].mean()


@pytest.mark.parametrize("sigma1", [2000.0, 3.0])
def test_frictional_lag_hysteresis_matches_its_linear_theory(sigma1):
    """Friction against velocity is a loop whose width grows with frequency.

    Linearised about steady sliding at v with the bristle's lag g/(sigma0 v),
    F - F_ss = (sigma1 - g/v) g'(v) (dv/dt) / sigma0, so the width at the mean
    velocity is 2 (sigma1 - L g/v) g'(v) A w / sigma0.  L = 1 in continuous
    time; the exact per-step update relaxes the bristle by exp(-a dt) a step
    (a = sigma0 v / g), so its lag is L = a dt exp(-a dt) / (1 - exp(-a dt)):
    0.64 at 10 cm/s, where the bristle relaxes in 0.3 ms, faster than the
    250 us step resolves.  The sign says which term leads: the bristle's lag
    (sigma1 < L g/v = 19 N.s/m here: more friction while the speed rises, the
    classic loop) or, for the default well-damped bristle, its damping (less).
    """
    law = LUGRE.with_params(damping_n_s_per_m=sigma1)
    p = law.params
    v = 0.1
    g = p.coulomb_n + (p.static_n - p.coulomb_n) * math.exp(-v / p.stribeck_m_s)
    slope = -(p.static_n - p.coulomb_n) / p.stribeck_m_s * math.exp(-v / p.stribeck_m_s)
    widths = {}
    for hz in (0.5, 5.0):
        widths[hz] = loop_width(law, hz)
        adt = p.stiffness_n_per_m * v / g * DT
        lag = adt * math.exp(-adt) / (1 - math.exp(-adt))
        theory = 2 * (sigma1 - lag * g / v) * slope * 0.08 * 2 * math.pi * hz / p.stiffness_n_per_m
        assert widths[hz] == pytest.approx(theory, rel=0.01)
    assert abs(widths[5.0]) > 5 * abs(widths[0.5]) > 0
    assert (widths[5.0] > 0) == (sigma1 < lag * g / v)


def peak_friction(rate_n_per_s, law=LUGRE):
    """The largest friction the contact holds under a force ramp at this rate (the breakaway force), N."""
    params = Params(table=TableParams(travel_m=1000.0))  # room to break away at any rate
    n = int((4.5 / rate_n_per_s + 0.3) / DT)
    f = np.minimum(rate_n_per_s * np.arange(n) * DT, 4.5)
    tr = run_open_loop(np.stack([f, np.zeros(n)], 1), friction=law, plant=AnalyticPlant(params), params=params)
    return float(np.nanmax(tr.friction[:, 0]))


def test_breakaway_force_rises_as_the_force_rate_falls():
    """0.1, 1 and 10 N/s: the slower the force rises, the more the contact holds, towards Fs = 3.8 N.

    Measured: 3.7951, 3.7879, 3.7832 N.  Faster than about 30 N/s the damping term sigma1 dz/dt of a
    well-damped bristle adds to the bristle force and the peak rises again (3.94 N at 100 N/s); with a
    lightly damped bristle (sigma1 = 300 N.s/m) it keeps falling (3.747 N at 100 N/s, 3.741 at 1000).
    """
    peaks = [peak_friction(r) for r in (0.1, 1.0, 10.0)]
    assert peaks[0] > peaks[1] > peaks[2]
    assert P.static_n - peaks[0] < 0.01  # the slow limit is Fs
    light = LUGRE.with_params(damping_n_s_per_m=300.0)
    fast = [peak_friction(r, light) for r in (10.0, 100.0, 1000.0)]
    assert fast[0] > fast[1] > fast[2]


def test_bad_parameters_are_refused_with_their_names():
    with pytest.raises(ValueError, match="coulomb_n"):
        LuGreParams(coulomb_n=4.0)
    with pytest.raises(ValueError, match="stiffness_n_per_m"):
        LuGreParams(stiffness_n_per_m=0.0)
    with pytest.raises(ValueError, match="stiffness_n_per_m"):
        LuGreParams(stiffness_n_per_m=-1e5)
    law = LUGRE.with_params(damping_n_s_per_m=2e5)  # fine as numbers, unstable at 250 us on this axis
    with pytest.raises(ValueError, match=r"damping_n_s_per_m = 200000 N.s/m .* unstable"):
        run_open_loop(np.zeros((10, 2)), friction=law)


def test_the_stability_bound_is_where_the_loop_starts_to_grow():
    """Just under the bound the presliding oscillation decays; the check refuses just over it."""
    ok = LUGRE.with_params(damping_n_s_per_m=1.1e5)  # the bound is 1.19e5 on Y, 1.35e5 on X
    ok.check(M_X, DT)
    with pytest.raises(ValueError):
        LUGRE.with_params(damping_n_s_per_m=1.4e5).check(M_X, DT)
    with pytest.raises(ValueError):
        LUGRE.with_params(damping_n_s_per_m=1.2e5).check(M_Y, DT)
    f = np.zeros((4000, 2))
    f[:200, 0] = 1.0
    tr = run_open_loop(f, friction=ok)
    assert np.abs(tr.pos[-400:, 0]).max() < np.abs(tr.pos[:400, 0]).max()
