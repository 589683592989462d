"""Case (b) of the paper: step pulses on both axes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from xytable.paths.base import Path, param
from xytable.paths.families import Family, StepsFamily


@dataclass(frozen=True)
class Steps(Path):
    """X to ``amplitude`` and back each period, Y the same a quarter period later.

    Together the axes trace a square (0,0) -> (A,0) -> (A,A) -> (0,A).  With
    Kp = 6/s the position loop's time constant is 167 ms, so the default half
    second between steps lets each step settle to the stick region.
    """

    name: ClassVar[str] = "steps"
    doc: ClassVar[str] = "case (b): step pulses, X then Y a quarter period later"
    camera: ClassVar[str] = "closeup"
    default_periods: ClassVar[float] = 2.0
    run_in_periods: ClassVar[float] = 0.0
    start_anywhere: ClassVar[bool] = False  # case (b) steps from rest at the origin at t = 0; an ensemble
    # varies the converters' grid only

    amplitude_m: float = param(0.010, "step height in m")
    period_s: float = param(2.0, "time between repeats in s")

    def families(self) -> tuple[Family, ...]:
        return (*super().families(), StepsFamily(interval_s=self.step_interval_s))

    @property
    def step_interval_s(self) -> float:
        """The time from one edge of an axis to its next: what the steps metrics need whole."""
        return self.period_s / 2.0

    @property
    def start_m(self) -> tuple[float, float]:
        """The table rests at the origin; the first X step comes at t = 0."""
        return (0.0, 0.0)

    def corners(self) -> np.ndarray:
        """The square the two axes' steps trace together."""
        a = self.amplitude_m
        return np.array([[0.0, 0.0], [a, 0.0], [a, a], [0.0, a]])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The velocity and acceleration of a step are 0 between edges."""
        phase_x = np.mod(t / self.period_s, 1.0)
        phase_y = np.mod(t / self.period_s - 0.25, 1.0)
        pos = np.stack([(phase_x < 0.5), (phase_y < 0.5) & (t >= 0.25 * self.period_s)], axis=1)
        zero = np.zeros((len(t), 2))
        return self.amplitude_m * pos.astype(float), zero, zero.copy()
