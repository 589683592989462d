"""A figure-eight: the 1:2 Lissajous figure."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from xytable.paths.base import Path, param


@dataclass(frozen=True)
class Eight(Path):
    """x = A sin(wt), y = (A/2) sin(2wt): both axes peak at the same speed A w.

    X reverses at the two ends, Y four times a period, at different speeds
    and accelerations, and the path crosses itself at the origin.
    """

    name: ClassVar[str] = "eight"
    doc: ClassVar[str] = "1:2 Lissajous figure-eight through the origin"

    amplitude_m: float = param(0.080, "half-width along X in m (Y: half of it)")
    frequency_hz: float = param(0.5, "figure-eights per second")

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w = 2.0 * math.pi * self.frequency_hz
        a = self.amplitude_m
        pos = np.stack([a * np.sin(w * t), 0.5 * a * np.sin(2 * w * t)], axis=1)
        vel = np.stack([a * w * np.cos(w * t), a * w * np.cos(2 * w * t)], axis=1)
        acc = np.stack([-a * w * w * np.sin(w * t), -2.0 * a * w * w * np.sin(2 * w * t)], axis=1)
        return pos, vel, acc

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz
