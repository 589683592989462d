"""An ensemble's numbers: the mean, its spread and a 95% interval, and ratios of paired ensembles.

A quantized servo loop is chaotic: its circular deviation moves by tens of µm
with where the run starts and where the table sits on the converters' grid.
One run is one sample of it; N seeded repeats give the mean with Student's t
interval, and a ratio of two ensembles run on the same seeds (each repeat of
one paired with the same repeat of the other) gets its interval by the delta
method, which counts their correlation.  With N = 1 there is no spread to
report, and none is made up: the interval is None.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from xytable.core.validate import InputError

CONFIDENCE = 0.95


def _t(n: int) -> float:
    """Student's t quantile for the two-sided interval of ``n`` values (scipy.special: scipy.stats is slow to
    import and is not needed for this)."""
    from scipy.special import stdtrit

    return float(stdtrit(n - 1, 0.5 + CONFIDENCE / 2))


def summary(values: Sequence[float]) -> dict[str, Any]:
    """``mean``, ``std`` (sample), ``se`` (of the mean) and the 95% interval ``lo``..``hi`` of the mean;
    ``std``, ``se``, ``lo`` and ``hi`` are None for a single value."""
    x = np.asarray(values, dtype=float)
    n = len(x)
    if n == 0:
        raise InputError("an ensemble needs at least one value")
    mean = float(np.mean(x))
    if n == 1:
        return {"n": 1, "mean": mean, "std": None, "se": None, "lo": None, "hi": None}
    std = float(np.std(x, ddof=1))
    se = std / math.sqrt(n)
    half = _t(n) * se
    return {"n": n, "mean": mean, "std": std, "se": se, "lo": mean - half, "hi": mean + half}


def ratio(num: Sequence[float], den: Sequence[float], *, least: float = 0.0) -> dict[str, Any]:
    """mean(num) / mean(den) for paired repeats, with its 95% interval (delta method); None where the
    denominator's mean is not above ``least`` (its resolution), since then the ratio says nothing."""
    a, b = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    if a.shape != b.shape or len(a) == 0:
        raise InputError(f"a ratio pairs repeats one to one, got {len(a)} and {len(b)}")
    ma, mb = float(np.mean(a)), float(np.mean(b))
    if not (mb > 0.0 and mb > least):
        return {"value": None, "lo": None, "hi": None}
    r = ma / mb
    n = len(a)
    if n == 1:
        return {"value": r, "lo": None, "hi": None}
    cov = np.cov(a, b, ddof=1)
    var = (cov[0, 0] / mb**2 - 2.0 * r * cov[0, 1] / mb**2 + r * r * cov[1, 1] / mb**2) / n
    half = _t(n) * math.sqrt(max(var, 0.0))
    return {"value": r, "lo": r - half, "hi": r + half}


def gap(none: dict[str, Any], reference: dict[str, Any], *, least_fraction: float = 0.1) -> dict[str, Any]:
    """Is there a gap between ``none`` and the ``reference`` (two :func:`summary` results) to close?

    There is where none - reference exceeds both ``least_fraction`` of the
    reference and the 95% half-interval of the difference, Student's t on the
    combined standard error of the two means (a few repeats widen it: t is
    12.7 for two).  With one run each there is no spread to test against, and
    the fraction alone decides, which the reason says.
    """
    size = none["mean"] - reference["mean"]
    n = min(none["n"], reference["n"])
    se = math.hypot(none["se"] or 0.0, reference["se"] or 0.0)
    noise = _t(n) * se if n > 1 else 0.0
    need = max(least_fraction * abs(reference["mean"]), noise)
    test = f"{least_fraction:.0%} of the reference" + (" and the 95% half-interval" if n > 1 else " (one run each)")
    if size > need:
        why = f"exceeds {test}"
    elif size <= 0.0:
        why = "none is at or below the reference: friction does not add to what the loop does without it"
    else:
        why = f"does not exceed {test}: no gap to close"
    return {"exists": size > need, "size": size, "se": se, "least": need, "why": why}
