"""A model of the sampled servo loop, run on the reference: the velocity the axis will have and the force it
will take, for the compensators that predict (feedforward) or must tell inertia from friction (learners).

The same cascade as :mod:`xytable.control.servo` and
:mod:`xytable.analysis.stability` (P position, PI velocity with the velocity
feedforward and the encoder filter, one sample of hold delay) on a
frictionless axis, without converters or the amplifier limit:

    vm = (1 - a) vm + a v,  e = Kp (x_ref - x) + kff v_ref - vm,  I += T e
    u/M = Kv (e + I / Ti),  v1 = v + T u_prev/M,  x += T v1     (the axis' mass cancels)

:func:`advance` returns the velocity over the interval this sample's command
will act on, (v1 + v2) / 2 with v2 = v1 + T u/M, and keeps u/M, so that
:func:`inertial_force` gives M u/M: the force the frictionless loop commands,
which is the inertial part of the real loop's feedback u_r.  A first-order
Kp / (s + Kp) model (the velocity loop taken as fast) lags the axis by a
phase that leaks inertia into what a learner attributes to friction.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from xytable.core.law import Block, Words
from xytable.core.validate import InputError, check_number

WORDS = Block("kp", "kv", "ti", "sample", "kff", "alpha", "mass")
KP, KV, TI, SAMPLE, KFF, ALPHA, MASS = WORDS
# The model's position (m), velocity (m/s), velocity-error integral (m), last command over the mass (m/s^2),
# filtered velocity (m/s), and whether it has started (the table starts at rest on its reference).
STATE = Block("x", "v", "integral", "accel", "vm", "primed")
X, V, INTEGRAL, ACCEL, VM, PRIMED = STATE


@dataclass(frozen=True)
class LoopModel:
    """The servo loop a law predicts through (Table 1's, X's mass); by name, the run's axis'."""

    kp_per_s: float = 6.0
    kv_rad_s: float = 40.0
    ti_s: float = 0.04
    sample_s: float = 250e-6
    velocity_ff: float = 0.0  # 0..1
    velocity_filter_s: float = 0.0  # the encoder velocity filter; 0: none
    mass_kg: float = 16.916142205535994  # the servo's mass of the axis: M u/M is the inertial force

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            zero_ok = f.name in ("velocity_ff", "velocity_filter_s", "mass_kg")  # mass 0: no inertia taken out
            check_number("LoopModel", f.name, getattr(self, f.name), positive=True, allow_zero=zero_ok)
        if self.velocity_ff > 1.0:
            raise InputError(f"LoopModel.velocity_ff must be in 0..1, got {self.velocity_ff!r}")

    @classmethod
    def of_run(cls, run: Any) -> LoopModel:
        """The loop of ``run``'s axis (a :class:`~xytable.sim.laws.LawRun`)."""
        c = run.servo
        return cls(c.kp_per_s, c.kv_rad_s, c.ti_s, c.sample_s, c.velocity_ff, c.velocity_filter_s, run.mass_kg)

    def words(self) -> list[float]:
        """The words of :data:`WORDS`, in order."""
        t = self.sample_s
        alpha = 1.0 - math.exp(-t / self.velocity_filter_s) if self.velocity_filter_s > 0 else 1.0
        return WORDS.pack(
            kp=self.kp_per_s,
            kv=self.kv_rad_s,
            ti=self.ti_s,
            sample=t,
            kff=self.velocity_ff,
            alpha=alpha,
            mass=self.mass_kg,
        )


def advance(ctx: Words, q: int, m: int, x_ref: float, v_ref: float) -> float:
    """Kernel: the model (words at ``q``, state at ``m``) one sample on; the velocity over the interval this
    sample's command acts (m/s)."""
    if ctx[m + PRIMED] == 0.0:
        ctx[m + PRIMED], ctx[m + X] = 1.0, x_ref
    t, x, v = ctx[q + SAMPLE], ctx[m + X], ctx[m + V]
    vm = ctx[m + VM] + ctx[q + ALPHA] * (v - ctx[m + VM])
    e = ctx[q + KP] * (x_ref - x) + ctx[q + KFF] * v_ref - vm
    integral = ctx[m + INTEGRAL] + t * e
    accel = ctx[q + KV] * (e + integral / ctx[q + TI])
    v1 = v + t * ctx[m + ACCEL]  # the previous command acts over this sample
    ctx[m + X], ctx[m + V], ctx[m + INTEGRAL], ctx[m + ACCEL], ctx[m + VM] = x + t * v1, v1, integral, accel, vm
    return v1 + 0.5 * t * accel


def model_position(ctx: Words, m: int) -> float:
    """Kernel: where the frictionless loop has the axis at this sample (m), before :func:`advance`."""
    return ctx[m + X] if ctx[m + PRIMED] != 0.0 else 0.0


def inertial_force(ctx: Words, q: int, m: int) -> float:
    """Kernel: the force the model commanded at its last sample (N), the inertial part of that sample's u_r;
    read it before :func:`advance` moves the model on."""
    return ctx[q + MASS] * ctx[m + ACCEL]
