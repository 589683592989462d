"""Reference paths for the two axes: the paper's case (a) circle and case (b) step pulses.

Each trajectory is sampled up front into arrays, so the 250 us loop only
indexes them.  Positions in m, velocities in m/s, times in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _positive(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class Circle:
    """Case (a): x = R cos(wt), y = +-R sin(wt) about the origin, starting at rest at (R, 0).

    The defaults, a 100 mm radius at 0.5 Hz (feed 0.31 m/s, past the 0.2 m/s
    Stribeck velocity, and 1 m/s^2 at the reversals), keep the 1 cm/s velocity
    quantization's ripple (about q^2 / (8 a) = 12 um) well below the friction
    glitches, which decay with the position loop's 1/Kp = 167 ms, i.e. 30
    degrees of the circle, so the four reversals stay apart.
    """

    radius_m: float = 0.100
    frequency_hz: float = 0.5
    clockwise: bool = False
    name: str = "circle"

    def __post_init__(self) -> None:
        _positive("radius", self.radius_m)
        _positive("frequency", self.frequency_hz)

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    @property
    def centre_m(self) -> tuple[float, float]:
        return (0.0, 0.0)

    @property
    def start_m(self) -> tuple[float, float]:
        """Where the table rests at t = 0: on the circle, where the reference starts."""
        return (self.radius_m, 0.0)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity, each (n, 2), at times ``t`` (n,)."""
        w = 2.0 * math.pi * self.frequency_hz
        s = -1.0 if self.clockwise else 1.0
        r = self.radius_m
        c, sn = np.cos(w * t), np.sin(w * t)
        pos = np.stack([r * c, s * r * sn], axis=1)
        vel = np.stack([-r * w * sn, s * r * w * c], axis=1)
        return pos, vel


@dataclass(frozen=True)
class Steps:
    """Case (b): step pulses, X to ``amplitude`` and back each period, Y the same a quarter period later.

    Together the axes trace a square (0,0) -> (A,0) -> (A,A) -> (0,A).  With
    Kp = 6/s the position loop's time constant is 167 ms, so the default half
    second between steps lets each step settle to the stick region.
    """

    amplitude_m: float = 0.010
    period_s: float = 2.0
    name: str = "steps"

    def __post_init__(self) -> None:
        _positive("amplitude", self.amplitude_m)
        _positive("period", self.period_s)

    @property
    def centre_m(self) -> tuple[float, float]:
        return (0.5 * self.amplitude_m, 0.5 * self.amplitude_m)

    @property
    def start_m(self) -> tuple[float, float]:
        """The table rests at the origin; the first X step comes at t = 0."""
        return (0.0, 0.0)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity, each (n, 2), at times ``t`` (n,); the velocity of a step is 0 between edges."""
        phase_x = np.mod(t / self.period_s, 1.0)
        phase_y = np.mod(t / self.period_s - 0.25, 1.0)
        pos = np.stack([(phase_x < 0.5), (phase_y < 0.5) & (t >= 0.25 * self.period_s)], axis=1)
        return self.amplitude_m * pos.astype(float), np.zeros((len(t), 2))


Trajectory = Circle | Steps


def make_trajectory(name: str, **kwargs: float) -> Trajectory:
    """Build a trajectory by scenario name, refusing unknown names and bad values."""
    kinds = {"circle": Circle, "steps": Steps}
    if name not in kinds:
        raise ValueError(f"unknown scenario {name!r}: choose one of {', '.join(kinds)}")
    return kinds[name](**{k: v for k, v in kwargs.items() if v is not None})
