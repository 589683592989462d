"""What a path (a reference trajectory for the two axes) declares.

A path is one module: a frozen dataclass of its parameters (units in the
field names, help text in the field metadata, from which the CLI options are
generated), its sampling, its default duration and run-in, the metric
families that apply to it, and the camera that shows it best.  Positions in
m, velocities in m/s, accelerations in m/s^2, times in s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from xytable.core.validate import InputError, check_number
from xytable.paths.families import Contour, F, Family, Tracking

UNIT_SUFFIXES = ("_m_s", "_hz", "_m", "_s")  # stripped for the CLI option: radius_m -> --radius


def param(default: Any, help: str) -> Any:
    """A path parameter with its help text (for the generated CLI option)."""
    return dataclasses.field(default=default, metadata={"help": help})


def option_name(field_name: str) -> str:
    for suffix in UNIT_SUFFIXES:
        if field_name.endswith(suffix):
            return field_name[: -len(suffix)].replace("_", "-")
    return field_name.replace("_", "-")


@dataclass(frozen=True)
class Path:
    """Base of every path; subclasses are frozen dataclasses of their parameters."""

    name: ClassVar[str]
    doc: ClassVar[str]
    camera: ClassVar[str] = "top"  # a camera of models/scene.xml
    default_periods: ClassVar[float] = 3.0  # default duration, in periods
    run_in_periods: ClassVar[float] = 1.0  # the least run-in (xytable.sim.run_in derives it from the loop)
    # Whether a run may start anywhere on its period (start_phase), as an ensemble draws it: a test of the path
    # that does not fix where it starts.
    start_anywhere: ClassVar[bool] = True

    # Where on the path the run starts (the table at rest there), as a fraction of a period: what a real test
    # does not choose, so an ensemble draws it per repeat.  Keyword-only, so subclasses keep their positions.
    start_phase: float = dataclasses.field(
        default=0.0,
        kw_only=True,
        metadata={
            "help": "where on the path the run starts, as a fraction of a period, 0 <= phase < 1",
            "positive": False,
        },
    )

    def __post_init__(self) -> None:
        check_number(self.name, "start_phase", self.start_phase)
        if not 0.0 <= self.start_phase < 1.0:
            raise InputError(f"{self.name}: start_phase must be in [0, 1) of a period, got {self.start_phase!r}")
        if self.start_phase != 0.0 and not self.start_anywhere:
            raise InputError(f"{self.name}: start_phase {self.start_phase:g}: this path starts where it is defined to")
        for f in dataclasses.fields(self):
            if f.name == "start_phase":
                continue
            value = getattr(self, f.name)
            if f.type in ("bool", bool):
                if not isinstance(value, bool):
                    raise InputError(f"{self.name}: {f.name} must be true or false, got {value!r}")
                continue
            check_number(self.name, f.name, value, positive=True, allow_zero=False)

    @property
    def period_s(self) -> float:
        raise NotImplementedError

    def families(self) -> tuple[Family, ...]:
        """The metric families that measure this path's runs (:mod:`xytable.paths.families`)."""
        return (Tracking(), Contour())

    def family(self, kind: type[F]) -> F | None:
        """This path's family of ``kind``, or None if it has none."""
        return next((f for f in self.families() if isinstance(f, kind)), None)

    @property
    def metrics(self) -> tuple[str, ...]:
        """The names of its metric families."""
        return tuple(f.name for f in self.families())

    @property
    def start_m(self) -> tuple[float, float]:
        """Where the table rests at t = 0."""
        pos, _, _ = self.reference(np.zeros(1))
        return float(pos[0, 0]), float(pos[0, 1])

    @property
    def default_duration_s(self) -> float:
        return self.default_periods * self.period_s

    @property
    def run_in_s(self) -> float:
        return self.run_in_periods * self.period_s

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration, each (n, 2), at times ``t`` (n,) of the path itself."""
        raise NotImplementedError

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What a run follows at its times ``t`` (n,): the path from its ``start_phase`` on."""
        return self.sample(t + self.start_phase * self.period_s) if self.start_phase else self.sample(t)

    def corners(self) -> np.ndarray | None:
        """The commanded path as a closed polygon's vertices (m, 2), where it is one; else None."""
        return None

    def distance_m(self, xy: np.ndarray) -> np.ndarray | None:
        """The exact distance of points (n, 2) to the commanded path, where it has a closed form; else None."""
        return None

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, **dataclasses.asdict(self)}


def polygon_path(vertices: np.ndarray, feed_m_s: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A closed polygon traversed at constant feed from its first vertex: position, velocity, acceleration.

    The velocity jumps at each corner, where one direction of travel ends and
    the next starts; the acceleration is 0 between corners (the impulses at
    the corners are not representable and are left out).
    """
    closed = np.vstack([vertices, vertices[:1]])
    edges = np.diff(closed, axis=0)
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    ends = np.cumsum(lengths)
    s = np.mod(feed_m_s * np.asarray(t, dtype=float), ends[-1])
    i = np.minimum(np.searchsorted(ends, s, side="right"), len(edges) - 1)
    start = ends[i] - lengths[i]
    direction = edges[i] / lengths[i][:, None]
    pos = closed[i] + direction * (s - start)[:, None]
    return pos, feed_m_s * direction, np.zeros_like(pos)
