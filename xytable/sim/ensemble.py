"""What the seeded repeats of an ensemble vary: what a real test of the table cannot control.

Two things: where on its path the run starts (``start_phase``, a fraction of
a period), and where the table's zero sits on each axis' position grid
(``grid_offset``, a fraction of a code).  The quantized loop is chaotic, so
its numbers move with both; N seeded repeats give their spread
(:mod:`xytable.analysis.spread`), and every run of a comparison meets the
same draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.physics.params import Params

MAX_REPEATS = 1000  # an ensemble larger than this is a typo, not a measurement
Variant = tuple[float, tuple[float, float]]  # start phase, (X, Y) grid offsets


def check_repeats(repeats: Any) -> int:
    """An ensemble size: a whole number in 1..:data:`MAX_REPEATS`, named in the refusal."""
    if isinstance(repeats, bool) or not isinstance(repeats, int) or not 1 <= repeats <= MAX_REPEATS:
        raise ValueError(f"repeats must be a whole number from 1 to {MAX_REPEATS}, got {repeats!r}")
    return repeats


def variants(repeats: int, seed: int = 0) -> list[Variant | None]:
    """What each repeat varies: one repeat is the scenario as given (None); more are drawn uniformly from
    ``seed``, so an ensemble is reproducible."""
    check_repeats(repeats)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
    if repeats == 1:
        return [None]
    draws = np.random.default_rng(seed).random((repeats, 3))
    return [(float(d[0]), (float(d[1]), float(d[2]))) for d in draws]


def offset_params(params: Params | None, grid_offset: tuple[float, float]) -> Params:
    """``params`` with each axis' position grid offset."""
    return (params or Params()).with_changes(
        controller={"grid_offset": grid_offset[0]}, controller_y={"grid_offset": grid_offset[1]}
    )
