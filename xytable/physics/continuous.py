"""Continuous friction in Simscape's terms: the Translational Friction block of the Simscape Foundation Library
(MathWorks, "Translational Friction", Simscape reference, https://mathworks.com/help/simscape/ref/translationalfriction.html).

The block's law, a function of the velocity alone (no stick state):

    F = sqrt(2e) (F_brk - F_C) exp(-(v/v_St)^2) v/v_St + F_C tanh(v/v_Coul) + f v
    v_St = sqrt(2) v_brk     (the Stribeck term peaks at v_brk: there F = F_brk + f v_brk - F_C (1 - tanh 10))
    v_Coul = v_brk / 10

with the breakaway friction F_brk (Coulomb plus Stribeck at its peak), the breakaway friction velocity v_brk,
the Coulomb friction F_C and the viscous coefficient f.  The block is symmetric: one set for both directions.

Against the paper's Karnopp law (Eqs. 2-6) it has no stick: at rest under a force below F_brk the axis creeps,
at a speed where the force balances the steep tanh (the slope at zero is ``zero_slope_n_s_per_m``), and its
Stribeck term is a Gaussian bump that rises from zero, where the paper's decays from Fs at v = 0+.  The
defaults map Table 1: F_brk = Fs, F_C = Fs - dF, f = B, and v_brk the least-squares fit of this curve to the
paper's slip law on 200 log-spaced speeds from 1 mm/s to 1 m/s (:func:`fit_breakaway_velocity`; 8.1 mm/s,
1.09 N rms and 1.93 N at most: the two shapes differ by that much on any one v_brk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import exp, sqrt, tanh

import numpy as np

from xytable.core.law import FrictionLaw, Words, offsets
from xytable.core.validate import InputError, PositiveFields
from xytable.physics.params import FrictionParams

SQRT_2E = math.sqrt(2.0 * math.e)  # makes the Stribeck term's peak F_brk - F_C
FIT_SPEEDS_M_S = (1e-3, 1.0)  # where the default's v_brk is fitted to Table 1's slip law (log-spaced)


@dataclass(frozen=True)
class ContinuousParams(PositiveFields):
    """The Translational Friction block's parameters, named as Simscape names them (forces in N)."""

    breakaway_n: float = 3.8  # F_brk: Table 1's Fs
    breakaway_velocity_m_s: float = 0.0081  # v_brk: fitted to Table 1's slip law (module docstring)
    coulomb_n: float = 1.7  # F_C: Table 1's Fs - dF
    viscous_n_s_per_m: float = 0.4  # f: Table 1's B

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.coulomb_n > self.breakaway_n:
            raise InputError(
                f"continuous coulomb_n {self.coulomb_n:g} N is above breakaway_n "
                f"{self.breakaway_n:g} N: Simscape's breakaway friction is the Coulomb friction plus "
                "the Stribeck peak"
            )

    @property
    def zero_slope_n_s_per_m(self) -> float:
        """dF/dv at v = 0: the stiffness of the law against creep, and what bounds the step."""
        v_st, v_coul = sqrt(2.0) * self.breakaway_velocity_m_s, self.breakaway_velocity_m_s / 10.0
        return SQRT_2E * (self.breakaway_n - self.coulomb_n) / v_st + self.coulomb_n / v_coul + self.viscous_n_s_per_m


FBRK, VBRK, FC, FV = offsets(
    ContinuousParams, "breakaway_n", "breakaway_velocity_m_s", "coulomb_n", "viscous_n_s_per_m"
)


def continuous_force(
    ctx: Words, p: int, s: int, v: float, f_applied: float, x: float, mass_kg: float, dt_s: float
) -> float:
    """Kernel: Simscape's Translational Friction force (N) at the velocity ``v``; F(0) = 0."""
    v_st = 1.4142135623730951 * ctx[p + VBRK]
    r = v / v_st
    stribeck = 2.331643981597124 * (ctx[p + FBRK] - ctx[p + FC]) * exp(-r * r) * r  # sqrt(2e), as a literal
    return stribeck + ctx[p + FC] * tanh(10.0 * v / ctx[p + VBRK]) + ctx[p + FV] * v


def continuous_force_array(v: np.ndarray, p: ContinuousParams) -> np.ndarray:
    """The law, vectorised (training, plots, fits); any shape."""
    v = np.asarray(v, dtype=float)
    r = v / (math.sqrt(2.0) * p.breakaway_velocity_m_s)
    return (
        SQRT_2E * (p.breakaway_n - p.coulomb_n) * np.exp(-r * r) * r
        + p.coulomb_n * np.tanh(10.0 * v / p.breakaway_velocity_m_s)
        + p.viscous_n_s_per_m * v
    )


def check_continuous_step(p: ContinuousParams, mass_kg: float, dt_s: float) -> None:
    """Refuse a law so steep at zero that the explicit step would reverse the axis: dt F'(0) / M < 1."""
    ratio = p.zero_slope_n_s_per_m * dt_s / mass_kg
    if ratio >= 1.0:
        raise InputError(
            f"continuous breakaway_velocity_m_s = {p.breakaway_velocity_m_s:g} m/s makes the law's slope at rest "
            f"{p.zero_slope_n_s_per_m:.4g} N s/m, which would reverse the {mass_kg:g} kg axis within one "
            f"{dt_s * 1e6:g} us step (dt F'(0) / M = {ratio:.3g}); raise it, or lower the Coulomb level"
        )


def fit_breakaway_velocity(
    fp: FrictionParams, direction: str = "pos", speeds_m_s: tuple[float, float] = FIT_SPEEDS_M_S
) -> dict[str, float]:
    """The block's parameters for one direction of a Karnopp law (Table 1's, or an identified one): F_brk = Fs,
    F_C = Fs - dF, f = B, and v_brk by least squares of the two slip curves on 200 log-spaced speeds; with
    the fit's rms and largest error (N), since the shapes differ."""
    from scipy.optimize import minimize_scalar  # imported here: only a fit needs it

    fs, df = getattr(fp, f"static_{direction}_n"), getattr(fp, f"drop_{direction}_n")
    x_cr, b = getattr(fp, f"stribeck_{direction}_m_s"), getattr(fp, f"viscous_{direction}_n_s_per_m")
    v = np.geomspace(*speeds_m_s, 200)
    karnopp = fs - df * (1.0 - np.exp(-v / x_cr)) + b * v
    fc = max(fs - df, 1e-12)

    def err(v_brk: float) -> np.ndarray:
        return continuous_force_array(v, ContinuousParams(fs, v_brk, fc, max(b, 1e-12))) - karnopp

    best = minimize_scalar(
        lambda vb: float(np.mean(err(vb) ** 2)), bounds=(1e-5, 10.0), method="bounded", options={"xatol": 1e-9}
    )
    e = err(best.x)
    out = {
        "breakaway_n": fs,
        "breakaway_velocity_m_s": float(best.x),
        "coulomb_n": round(fs - df, 12),
        "viscous_n_s_per_m": b,
        "fit_rms_n": float(np.sqrt(np.mean(e**2))),
        "fit_max_n": float(np.max(np.abs(e))),
        "fit_speeds_m_s": list(speeds_m_s),
    }
    if not (fs - df > 0 and b > 0):  # the block (and the continuous law) takes neither as zero
        out["note"] = "a Coulomb level or viscous coefficient of zero: the block needs both positive"
    return out


def simscape_terms(fp: FrictionParams, speeds_m_s: tuple[float, float] = FIT_SPEEDS_M_S) -> dict[str, object]:
    """A Karnopp law as the Translational Friction block's parameters, per direction (the block is symmetric:
    give it one direction's, or the two's mean where they agree), each fitted over ``speeds_m_s``."""
    return {
        "block": "Simscape Foundation Library, Translational Friction",
        "positive": fit_breakaway_velocity(fp, "pos", speeds_m_s),
        "negative": fit_breakaway_velocity(fp, "neg", speeds_m_s),
        "note": "F_brk = Fs, F_C = Fs - dF, f = B; v_brk fitted by least squares to the slip law on log-spaced "
        "speeds: the block's Gaussian Stribeck term and tanh Coulomb term differ in shape from the "
        "exponential law, by fit_rms_n",
    }


CONTINUOUS = FrictionLaw(
    name="continuous",
    kernel=continuous_force,
    params=ContinuousParams(),
    doc="Simscape's Translational Friction: tanh Coulomb, Gaussian Stribeck, viscous; no stick",
    levels=("breakaway_n", "coulomb_n"),
    steady_state=continuous_force_array,
    check_step=check_continuous_step,
)
