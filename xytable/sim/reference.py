"""A path's reference as the step reads it, sampled once and kept for the runs that follow."""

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


def reference(path: Path, n: int, sample_s: float) -> np.ndarray:
    """The first ``n`` samples of ``path``'s reference: (n, IN_WIDTH) positions, velocities, accelerations."""
    if n * IN_WIDTH <= REFERENCE_CACHE_WORDS:
        try:
            return _reference(path, n, sample_s)
        except TypeError:  # a path of the user's own that cannot be hashed: sample it afresh
            pass
    return _reference.__wrapped__(path, n, sample_s)
