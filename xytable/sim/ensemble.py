"""What the seeded repeats of an ensemble vary: what a real test of the table cannot control.

Two things: where on its path the run starts (``start_phase``, a fraction of
a period), and where the table's zero sits on each axis' position grid
(``grid_offset``, a fraction of a code).  The quantized loop is chaotic, so
its numbers move with both; N seeded repeats give their spread
(:mod:`xytable.analysis.spread`), and every run of a comparison meets the
same draws.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from xytable.core.validate import InputError, InputTypeError
from xytable.physics.params import Params

MAX_REPEATS = 1000  # an ensemble larger than this is a typo, not a measurement
Variant = tuple[float, tuple[float, float]]  # start phase, (X, Y) grid offsets


def _whole(name: str, value: Any, least: int, most: int | None = None) -> int:
    """A whole number (numpy's too) in ``least``..``most``: TypeError for another type, ValueError out of range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputTypeError(f"{name} must be a whole number, got {value!r}")
    n = int(value)
    if n < least or (most is not None and n > most):
        span = f"from {least} to {most}" if most is not None else f">= {least}"
        raise InputError(f"{name} must be a whole number {span}, got {value!r}")
    return n


def check_repeats(repeats: Any) -> int:
    """An ensemble size: a whole number in 1..:data:`MAX_REPEATS`, named in the refusal."""
    return _whole("repeats", repeats, 1, MAX_REPEATS)


def check_seed(seed: Any) -> int:
    """An ensemble's seed: a whole number >= 0."""
    return _whole("seed", seed, 0)


def variants(repeats: int, seed: int = 0) -> list[Variant | None]:
    """What each repeat varies: one repeat is the scenario as given (None); more are drawn uniformly from
    ``seed``, so an ensemble is reproducible."""
    repeats, seed = check_repeats(repeats), check_seed(seed)
    if repeats == 1:
        return [None]
    draws = np.random.default_rng(seed).random((repeats, 3))
    return [(float(d[0]), (float(d[1]), float(d[2]))) for d in draws]


def offset_params(params: Params | None, grid_offset: tuple[float, float]) -> Params:
    """``params`` with each axis' position grid offset."""
    return (params or Params()).with_changes(
        controller={"grid_offset": grid_offset[0]}, controller_y={"grid_offset": grid_offset[1]}
    )
