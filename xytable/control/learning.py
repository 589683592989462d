"""What a learning compensator may add: a bound from the nominal friction, so that no lesson breaks the loop.

A learner that reads quantized signals can learn their chatter, and what it
then adds can grow until the amplifier saturates and the loop hunts in a
limit cycle.  Bounded by twice the nominal static friction (7.6 N with
Table 1's, 5% of the 142 N amplifier), the compensation stays a small,
bounded disturbance of a stable linear loop: it can make the path worse
only by about what friction itself does, and cannot make the loop unstable.
"""

from __future__ import annotations

from typing import Any

from xytable.physics.params import FrictionParams

BOUND_STATIC = 2.0  # what a learner may add, in nominal static frictions


def learner_bound_n(run: Any) -> float:
    """By name: the bound in N on what a learning law adds on ``run``'s axis, from its nominal friction
    (the identified one where the run has it, else Table 1's)."""
    f = run.nominal_friction if getattr(run, "nominal_friction", None) is not None else FrictionParams()
    return BOUND_STATIC * max(f.static_pos_n, f.static_neg_n)
