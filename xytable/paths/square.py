"""The square of the NAS 979 circle-diamond-square test piece, axis-aligned."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from xytable.paths.base import Path, param, polygon_path


@dataclass(frozen=True)
class Square(Path):
    """An axis-aligned square about the origin at constant feed, counter-clockwise from (-L/2, -L/2).

    Each corner is a sharp stop of one axis and a start of the other, so one
    axis meets static friction while the other is already moving.
    """

    name: ClassVar[str] = "square"
    doc: ClassVar[str] = "NAS 979 square: sharp corners, one axis stops as the other starts"

    side_m: float = param(0.100, "side length in m")
    feed_m_s: float = param(0.2, "feed along the path in m/s")

    @property
    def period_s(self) -> float:
        return 4.0 * self.side_m / self.feed_m_s

    def corners(self) -> np.ndarray:
        return self.vertices()

    def vertices(self) -> np.ndarray:
        h = 0.5 * self.side_m
        return np.array([[-h, -h], [h, -h], [h, h], [-h, h]])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return polygon_path(self.vertices(), self.feed_m_s, t)
