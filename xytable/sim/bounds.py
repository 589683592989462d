"""A run's bounds, checked before anything is allocated or run: its length, its path's period, its reach."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from xytable.core.validate import InputError, check_number
from xytable.paths import Path

MIN_SAMPLES = 4  # the metrics need a few samples; a shorter run is a typo
MAX_SAMPLES = 2_400_000  # 10 min at 250 us in memory: about 0.85 GB at the bytes a sample a run peaks at
MIN_PERIOD_SAMPLES = 20  # a path repeating faster than this is aliased by the 250 us loop
BYTES_PER_SAMPLE = 360  # measured peak of a 120 s run with metrics, per sample (xytable bench --memory)
# The API's advice for a run past max_samples; each command gives its own options instead (xytable.cli.app).
LONG_RUN_ADVICE = "stream it to disk (record_to=), or raise max_samples knowingly"


def n_samples(duration_s: Any, sample_s: float, max_samples: int | None = None, *, default: bool = False) -> int:
    """The samples of a run of ``duration_s`` (``default``: the path's own), refused before any allocation if
    out of bounds."""
    check_number("run", "duration_s", duration_s, positive=True, allow_zero=False)
    limit = MAX_SAMPLES if max_samples is None else max_samples
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < MIN_SAMPLES:
        raise InputError(f"max_samples must be an integer of at least {MIN_SAMPLES}, got {max_samples!r}")
    exact = duration_s / sample_s  # a float: 1e308 s is inf samples, not an OverflowError
    if exact > limit:
        whose = "the path's default " if default else ""
        raise InputError(
            f"{whose}duration_s {duration_s:g} s is {exact:.3g} samples of {sample_s * 1e6:g} µs, more than the "
            f"limit of {limit} ({limit * sample_s:g} s, about {limit * BYTES_PER_SAMPLE / 2**30:.1f} GiB in memory); "
            + LONG_RUN_ADVICE
        )
    if exact < MIN_SAMPLES - 0.5:
        raise InputError(f"duration_s {duration_s:g} s is under {MIN_SAMPLES} samples ({MIN_SAMPLES * sample_s:g} s)")
    return round(exact)


def _fields(path: Path) -> str:
    given = {
        k: v
        for k, v in path.describe().items()
        if isinstance(v, int | float) and not isinstance(v, bool) and (k != "start_phase" or v)
    }
    return ", ".join(f"{k} = {v:g}" for k, v in given.items())


def check_period(path: Path, sample_s: float) -> None:
    """Refuse a path that repeats too fast for the sampled loop: it would alias to something else."""
    period = path.period_s
    if not (math.isfinite(period) and period >= MIN_PERIOD_SAMPLES * sample_s):
        raise InputError(
            f"the {path.name} path repeats every {period:g} s, under {MIN_PERIOD_SAMPLES} samples "
            f"({MIN_PERIOD_SAMPLES * sample_s:g} s): the {sample_s * 1e6:g} µs loop would see an alias of it; "
            f"check {_fields(path)}"
        )


def check_travel(path: Path, inputs: np.ndarray, travel_m: float) -> None:
    """Refuse a reference (rows of x, y, ...) that leaves the travel before the run, naming the path's parameters.

    A column at a time: the same maxima, but numpy's reduction over the rows of the (n, 2) view took 0.6 ms
    of a 20000-sample run (2% of its bare mj_step time), and 40 us so."""
    check_reach(path, tuple(np.abs(inputs[:, axis]).max() for axis in (0, 1)), travel_m)


def check_reach(path: Path, reach: Sequence[float], travel_m: float) -> None:
    """Refuse a path whose largest |x| or |y| (m) is outside the travel, naming the path's parameters."""
    for axis in (0, 1):
        if not reach[axis] <= travel_m:
            raise InputError(
                f"the {path.name} reference reaches {reach[axis]:.4g} m on {'XY'[axis]}, outside the +-{travel_m:g} m "
                f"travel: check {_fields(path)}"
            )


def check_force(path: Path, acceleration: Sequence[float], mass_kg: Sequence[float], limit_n: float) -> None:
    """Refuse a path whose inertia alone, mass times the reference's peak acceleration, is past what the
    amplifier gives: no gain can follow it, and the run would only saturate and diverge."""
    for axis in (0, 1):
        need = mass_kg[axis] * acceleration[axis]
        if not need <= limit_n:
            raise InputError(
                f"the {path.name} reference accelerates at up to {acceleration[axis]:.4g} m/s^2 on {'XY'[axis]}, so "
                f"its {mass_kg[axis]:.4g} kg need {need:.4g} N, more than the amplifier's {limit_n:.4g} N before any "
                f"friction: check {_fields(path)}"
            )
