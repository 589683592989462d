"""The sampled cascade servo of Eqs. 10-12, one instance per axis.

Per sample (250 us):

    x_m = Q_pos(x),  v_m = Q_vel(v)               12-bit converters
    v_ref = Kp (x_d - x_m)                        P position loop, Eq. 11
    u_r = M Kv [(v_ref - v_m) + (1/Ti) integral (v_ref - v_m) dt]     PI velocity loop, Eq. 12
    u = sat(u_r + u_c(v_m history))               Eq. 10, amplifier limit

and ``u`` is applied one sample later (zero-order hold with one sample of
computation delay).  Forces are at the carriage, in N.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

from xytable.friction import slip_force
from xytable.params import ControllerParams, FrictionParams

# The functions below are kernels: plain float arithmetic that the Python
# path calls as it is and :mod:`xytable.fast` compiles unchanged, so the two
# engines cannot drift apart.


class Sensors(NamedTuple):
    """The position and velocity converters of one axis, as the kernel :func:`measure` takes them."""

    position_resolution_m: float
    velocity_resolution_m_s: float
    code_lo: int  # lowest code, -2**(bits-1)
    code_hi: int  # highest code, 2**(bits-1) - 1
    enabled: bool  # False: ideal sensors


def measure(x: float, v: float, s: Sensors) -> tuple[float, float]:
    """Kernel: what the converters read for position ``x`` (m) and velocity ``v`` (m/s).

    Each is a mid-tread converter: it rounds to the nearest level and
    saturates at the end codes.  Written out for both rather than as a helper
    called twice: this runs every 250 us, where a call costs more than the
    arithmetic.
    """
    if not s.enabled:
        return x, v
    rp, rv, lo, hi = s.position_resolution_m, s.velocity_resolution_m_s, s.code_lo, s.code_hi
    cx = math.floor(x / rp + 0.5)
    cv = math.floor(v / rv + 0.5)
    return (lo if cx < lo else hi if cx > hi else cx) * rp, (lo if cv < lo else hi if cv > hi else cv) * rv


class ServoGains(NamedTuple):
    """One axis' cascade constants, as the kernel :func:`servo_law` takes them."""

    kp_per_s: float  # position-loop gain
    gain_n_s_per_m: float  # M * Kv: velocity error to force
    ti_s: float  # integral time
    sample_s: float
    force_limit_n: float  # amplifier limit at the carriage


def servo_law(
    x_ref: float, x_meas: float, v_meas: float, integral_m: float, u_c: float, g: ServoGains
) -> tuple[float, float, float]:
    """Eqs. 10-12 for one sample: returns (u_r, u, the new integral of the velocity error in m)."""
    ev = g.kp_per_s * (x_ref - x_meas) - v_meas
    u_r = g.gain_n_s_per_m * (ev + (integral_m + ev * g.sample_s) / g.ti_s)
    u = u_r + u_c
    lim = g.force_limit_n
    if u > lim:
        u = lim
    elif u < -lim:
        u = -lim
    # Conditional integration: the integrator stops while the amplifier is
    # saturated in the direction it would push, so steps do not wind it up.
    if u == u_r + u_c or (u > 0.0) != (ev > 0.0):
        integral_m += ev * g.sample_s
    return u_r, u, integral_m


class Compensator(Protocol):
    """u_c of Eq. 10: a force (N) from the measured velocity, one instance per axis."""

    name: str

    def reset(self) -> None: ...

    def __call__(self, v_meas: float) -> float: ...


class NoCompensator:
    name = "none"

    def reset(self) -> None:
        pass

    def __call__(self, v_meas: float) -> float:
        return 0.0


class ModelCompensator:
    """The oracle: the true slip law evaluated at the measured velocity."""

    name = "model"

    def __init__(self, friction: FrictionParams) -> None:
        self.friction = friction

    def reset(self) -> None:
        pass

    def __call__(self, v_meas: float) -> float:
        return slip_force(v_meas, self.friction)


class AxisServo:
    """One axis of the cascade: its constants for the kernels, and its compensator.

    The loop (:mod:`xytable.loop`, or the compiled :mod:`xytable.fast`) runs
    it once per sample: ``measure``, then the compensator on the measured
    velocity, then ``servo_law``; the force is applied one sample later.
    """

    __slots__ = ("compensator", "gains", "sensors")

    def __init__(
        self, *, params: ControllerParams, mass_kg: float, force_limit_n: float, compensator: Compensator
    ) -> None:
        self.gains = ServoGains(
            kp_per_s=params.kp_per_s,
            gain_n_s_per_m=mass_kg * params.kv_rad_s,
            ti_s=params.ti_s,
            sample_s=params.sample_s,
            force_limit_n=force_limit_n,
        )
        lo, hi = -(2 ** (params.adc_bits - 1)), 2 ** (params.adc_bits - 1) - 1
        self.sensors = Sensors(
            position_resolution_m=params.position_resolution_m,
            velocity_resolution_m_s=params.velocity_resolution_m_s,
            code_lo=lo,
            code_hi=hi,
            enabled=params.quantize,
        )
        self.compensator = compensator
