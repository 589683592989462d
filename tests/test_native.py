"""The friction laws MuJoCo computes: its dcmotor LuGre against xytable's, and frictionloss's creep.

MuJoCo 4.0.1's technical note on ``dcmotor`` is not in the installed
package, so the law is pinned down here by measurement: a numpy peer of
what the reference documents (g with a Gaussian exponent, the bristle as
an activation) reproduces MuJoCo to rounding once its discretization is
stated: force from the bristle at the step's start, bristle advanced
exactly for the step's velocity, the actuator damping sigma2 implicit (as
MuJoCo's Euler integrator treats damping).
"""

import math

import mujoco
import numpy as np
import pytest

from xytable import Params, run, run_open_loop
from xytable.engine.plants import AnalyticPlant
from xytable.physics.lugre import LUGRE
from xytable.physics.native import MUJOCO_LUGRE, mujoco_lugre_steady_state

DT = 250e-6
N = 16000  # 4 s
T = np.arange(N) * DT
M_X = Params().axis_mass_kg[0]
GAUSSIAN = LUGRE.with_params(stribeck_exponent=2.0)  # xytable's law with MuJoCo's g(v)


def profiles():
    ramp = np.minimum(T / 2.0 * 4.5, 4.5)  # through breakaway at 2.25 N/s ...
    ramp[T > 2.2] = 0.0  # ... then released
    return {
        "ramp": ramp,
        "reversal": 4.5 * np.sin(2 * math.pi * 0.5 * T),  # sliding both ways, through zero velocity
        "presliding": 2.0 * np.sin(2 * math.pi * 2.0 * T),  # 0.53 Fs: never breaks away
    }


def both(f):
    return np.stack([f, f], axis=1)


def mujoco_peer(force, p=MUJOCO_LUGRE.params, m=M_X, h=DT):
    """MuJoCo's dcmotor LuGre on one axis as measured, in plain Python: positions per step."""
    x = v = z = 0.0
    out = np.empty(len(force))
    for k, f in enumerate(force):
        out[k] = x
        speed = abs(v)
        g = p.coulomb_n + (p.static_n - p.coulomb_n) * math.exp(-((speed / p.stribeck_m_s) ** 2))
        friction = p.stiffness_n_per_m * z + p.damping_n_s_per_m * (v - p.stiffness_n_per_m * speed * z / g)
        if speed > 0:
            z_ss = math.copysign(g / p.stiffness_n_per_m, v)
            z = z_ss + (z - z_ss) * math.exp(-p.stiffness_n_per_m * speed / g * h)
        v = (m * v + h * (f - friction)) / (m + h * p.viscous_n_s_per_m)  # implicit damping
        x += h * v
    return out


def test_mujoco_steady_state_is_the_gaussian_curve():
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><option timestep="0.00025"/><worldbody><body><joint name="x" type="slide"/>'
        '<geom size=".1" mass="1"/></body></worldbody><actuator><dcmotor joint="x" input="none" resistance="1" '
        'motorconst="0 0" lugre="1e5 2000 1.7 3.8 0.2"/></actuator></mujoco>'
    )
    d = mujoco.MjData(m)
    for v in (0.01, 0.1, 0.2, 0.5):
        mujoco.mj_resetData(m, d)
        for _ in range(4000):
            d.qvel[0] = v
            mujoco.mj_step(m, d)
        d.qvel[0] = v
        mujoco.mj_forward(m, d)
        expected = mujoco_lugre_steady_state(v, MUJOCO_LUGRE.params) - 0.4 * v  # no damping in this model
        assert -d.actuator_force[0] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("name", ["ramp", "reversal", "presliding"])
def test_mujoco_lugre_is_the_measured_law_to_rounding(name):
    f = profiles()[name]
    tr = run_open_loop(both(f), friction="mujoco-lugre")
    assert np.abs(tr.pos[:, 0] - mujoco_peer(f)).max() < 1e-12


@pytest.mark.parametrize(("name", "bound_m"), [("ramp", 2e-6), ("reversal", 3e-6), ("presliding", 2e-7)])
def test_xytable_lugre_and_mujocos_differ_by_their_discretization_only(name, bound_m):
    """With the same g(v), the two differ in where the step takes the bristle force.

    MuJoCo takes sigma0 z + sigma1 dz/dt at the step's start; xytable at the
    step's end with the step's mean rate.  Measured: 0.75 um (ramp), 1.6 um
    (reversal) and 0.08 um (presliding) on millimetre motions; the friction
    forces differ by at most 0.02 N, at breakaway and reversal.
    """
    f = profiles()[name]
    ours = run_open_loop(both(f), friction=GAUSSIAN)
    theirs = run_open_loop(both(f), friction="mujoco-lugre")
    diff = np.abs(ours.pos - theirs.pos).max()
    assert diff < bound_m
    assert np.nanmax(np.abs(ours.friction - theirs.friction)) < 0.02
    assert diff > 1e-9  # they are not the same discretization: the bound is not vacuous


def test_the_papers_exponent_differs_from_mujocos_by_its_curve():
    """The default lugre law keeps the paper's exp(-|v|/vs); MuJoCo's is Gaussian: 0.36 N apart at 0.1 m/s,
    which moves the released ramp 0.48 mm and the reversal 0.60 mm apart."""
    v = 0.1
    gap = mujoco_lugre_steady_state(v, MUJOCO_LUGRE.params) - LUGRE.steady_state(v, LUGRE.params)
    assert gap == pytest.approx(2.1 * (math.exp(-0.25) - math.exp(-0.5)), rel=1e-12)
    for name in ("ramp", "reversal"):
        f = both(profiles()[name])
        d = np.abs(run_open_loop(f, friction="lugre").pos - run_open_loop(f, friction="mujoco-lugre").pos).max()
        assert 3e-4 < d < 1e-3


def test_frictionloss_creeps_where_karnopp_holds():
    """Under a constant 0.9 Fs = 3.42 N from rest: frictionloss creeps at 0.21 mm/s, Karnopp does not move."""
    f = np.stack([np.full(8000, 0.9 * 3.8), np.full(8000, 0.5 * 3.8)], axis=1)
    soft = run_open_loop(f, friction="frictionloss")
    creep = soft.vel[-1, 0]
    assert 1e-4 < creep < 5e-4  # m/s
    assert soft.vel[4000, 0] == pytest.approx(creep, rel=0.01)  # steady: a creep, not a transient
    assert 0 < soft.vel[-1, 1] < creep  # slower under less force
    hard = run_open_loop(f, friction="karnopp")
    assert np.all(hard.pos == 0.0) and np.all(hard.vel == 0.0)


def test_frictionloss_holds_its_level_as_peak_but_moves_before_it():
    """A ramp at 2.25 N/s: the friction peaks at its 3.8 N level, but the creep has moved the axis
    0.1 mm by 2.7 N; Karnopp moves 0.1 mm only past 4.1 N, once it has broken away at 3.8 N."""
    f = both(np.minimum(T / 2.0 * 4.5, 4.5))
    soft = run_open_loop(f[:8000], friction="frictionloss")
    hard = run_open_loop(f[:8000], friction="karnopp")
    assert np.nanmax(soft.friction[:, 0]) == pytest.approx(3.8, abs=0.01)
    at = f[np.argmax(soft.pos[:, 0] > 1e-4), 0]
    assert 2.0 < at < 3.2
    assert f[np.argmax(hard.pos[:, 0] > 1e-4), 0] > 3.8


def test_the_friction_column_of_a_mujoco_law_is_recovered_from_the_motion():
    f = both(profiles()["reversal"])
    tr = run_open_loop(f, friction="mujoco-lugre")
    assert np.isnan(tr.friction[-1]).all() and np.isnan(tr.friction_state).all()
    # the force that acted: sliding at the Gaussian curve plus the viscous term once steady
    k = np.argmax(T > 0.8)  # sliding since breakaway at 0.3 s
    v = tr.vel[k, 0]
    assert v > 0.005
    assert tr.friction[k, 0] == pytest.approx(mujoco_lugre_steady_state(v, MUJOCO_LUGRE.params), rel=0.02)


def test_mujoco_laws_run_on_the_mujoco_plant_only():
    with pytest.raises(ValueError, match=r"mujoco-lugre.*mujoco plant only"):
        run_open_loop(np.zeros((10, 2)), friction="mujoco-lugre", plant=AnalyticPlant(Params()))
    with pytest.raises(ValueError, match=r"frictionloss.*mujoco plant only"):
        run("circle", friction="frictionloss", plant="analytic", duration_s=0.1, metrics=False)
