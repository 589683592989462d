"""LuGre friction (Canudas de Wit, Olsson, Astrom and Lischinsky, 1995) as a plant law, per axis.

With the bristle deflection z (m) as the law's state:

    dz/dt = v - sigma0 |v| z / g(v)
    F     = sigma0 z + sigma1 dz/dt + sigma2 v
    g(v)  = Fc + (Fs - Fc) exp(-(|v| / vs)^delta)

At steady sliding dz/dt = 0, so F = g(v) sign(v) + sigma2 v.  The paper's
slip law (Eqs. 4-6) is Fs - dF (1 - exp(-|v|/x_cr)) + B v = Fc + (Fs - Fc)
exp(-|v|/x_cr) + B v with Fc = Fs - dF: the same curve with delta = 1,
vs = x_cr and sigma2 = B.  The defaults are that mapping of Table 1, so
the LuGre plant and the Karnopp plant share their steady-state curve and
differ only in what happens near zero velocity.  delta = 2 is Canudas' and
MuJoCo's Gaussian form (the ``mujoco-lugre`` law).

Integration: for the velocity held over a step the bristle equation is
linear in z, dz/dt = v - a z with a = sigma0 |v| / g(v), so z is advanced by
its exact solution, z' = z_ss + (z - z_ss) exp(-a dt), z_ss = sign(v) g / sigma0.
It is exact for any a dt, so the stiff bristle (a dt up to 10 at 1e5 N/m)
needs no substeps and the steady state is exact.  The force over the step
uses z' and the step's mean rate (z' - z) / dt: the bristle spring then acts
like MuJoCo's own semi-implicit position update, and the presliding loop of
mass and bristle is stable for every sigma1 below the bound that
:func:`check_lugre_step` enforces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import exp

import numpy as np

from xytable.core.law import Fixed, FrictionLaw, Words, offsets
from xytable.core.validate import InputError, PositiveFields

DEFAULT_STIFFNESS_N_PER_M = 1.0e5


@dataclass(frozen=True)
class LuGreParams(PositiveFields):
    """LuGre parameters, symmetric in direction; forces in N, velocities in m/s."""

    static_n: float = 3.8  # Fs: Table 1's Fs+
    coulomb_n: float = 1.7  # Fc = Fs - dF = 3.8 - 2.1
    stribeck_m_s: float = 0.2  # vs: Table 1's x_cr
    stribeck_exponent: float = 1.0  # delta: 1 is the paper's exp(-|v|/x_cr), 2 the Gaussian
    # sigma0: presliding stiffness.  A linear-guide and ball-screw table shows 1e5-1e6 N/m; with 1e5 the
    # elastic presliding range Fs/sigma0 is 38 um, below the 250 um position converter's step.
    stiffness_n_per_m: float = DEFAULT_STIFFNESS_N_PER_M
    # sigma1: bristle damping.  The bristle and the axis mass form an oscillator of
    # w = sqrt(sigma0 / M): 76.9 rad/s on X (M = 16.92 kg), 81.9 rad/s on Y (14.92 kg).
    # sigma1 = 2000 N.s/m = 2 zeta sqrt(sigma0 M) gives zeta = 0.77 on X and 0.82 on Y: well damped.
    damping_n_s_per_m: float = 2000.0
    viscous_n_s_per_m: float = 0.4  # sigma2: Table 1's B

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.coulomb_n > self.static_n:
            raise InputError(
                f"LuGreParams.coulomb_n ({self.coulomb_n} N) must not exceed static_n ({self.static_n} N): Fc <= Fs"
            )
        if self.stribeck_exponent > 10:
            raise InputError(f"LuGreParams.stribeck_exponent must be in (0, 10], got {self.stribeck_exponent}")


FS, FC, VS, DELTA, SIGMA0, SIGMA1, SIGMA2 = offsets(
    LuGreParams,
    "static_n",
    "coulomb_n",
    "stribeck_m_s",
    "stribeck_exponent",
    "stiffness_n_per_m",
    "damping_n_s_per_m",
    "viscous_n_s_per_m",
)
Z = 0  # the state: bristle deflection, m


def lugre_force(ctx: Words, p: int, s: int, v: float, f_applied: float, x: float, mass_kg: float, dt_s: float) -> float:
    """Kernel: advance z over the step exactly for the velocity ``v``; return the friction over the step (N)."""
    z = ctx[s + Z]
    sigma0 = ctx[p + SIGMA0]
    speed = v if v >= 0.0 else -v
    if speed > 0.0:
        fc, delta = ctx[p + FC], ctx[p + DELTA]
        u = speed / ctx[p + VS]
        g = fc + (ctx[p + FS] - fc) * exp(-(u if delta == 1.0 else u**delta))  # the paper's delta = 1: no pow
        z_ss = g / sigma0 if v > 0.0 else -g / sigma0
        z_new = z_ss + (z - z_ss) * exp(-sigma0 * speed / g * dt_s)
    else:
        z_new = z  # at rest the bristle holds its deflection: no creep
    ctx[s + Z] = z_new
    return sigma0 * z_new + ctx[p + SIGMA1] * ((z_new - z) / dt_s) + ctx[p + SIGMA2] * v


def presliding_radius(p: LuGreParams, mass_kg: float, dt_s: float) -> float:
    """Spectral radius of the discrete presliding loop (|v| << vs: z' = z + dt v) of the axis and bristle.

    State (z, v): z' = z + dt v; v' = v - dt/M (sigma0 z' + (sigma1 + sigma2) v).
    """
    h, m = dt_s, mass_kg
    c = p.damping_n_s_per_m + p.viscous_n_s_per_m
    a = np.array([[1.0, h], [-h * p.stiffness_n_per_m / m, 1.0 - h * (p.stiffness_n_per_m * h + c) / m]])
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def check_lugre_step(p: LuGreParams, mass_kg: float, dt_s: float) -> None:
    """Refuse a bristle whose discrete presliding loop grows at this step (too much sigma1 or sigma0)."""
    radius = presliding_radius(p, mass_kg, dt_s)
    if not radius < 1.0:
        h = dt_s
        limit = (4.0 * mass_kg / h - h * p.stiffness_n_per_m) / 2.0 - p.viscous_n_s_per_m
        raise InputError(
            f"LuGre damping_n_s_per_m = {p.damping_n_s_per_m:g} N.s/m (with stiffness_n_per_m = "
            f"{p.stiffness_n_per_m:g} N/m) is unstable at a {h * 1e6:g} us step on a {mass_kg:.3g} kg axis "
            f"(spectral radius {radius:.3f}): keep damping_n_s_per_m below {max(limit, 0.0):.4g} N.s/m"
        )


def lugre_steady_state(v: np.ndarray, p: LuGreParams) -> np.ndarray:
    """g(v) sign(v) + sigma2 v, vectorised."""
    v = np.asarray(v, dtype=float)
    g = p.coulomb_n + (p.static_n - p.coulomb_n) * np.exp(-((np.abs(v) / p.stribeck_m_s) ** p.stribeck_exponent))
    return np.sign(v) * g + p.viscous_n_s_per_m * v


def bristle_damping_ratio(p: LuGreParams, mass_kg: float) -> float:
    """zeta of the presliding oscillator of the bristle and the axis: (sigma1 + sigma2) / (2 sqrt(sigma0 M))."""
    return (p.damping_n_s_per_m + p.viscous_n_s_per_m) / (2.0 * math.sqrt(p.stiffness_n_per_m * mass_kg))


LUGRE = FrictionLaw(
    name="lugre",
    kernel=lugre_force,
    params=LuGreParams(),
    doc="LuGre bristle friction with the paper's Stribeck curve (exact bristle update per step)",
    state_size=Fixed(1),
    levels=("static_n", "coulomb_n"),
    check_step=check_lugre_step,
    steady_state=lugre_steady_state,
)
