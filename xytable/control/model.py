"""The oracle: a friction law's slip curve evaluated at the measured velocity.

With the plant's own parameters it is the best a compensator that reads only
the measured velocity can know; with other parameters (``with_params``) it is
a model-based compensator built from a friction model that is not the
plant's.
"""

from __future__ import annotations

from typing import Any

from xytable.core.law import CompensatorLaw, Words
from xytable.core.signals import V_MEAS
from xytable.physics.karnopp import slip_force
from xytable.physics.params import FrictionParams


def model_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: F_slip(v_meas), Eqs. 4-6, with the parameters at ``ctx[p:]``."""
    return slip_force(ctx, p, ctx[sig + V_MEAS])


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name the oracle: the plant's own slip-law parameters, where its law has them; with a nominal
    friction (an identified law), that one, and no oracle."""
    if run.nominal_friction is not None:
        return law.with_params(run.nominal_friction)  # type: ignore[return-value]
    if isinstance(run.plant_friction.params, FrictionParams):
        return law.with_params(run.plant_friction.params)  # type: ignore[return-value]
    return law


MODEL = CompensatorLaw(
    name="model",
    kernel=model_compensation,
    params=FrictionParams(),
    doc="the slip law at the measured velocity (an oracle with the plant's parameters)",
    reads=("v_meas",),
    for_run=for_run,
    takes_nominal=True,
    oracle=True,
)
