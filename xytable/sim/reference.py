"""A path's reference as the step reads it, sampled once and kept for the runs that follow; and its reach,
kept apart (two numbers), for the scenario's travel check."""

from __future__ import annotations

import functools

import numpy as np

from xytable.engine.layout import IN_WIDTH
from xytable.paths import Path

REFERENCE_CACHE_WORDS = 1 << 22  # references up to 32 MiB are kept for the next run of the same path


@functools.lru_cache(maxsize=8)
def _reference(path: Path, n: int, sample_s: float) -> np.ndarray:
    """The reference of ``n`` samples as the step reads it, (n, IN_WIDTH), read-only.

    Kept for the runs that follow (a sweep runs one path many times), so that a
    short compiled run is not dominated by sampling it again with the GIL held.
    """
    inputs = np.empty((n, IN_WIDTH))  # sampled into place a block at a time: no (n, 2) temporaries
    for b in range(0, n, 1 << 16):
        pos, vel, acc = path.reference(np.arange(b, min(n, b + (1 << 16))) * sample_s)
        rows = inputs[b : b + len(pos)]
        rows[:, 0:2], rows[:, 2:4], rows[:, 4:6] = pos, vel, acc
    inputs.flags.writeable = False
    return inputs


def cacheable(path: Path) -> bool:
    """Whether ``path``'s hash covers what it is: its own class a frozen dataclass (a subclass that adds
    attributes without being one inherits a hash that cannot see them), and hashable."""
    params = vars(type(path)).get("__dataclass_params__")
    if params is None or not params.frozen:
        return False
    try:
        hash(path)
    except TypeError:  # a field that cannot be hashed (a list)
        return False
    return True


def reference(path: Path, n: int, sample_s: float) -> np.ndarray:
    """The first ``n`` samples of ``path``'s reference: (n, IN_WIDTH) positions, velocities, accelerations."""
    if n * IN_WIDTH <= REFERENCE_CACHE_WORDS and cacheable(path):
        return _reference(path, n, sample_s)
    return _reference.__wrapped__(path, n, sample_s)


@functools.lru_cache(maxsize=64)
def _extent(path: Path, n: int, sample_s: float) -> tuple[float, float, float, float]:
    """The largest |x|, |y| (m) and |x''|, |y''| (m/s^2) over the first ``n`` samples, a block at a time: no
    reference is kept."""
    extent = np.zeros(4)
    for b in range(0, n, 1 << 16):
        pos, _, acc = path.reference(np.arange(b, min(n, b + (1 << 16))) * sample_s)
        extent = np.maximum(extent, np.concatenate([np.max(np.abs(pos), axis=0), np.max(np.abs(acc), axis=0)]))
    return float(extent[0]), float(extent[1]), float(extent[2]), float(extent[3])


def _extent_of(path: Path, n: int, sample_s: float) -> tuple[float, float, float, float]:
    return _extent(path, n, sample_s) if cacheable(path) else _extent.__wrapped__(path, n, sample_s)


def reach(path: Path, n: int, sample_s: float) -> tuple[float, float]:
    """The largest |x| and |y| (m) of ``path``'s first ``n`` samples, kept for the next check of the same path."""
    return _extent_of(path, n, sample_s)[:2]


def peak_acceleration(path: Path, n: int, sample_s: float) -> tuple[float, float]:
    """The largest |x''| and |y''| (m/s^2) of ``path``'s first ``n`` samples (of the same cached pass)."""
    return _extent_of(path, n, sample_s)[2:]
