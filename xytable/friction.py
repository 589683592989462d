"""Karnopp stick-slip friction with the Stribeck slip law, Eqs. 2-6.

Sign convention: the friction force F opposes motion, so an axis obeys
``M dv/dt = f_applied - F``.  F_slip(v) > 0 for v > 0.

Eq. 6b is written with signed parameters (Fs- < 0, dF- < 0, x_cr- < 0); this
module takes magnitudes, so for v < 0

    F_d-(v) = -Fs- + dF- (1 - exp(-|v|/x_cr-)) + B- v.

Scalar functions on Python floats: they run inside the 250 us loop, where
numpy's per-call overhead would dominate.
"""

from __future__ import annotations

import math

import numpy as np

from xytable.params import FrictionParams


def slip_force(v: float, p: FrictionParams) -> float:
    """Slip friction F_slip(v) in N, Eqs. 4-6.  F_slip(0) = 0 by Eq. 5."""
    if v > 0.0:
        return p.static_pos_n - p.drop_pos_n * (1.0 - math.exp(-v / p.stribeck_pos_m_s)) + p.viscous_pos_n_s_per_m * v
    if v < 0.0:
        return -p.static_neg_n + p.drop_neg_n * (1.0 - math.exp(v / p.stribeck_neg_m_s)) + p.viscous_neg_n_s_per_m * v
    return 0.0


def slip_force_array(v: np.ndarray, p: FrictionParams) -> np.ndarray:
    """Vectorised :func:`slip_force` for offline use (training, plots); any shape."""
    v = np.asarray(v, dtype=float)
    pos = p.static_pos_n - p.drop_pos_n * (1.0 - np.exp(-np.abs(v) / p.stribeck_pos_m_s)) + p.viscous_pos_n_s_per_m * v
    neg = -p.static_neg_n + p.drop_neg_n * (1.0 - np.exp(-np.abs(v) / p.stribeck_neg_m_s)) + p.viscous_neg_n_s_per_m * v
    return np.where(v > 0.0, pos, np.where(v < 0.0, neg, 0.0))


def karnopp_force(v: float, f_applied: float, mass_kg: float, dt_s: float, p: FrictionParams) -> float:
    """Friction force (N) acting over the next step of length ``dt_s``, Eqs. 2-3.

    Outside the band |v| <= alpha the slip law applies.  Inside it the axis
    sticks: Eq. 3's F_stick = clip(f_applied) is extended by the momentum term
    ``mass * v / dt``, the force that brings the axis exactly to rest within
    this step.  Without it a velocity inside the band would persist and the
    axis would creep at up to alpha = 1 mm/s; with it an axis at rest under
    |f_applied| < Fs stays at rest to the last bit.  The force is limited to
    the static levels, so a larger applied force breaks the axis away.
    """
    if v > p.alpha_m_s or v < -p.alpha_m_s:
        return slip_force(v, p)
    f = f_applied + mass_kg * v / dt_s
    if f > p.static_pos_n:
        return p.static_pos_n
    if f < -p.static_neg_n:
        return -p.static_neg_n
    return f


def slip_bound(p: FrictionParams, margin: float = 1e-9) -> tuple[float, float]:
    """Constants (F0, B1) of the linear bound of Eq. 9: |F_slip(v)| <= F0 + B1 |v|."""
    f0 = max(p.static_pos_n, p.static_neg_n)
    b1 = max(p.viscous_pos_n_s_per_m, p.viscous_neg_n_s_per_m) + margin
    return f0, b1
