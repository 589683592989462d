"""The compensators, by name."""

from __future__ import annotations

from xytable.control.dob import DOB
from xytable.control.feedforward import FEEDFORWARD, FEEDFORWARD_ADAPTIVE
from xytable.control.model import MODEL
from xytable.control.nn import shipped_network
from xytable.control.none import NONE
from xytable.core.law import CompensatorLaw, Registry

COMPENSATORS: Registry[CompensatorLaw] = Registry("compensator")
COMPENSATORS.add(NONE)
COMPENSATORS.add(MODEL)
COMPENSATORS.add(shipped_network())
COMPENSATORS.add(FEEDFORWARD)
COMPENSATORS.add(FEEDFORWARD_ADAPTIVE)
COMPENSATORS.add(DOB)
