"""The plant friction laws, by name."""

from __future__ import annotations

from xytable.core.law import FrictionLaw, Registry
from xytable.physics.frictionless import FRICTIONLESS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.lugre import LUGRE
from xytable.physics.native import FRICTIONLOSS, MUJOCO_LUGRE

FRICTION_LAWS: Registry[FrictionLaw] = Registry("friction law")
for _law in (KARNOPP, LUGRE, MUJOCO_LUGRE, FRICTIONLOSS, FRICTIONLESS):
    FRICTION_LAWS.add(_law)
