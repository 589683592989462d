"""Case (a) of the paper, and the ISO 230-4 circular test's path."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from xytable.paths.base import Path, param
from xytable.paths.families import CircleFamily, Family


@dataclass(frozen=True)
class Circle(Path):
    """x = R cos(wt), y = +-R sin(wt) about the origin, starting at rest at (R, 0).

    The defaults, a 100 mm radius at 0.5 Hz (feed 0.31 m/s, past the 0.2 m/s
    Stribeck velocity, and 1 m/s^2 at the reversals), keep the 1 cm/s velocity
    quantization's ripple (about q^2 / (8 a) = 12 um) well below the friction
    glitches, which decay with the position loop's 1/Kp = 167 ms, i.e. 30
    degrees of the circle, so the four reversals stay apart.
    """

    name: ClassVar[str] = "circle"
    doc: ClassVar[str] = "case (a): a circle about the origin (ISO 230-4)"
    camera: ClassVar[str] = "overview"

    radius_m: float = param(0.100, "circle radius in m")
    frequency_hz: float = param(0.5, "revolutions per second")
    clockwise: bool = param(False, "run clockwise")

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    def families(self) -> tuple[Family, ...]:
        return (*super().families(), CircleFamily(nominal_radius_m=self.radius_m, period_s=self.period_s))

    def distance_m(self, xy: np.ndarray) -> np.ndarray:
        return np.abs(np.hypot(xy[:, 0], xy[:, 1]) - self.radius_m)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * math.pi * self.frequency_hz
        s = -1.0 if self.clockwise else 1.0
        r = self.radius_m
        c, sn = np.cos(w * t), np.sin(w * t)
        pos = np.stack([r * c, s * r * sn], axis=1)
        vel = np.stack([-r * w * sn, s * r * w * c], axis=1)
        return pos, vel, -(w * w) * pos
