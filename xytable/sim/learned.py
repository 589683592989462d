"""What a run's learning compensators learned: at its end, and once per period of its path.

Each law says what it learns by name (:attr:`CompensatorLaw.reports
<xytable.core.law.CompensatorLaw>`), as functions of its state words.  The
end values come from the state the run left; the samples per period from
the same run advanced one period at a time (:class:`~xytable.engine.stepwise.Stepper`,
whose trace is the whole run's bit for bit), reading the state words at each
boundary.  A run whose laws report nothing runs as it always did.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from xytable.paths import Path

if TYPE_CHECKING:
    from xytable.engine.context import Setup
    from xytable.engine.plants import Plant

AXES = ("x", "y")
Learned = dict[str, dict[str, float | None]]  # name -> axis -> value
PREFIX = "learned_"  # trace.npz's arrays of the samples per period: learned_t_s, learned_<name>


def at_end(laws: Any, states: Any) -> Learned:
    """Each learned quantity by name, per axis (``{"theta": {"x": .., "y": ..}}``); None on an axis whose law
    does not report it; {} where neither does."""
    if laws is None or states is None:
        return {}
    per_axis: list[dict[str, float]] = [
        law.learned(state) if law is not None else {} for law, state in zip(laws, states, strict=True)
    ]
    names = list(dict.fromkeys(name for values in per_axis for name in values))
    return {name: {a: values.get(name) for a, values in zip(AXES, per_axis, strict=True)} for name in names}


def reports(laws: Any) -> bool:
    return any(law is not None and law.reports is not None for law in laws)


def period_samples(path: Path, sample_s: float) -> float | None:
    """The path's period in samples, or None for a path without one."""
    try:
        period = float(path.period_s)
    except (AttributeError, NotImplementedError, TypeError, ValueError):
        return None
    return period / sample_s if math.isfinite(period) and period > 0.0 else None


def run(plant: Plant, setup: Setup, path: Path, sample_s: float) -> dict[str, np.ndarray] | None:
    """Run ``setup`` on ``plant`` from ``path``'s start; for laws that report, sample what they learned at each
    whole period, as ``{"t_s": (k,), name: (k, 2)}`` (NaN on an axis whose law does not report the name).
    None, and the plain run, where nothing reports, the path has no period, or MuJoCo takes several steps
    per sample (a step-wise run needs one)."""
    from xytable.engine.plants import MujocoPlant, recover_native_friction  # MuJoCo: for a run, not a result
    from xytable.engine.stepwise import Stepper

    laws = [a.compensator for a in setup.axes]
    period = period_samples(path, sample_s)
    if not reports(laws) or period is None or plant.substeps != 1:
        plant.run(setup, path.start_m)
        return None
    stepper = Stepper(plant, setup, path.start_m)
    plant.engine_used = stepper.engine
    rows: list[int] = []
    values: list[Learned] = []
    try:
        while (boundary := round((len(rows) + 1) * period)) <= setup.n_samples:
            stepper.advance(boundary - stepper.samples_done)
            rows.append(boundary)
            values.append(at_end(laws, (setup.compensator_state(0), setup.compensator_state(1))))
        stepper.advance(stepper.remaining)
    finally:  # an error or a Ctrl-C between periods: the run is over, its plant free again
        stepper.close()
    if isinstance(plant, MujocoPlant):
        recover_native_friction(setup, plant.substeps)
    return _arrays(rows, values, sample_s)


def _arrays(rows: list[int], values: list[Learned], sample_s: float) -> dict[str, np.ndarray]:
    names = list(dict.fromkeys(name for v in values for name in v))
    out = {"t_s": np.asarray(rows, dtype=float) * sample_s}
    for name in names:
        out[name] = np.array([[_nan(v.get(name, {}).get(a)) for a in AXES] for v in values], dtype=float).reshape(-1, 2)
    return out


def _nan(value: float | None) -> float:
    return math.nan if value is None else value


def npz_arrays(samples: dict[str, np.ndarray] | None) -> dict[str, np.ndarray]:
    """The samples as trace.npz holds them: ``learned_t_s`` and ``learned_<name>``; {} for none."""
    return {} if not samples else {PREFIX + name: a for name, a in samples.items()}
