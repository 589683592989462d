"""No compensation: u_c = 0."""

from __future__ import annotations

from dataclasses import dataclass

from xytable.core.law import CompensatorLaw, Words


@dataclass(frozen=True)
class NoParams:
    """This law has no parameters."""


def no_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: nothing."""
    return 0.0


NONE = CompensatorLaw(name="none", kernel=no_compensation, params=NoParams(), doc="no compensation", reads=())
