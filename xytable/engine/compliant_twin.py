"""The compliant table's twin: each axis' rotor and carriage on the screw's spring, without MuJoCo.

It repeats what MuJoCo does with ``models/compliant.xml`` under the Euler
integrator (no joint damping, so semi-implicit: v += h a, then q += h v),
in MuJoCo's order: the
tendon's length, its dead-band spring (:func:`xytable.physics.screw.spring`),
the passive forces the engine adds (the screw's damper and the friction on
each side), the motor's torque, the inverse of the diagonal inertia.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from xytable.physics.compliant_model import CompliantAxis
from xytable.physics.screw import damper, spring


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
