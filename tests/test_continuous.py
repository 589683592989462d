"""The ``continuous`` plant law, Simscape's Translational Friction: its curve against the block's published
equation (written out here on its own), both engines, its step bound, the Table 1 mapping, the identified
law in the block's terms, and what the paper's compensators do on it."""

import json
import math

import numpy as np
import pytest

import xytable
from xytable.cli import main
from xytable.physics.continuous import CONTINUOUS, ContinuousParams, continuous_force, fit_breakaway_velocity
from xytable.physics.params import FrictionParams


def simscape(v, f_brk, v_brk, f_c, f_v):
    """The block's equation as its reference page gives it (v_St = sqrt(2) v_brk, v_Coul = v_brk / 10)."""
    v_st, v_coul = math.sqrt(2) * v_brk, v_brk / 10
    return (
        math.sqrt(2 * math.e) * (f_brk - f_c) * math.exp(-((v / v_st) ** 2)) * v / v_st
        + f_c * math.tanh(v / v_coul)
        + f_v * v
    )


@pytest.mark.parametrize("v", [-1.0, -0.05, -0.0081, -1e-4, 0.0, 3e-4, 0.0081, 0.02, 0.3, 2.0])
def test_the_kernel_is_the_blocks_equation(v):
    p = ContinuousParams(breakaway_n=5.0, breakaway_velocity_m_s=0.01, coulomb_n=2.0, viscous_n_s_per_m=1.5)
    ctx = np.array([p.breakaway_n, p.breakaway_velocity_m_s, p.coulomb_n, p.viscous_n_s_per_m])
    assert continuous_force(ctx, 0, 0, v, 0.0, 0.0, 10.0, 250e-6) == pytest.approx(
        simscape(v, 5.0, 0.01, 2.0, 1.5), rel=1e-14, abs=1e-15
    )
    assert CONTINUOUS.steady_state(np.array([v]), p)[0] == pytest.approx(
        simscape(v, 5.0, 0.01, 2.0, 1.5), rel=1e-14, abs=1e-15
    )


def test_breakaway_is_the_peak_at_the_breakaway_velocity():
    p = ContinuousParams()
    v = np.linspace(1e-5, 0.05, 20001)
    f = CONTINUOUS.steady_state(v, p)
    assert v[np.argmax(f)] == pytest.approx(p.breakaway_velocity_m_s, rel=0.02)
    assert f.max() == pytest.approx(p.breakaway_n, rel=2e-3)


def test_the_default_maps_table_1():
    """F_brk = Fs, F_C = Fs - dF, f = B, and v_brk the least-squares fit to the slip law on 1 mm/s - 1 m/s."""
    fit = fit_breakaway_velocity(FrictionParams())
    p, t1 = ContinuousParams(), FrictionParams()
    assert (p.breakaway_n, p.viscous_n_s_per_m) == (t1.static_pos_n, t1.viscous_pos_n_s_per_m)
    assert p.coulomb_n == pytest.approx(t1.static_pos_n - t1.drop_pos_n)
    assert fit["breakaway_velocity_m_s"] == pytest.approx(p.breakaway_velocity_m_s, abs=5e-5)
    assert 1.0 < fit["fit_rms_n"] < 1.2  # the shapes differ: said in the module and the README


def test_both_engines_run_it_bit_for_bit_and_the_twin_follows_mujoco():
    a, b = (
        xytable.run("circle", friction="continuous", engine=e, duration_s=1.0, metrics=False).trace
        for e in ("python", "fast")
    )
    assert np.array_equal(a.pos, b.pos) and np.any(a.friction != 0)
    twin = xytable.run("circle", friction="continuous", plant="analytic", duration_s=1.0, metrics=False).trace
    assert np.max(np.abs(twin.pos - b.pos)) < 1e-9


def test_a_law_too_steep_for_the_step_is_refused_by_name(tmp_path, capsys):
    argv = ["run", "circle", "--friction", "continuous", "--friction-param", "breakaway_velocity_m_s=1e-5"]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "breakaway_velocity_m_s = 1e-05 m/s" in err and "would reverse" in err
    assert not (tmp_path / "o").exists()


def test_coulomb_above_breakaway_is_refused():
    with pytest.raises(xytable.InputError, match=r"coulomb_n 4 N is above breakaway_n 3\.8 N"):
        ContinuousParams(coulomb_n=4.0)


def test_the_identified_law_is_written_in_the_blocks_terms(tmp_path):
    assert main(["identify", "--experiment", "stribeck", "--out", str(tmp_path / "id"), "--quiet"]) == 0
    doc = json.loads((tmp_path / "id" / "identified.json").read_text())
    for axis in "xy":
        s = doc["axes"][axis]["simscape"]
        k = doc["axes"][axis]["karnopp"]
        for side, d in (("positive", "pos"), ("negative", "neg")):
            assert s[side]["breakaway_n"] == k[f"static_{d}_n"]
            assert s[side]["coulomb_n"] == pytest.approx(k[f"static_{d}_n"] - k[f"drop_{d}_n"])
            assert s[side]["breakaway_velocity_m_s"] == pytest.approx(0.0081, rel=0.05)


@pytest.mark.parametrize(
    ("radius_m", "frequency_hz", "worse"), [(0.1, 0.5, True), (0.02, 1.0, True), (0.12, 0.9, False)]
)
def test_on_the_continuous_plant_the_papers_compensation_helps_only_on_quick_reversals(radius_m, frequency_hz, worse):
    """The README's robustness row: G with nn (and the nominal model) is 1.25-2.0 times none's on circles whose
    v^2/R is at most 1 m/s^2, and 0.63-0.71 times on those of 1.26 m/s^2 and more (8 repeats, six circles)."""
    from test_robustness import deviations

    g = deviations(["continuous"], radius_m=radius_m, frequency_hz=frequency_hz)
    for comp in ("nn", "model"):
        ratio = g["continuous", comp] / g["continuous", "none"]
        assert ratio > 1.2 if worse else ratio < 0.8, (comp, ratio)
