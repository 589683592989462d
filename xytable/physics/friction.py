"""The plant friction laws, by name: the package's, installed plugins' (entry points in ``xytable.friction``),
and the user's by reference (``module:NAME``, ``file.py:NAME``; :mod:`xytable.core.registry`)."""

from __future__ import annotations

from xytable.core.law import FrictionLaw, Registry
from xytable.physics.continuous import CONTINUOUS
from xytable.physics.frictionless import FRICTIONLESS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.lugre import LUGRE
from xytable.physics.native import FRICTIONLOSS, MUJOCO_LUGRE


def _is_friction_law(obj: object) -> bool:
    return isinstance(obj, FrictionLaw)


FRICTION_LAWS: Registry[FrictionLaw] = Registry(
    "friction law",
    group="xytable.friction",
    accepts=_is_friction_law,
    arity=8,
    expected="a friction law (xytable.FrictionLaw)",
)
for _law in (KARNOPP, LUGRE, CONTINUOUS, MUJOCO_LUGRE, FRICTIONLOSS, FRICTIONLESS):
    FRICTION_LAWS.add(_law)
