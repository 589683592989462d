"""The compliant drive's axial mode, measured on MuJoCo's free response and set against its closed form.

The two masses on the screw's spring, rotor m1 and carriage m2, ring at
omega = sqrt(k (1/m1 + 1/m2)).  Semi-implicit Euler at step h rings at
acos(1 - (omega h)^2 / 2) / h instead, with no numerical damping, and only
while omega h < 2; MuJoCo's other integrators are measured, not predicted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from xytable.engine.plants import quiet_mujoco_log
from xytable.physics.compliant_model import CompliantAxis


@dataclass(frozen=True)
class ModeMeasurement:
    """One axis' ringing after a kick, against the closed form (Hz, and the amplitude kept per cycle)."""

    measured_hz: float
    closed_form_hz: float
    euler_hz: float  # semi-implicit Euler's discrete frequency at this step; NaN past its limit
    kept_per_cycle: float  # amplitude ratio from one cycle to the next: 1 without numerical damping
    omega_h: float

    @property
    def error(self) -> float:
        """Measured over closed form, minus 1."""
        return self.measured_hz / self.closed_form_hz - 1.0


def euler_hz(closed_form_hz: float, h: float) -> float:
    """The frequency semi-implicit Euler gives an undamped spring-mass: cos(Omega h) = 1 - (omega h)^2 / 2."""
    wh = 2.0 * math.pi * closed_form_hz * h
    return math.acos(1.0 - wh * wh / 2.0) / (2.0 * math.pi * h) if wh < 2.0 else math.nan


def ring(model: mujoco.MjModel, axis: CompliantAxis, *, cycles: int, stretch_m: float) -> np.ndarray:
    """The screw's stretch after a kick of zero momentum (the pair rings about a still centre), each step."""
    m = axis.mech
    rate = 2.0 * math.pi * m.mode_hz * stretch_m
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    total = m.motor_mass_kg + m.carriage_mass_kg
    data.qvel[axis.rotor_dof] = rate * m.carriage_mass_kg / total
    data.qvel[axis.carriage_dof] = -rate * m.motor_mass_kg / total
    n = math.ceil(cycles / (m.mode_hz * model.opt.timestep))
    out = np.empty(n)
    with quiet_mujoco_log():  # a step past Euler's limit diverges: measured, not printed
        for i in range(n):
            mujoco.mj_step(model, data)
            out[i] = data.qpos[axis.rotor_dof] - data.qpos[axis.carriage_dof]
    if data.warning.number.any():
        return np.full(n, np.nan)  # diverged: MuJoCo reset the state
    return out


def measure_mode(
    model: mujoco.MjModel, axis: CompliantAxis, *, cycles: int = 60, stretch_m: float = 1e-6
) -> ModeMeasurement:
    """Ring the axis for ``cycles`` of its mode and time the upward zero crossings of the stretch."""
    s = ring(model, axis, cycles=cycles, stretch_m=stretch_m)
    h, closed = float(model.opt.timestep), axis.mech.mode_hz
    wh = 2.0 * math.pi * closed * h
    up = np.flatnonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))
    if len(up) < 3 or not np.all(np.isfinite(s)) or np.abs(s).max() > 1e3 * stretch_m:
        return ModeMeasurement(math.nan, closed, euler_hz(closed, h), math.nan, wh)
    t = (up + 1 + s[up] / (s[up] - s[up + 1])) * h  # linear interpolation between the steps (the state after step i)
    measured = (len(t) - 1) / (t[-1] - t[0])
    first, last = np.abs(s[up[0] : up[1]]).max(), np.abs(s[up[-2] : up[-1]]).max()
    kept = (last / first) ** (1.0 / (len(up) - 2)) if len(up) > 2 else math.nan
    return ModeMeasurement(measured, closed, euler_hz(closed, h), float(kept), wh)
