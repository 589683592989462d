"""The Stribeck-curve experiment: constant-velocity plateaus, log-spaced, out and back on both axes at once.

Each plateau is a smooth rise in velocity (a raised cosine, peak acceleration
:data:`ACCEL_M_S2`), a cruise, a smooth fall and a dwell, and come back the same way at the opposite
velocity, so that every plateau starts from the same end of the stroke.  A
cruise lasts :data:`SETTLE_S` plus long enough to travel :data:`MEASURE_M`
(a 20 mm plateau holds 80 of the paper's 0.25 mm position codes), within
the stroke.  At steady sliding the applied force is the friction, which is
what :mod:`xytable.analysis.identify` fits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from xytable.core.validate import InputError
from xytable.engine.trace import Trace
from xytable.paths import make_path
from xytable.paths.base import Path, param
from xytable.physics.params import Params
from xytable.sim.result import RunResult

ACCEL_M_S2 = 5.0  # 85 N on the heavier axis, within the amplifier's 142 N with friction
SETTLE_S = 0.5  # the cruise before the measured 20 mm: the loops settle from the ramp (1/Kp = 0.17 s)
MEASURE_M = 0.020
DWELL_S = 0.2
MIN_RAMP_S = 0.02  # the slow plateaus' ramps: 80 samples, however small the change


@dataclass(frozen=True)
class Stribeck(Path):
    """Plateaus from ``v_min`` to ``v_max`` (``levels``, log-spaced), out and back over ``stroke`` about 0."""

    name: ClassVar[str] = "stribeck"
    doc: ClassVar[str] = "the Stribeck-curve experiment: constant-velocity plateaus, both directions"
    metrics: ClassVar[tuple[str, ...]] = ("tracking",)

    v_min_m_s: float = param(0.001, "slowest plateau in m/s")
    v_max_m_s: float = param(0.35, "fastest plateau in m/s (its cruise must settle within the stroke)")
    levels: int = param(12, "plateau speeds, log-spaced")
    stroke_m: float = param(0.26, "travel used, centred on 0, in m")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.v_min_m_s < self.v_max_m_s or self.levels < 2 or self.levels != int(self.levels):
            raise InputError(
                f"stribeck: need v_min < v_max and levels >= 2, got {self.v_min_m_s}, {self.v_max_m_s}, {self.levels}"
            )
        if self.v_max_m_s**2 * math.pi / (2 * ACCEL_M_S2) >= self.stroke_m:
            raise InputError(
                f"stribeck: {self.v_max_m_s} m/s needs more than the {self.stroke_m} m stroke "
                f"to reach and leave at {ACCEL_M_S2} m/s^2"
            )

    def speeds(self) -> np.ndarray:
        return np.geomspace(self.v_min_m_s, self.v_max_m_s, int(self.levels))

    def segments(self) -> list[tuple[float, float, float]]:
        """(duration s, velocity at its start, at its end) of each piece, from rest at -stroke/2.

        A change of velocity is a raised cosine of peak acceleration :data:`ACCEL_M_S2`: with no step in
        the acceleration, the PI velocity loop follows it without the transient a trapezoid's corners set
        off, so the cruise is sliding at its speed almost from its start."""
        out: list[tuple[float, float, float]] = [(DWELL_S, 0.0, 0.0)]
        for v in self.speeds():
            ramp = max(math.pi * v / (2 * ACCEL_M_S2), MIN_RAMP_S)
            cruise = min(SETTLE_S + MEASURE_M / v, (self.stroke_m - v * ramp) / v)
            for sv in (v, -v):
                out += [(ramp, 0.0, sv), (cruise, sv, sv), (ramp, sv, 0.0), (DWELL_S, 0.0, 0.0)]
        return out

    @property
    def period_s(self) -> float:
        return sum(d for d, _, _ in self.segments())

    default_periods: ClassVar[float] = 1.0
    run_in_periods: ClassVar[float] = 0.0
    start_anywhere: ClassVar[bool] = False

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact: x, v and a of each raised cosine or cruise; both axes follow the same profile."""
        seg = np.array(self.segments())
        dur, v0, v1 = seg.T
        starts = np.concatenate([[0.0], np.cumsum(dur)])
        dx = (v0 + v1) / 2 * dur  # a raised cosine covers the mean of its end velocities times its length
        x0 = -self.stroke_m / 2 + np.concatenate([[0.0], np.cumsum(dx)])
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(seg) - 1)
        tau = np.clip(t - starts[k], 0.0, dur[k])
        dv, w = v1[k] - v0[k], np.pi / dur[k]
        v = v0[k] + dv * (1 - np.cos(w * tau)) / 2
        x = x0[k] + v0[k] * tau + dv / 2 * (tau - np.sin(w * tau) / w)
        a = dv * w / 2 * np.sin(w * tau)
        after = t >= starts[-1]
        x, v, a = np.where(after, x0[-1], x), np.where(after, 0.0, v), np.where(after, 0.0, a)
        both = lambda q: np.stack([q, q], axis=1)  # noqa: E731
        return both(x), both(v), both(a)


# The identification circle (``xytable identify --experiment circle``): fast enough that the slip law's
# exponential has died out (0.70 m/s is 2.8 x_cr for x_cr = 0.25 m/s), so the viscous B is not traded
# against it, within the travel (0.14 of +-0.15 m) and the amplifier: v^2/R = (2 pi 0.8)^2 0.14 = 3.5 m/s^2,
# 60 N on X's 16.9 kg of the 142 N.  Three revolutions; every reversal also shows LuGre's presliding.
IDENTIFY_CIRCLE = {"radius_m": 0.14, "frequency_hz": 0.8}


def experiment_params(params: Params | None = None) -> Params:
    """The servo the experiment runs: ``params``' with velocity feedforward 1 (the loop follows each plateau's
    velocity from its start, as a drive's velocity mode would)."""
    p = (params or Params()).with_changes(controller={"velocity_ff": 1.0})
    return p if p.controller_y is None else p.with_changes(controller_y={"velocity_ff": 1.0})


def run_stribeck(
    path: Stribeck | None = None, *, params: Params | None = None, friction: Any = "karnopp", engine: str = "auto"
) -> RunResult:
    """The experiment on the simulated table, with :func:`experiment_params`' servo."""
    from xytable.sim.run import run  # the engines: for a run, not for the list of experiments

    path = path or Stribeck()
    p = experiment_params(params)
    duration = math.floor(path.period_s / p.controller.sample_s) * p.controller.sample_s
    return run(path, params=p, friction=friction, engine=engine, duration_s=duration, metrics=False)


@dataclass(frozen=True)
class Experiment:
    """An identification experiment on the simulated table: whether it holds constant-velocity plateaus
    (which the plateau fit reads; else it is for the loop fit alone), and how it runs on a plant."""

    name: str
    plateaus: bool
    run: Callable[[Params, Any], tuple[Path, Params, Trace]]  # (servo, friction) -> the path, the servo it ran, trace


def _stribeck(params: Params, friction: Any) -> tuple[Path, Params, Trace]:
    path = Stribeck()
    return path, experiment_params(params), run_stribeck(path, params=params, friction=friction).trace


def _circle(params: Params, friction: Any) -> tuple[Path, Params, Trace]:
    from xytable.sim.run import run

    path = make_path("circle", **IDENTIFY_CIRCLE)
    return path, params, run(path, params=params, friction=friction, metrics=False).trace


EXPERIMENTS = {e.name: e for e in (Experiment("stribeck", True, _stribeck), Experiment("circle", False, _circle))}
