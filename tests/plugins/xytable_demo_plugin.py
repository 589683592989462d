"""A plugin package of laws, as a user would ship one: a compensator, a friction law, a path, a sensor model
and a velocity estimator.

The tests install it through a ``dist-info`` with entry points in ``xytable.compensators``,
``xytable.friction``, ``xytable.paths``, ``xytable.sensors`` and ``xytable.estimators``, and name its
objects by reference too
(``xytable_demo_plugin:DEMO_COULOMB``, ``.../xytable_demo_plugin.py:DEMO_COULOMB``).  Nothing in the package
knows it.
"""

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from xytable import CompensatorLaw, Estimator, FrictionLaw, Sensor, offsets
from xytable.core.signals import V_REF
from xytable.paths import Circle


@dataclass(frozen=True)
class Coulomb:
    level_n: float = 2.0


(LEVEL,) = offsets(Coulomb, "level_n")


def coulomb_on_the_reference(ctx, p, s, sig):
    """u_c = Fc sign(v_ref): Coulomb friction fed forward at the reference's direction."""
    v = ctx[sig + V_REF]
    if v > 0.0:
        return ctx[p + LEVEL]
    if v < 0.0:
        return -ctx[p + LEVEL]
    return 0.0


DEMO_COULOMB = CompensatorLaw(
    name="demo-coulomb",
    kernel=coulomb_on_the_reference,
    params=Coulomb(),
    reads=("v_ref",),
    doc="Coulomb feedforward at the reference's direction",
)


@dataclass(frozen=True)
class CoulombViscous:
    coulomb_n: float = 2.5
    viscous_n_s_per_m: float = 4.0
    band_m_s: float = 1e-4


FC, BV, BAND = offsets(CoulombViscous, "coulomb_n", "viscous_n_s_per_m", "band_m_s")


def coulomb_viscous(ctx, p, s, v, f, x, m, dt):
    """Coulomb plus viscous friction, sticking within the band (the force that stops the axis in the step)."""
    if v > ctx[p + BAND]:
        return ctx[p + FC] + ctx[p + BV] * v
    if v < -ctx[p + BAND]:
        return -ctx[p + FC] + ctx[p + BV] * v
    return max(-ctx[p + FC], min(ctx[p + FC], f + m * v / dt))


DEMO_FRICTION = FrictionLaw(
    name="demo-coulomb-viscous", kernel=coulomb_viscous, params=CoulombViscous(), levels=("coulomb_n",)
)


@dataclass(frozen=True)
class DemoCircle(Circle):
    """The circle under a plugin's name."""

    name: ClassVar[str] = "demo-circle"


# 16-bit converters on the paper's ranges: 1/16 of the 12-bit codes (15.6 um, 0.625 mm/s)
DEMO_ADC16 = Sensor(
    "demo-adc16",
    Sensor.READ_CONVERTERS,
    bits=16,
    observer_bandwidth_hz=100.0,
    dob_bandwidth_hz=12.0,
    repeats=8,
    doc="16-bit converters",
)
ALPHA = 0.05  # the share of the position's innovation a sample
BETA = ALPHA**2 / (2.0 - ALPHA)  # Benedict-Bordner's choice for that alpha


def alpha_beta(design):
    """A fixed-gain alpha-beta tracker on the position code: L_x = (alpha, beta / T), no velocity gains."""
    return np.array([ALPHA, BETA / design.sample_s]), np.zeros(2)


DEMO_ALPHA_BETA = Estimator("demo-alpha-beta", alpha_beta, doc="an alpha-beta tracker")


def wrong_gains(design):
    return np.zeros(5), np.zeros(5)


WRONG_GAINS = Estimator("wrong", wrong_gains)


def raising_gains(design):
    return 1 / 0


RAISING_GAINS = Estimator("raising", raising_gains)
NOT_A_LAW = 42
