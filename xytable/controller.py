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
from typing import Protocol

from xytable.friction import slip_force
from xytable.params import ControllerParams, FrictionParams


class Quantizer:
    """Mid-tread converter with ``2**bits`` levels: codes -2**(bits-1) .. 2**(bits-1)-1, saturating."""

    def __init__(self, resolution: float, bits: int, enabled: bool = True) -> None:
        self.resolution = resolution
        self.levels = 2**bits
        self._lo = -(self.levels // 2)
        self._hi = self.levels // 2 - 1
        self.enabled = enabled

    def code(self, x: float) -> int:
        c = math.floor(x / self.resolution + 0.5)
        return self._lo if c < self._lo else self._hi if c > self._hi else c

    def __call__(self, x: float) -> float:
        if not self.enabled:
            return x
        return self.code(x) * self.resolution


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
    """One axis of the cascade.  ``update`` runs once per sample and returns the force for the next one."""

    def __init__(
        self, *, params: ControllerParams, mass_kg: float, force_limit_n: float, compensator: Compensator
    ) -> None:
        self.p = params
        self.gain_n_s_per_m = mass_kg * params.kv_rad_s
        self.force_limit_n = force_limit_n
        self.compensator = compensator
        self.q_pos = Quantizer(params.position_resolution_m, params.adc_bits, params.quantize)
        self.q_vel = Quantizer(params.velocity_resolution_m_s, params.adc_bits, params.quantize)
        self.reset()

    def reset(self) -> None:
        self.integral_m = 0.0  # integral of the velocity error
        self.x_meas = self.v_meas = self.u_r = self.u_c = self.u = 0.0
        self.compensator.reset()

    def update(self, x_ref: float, x: float, v: float) -> float:
        p = self.p
        self.x_meas = xm = self.q_pos(x)
        self.v_meas = vm = self.q_vel(v)
        ev = p.kp_per_s * (x_ref - xm) - vm
        u_r = self.gain_n_s_per_m * (ev + (self.integral_m + ev * p.sample_s) / p.ti_s)
        u_c = self.compensator(vm)
        u = u_r + u_c
        lim = self.force_limit_n
        if u > lim:
            u = lim
        elif u < -lim:
            u = -lim
        # Conditional integration: the integrator stops while the amplifier is
        # saturated in the direction it would push, so steps do not wind it up.
        if u == u_r + u_c or (u > 0.0) != (ev > 0.0):
            self.integral_m += ev * p.sample_s
        self.u_r, self.u_c, self.u = u_r, u_c, u
        return u
