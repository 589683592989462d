"""Karnopp stick-slip friction with the Stribeck slip law, Eqs. 2-6: the paper's plant friction.

Sign convention: the friction force F opposes motion, so an axis obeys
``M dv/dt = f_applied - F``.  F_slip(v) > 0 for v > 0.

Eq. 6b is written with signed parameters (Fs- < 0, dF- < 0, x_cr- < 0); the
parameters here are magnitudes, so for v < 0

    F_d-(v) = -Fs- + dF- (1 - exp(-|v|/x_cr-)) + B- v.

The kernels read the parameters of :class:`~xytable.physics.params.FrictionParams`
from the context, word by word (see :mod:`xytable.core.law`).
"""

from __future__ import annotations

from math import exp

import numpy as np

from xytable.core.law import FrictionLaw, Words, offsets
from xytable.core.validate import InputError
from xytable.physics.params import FrictionParams

FS_POS, FS_NEG, DF_POS, DF_NEG, VS_POS, VS_NEG, B_POS, B_NEG, ALPHA = offsets(
    FrictionParams,
    "static_pos_n",
    "static_neg_n",
    "drop_pos_n",
    "drop_neg_n",
    "stribeck_pos_m_s",
    "stribeck_neg_m_s",
    "viscous_pos_n_s_per_m",
    "viscous_neg_n_s_per_m",
    "alpha_m_s",
)


def slip_force(ctx: Words, p: int, v: float) -> float:
    """Kernel: the slip friction F_slip(v) in N, Eqs. 4-6, with the parameters at ``ctx[p:]``.  F_slip(0) = 0."""
    if v > 0.0:
        return ctx[p + FS_POS] - ctx[p + DF_POS] * (1.0 - exp(-v / ctx[p + VS_POS])) + ctx[p + B_POS] * v
    if v < 0.0:
        return -ctx[p + FS_NEG] + ctx[p + DF_NEG] * (1.0 - exp(v / ctx[p + VS_NEG])) + ctx[p + B_NEG] * v
    return 0.0


def karnopp_force(
    ctx: Words, p: int, s: int, v: float, f_applied: float, x: float, mass_kg: float, dt_s: float
) -> float:
    """Kernel: the friction force (N) acting over the next step of length ``dt_s``, Eqs. 2-3.

    Outside the band |v| <= alpha the slip law applies.  Inside it the axis
    sticks: Eq. 3's F_stick = clip(f_applied) is extended by the momentum term
    ``mass * v / dt``, the force that brings the axis exactly to rest within
    this step.  Without it a velocity inside the band would persist and the
    axis would creep at up to alpha = 1 mm/s; with it an axis at rest under
    |f_applied| < Fs stays at rest to the last bit.  The force is limited to
    the static levels, so a larger applied force breaks the axis away.
    """
    alpha = ctx[p + ALPHA]
    if v > alpha or v < -alpha:
        return slip_force(ctx, p, v)
    f = f_applied + mass_kg * v / dt_s
    if f > ctx[p + FS_POS]:
        return ctx[p + FS_POS]
    if f < -ctx[p + FS_NEG]:
        return -ctx[p + FS_NEG]
    return f


def slip_force_array(v: np.ndarray, p: FrictionParams) -> np.ndarray:
    """Vectorised slip law for offline use (training, plots); any shape."""
    v = np.asarray(v, dtype=float)
    pos = p.static_pos_n - p.drop_pos_n * (1.0 - np.exp(-np.abs(v) / p.stribeck_pos_m_s)) + p.viscous_pos_n_s_per_m * v
    neg = -p.static_neg_n + p.drop_neg_n * (1.0 - np.exp(-np.abs(v) / p.stribeck_neg_m_s)) + p.viscous_neg_n_s_per_m * v
    return np.where(v > 0.0, pos, np.where(v < 0.0, neg, 0.0))


def check_karnopp_step(p: FrictionParams, mass_kg: float, dt_s: float) -> None:
    """Refuse a viscous coefficient that would reverse the axis within one step.

    The slip law is applied explicitly over the step: v' = v - dt B v / M from
    viscous friction alone, which changes the sign of v when B dt / M > 1, so
    the bound on B is M / dt (about 100 N s/m per kg at 250 us).
    """
    bound = mass_kg / dt_s
    for name in ("viscous_pos_n_s_per_m", "viscous_neg_n_s_per_m"):
        value = getattr(p, name)
        if value >= bound:
            raise InputError(
                f"karnopp {name} = {value:g} would reverse the {mass_kg:g} kg axis within one {dt_s * 1e6:g} us "
                f"step (B dt / M = {value * dt_s / mass_kg:.3g}); it must be under M / dt = {bound:.4g} N s/m"
            )


KARNOPP = FrictionLaw(
    name="karnopp",
    kernel=karnopp_force,
    params=FrictionParams(),
    doc="Karnopp stick-slip with the Stribeck slip law (Eqs. 2-6), the paper's friction",
    levels=("static_pos_n", "static_neg_n", "drop_pos_n", "drop_neg_n"),
    steady_state=slip_force_array,
    check_step=check_karnopp_step,
)
