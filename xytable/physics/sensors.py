"""What the servo reads: sensor models as declared records, found by name as laws are.

A :class:`Sensor` says how the kernel reads the axis (:data:`READ_TRUE`, :data:`READ_CONVERTERS`: a position
and a velocity converter, each rounding to its code and saturating at its end codes, or :data:`READ_COUNTS`:
an encoder's counts, the velocity their difference over a sample), the codes it reads in, and the defaults a
sensor decides: the velocity observer's and the disturbance observer's bandwidths, and the repeats a
comparison takes (a quantized loop is chaotic; an exact one is not).

``ControllerParams.sensors`` names one: ``paper``, ``encoder``, ``ideal``, ``module:NAME``,
``path/to/file.py:NAME`` or an installed plugin of the group ``xytable.sensors``.  A user's sensor is one
file (docs/extending.md shows a 16-bit converter); the kernel reads its codes from the run's words, so both
engines run it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

from xytable.core.registry import Registry
from xytable.core.validate import InputError


class ControllerParams(Protocol):
    """The servo's fields a sensor reads (:class:`xytable.physics.params.ControllerParams`, which imports this)."""

    @property
    def adc_bits(self) -> int: ...
    @property
    def position_resolution_m(self) -> float: ...
    @property
    def velocity_resolution_m_s(self) -> float: ...
    @property
    def encoder_counts_per_rev(self) -> int: ...
    @property
    def sample_s(self) -> float: ...


READ_TRUE, READ_CONVERTERS, READ_COUNTS = 0.0, 1.0, 2.0  # the servo kernel's reading (xytable.control.servo)
READINGS = {READ_TRUE: "the true state", READ_CONVERTERS: "converters", READ_COUNTS: "encoder counts"}
MIN_BITS, MAX_BITS = 2, 32


@dataclass(frozen=True)
class Sensor:
    """A sensor model: how the servo reads position and velocity, and what that decides.

    ``bits`` is a converter's resolution over the servo's ranges (``ControllerParams``'s
    ``position_resolution_m`` and ``velocity_resolution_m_s`` are a code at ``adc_bits``, so a 16-bit
    converter on the same ±0.512 m reads 1/16 of the 12-bit code); None: the servo's ``adc_bits``.
    ``counts_per_rev``, an encoder's counts per screw turn; None: the servo's ``encoder_counts_per_rev``.
    """

    READ_TRUE: ClassVar[float] = READ_TRUE  # the readings, at hand for a user's record: Sensor.READ_COUNTS
    READ_CONVERTERS: ClassVar[float] = READ_CONVERTERS
    READ_COUNTS: ClassVar[float] = READ_COUNTS

    name: str
    reading: float
    observer_bandwidth_hz: float  # the velocity observer's poles where the servo gives none
    dob_bandwidth_hz: float  # the disturbance observer's Q-filter where its law gives none
    repeats: int = 1  # a comparison's seeded repeats where none are given: more where the loop is chaotic
    bits: int | None = None
    counts_per_rev: int | None = None
    doc: str = ""

    def __post_init__(self) -> None:
        if self.reading not in READINGS:
            raise InputError(f"Sensor {self.name!r}: reading {self.reading!r} is none of {sorted(READINGS)}")
        for field, (lo, hi), applies in (
            ("bits", (MIN_BITS, MAX_BITS), self.reading == READ_CONVERTERS),
            ("counts_per_rev", (1, 1 << 40), self.reading == READ_COUNTS),
        ):
            value = getattr(self, field)
            if value is None:
                continue
            if not applies:
                raise InputError(
                    f"Sensor {self.name!r}: {field} does not apply to a reading of {READINGS[self.reading]}"
                )
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise InputError(f"Sensor {self.name!r}: {field} must be a whole number in {lo}..{hi}, got {value!r}")
        for name in ("observer_bandwidth_hz", "dob_bandwidth_hz"):
            if not getattr(self, name) > 0:
                raise InputError(f"Sensor {self.name!r}: {name} must be positive, got {getattr(self, name)!r}")
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise InputError(f"Sensor {self.name!r}: repeats must be a whole number from 1, got {self.repeats!r}")

    @property
    def converters(self) -> bool:
        """Whether position and velocity each have a converter of their own (the velocity a measurement)."""
        return self.reading == READ_CONVERTERS

    @property
    def counts(self) -> bool:
        """Whether the position is an encoder's count (``encoder_counts_per_rev`` and the velocity filter apply)."""
        return self.reading == READ_COUNTS

    def adc_bits(self, c: ControllerParams) -> int:
        return c.adc_bits if self.bits is None else self.bits

    def code_range(self, c: ControllerParams) -> tuple[int, int]:
        """The converters' lowest and highest code."""
        half = 2 ** (self.adc_bits(c) - 1)
        return -half, half - 1

    def _scale(self, c: ControllerParams) -> float:
        return 1.0 if self.bits is None else 2.0 ** (c.adc_bits - self.bits)

    def encoder_step_m(self, c: ControllerParams, screw_lead_m: float) -> float:
        """One count on the screw: lead / counts per turn (19 nm at 2^20 on 20 mm)."""
        return screw_lead_m / (c.encoder_counts_per_rev if self.counts_per_rev is None else self.counts_per_rev)

    def converter_codes(self, c: ControllerParams) -> tuple[float, float]:
        """The converters' position (m) and velocity (m/s) codes, whatever the reading."""
        scale = self._scale(c)
        return c.position_resolution_m * scale, c.velocity_resolution_m_s * scale

    def position_code_m(self, c: ControllerParams, screw_lead_m: float) -> float:
        """The step of the position read: the converter's code, an encoder count, or 0 for the true state."""
        if self.converters:
            return self.converter_codes(c)[0]
        return self.encoder_step_m(c, screw_lead_m) if self.counts else 0.0

    def velocity_code_m_s(self, c: ControllerParams, screw_lead_m: float) -> float:
        """The step of the velocity read: the converter's code, one count over a sample, or 0."""
        if self.converters:
            return self.converter_codes(c)[1]
        return self.position_code_m(c, screw_lead_m) / c.sample_s


SENSORS: Registry[Sensor] = Registry(
    "sensors",
    group="xytable.sensors",
    accepts=lambda obj: isinstance(obj, Sensor),
    expected="an xytable.physics.sensors.Sensor",
)
# Bandwidths: the velocity observer's above the velocity loop's 40 rad/s (6.4 Hz) by a decade and more, and,
# under the paper's 0.25 mm code, low enough that one code's jump moves the estimate by less than the 1 cm/s
# code it replaces.  The disturbance observer's: one 1 cm/s code is M dv/T = 677 N on X, so on the paper's
# converters it must average over many samples (3 Hz adds about 1 N of noise); 100 Hz elsewhere.
PAPER = SENSORS.add(
    Sensor(
        "paper",
        READ_CONVERTERS,
        observer_bandwidth_hz=25.0,
        dob_bandwidth_hz=3.0,
        repeats=8,
        doc="Table 1's 12-bit converters: position 0.25 mm and velocity 1 cm/s a code",
    )
)
ENCODER = SENSORS.add(
    Sensor(
        "encoder",
        READ_COUNTS,
        observer_bandwidth_hz=400.0,
        dob_bandwidth_hz=100.0,
        doc="a rotary encoder on the screw (2^20 counts: 19 nm on 20 mm), the velocity its difference",
    )
)
IDEAL = SENSORS.add(
    Sensor("ideal", READ_TRUE, observer_bandwidth_hz=400.0, dob_bandwidth_hz=100.0, doc="the true state")
)


def sensor(name: str) -> Sensor:
    """The sensor model by name or reference (:class:`InputError` naming the choices for an unknown one)."""
    return SENSORS.get(name)
