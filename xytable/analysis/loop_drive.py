"""The cascade on the compliant table: the sampled loop of :mod:`.loop` with the two-mass plant in it.

Each axis' plant is the rotor m1 and the carriage m2 on the screw's spring k
and damper c (:mod:`xytable.physics.drive`), the nut preloaded: the dead
band of a drive with play, like quantization, is left out of the linear
loop.  Its transfer functions are sampled exactly (zero-order hold over the
250 us sample), so the axial mode sits where the plant has it:

    v1 / F = (m2 s^2 + c s + k) / (s (m1 m2 s^2 + (m1 + m2)(c s + k)))

with the antiresonance sqrt(k / m2) (the carriage on the screw, the motor
held) and the resonance sqrt(k (1/m1 + 1/m2)).  The velocity loop reads the
motor; the position loop reads the motor (semi-closed) or the carriage
(closed).  The loops are then the rigid ones' (:func:`xytable.analysis.loop.axis_loop`):
L_v = C D P_v H, and L_x = Kp C D P_x / (1 + L_v) with P_x the plant's
force-to-position-read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.analysis import loop
from xytable.analysis.stability import UnstableLoopError
from xytable.core.validate import InputError
from xytable.physics.drive import AxisDrive, axis_drives, drive
from xytable.physics.params import Params

FEEDBACKS = ("semi-closed", "closed")
GRID = 8000  # frequencies of the loops' responses, 0.1 rad/s to Nyquist


@dataclass(frozen=True)
class DriveLoop:
    """One axis' loops on the compliant table (python-control transfer functions, dt = T)."""

    axis: str
    mech: AxisDrive
    velocity_open: Any  # frequency responses (python-control FRD): margins and Bode read them
    position_open: Any
    closed: np.ndarray  # the closed loop's state matrix (its poles: a polynomial would lose them near z = 1)

    @property
    def antiresonance_hz(self) -> float:
        return math.sqrt(self.mech.stiffness_n_per_m / self.mech.carriage_mass_kg) / (2.0 * math.pi)


def _continuous(mech: AxisDrive) -> tuple[np.ndarray, np.ndarray]:
    """The two masses on the spring and damper: state (x1, v1, x2, v2), input the motor's force."""
    m1, m2, k, c = mech.motor_mass_kg, mech.carriage_mass_kg, mech.stiffness_n_per_m, mech.damping_n_s_per_m
    a = np.array([[0, 1, 0, 0], [-k / m1, -c / m1, k / m1, c / m1], [0, 0, 0, 1], [k / m2, c / m2, -k / m2, -c / m2]])
    return a, np.array([[0.0], [1.0 / m1], [0.0], [0.0]])


def zoh(mech: AxisDrive, sample_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant sampled by a zero-order hold: expm of the augmented matrix, [[A, B], [0, 0]] T."""
    from scipy.linalg import expm

    a, b = _continuous(mech)
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4:] = a, b
    e = expm(aug * sample_s)
    return e[:4, :4], e[:4, 4:]


def closed_matrix(params: Params, axis: int, mech: AxisDrive, feedback: str) -> np.ndarray:
    """The closed loop's state matrix, without python-control (the scenario's check runs it): the plant's 4
    states, the command's one-sample delay, the velocity filter and the PI law's integral."""
    c = params.axis_controllers[axis]
    t, m, a = c.sample_s, params.axis_mass_kg[axis], c.velocity_filter_alpha
    ad, bd = zoh(mech, t)
    cv, cx = np.array([0.0, 1, 0, 0]), np.array([1.0, 0, 0, 0] if feedback == "semi-closed" else [0.0, 0, 1, 0])
    e_x = -c.kp_per_s * cx - a * cv  # the velocity error's dependence on the plant's state (x_ref = 0)
    e_f = -(1.0 - a)  # on the filter's state (its last output)
    gain, ratio = m * c.kv_rad_s, t / c.ti_s
    out = np.zeros((7, 7))  # x (4), delay d, filter f, integral g
    out[:4, :4], out[:4, 4] = ad, bd[:, 0]
    out[4, :4], out[4, 5], out[4, 6] = gain * (1 + ratio) * e_x, gain * (1 + ratio) * e_f, gain * ratio
    out[5, :4], out[5, 5] = a * cv, 1.0 - a
    out[6, :4], out[6, 5], out[6, 6] = e_x, e_f, 1.0
    return out


def responses(
    params: Params, axis: int, mech: AxisDrive, feedback: str, omega_rad_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """L_v and L_x at these frequencies, each block evaluated on its own on the unit circle: the plant from
    its state space (C (zI - A)^-1 B), the rest from their few coefficients.  A product of transfer
    functions would lose the position loop's pole-zero cancellations near z = 1 to rounding."""
    c = params.axis_controllers[axis]
    t, m, a = c.sample_s, params.axis_mass_kg[axis], c.velocity_filter_alpha
    ad, bd = zoh(mech, t)
    z = np.exp(1j * omega_rad_s * t)
    read = 0 if feedback == "semi-closed" else 2
    resolvent = np.linalg.solve(z[:, None, None] * np.eye(4) - ad, np.broadcast_to(bd, (len(z), 4, 1)))[..., 0]
    p_v, p_x = resolvent[:, 1], resolvent[:, read]
    pi = m * c.kv_rad_s * (1.0 + (t / c.ti_s) * z / (z - 1.0))
    velocity = pi / z * p_v * (a * z / (z - (1.0 - a)))
    position = c.kp_per_s * pi / z * p_x / (1.0 + velocity)
    return velocity, position


def drive_loop(params: Params, axis: int, drive_name: str = "preloaded", feedback: str = "semi-closed") -> DriveLoop:
    """The loops of axis ``axis`` (0: X, 1: Y) on the compliant table with this drive and feedback."""
    if feedback not in FEEDBACKS:
        raise InputError(f"unknown feedback {feedback!r}: choose one of {', '.join(FEEDBACKS)}")
    c = params.axis_controllers[axis]
    if c.estimator.models:
        raise InputError("the compliant table's loop analysis takes the measured velocity: no estimator's model")
    ct = loop._control()
    t = c.sample_s
    mech = axis_drives(params, drive(drive_name))[axis]
    w = np.geomspace(0.1, 0.999 * math.pi / t, GRID)
    velocity, position = responses(params, axis, mech, feedback, w)
    velocity_open, position_open = ct.frd(velocity, w), ct.frd(position, w)
    closed = closed_matrix(params, axis, mech, feedback)
    return DriveLoop("xy"[axis], mech, velocity_open, position_open, closed)


def analyse_drive(params: Params, drive_name: str = "preloaded", feedback: str = "semi-closed") -> dict[str, Any]:
    """Per axis: the margins on the compliant table, whether it is stable, and the mode: its resonance and
    antiresonance (Hz) and the velocity loop's gain there (dB), the compliant table's and the rigid one's."""
    out: dict[str, Any] = {"drive": drive(drive_name).name, "feedback": feedback, "axes": {}}
    for axis in (0, 1):
        dl = drive_loop(params, axis, drive_name, feedback)
        rigid = loop.axis_loop(params, axis)
        radius = _radius(dl)
        w = 2.0 * math.pi * dl.mech.mode_hz
        gain = float(np.abs(responses(params, axis, dl.mech, feedback, np.array([w]))[0][0]))
        rigid_gain = float(np.abs(loop.frequency_response(rigid.velocity_open, np.array([w]))[0]))
        out["axes"][dl.axis] = {
            "velocity_loop": loop._margins(dl.velocity_open),
            "position_loop": loop._margins(dl.position_open),
            "stable": radius < 1.0,
            "largest_pole_radius": radius,
            "resonance_hz": dl.mech.mode_hz,
            "antiresonance_hz": dl.antiresonance_hz,
            "velocity_loop_gain_at_resonance_db": 20.0 * math.log10(gain),
            "rigid_velocity_loop_gain_at_resonance_db": 20.0 * math.log10(rigid_gain),
        }
    return out


def _radius(dl: DriveLoop) -> float:
    """The closed loop's largest pole radius, from its state matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(dl.closed))))


def check_drive_stable(params: Params, drive_name: str, feedback: str) -> None:
    """Refuse gains whose loop the compliant table makes unstable, naming the axial mode where the rigid loop
    is stable with them (the mode, not the gains' sampled limit, is then the cause).  An axis whose velocity
    comes from an estimator's model is left to the rigid table's check."""
    from xytable.analysis.stability import pole_radius

    for axis in (0, 1):
        c = params.axis_controllers[axis]
        if c.estimator.models:
            continue
        mech = axis_drives(params, drive(drive_name))[axis]
        radius = float(np.max(np.abs(np.linalg.eigvals(closed_matrix(params, axis, mech, feedback)))))
        if radius < 1.0:
            continue
        rigid = pole_radius(c, params.axis_mass_kg[axis])
        where = f"on {'XY'[axis]} ({feedback}, {mech.stiffness_n_per_m / 1e6:.1f} N/um)"
        if rigid < 1.0:
            raise UnstableLoopError(
                axis,
                f"Kv {c.kv_rad_s:g} rad/s excites the screw's axial mode at {mech.mode_hz:.0f} Hz {where}: the "
                f"loop is stable on the rigid table (largest pole {rigid:.4f}) and not on this one ({radius:.4f}); "
                "lower kv_rad_s, or filter the velocity (velocity_filter_s)",
                "kv_rad_s",
            )
        raise UnstableLoopError(axis, f"the loop is unstable {where}, as on the rigid table: largest pole {radius:.4f}")
