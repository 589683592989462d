"""The compensators, by name: the package's, installed plugins' (entry points in ``xytable.compensators``),
and the user's by reference (``module:NAME``, ``file.py:NAME``; :mod:`xytable.core.registry`)."""

from __future__ import annotations

from xytable.control.dob import DOB
from xytable.control.feedforward import FEEDFORWARD, FEEDFORWARD_ADAPTIVE
from xytable.control.model import MODEL
from xytable.control.nn import shipped_network
from xytable.control.nn_online import NN_ONLINE
from xytable.control.none import NONE
from xytable.control.repetitive import REPETITIVE
from xytable.control.reversal_pulse import REVERSAL_PULSE, REVERSAL_PULSE_LEARN
from xytable.core.law import CompensatorLaw, Registry


def _is_compensator(obj: object) -> bool:
    return isinstance(obj, CompensatorLaw)


COMPENSATORS: Registry[CompensatorLaw] = Registry(
    "compensator",
    group="xytable.compensators",
    accepts=_is_compensator,
    arity=4,
    expected="a compensator law (xytable.CompensatorLaw)",
)
COMPENSATORS.add(NONE)
COMPENSATORS.add(MODEL)
COMPENSATORS.add(shipped_network())
COMPENSATORS.add(FEEDFORWARD)
COMPENSATORS.add(FEEDFORWARD_ADAPTIVE)
COMPENSATORS.add(DOB)
COMPENSATORS.add(NN_ONLINE)
COMPENSATORS.add(REVERSAL_PULSE)
COMPENSATORS.add(REVERSAL_PULSE_LEARN)
COMPENSATORS.add(REPETITIVE)
