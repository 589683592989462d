"""The metric families a path declares: what its runs are measured by, each with the path's numbers it needs.

A path's :meth:`~xytable.paths.base.Path.families` returns instances, so a
family's evaluation (:func:`xytable.sim.result.evaluate`) reads its own typed
fields, never a path attribute that another path may not have.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, TypeVar


@dataclass(frozen=True)
class Family:
    name: ClassVar[str]


@dataclass(frozen=True)
class Tracking(Family):
    """The tracking error against the reference, over the whole run and after the run-in."""

    name: ClassVar[str] = "tracking"


@dataclass(frozen=True)
class Contour(Family):
    """The contour error: the distance to the commanded path, where the path has one."""

    name: ClassVar[str] = "contour"


@dataclass(frozen=True)
class CircleFamily(Family):
    """ISO 230-4's circular deviation G and the reversal spikes, about a circle of this radius."""

    name: ClassVar[str] = "circle"
    nominal_radius_m: float
    period_s: float


@dataclass(frozen=True)
class StepsFamily(Family):
    """The settling error at the end of each step, whose edges are this far apart."""

    name: ClassVar[str] = "steps"
    interval_s: float


F = TypeVar("F", bound=Family)
