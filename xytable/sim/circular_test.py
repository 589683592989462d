"""The circular test's simulated passes: the table run ccw and cw, evaluated as ISO 230-4 asks."""

from __future__ import annotations

import dataclasses
import datetime
import math
from collections.abc import Callable
from typing import Any

from xytable.analysis.circular import evaluate_paths
from xytable.analysis.spread import summary
from xytable.control.nn_weights import load_weights
from xytable.core.validate import InputError
from xytable.paths import Circle
from xytable.paths.families import CircleFamily
from xytable.physics.params import Params
from xytable.sim.ensemble import offset_params, variants
from xytable.sim.result import RunResult
from xytable.sim.run import run
from xytable.sim.run_in import run_in

RUN_OUT_DEG = 45.0  # after the measured revolution, so its end is not the run's


RunAll = Callable[[list[dict[str, Any]]], list[RunResult]]  # run() keyword sets -> their results, in order


def _serially(calls: list[dict[str, Any]]) -> list[RunResult]:
    return [run(**c) for c in calls]


def pass_runs(
    *,
    compensator: str,
    radius_m: float,
    feed_m_s: float,
    params: Any = None,
    weights: Any = None,
    friction: Any = "karnopp",
    variation: Any = None,
    nominal_friction: Any = None,
    start_phase: float = 0.0,
    plant: str = "mujoco",
    **drive: Any,
) -> list[dict[str, Any]]:
    """The two passes, ccw then cw, as :func:`xytable.sim.run.run` keywords: each a feed-in arc, the measured
    revolution and a 45-degree run-out.

    The feed-in arc is the loop's run-in (:mod:`xytable.sim.run_in`): at least a
    revolution, and as long as the start-up transient takes to fade, so a fast
    circle's first revolution is not measured.  ``start_phase`` (of a revolution)
    is where both passes start, as an ensemble varies it.  ``plant`` is the table (the compliant one takes
    ``drive``, ``feedback`` and ``motor_share`` too, :func:`xytable.run`'s keys).
    """
    for name, value in (("radius_m", radius_m), ("feed_m_s", feed_m_s)):  # the API as strict as the CLI
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
            raise InputError(f"the circular test's {name} must be a finite number > 0, got {value!r}")
    period = 2 * math.pi * radius_m / feed_m_s
    out = []
    for clockwise in (False, True):
        traj = Circle(radius_m=radius_m, frequency_hz=1.0 / period, clockwise=clockwise, start_phase=start_phase)
        feed_in = run_in(traj, params or Params()).s
        out.append(
            {
                "path": traj,
                "compensator": compensator,
                "duration_s": feed_in + period * (1 + RUN_OUT_DEG / 360),
                "params": params,
                "weights": weights,
                "friction": friction,
                "variation": variation,
                "nominal_friction": nominal_friction,
                "metrics": False,
                "plant": plant,
                **drive,
            }
        )
    return out


def report_of(results: list[RunResult], *, feed_m_s: float, weights: Any = None, nominal_friction: Any = None) -> dict:
    """The ISO report of the two passes' runs (:func:`pass_runs`), each over its measured 360 degrees."""
    paths = []
    for r in results:
        feed_in = r.run_in.s
        sel = (r.trace.t_s >= feed_in) & (r.trace.t_s <= feed_in + r.path.period_s)  # the evaluated 360 degrees
        paths.append((r.trace.t_s[sel], r.trace.pos_m[sel]))
    first, p = results[0], results[0].params
    circle = first.path.family(CircleFamily)
    if circle is None:  # a run_all of the caller's own, or runs of another path: no circle to evaluate about
        raise InputError(f"the circular test evaluates circle passes, not a {first.path.name} run")
    report = evaluate_paths(
        paths, nominal_radius_m=circle.nominal_radius_m, reference_centre=(0.0, 0.0), pitch_m=p.table.screw_lead_m
    )
    compensator = first.compensator
    uses_nn = weights is not None or any(law.uses_network for law in first.compensator_laws or ())
    report["conditions"].update(
        {
            "feed_m_s": feed_m_s,
            "compensator": compensator,
            "friction": first.friction,
            "nominal_friction": None if nominal_friction is None else _nominal_record(nominal_friction),
            "sensors": p.controller.sensors,
            "plant": first.plant,
            **({"drive": first.drive_options} if first.drive_options is not None else {}),
            "weights_digest": (weights or load_weights()).digest if uses_nn else None,
            "sample_rate_hz": 1.0 / p.controller.sample_s,
            "run_in_deg": 360.0 * first.run_in.s / first.path.period_s,
            "run_in_why": first.run_in.why,
            "run_out_deg": RUN_OUT_DEG,
            "source": "simulation",
            "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        }
    )
    return report


def simulate(*, run_all: RunAll = _serially, **kw: Any) -> dict[str, Any]:
    """Run the table ccw and cw on the circle (:func:`pass_runs`' keywords) and evaluate it as ISO 230-4 asks.

    Each pass is a feed-in arc (the loop's run-in: at least a revolution), the measured revolution and a
    45-degree run-out, on the MuJoCo plant; each direction is evaluated over its measured 360 degrees about
    its least-squares centre.  :func:`simulate_repeats` is the same as an ensemble (``xytable circular-test``).

    Parameters
    ----------
    run_all : callable, optional
        ``run_all(calls) -> list of RunResult``: runs :func:`xytable.run` keyword sets, results in order;
        default one after the other here (``xytable.batch.run_batch`` runs them on all cores).
    **kw
        :func:`pass_runs`' keywords: ``compensator`` (a name), ``radius_m`` (nominal radius, m) and
        ``feed_m_s`` (feed, m/s), all required; ``params``, ``weights``, ``friction``, ``variation``,
        ``nominal_friction`` as :func:`xytable.run` takes them; ``start_phase`` (of a revolution).

    Returns
    -------
    dict
        ``ccw`` and ``cw`` (each ``centre_m``, ``fitted_radius_m``, ``circular_deviation_m`` G,
        ``radial_deviation_max_m`` and ``_min_m``, ``reversal_spikes`` with heights in m and widths in degrees
        and s, ``samples``), ``bidirectional_deviation_m``, ``mean_radial_deviation_m``, ``common_centre_m``,
        ``hysteresis_m``, ``diagnostics``, and ``conditions`` (feed, compensator, friction, sensors, sample rate,
        run-in and run-out in degrees, the date).  Keys starting with ``_`` hold the evaluated arrays.

    Raises
    ------
    InputError
        A pass :func:`xytable.run` refuses (a circle outside the travel, a bad value), or a measured circle
        whose least-squares radius is more than 25% off the nominal.
    TypeError
        ``compensator``, ``radius_m`` or ``feed_m_s`` not given.

    Examples
    --------
    >>> from xytable.sim.circular_test import simulate
    >>> report = simulate(compensator="none", radius_m=0.05, feed_m_s=0.1)   # m, m/s
    >>> report["conditions"]["run_out_deg"], report["ccw"]["samples"] > 10_000
    (45.0, True)
    >>> 0 < report["bidirectional_deviation_m"] < 1e-3                       # m
    True
    >>> 0.04 < report["ccw"]["fitted_radius_m"] < 0.05                        # m: the loop's lag draws it small
    True
    """
    results = run_all(pass_runs(**kw))
    return report_of(
        results, feed_m_s=kw["feed_m_s"], weights=kw.get("weights"), nominal_friction=kw.get("nominal_friction")
    )


def _nominal_record(nominal: Any) -> Any:
    """The friction the compensators were told, per axis, as the report's conditions record it."""
    pair = nominal if isinstance(nominal, tuple | list) else (nominal, nominal)
    return {axis: dataclasses.asdict(p) for axis, p in zip("xy", pair, strict=True)}


def _figures(report: dict[str, Any], prefix: str = "") -> dict[str, float]:
    """The report's numbers by dotted key, its test conditions left out."""
    out: dict[str, float] = {}
    for k, v in report.items():
        if k.startswith("_") or k == "conditions":
            continue
        if isinstance(v, dict):
            out |= _figures(v, f"{prefix}{k}.")
        elif isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
            out[f"{prefix}{k}"] = float(v)
    return out


def simulate_repeats(
    *, repeats: int, seed: int = 0, params: Any = None, run_all: RunAll = _serially, **kw: Any
) -> dict[str, Any]:
    """:func:`simulate` as an ensemble: the first repeat's report, with ``ensemble`` holding each figure's
    mean, spread and 95% interval over the seeded repeats (:mod:`xytable.sim.ensemble`).  ``run_all`` runs
    every pass of every repeat at once (``xytable.batch`` runs them on all cores)."""
    draws = variants(repeats, seed)
    calls = [
        pass_runs(params=params, **kw)
        if v is None
        else pass_runs(params=offset_params(params, v[1]), start_phase=v[0], **kw)
        for v in draws
    ]
    results = run_all([c for pair in calls for c in pair])
    reports = [
        report_of(
            results[2 * i : 2 * i + 2],
            feed_m_s=kw["feed_m_s"],
            weights=kw.get("weights"),
            nominal_friction=kw.get("nominal_friction"),
        )
        for i in range(len(draws))
    ]
    report = reports[0]
    if repeats > 1:
        per = [_figures(r) for r in reports]
        keys = [k for k in per[0] if all(k in p for p in per)]
        report["ensemble"] = {
            "repeats": repeats,
            "seed": seed,
            "varied": "start phase, grid offsets",
            "figures": {k: summary([p[k] for p in per]) for k in keys},
        }
    return report
