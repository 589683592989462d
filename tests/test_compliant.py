"""The compliant feed drive: its file against the sources, its mode against the closed form, and the twin
against MuJoCo with the nut's backlash."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from xytable.analysis.mode import euler_hz, measure_mode
from xytable.core.validate import InputError
from xytable.physics import screw
from xytable.physics.compliant_model import (
    ROTORS,
    CompliantAxis,
    check_compliant_model,
    compliant_axes,
    compliant_path,
    load_compliant_model,
)
from xytable.physics.drive import DRIVES, Drive, axis_drives, drive
from xytable.physics.params import Params
from xytable.physics.screw import damper, spring

# -- an open-loop peer of MuJoCo's tendon step, apart from the engine's twin: per axis, the tendon's spring and
# the contact damper, the motor's torque, semi-implicit Euler with MuJoCo's inverse inertias ---------------


@dataclass(frozen=True)
class AxisConstants:
    """One axis' numbers as the twin uses them (from the compiled model, so that they are MuJoCo's)."""

    inv_rotor: float  # 1 / (Jm + Jl)(2 pi / lead)^2, 1/kg
    inv_mass: float  # 1 / carriage mass, 1/kg
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    lo_m: float
    hi_m: float

    @classmethod
    def of(cls, model: mujoco.MjModel, axis: CompliantAxis) -> AxisConstants:
        data = mujoco.MjData(model)
        mujoco.mj_fwdPosition(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        lo, hi = model.tendon_lengthspring[axis.tendon]
        return cls(
            1.0 / full[axis.rotor_dof, axis.rotor_dof],
            1.0 / full[axis.carriage_dof, axis.carriage_dof],
            float(model.tendon_stiffness[axis.tendon]),
            axis.mech.damping_n_s_per_m,
            float(lo),
            float(hi),
        )


def passive(q_r: float, q_c: float, v_r: float, v_c: float, a: AxisConstants) -> tuple[float, float, float, float]:
    """The screw's forces at one state (N): the spring on the rotor and on the carriage, the damper on each."""
    stretch = q_r + -1.0 * q_c  # MuJoCo's tendon length: its coefficients (1, -1) times the positions
    rate = v_r + -1.0 * v_c
    fs = spring(stretch, a.stiffness_n_per_m, a.lo_m, a.hi_m)
    fd = damper(stretch, rate, fs, a.damping_n_s_per_m, a.lo_m, a.hi_m)
    return fs, -fs, fd, -fd


def open_loop(
    state: np.ndarray, torques: np.ndarray, axes: tuple[AxisConstants, AxisConstants], h: float, gear: float
) -> np.ndarray:
    """Step ``state`` = (rotor, carriage, rotor rate, carriage rate) x (X, Y) (m, m/s; shape (2, 4)) under
    ``torques`` (N.m, shape (n, 2), one row a physics step of ``h`` s, ``gear`` rad/m); returns the states,
    shape (n + 1, 2, 4)."""
    out = np.empty((len(torques) + 1, 2, 4))
    s = np.array(state, dtype=float)
    out[0] = s
    for i in range(len(torques)):
        for j in range(2):
            q_r, q_c, v_r, v_c = s[j]
            a = axes[j]
            sr, sc, dr, dc = passive(q_r, q_c, v_r, v_c, a)
            v_r += h * ((sr + dr + gear * torques[i, j]) * a.inv_rotor)
            v_c += h * ((sc + dc) * a.inv_mass)
            s[j] = q_r + h * v_r, q_c + h * v_c, v_r, v_c
        out[i + 1] = s
    return out


LEAD_10MM = Params().with_changes(table={"screw_lead_m": 0.010, "carriage_x_kg": 3.5, "carriage_y_kg": 1.7})


def test_the_two_sides_of_each_axis_add_up_to_the_rigid_axis() -> None:
    for params in (Params(), LEAD_10MM):
        model = load_compliant_model(params)
        for axis, rigid in zip(compliant_axes(model, params, drive("preloaded")), params.axis_mass_kg, strict=True):
            assert axis.mech.motor_mass_kg + axis.mech.carriage_mass_kg == pytest.approx(rigid, rel=1e-12)


def test_a_file_that_drifts_from_the_sources_is_refused_by_name() -> None:
    spec = mujoco.MjSpec.from_file(compliant_path())
    spec.tendon("y_screw").stiffness = [5e7, 0, 0]
    spec.tendon("x_screw").damping = [100.0, 0, 0]
    with pytest.raises(InputError, match=r"(?s)x screw: .*damping 100\.0 .*y screw: stiffness 50000000\.0 !="):
        check_compliant_model(spec.compile(), Params(), drive("preloaded"))
    spec = mujoco.MjSpec.from_file(compliant_path())
    spec.tendon("x_screw").springlength = [-1e-6, 1e-6]
    with pytest.raises(InputError, match=r"x screw: dead band \(-1e-06, 1e-06\) != \+-0.0 m \(the backlash\)"):
        check_compliant_model(spec.compile(), Params(), drive("preloaded"))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"substeps": 0}, "substeps must be .* got 0"),
        ({"substeps": 2.5}, "substeps must be .* got 2.5"),
        ({"integrator": "verlet"}, "unknown integrator 'verlet'"),
        ({"drive_name": "loose"}, "unknown drive 'loose': choose one of preloaded, backlash-5um"),
    ],
)
def test_bad_input_is_named(kwargs: dict, message: str) -> None:
    with pytest.raises(InputError, match=message):
        load_compliant_model(**kwargs)


def test_drives_are_registered_and_a_negative_backlash_is_refused() -> None:
    assert DRIVES["backlash-5um"].backlash_m == 5e-6 and DRIVES["preloaded"].backlash_m == 0.0
    assert drive("preloaded").with_backlash(3e-6).name == "backlash-3um"
    with pytest.raises(InputError, match="backlash_m must be non-negative, got -1e-06"):
        Drive("bad", -1e-6, "")
    model = load_compliant_model(drive_name="backlash-5um")
    assert np.allclose(model.tendon_lengthspring, [[-2.5e-6, 2.5e-6]] * 2, rtol=0, atol=1e-18)


@pytest.mark.parametrize("params", [Params(), LEAD_10MM], ids=["table1", "lead10-heavier"])
def test_the_mode_rings_at_the_closed_form(params: Params) -> None:
    """sqrt(k (1/m1 + 1/m2)) / 2 pi, within semi-implicit Euler's own frequency error at the file's step
    (0.15% on X, 0.39% on Y), which the measurement resolves: it equals Euler's discrete frequency."""
    model = load_compliant_model(params)
    h = model.opt.timestep
    for axis in compliant_axes(model, params, drive("preloaded")):
        closed = math.sqrt(axis.mech.stiffness_n_per_m * (1 / axis.mech.motor_mass_kg + 1 / axis.mech.carriage_mass_kg))
        closed /= 2 * math.pi
        got = measure_mode(model, axis)
        assert got.closed_form_hz == pytest.approx(closed, rel=1e-12)
        assert got.measured_hz == pytest.approx(euler_hz(closed, h), rel=2e-4)
        assert abs(got.error) < 0.005 and got.omega_h < 0.5
        assert got.kept_per_cycle == pytest.approx(1.0, abs=2e-3)  # Euler adds no numerical damping
    fine = load_compliant_model(params, substeps=32)
    for axis in compliant_axes(fine, params, drive("preloaded")):
        assert abs(measure_mode(fine, axis).error) < 3e-4


def test_the_y_mode_is_past_eulers_limit_at_one_step_a_sample() -> None:
    """omega h = 2.43 on Y at 250 us: the reason the file takes 8 steps a sample."""
    model = load_compliant_model(substeps=1)
    x, y = compliant_axes(model, Params(), drive("preloaded"))
    assert measure_mode(model, y).omega_h > 2.0 and math.isnan(measure_mode(model, y).measured_hz)
    assert measure_mode(model, x).omega_h < 2.0


@pytest.mark.parametrize("backlash_um", [0.0, 3.0, 5.0, 10.0])
def test_the_twin_repeats_mujoco_to_the_bit_with_backlash(backlash_um: float) -> None:
    """Random torque steps (seeds no other test uses) make the carriage cross the gap and hit each flank;
    MuJoCo applies the spring and its dead band, both apply the same contact damper."""
    params, rng = LEAD_10MM if backlash_um == 3.0 else Params(), np.random.default_rng(4000 + int(backlash_um))
    dr = drive("preloaded").with_backlash(backlash_um * 1e-6)
    model = load_compliant_model(params, dr)
    data = mujoco.MjData(model)
    axes = compliant_axes(model, params, dr)
    consts = tuple(AxisConstants.of(model, a) for a in axes)
    n = 6400  # 0.2 s
    torques = np.repeat(rng.uniform(-0.3, 0.3, (n // 64, 2)), 64, axis=0)
    twin = open_loop(np.zeros((2, 4)), torques, consts, model.opt.timestep, params.table.gear_rad_per_m)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    worst, contacts = 0.0, 0
    for i in range(n):
        for a, c in zip(axes, consts, strict=True):
            q, v = data.qpos, data.qvel
            _, _, dr_, dc_ = passive(q[a.rotor_dof], q[a.carriage_dof], v[a.rotor_dof], v[a.carriage_dof], c)
            data.qfrc_applied[a.rotor_dof], data.qfrc_applied[a.carriage_dof] = dr_, dc_
        data.ctrl[:] = torques[i]
        mujoco.mj_step(model, data)
        for j, a in enumerate(axes):
            worst = max(worst, abs(data.qpos[a.carriage_dof] - twin[i + 1, j, 1]))
            worst = max(worst, abs(data.qpos[a.rotor_dof] - twin[i + 1, j, 0]))
        contacts += int(data.qfrc_spring.any())
    assert worst <= 1e-12, worst
    assert not data.warning.number.any()
    if backlash_um:  # the nut did cross its play: some steps had no spring force at all
        assert 0 < contacts < n


def test_the_damper_never_pulls_the_flanks_together() -> None:
    lo, hi, k, c = -2.5e-6, 2.5e-6, 8.8e7, 590.0
    for stretch in np.linspace(-1e-5, 1e-5, 81):
        for rate in np.linspace(-0.02, 0.02, 41):
            fs = screw.spring(stretch, k, lo, hi)
            total = fs + screw.damper(stretch, rate, fs, c, lo, hi)
            if stretch > hi:
                assert total <= 0.0
            elif stretch < lo:
                assert total >= 0.0
            else:
                assert total == 0.0
    # preloaded: one linear spring-damper both ways
    assert screw.damper(1e-6, 0.01, screw.spring(1e-6, k, 0.0, 0.0), c, 0.0, 0.0) == -c * 0.01


def test_the_derived_numbers() -> None:
    """The derivations models/README.md gives: the shaft's A E / L and the three rigidities in series."""
    d = drive("preloaded").screw
    assert d.shaft_rigidity_n_per_m == pytest.approx(math.pi * 0.017**2 / 4 * 206e9 / 0.25)
    assert d.stiffness_n_per_m == pytest.approx(1 / (1 / d.shaft_rigidity_n_per_m + 1 / 250e6 + 1 / 500e6))
    x, y = axis_drives(Params(), drive("preloaded"))
    assert (x.mode_hz, y.mode_hz) == pytest.approx((951.08, 1546.87), abs=0.01)
    for a in (x, y):
        assert a.damping_n_s_per_m / (2 * math.sqrt(a.stiffness_n_per_m * a.reduced_mass_kg)) == pytest.approx(0.02)
    assert ROTORS == ("x_rotor", "y_rotor")
