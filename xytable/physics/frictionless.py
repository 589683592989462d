"""No friction at all: the plant of the sensors' floor, which no compensator can beat."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.law import FrictionLaw, Words


@dataclass(frozen=True)
class NoFriction:
    """This law has no parameters."""


def no_friction(ctx: Words, p: int, s: int, v: float, f_applied: float, x: float, mass_kg: float, dt_s: float) -> float:
    """Kernel: zero."""
    return 0.0


def no_force(v: Any, _p: Any) -> Any:
    """The steady-state curve: zero at every velocity."""
    return np.zeros_like(np.asarray(v, dtype=float))


FRICTIONLESS = FrictionLaw(
    name="frictionless",
    kernel=no_friction,
    params=NoFriction(),
    doc="no friction: the floor of a comparison, what the loop and its sensors do on their own",
    steady_state=no_force,
)
