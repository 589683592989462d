"""The diamond of the NAS 979 test piece: the square turned 45 degrees."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from xytable.paths.square import Square


@dataclass(frozen=True)
class Diamond(Square):
    """The square turned 45 degrees about the origin, counter-clockwise from its vertex on +X.

    Both axes move at feed / sqrt(2) along every edge; at each vertex one axis
    reverses while the other keeps going, as on a circle but abruptly.
    """

    name: ClassVar[str] = "diamond"
    doc: ClassVar[str] = "NAS 979 diamond: the square turned 45 degrees, one axis reverses at each vertex"

    def vertices(self) -> np.ndarray:
        d = self.side_m / math.sqrt(2.0)  # centre to vertex
        return np.array([[d, 0.0], [0.0, d], [-d, 0.0], [0.0, -d]])
