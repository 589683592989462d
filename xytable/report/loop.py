"""The cascade's margins beside the simulated table's step: what ``xytable loop`` reports."""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.analysis import loop
from xytable.analysis.stability import UnstableLoopError, check_codes
from xytable.physics.params import Params
from xytable.sim.run import run

MAX_STEP_M = 0.02  # well inside the 0.1 m travel
Steps = list[tuple[np.ndarray, np.ndarray]]  # per axis: (t in s, x / x_ref)
STEP_WINDOW_S = 2.0  # X steps up at t = 0 and holds this long (half the steps path's period)


def step_size_m(params: Params) -> float:
    """Half the step whose first command reaches the amplifier's limit on either axis, so the loop stays
    linear: a step A asks u = M Kv (1 + T/Ti) Kp A at its edge.  Capped at :data:`MAX_STEP_M`."""
    largest = min(
        params.force_limit_n / (m * c.kv_rad_s * (1.0 + c.sample_s / c.ti_s) * c.kp_per_s)
        for m, c in zip(params.axis_mass_kg, params.axis_controllers, strict=True)
    )
    return min(MAX_STEP_M, 0.5 * largest)


def not_simulated(params: Params) -> str | None:
    """Why the table's step cannot be simulated with ``params``, or None: a loop that is unstable, or one that
    the run refuses because one sensor code swings its command across the amplifier's range."""
    if not all(np.max(np.abs(loop.closed_loop_poles(loop.axis_loop(params, a)))) < 1.0 for a in (0, 1)):
        return "a loop of the cascade is unstable"
    try:
        check_codes(params)
    except UnstableLoopError as exc:
        return str(exc)
    return None


def simulated_steps(params: Params) -> Steps:
    """Per axis, (t in s, x / x_ref) of its first step on the frictionless table (the steps path)."""
    step_m = step_size_m(params)
    period_s = 4 * STEP_WINDOW_S  # X steps up at 0 and Y at a quarter period: each holds a whole window
    result = run(
        "steps",
        friction="frictionless",
        params=params,
        amplitude_m=step_m,
        period_s=period_s,
        duration_s=2 * STEP_WINDOW_S,
        metrics=False,
    )
    tr = result.trace
    out = []
    for axis in (0, 1):
        start = axis * STEP_WINDOW_S
        sel = (tr.t_s >= start - 1e-12) & (tr.t_s < start + STEP_WINDOW_S - 1e-12)
        out.append((tr.t_s[sel] - start, tr.pos_m[sel, axis] / step_m))
    return out


def measured_step_info(t: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Overshoot (%) and 2% settling time (s) of a sampled unit-step response, its final value its last."""
    final = float(y[-1])
    outside = np.nonzero(np.abs(y - final) > loop.SETTLING_BAND * abs(final))[0]
    settled = 0 if len(outside) == 0 else min(outside[-1] + 1, len(t) - 1)
    return {"overshoot_pct": max(0.0, 100.0 * (float(np.max(y)) - final) / final), "settling_time_s": float(t[settled])}


def loop_report(params: Params, steps: Steps | None, why: str = "a loop of the cascade is unstable") -> dict[str, Any]:
    """:func:`xytable.analysis.loop.analyse` with each axis' simulated step figures beside the model's.

    ``steps`` is None when the table cannot be simulated (``why``): the report says so.
    """
    out = loop.analyse(params)
    for axis, name in enumerate("xy"):
        if steps is None:
            out["axes"][name]["simulated_step"] = None
            out["axes"][name]["simulated_step_note"] = f"not simulated: {why}"
            continue
        t, y = steps[axis]
        out["axes"][name]["simulated_step"] = {
            **measured_step_info(t, y),
            "step_m": step_size_m(params),
            "sensors": params.axis_controllers[0].sensors,
        }
    return out
