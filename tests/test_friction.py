"""The friction law of Eqs. 2-6 against hand-computed values, and its discrete-time stick behaviour."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from xytable import FrictionParams, Params, run_open_loop
from xytable.physics.karnopp import KARNOPP, karnopp_force, slip_force, slip_force_array

P = FrictionParams()


def words(p=P):
    """A context holding just this law's parameter words, at offset 0."""
    return KARNOPP.with_params(p).param_words()


def slip(v, p=P):
    return slip_force(words(p), 0, v)


def stick(v, f, m, dt, p=P):
    return karnopp_force(words(p), 0, 0, v, f, 0.0, m, dt)


@pytest.mark.parametrize(
    ("v", "expected"),
    [
        # 3.8 - 2.1 (1 - e^-0.5) + 0.4 * 0.1
        (0.1, 3.8 - 2.1 * (1 - 0.6065306597126334) + 0.04),
        # -3.8 + 2.1 (1 - e^-1) - 0.4 * 0.2
        (-0.2, -3.8 + 2.1 * (1 - 0.36787944117144233) - 0.08),
        # just above zero the slip law starts at the static level
        (1e-13, 3.8 - 2.1 * 5e-13),
        # high speed: Coulomb level 1.7 N plus viscous 0.4 N/(m/s) * 2 m/s
        (2.0, 1.7 + 2.1 * math.exp(-10.0) + 0.8),
        (0.0, 0.0),
    ],
)
def test_slip_law_values(v, expected):
    assert slip(v) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_slip_law_asymmetry_uses_each_directions_parameters():
    p = FrictionParams(static_neg_n=5.0, drop_neg_n=1.0, stribeck_neg_m_s=0.1, viscous_neg_n_s_per_m=2.0)
    assert slip(0.3, p) == pytest.approx(slip(0.3))
    assert slip(-0.3, p) == pytest.approx(-5.0 + 1.0 * (1 - math.exp(-3.0)) - 0.6)


def test_array_version_matches_scalar():
    v = np.linspace(-1, 1, 2001)
    assert_allclose(slip_force_array(v, P), [slip(x) for x in v], rtol=0, atol=1e-14)


def test_dissipative_and_bounded_by_eq9():
    v = np.concatenate([np.linspace(-5, -1e-6, 5000), np.linspace(1e-6, 5, 5000)])
    f = slip_force_array(v, P)
    assert np.all(f * v > 0)
    f0 = max(P.static_pos_n, P.static_neg_n)  # Eq. 9: |F_slip(v)| <= F0 + B1 |v|
    b1 = max(P.viscous_pos_n_s_per_m, P.viscous_neg_n_s_per_m)
    assert np.all(np.abs(f) <= f0 + b1 * np.abs(v) + 1e-12)


def test_stick_cancels_applied_force_and_momentum():
    m, dt = 10.0, 250e-6
    # at rest under 2 N: friction is exactly the applied force
    assert stick(0.0, 2.0, m, dt) == 2.0
    # inside the band, moving: the force that stops it within one step
    f = stick(5e-5, 0.0, m, dt)
    assert f == pytest.approx(2.0)
    assert 5e-5 + dt * (0.0 - f) / m == pytest.approx(0.0, abs=1e-18)
    # above the static level it is capped: breakaway
    assert stick(0.0, 10.0, m, dt) == P.static_pos_n
    assert stick(0.0, -10.0, m, dt) == -P.static_neg_n


@pytest.mark.parametrize("bad", [{"drop_pos_n": 4.0}, {"alpha_m_s": 0.0}, {"static_neg_n": math.inf}])
def test_bad_friction_parameters_are_refused_by_name(bad):
    with pytest.raises(ValueError, match=r"drop|alpha|static_neg_n"):
        FrictionParams(**bad)


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_stick_holds_below_and_breaks_away_above_static_level(plant):
    n = 4000  # 1 s
    below = run_open_loop(np.full((n, 2), 0.9 * P.static_pos_n), plant=plant)
    assert np.max(np.abs(below.pos)) < 1e-6
    # no creep and no chatter through zero: the velocity stays at rounding level
    assert np.max(np.abs(below.vel)) < 1e-18
    above = run_open_loop(np.full((n, 2), 1.1 * P.static_pos_n), plant=plant)
    assert np.all(above.pos[-1] > 1e-3)


def test_reversal_passes_through_a_stick_phase():
    # A slow sinusoidal force, 5 N peak: the axis slides while f > Fs, stops as the
    # force falls, and stays stuck until the force passes -Fs.
    t = np.arange(16000) * 250e-6
    f = 5.0 * np.sin(2 * np.pi * 0.25 * t)
    tr = run_open_loop(np.column_stack([f, f]), plant="mujoco")
    v = tr.vel[:, 0]
    moving_then = np.flatnonzero(np.abs(v) > 1e-6)
    stuck = np.flatnonzero(np.abs(v[moving_then[0] :]) < 1e-18) + moving_then[0]
    assert len(stuck) > 1000  # stuck for > 0.25 s around the reversal of the force
    assert np.ptp(tr.pos[stuck, 0]) < 1e-15  # and it holds its position
    held = stuck[:-1]  # the last one is the sample in which it breaks away
    assert np.all(np.abs(f[held]) <= P.static_pos_n)
    assert_allclose(tr.friction[held, 0], f[held], atol=1e-12)  # stick friction balances the force
    assert v[stuck[-1] + 50] < 0 < v[moving_then[0] + 50]  # it did reverse


def test_open_loop_matches_independent_ode_solution():
    solve_ivp = pytest.importorskip("scipy.integrate").solve_ivp
    params = Params()
    m = params.axis_mass_kg[0]
    force = 5.0
    n = 4000
    tr = run_open_loop(np.full((n, 2), force), plant="mujoco")

    def rhs(_t, s):
        return [s[1], (force - slip(s[1])) / m]

    # From rest the axis breaks away at once (5 N > Fs); start the ODE just off zero.
    sol = solve_ivp(rhs, (0, n * 250e-6), [0.0, 1e-12], rtol=1e-10, atol=1e-14, dense_output=True)
    ref = sol.sol(tr.t)
    assert tr.pos[-1, 0] > 0.03
    # semi-implicit Euler at 250 us: position error ~ dt * v / 2 = 12 um here
    assert_allclose(tr.pos[:, 0], ref[0], rtol=0, atol=2e-5)
    assert_allclose(tr.vel[:, 0], ref[1], rtol=0, atol=2e-5)
