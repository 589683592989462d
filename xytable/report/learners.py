"""A comparison's learners over time: the horizon they run, their trend, and what they learned.

A learner can look good over the two settled revolutions of a path's default
run and degrade later, so ``compare`` gives learners :data:`REVOLUTIONS`
settled revolutions when no duration is given (:func:`horizon`).  Over the
last half of them (:data:`TREND_FRACTION`, at least :data:`LEAST_TREND`),
each repeat's G per revolution gives its mean and its least-squares slope;
the rows carry the ensemble's means and 95% intervals of both
(:func:`trend`).  These are measurements.  Whether a trend is flat is a
verdict, made only where the user asks for one (``--require``,
:func:`drift`): a slope whose interval excludes 0 and which, over the
revolutions it was fitted on, moves G by more than :data:`DRIFT_FRACTION` of
it, is not flat.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from xytable.analysis.spread import summary
from xytable.sim.result import RunResult
from xytable.sim.run_in import run_in
from xytable.sim.scenario import Scenario

REVOLUTIONS = 10  # the settled revolutions a learner gets by default
TREND_FRACTION = 0.5  # the trend is fitted on this last part of the settled revolutions,
LEAST_TREND = 3  # and on at least this many; fewer: no trend is measured
DRIFT_FRACTION = 0.05  # a trend moving G by more than this over its revolutions is not flat
TREND_KEYS = ("G_last_m", "G_trend_m_per_rev")


def horizon(setting: Scenario, revolutions: int = REVOLUTIONS) -> Scenario:
    """``setting`` with at least ``revolutions`` settled periods after its run-in, where its duration is the
    path's default (``duration_s`` None) and the path has a run-in; otherwise as it is."""
    if setting.duration_s is not None:
        return setting
    r = run_in(setting.path, setting.params)
    if r.s == 0.0:
        return setting
    t = setting.params.controller.sample_s
    need = math.ceil((r.s + revolutions * setting.path.period_s) / t - 1e-9) * t
    return setting if need <= setting.duration else setting.replace(**{"run.duration_s": need})


def trend(curves: Sequence[Sequence[float]]) -> dict[str, Any]:
    """G over the last revolutions and its slope per revolution, each repeat's (m and m/rev), as the ensemble's
    mean and 95% interval; None where fewer than :data:`LEAST_TREND` revolutions are there to fit."""
    n = min((len(c) for c in curves), default=0)
    last = max(LEAST_TREND, math.ceil(TREND_FRACTION * n))
    out: dict[str, Any] = {"trend_revolutions": last if n >= last else 0}
    if n < last:
        return out | {f"{k}{p}": None for k in TREND_KEYS for p in ("", "_lo", "_hi")}
    x = np.arange(last, dtype=float)
    tails = [np.asarray(c[n - last : n], dtype=float) for c in curves]
    for key, values in (("G_last_m", [t.mean() for t in tails]), ("G_trend_m_per_rev", [_slope(x, t) for t in tails])):
        s = summary(values)
        out[key], out[f"{key}_lo"], out[f"{key}_hi"] = s["mean"], s["lo"], s["hi"]
    return out


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(x, y, 1)[0])


def drift(row: dict[str, Any]) -> str | None:
    """Why a learner's trend is not flat, or None if it is (or was not measured: no circle, too few
    revolutions)."""
    slope, g, n = row.get("G_trend_m_per_rev"), row.get("G_last_m"), row.get("trend_revolutions", 0)
    if slope is None or g is None or not row.get("learns"):
        return None
    lo, hi = row["G_trend_m_per_rev_lo"], row["G_trend_m_per_rev_hi"]
    excludes_zero = lo is None or lo > 0.0 or hi < 0.0  # one run has no interval: its slope alone
    moved = abs(slope) * n
    if not (excludes_zero and moved > DRIFT_FRACTION * g):
        return None
    interval = "one run, no interval" if lo is None else f"95% {lo * 1e6:+.2f} to {hi * 1e6:+.2f}"
    return (
        f"{row['compensator']}'s G is still trending over its last {n} revolutions: {slope * 1e6:+.2f} µm/rev "
        f"({interval}), {moved * 1e6:.1f} µm over them, {moved / g:.0%} of its {g * 1e6:.1f} µm (more than "
        f"{DRIFT_FRACTION:.0%}): a bound met now may not hold later (a longer --duration shows where it goes)"
    )


def learned(results: Sequence[RunResult]) -> dict[str, dict[str, float | None]]:
    """What each repeat learned by the end, by name and axis: the ensemble's mean and 95% interval."""
    ends = [r.learned for r in results]
    out: dict[str, dict[str, float | None]] = {}
    for name in dict.fromkeys(k for e in ends for k in e):
        out[name] = {}
        for axis in ("x", "y"):
            values = [e.get(name, {}).get(axis) for e in ends]
            known = [float(v) for v in values if v is not None]
            s = summary(known) if len(known) == len(values) else None
            for part, key in (("", "mean"), ("_lo", "lo"), ("_hi", "hi")):
                out[name][axis + part] = None if s is None else s[key]
    return out


def lines(row: dict[str, Any]) -> list[str]:
    """A learner's trend and what it learned, for the table's notes."""
    out = []
    if row.get("G_last_m") is not None:
        n = row["trend_revolutions"]
        out.append(
            f"{row['compensator']}: G over its last {n} revolutions {_um(row, 'G_last_m')} µm, "
            f"trend {_um(row, 'G_trend_m_per_rev', signed=True)} µm/rev"
        )
    for name, v in (row.get("learned") or {}).items():
        axes = ", ".join(f"{a} {_num(v, a)}" for a in ("x", "y") if v[a] is not None)
        out.append(f"{row['compensator']} learned {name}: {axes}")
    return out


def _um(row: dict[str, Any], key: str, *, signed: bool = False) -> str:
    fmt = "{:+.2f}" if signed else "{:.1f}"
    value = fmt.format(row[key] * 1e6)
    lo, hi = row[f"{key}_lo"], row[f"{key}_hi"]
    return value if lo is None else f"{value} ({fmt.format(lo * 1e6)} to {fmt.format(hi * 1e6)})"


def _num(v: dict[str, float | None], axis: str) -> str:
    lo, hi = v[f"{axis}_lo"], v[f"{axis}_hi"]
    return f"{v[axis]:.4g}" if lo is None or hi is None else f"{v[axis]:.4g} ({lo:.4g} to {hi:.4g})"
