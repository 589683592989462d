"""The plant friction laws, by name."""

from __future__ import annotations

from xytable.core.law import FrictionLaw, Registry
from xytable.physics.karnopp import KARNOPP

FRICTION_LAWS: Registry[FrictionLaw] = Registry("friction law")
FRICTION_LAWS.add(KARNOPP)
