"""How long a run must go before its path metrics mean anything: the run-in, derived from the loop.

The table starts at rest while its reference starts at full feed, so the first
part of every run is the closed loop's own transient.  Its slowest pole (the
sampled cascade's largest |z|, :func:`xytable.analysis.stability.pole_radius`)
decays as |z|^k; the transient is gone, to 1e-4 of its start, after

    k = ln(1e-4) / ln|z| samples   (1.60 s with the paper's Kp = 6/s),

and at least until the transient's start, the following error the loop builds
from rest (v_max / Kp, 52 mm on the default circle), has decayed to 1 nm,
which a fast circle needs: 0.15 m at 0.8 Hz starts 126 mm behind, and 1e-4 of
that is 9 µm of circular deviation on a frictionless table (measured).  The
metrics start after the longer of those and one period (a periodic path's first
period is the run-in from rest whatever the loop).  The ISO 230-4 circular
test's feed-in arc follows the same rule.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.analysis.stability import pole_radius
from xytable.core.validate import InputError
from xytable.paths import Path
from xytable.paths.families import StepsFamily
from xytable.physics.params import Params

SETTLE_DECAY = 1e-4  # at most this much of the start-up transient is left when the metrics start,
SETTLE_RESIDUAL_M = 1e-9  # and at most this much of it in m: a thousandth of the 1 um a ballbar resolves


@dataclass(frozen=True)
class RunIn:
    """The run-in a path's metrics leave out, and why it is that long."""

    s: float  # the metrics start here
    period_s: float  # the path's period (one period is the least run-in of a periodic path)
    loop_settle_s: float  # the slowest closed-loop pole's time to decay to SETTLE_DECAY and SETTLE_RESIDUAL_M
    start_lag_m: float = 0.0  # the transient's start: the following error v_max / Kp

    @property
    def why(self) -> str:
        if self.s == 0.0:
            return "this path's metrics are per event (each step's own settling), so nothing is left out"
        ruled = "the loop's settling" if self.loop_settle_s >= self.period_s else "one period"
        return (
            f"the longer of one period ({self.period_s:.4g} s) and the slowest closed-loop pole's decay from "
            f"the {self.start_lag_m * 1e3:.3g} mm following error to {SETTLE_RESIDUAL_M * 1e9:g} nm and to "
            f"{SETTLE_DECAY:g} of it ({self.loop_settle_s:.4g} s): {ruled}"
        )

    def describe(self) -> dict[str, Any]:
        return {
            "s": self.s,
            "period_s": self.period_s,
            "loop_settle_s": self.loop_settle_s,
            "start_lag_m": self.start_lag_m,
            "decay": SETTLE_DECAY,
            "residual_m": SETTLE_RESIDUAL_M,
            "why": self.why,
        }


def loop_settle_s(params: Params, start_lag_m: float = 0.0) -> float:
    """The time the slower axis' slowest closed-loop pole takes to decay to :data:`SETTLE_DECAY`, and from
    ``start_lag_m`` to :data:`SETTLE_RESIDUAL_M`, in s."""
    worst = max(pole_radius(c, m) for c, m in zip(params.axis_controllers, params.axis_mass_kg, strict=True))
    decay = min(SETTLE_DECAY, SETTLE_RESIDUAL_M / start_lag_m) if start_lag_m > 0.0 else SETTLE_DECAY
    samples = math.log(decay) / math.log(worst) if 0.0 < worst < 1.0 else 0.0
    return samples * params.controller.sample_s


PEAK_SAMPLES = 4096  # points of a period searched for the peak speed: bounded, whatever the period


@functools.lru_cache(maxsize=64)
def _peak_speed_m_s(path: Path, sample_s: float) -> float:
    n = min(PEAK_SAMPLES, max(2, math.ceil(path.period_s / sample_s)))
    _, vel, _ = path.reference(np.linspace(0.0, path.period_s, n, endpoint=False))
    return float(np.max(np.abs(vel)))


def _on_grid(s: float, sample_s: float) -> float:
    """``s`` rounded up to the servo's sample grid, so that counting samples loses no period to rounding."""
    return math.ceil(s / sample_s - 1e-9) * sample_s


def run_in(path: Path, params: Params) -> RunIn:
    """The run-in of ``path`` under ``params``' loop, on the sample grid; 0 for paths whose metrics are per
    event (steps, logs)."""
    if path.run_in_periods == 0.0:
        return RunIn(0.0, path.period_s, loop_settle_s(params))
    try:
        speed = _peak_speed_m_s(path, params.controller.sample_s)
    except TypeError:  # a path of the user's own that cannot be hashed
        speed = _peak_speed_m_s.__wrapped__(path, params.controller.sample_s)
    lag = speed / min(c.kp_per_s for c in params.axis_controllers)
    settle = loop_settle_s(params, lag)
    return RunIn(_on_grid(max(path.run_in_s, settle), params.controller.sample_s), path.period_s, settle, lag)


def shortest_duration_s(path: Path, params: Params) -> float:
    """The shortest run that holds one whole settled period after the run-in, on the sample grid; for the
    steps, one whole interval between an axis' edges; 0 for a path measured as it goes (a log)."""
    r = run_in(path, params)
    steps = path.family(StepsFamily)
    if steps is not None:
        return _on_grid(steps.interval_s, params.controller.sample_s)
    return 0.0 if r.s == 0.0 else _on_grid(r.s + path.period_s, params.controller.sample_s)


def default_duration_s(path: Path, params: Params) -> float:
    """The path's own default, lengthened where the loop's run-in would leave fewer settled periods."""
    r = run_in(path, params)
    if r.s == 0.0:
        return path.default_duration_s
    settled = path.default_periods - path.run_in_periods
    return _on_grid(max(path.default_duration_s, r.s + settled * path.period_s), params.controller.sample_s)


def check_settles(path: Path, params: Params, duration_s: float) -> None:
    """Refuse a run with metrics too short for one whole settled period, naming the shortest that works;
    counted in samples, as the run counts them."""
    need, t = shortest_duration_s(path, params), params.controller.sample_s
    if need > 0.0 and round(duration_s / t) < round(need / t):
        r = run_in(path, params)
        if r.s > 0.0:
            what = f"they start after a {r.s:.4g} s run-in ({r.why}) and need one whole period of {path.period_s:.4g} s"
        else:
            what = f"they need one whole interval between steps, {need:.4g} s"
        raise InputError(
            f"duration {duration_s:g} s is too short for the {path.name} path's metrics: {what}; the shortest "
            f"duration that works is {math.ceil(need * 1000) / 1000:g} s"
        )
