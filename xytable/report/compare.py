"""``xytable compare``: compensators side by side on one path, each against ``none`` and a reference.

Every compensator runs as an ensemble of seeded repeats that differ only in
what a real test cannot control (:func:`xytable.batch.variants`: where on the
path it starts, where the table sits on the converters' grids), and every row
reports the mean, its 95% interval and its ratio to ``none`` on the same seeds.

The ``frictionless`` reference is the same loop on a plant without friction.
It is a reference, not a floor: with the paper's quantized sensors friction
damps the loop's hunting, so ``none`` can lie below it.  A gap closure,
(none - c) / (none - frictionless), is given only where that gap exists
(:func:`xytable.analysis.spread.gap`); elsewhere the row shows the ratio alone.
The module reports measurements; what counts as good enough is the caller's
(``--require``, or a test).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

from xytable.analysis.metrics import deviation_per_revolution
from xytable.analysis.spread import gap, ratio, summary
from xytable.batch import repeat_specs, run_batch
from xytable.control.compensators import COMPENSATORS
from xytable.paths import Path
from xytable.paths.families import CircleFamily
from xytable.physics.frictionless import FRICTIONLESS
from xytable.physics.params import Params
from xytable.report import learners
from xytable.sim.laws import nominal_for, pair, parts
from xytable.sim.result import RunResult
from xytable.sim.run_in import SETTLE_RESIDUAL_M
from xytable.sim.scenario import Scenario

REFERENCE = "frictionless"  # the row of the same loop on a plant without friction
COLUMNS = {  # row key: metric key of the run
    "G_m": "circular_deviation_m",
    "spike_m": "max_reversal_spike_m",
    "max_contour_m": "max_contour_error_m",
    "rms_contour_m": "rms_contour_error_m",
    "settle_m": "step_settling_error_m",
}
GAPPED = {"G": "G_m", "spike": "spike_m", "settle": "settle_m", "contour": "max_contour_m"}  # ratios and closures
RESOLUTION_M = SETTLE_RESIDUAL_M  # none's metric must exceed this for a ratio to it: what the run-in leaves


def scenario(
    path: str | Path = "circle", *, sensors: str = "paper", repeats: int | None = None, **names: Any
) -> Scenario:
    """What every row of a comparison shares, as a Scenario of :meth:`Scenario.from_names`'s keywords, with the
    servo's ``sensors`` and ``repeats`` (None: the sensor model's ``repeats``, 8 for the paper's chaotic
    quantized loop)."""
    params = names.pop("params", None) or Params()
    params = params.with_changes(controller={"sensors": sensors})
    if params.controller_y is not None:
        params = params.with_changes(controller_y={"sensors": sensors})
    n = params.controller.sensor.repeats if repeats is None else repeats
    return Scenario.from_names(path, params=params, repeats=n, **names)


def is_oracle(compensator: str, nominal: Any = None) -> bool:
    """A compensator that knows the plant's own friction (``model``), unless it was given a nominal law."""
    return nominal is None and any(COMPENSATORS.get(p).oracle for p in parts(compensator) if p in COMPENSATORS)


def specs(compensators: Sequence[str], s: Scenario, nominal_friction: Any = None) -> list[Scenario]:
    """One scenario per compensator, then the reference: ``none`` on the frictionless plant."""
    out = [
        dataclasses.replace(s, compensator=(c, c), nominal_friction=nominal_for(c, nominal_friction))
        for c in compensators
    ]
    out.append(
        dataclasses.replace(
            s,
            compensator=("none", "none"),
            friction=(FRICTIONLESS, FRICTIONLESS),
            variation=None,
            nominal_friction=None,
            model_params="plant",
        )
    )
    return out


def _values(results: Sequence[RunResult], metric: str) -> list[float] | None:
    values = [r.metrics.get(metric) for r in results]
    return None if any(v is None for v in values) else [float(v) for v in values]  # type: ignore[arg-type]


def row_of(name: str, results: Sequence[RunResult], none: Sequence[RunResult], nominal: Any = None) -> dict:
    """A compensator's ensemble: each metric's mean, spread and interval, and its ratio to none's."""
    row: dict[str, Any] = {
        "compensator": name,
        "oracle": is_oracle(name, nominal_for(name, nominal)),
        "repeats": len(results),
    }
    for key, metric in COLUMNS.items():
        values = _values(results, metric)
        s = None if values is None else summary(values)
        row[key] = None if s is None else s["mean"]
        for part in ("std", "lo", "hi"):
            row[f"{key}_{part}"] = None if s is None else s[part]
    for short, key in GAPPED.items():
        mine, base = _values(results, COLUMNS[key]), _values(none, COLUMNS[key])
        r = (
            ratio(mine, base, least=RESOLUTION_M)
            if mine is not None and base is not None
            else {"value": None, "lo": None, "hi": None}
        )
        row[f"{short}_ratio"], row[f"{short}_ratio_lo"], row[f"{short}_ratio_hi"] = r["value"], r["lo"], r["hi"]
    row["learns"] = learns(name)
    if results[0].path.family(CircleFamily) is not None:
        curves = [
            deviation_per_revolution(r.trace.t_s, r.trace.pos_m, period_s=r.path.period_s, from_s=r.run_in.s)
            for r in results
        ]
        n = min(len(c) for c in curves)
        row["G_per_revolution_m"] = [float(v) for v in np.mean([c[:n] for c in curves], axis=0)] if n else []
        row.update(learners.trend(curves))
    if row["learns"]:
        row["learned"] = learners.learned(results)
    return row


def compare(
    compensators: Sequence[str],
    setting: Scenario,
    *,
    nominal_friction: Any = None,
    workers: int | None = None,
    max_runs: int | None = None,
) -> dict[str, Any]:
    """Each compensator's and the reference's ensemble of ``setting.repeats`` (:func:`scenario` makes one), with
    ratios to none and, where a gap exists, closures.  ``nominal_friction`` is what the compensators that take a
    nominal law believe (the others run without it)."""
    names = list(compensators) if "none" in compensators else ["none", *compensators]
    n = setting.repeats
    runs = [v for spec in specs(names, setting, nominal_friction) for v in repeat_specs(spec)]
    results = run_batch(runs, workers=workers, max_runs=max_runs)
    groups = {name: results[i * n : (i + 1) * n] for i, name in enumerate([*names, REFERENCE])}
    rows = [row_of(c, groups[c], groups["none"], nominal_friction) for c in groups]
    by = {r["compensator"]: r for r in rows}
    gaps = {}
    for short, key in GAPPED.items():
        none, ref = _values(groups["none"], COLUMNS[key]), _values(groups[REFERENCE], COLUMNS[key])
        if none is None or ref is None:
            continue
        gaps[short] = g = gap(summary(none), summary(ref))
        for r in rows:
            r[f"closure_{short}"] = (by["none"][key] - r[key]) / g["size"] if g["exists"] else None
    first = results[0]
    varied = (
        "start phase on the path, and each axis' grid offset"
        if first.path.start_anywhere
        else ("each axis' grid offset (this path starts where it is defined to)")
    )
    return {
        "setting": {
            "path": setting.path.describe(),
            "sensors": setting.params.controller.sensors,
            "friction": first.friction,
            "variation": None if setting.variation is None else dataclasses.asdict(setting.variation),
            "duration_s": first.duration_s,
            "run_in": first.run_in.describe(),
            "repeats": n,
            "seed": setting.seed,
            "varied": varied if n > 1 else "nothing (one run)",
            "nominal_friction": None
            if nominal_friction is None
            else [dataclasses.asdict(p) for p in pair(nominal_friction)],
        },
        "rows": rows,
        "gaps": gaps,
        "_results": {name: group[0] for name, group in groups.items()},  # the first repeat: the figures' runs
        "_ensembles": groups,
    }


def _um(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e6:.1f}"


def _um_ci(r: dict[str, Any], key: str) -> str:
    if r[key] is None:
        return "-"
    return _um(r[key]) if r[f"{key}_hi"] is None else f"{_um(r[key])} ± {(r[f'{key}_hi'] - r[key]) * 1e6:.1f}"


def _r(value: float) -> str:
    return f"{value:.2f}" if abs(value) >= 0.1 else f"{value:.3f}"  # a cut to 0.4% is not "0.00"


def _ratio(r: dict[str, Any], short: str) -> str:
    v, lo, hi = r[f"{short}_ratio"], r[f"{short}_ratio_lo"], r[f"{short}_ratio_hi"]
    if v is None:
        return "-"
    return _r(v) if lo is None else f"{_r(v)} ({_r(lo)}–{_r(hi)})"


def _closure(doc: dict[str, Any], r: dict[str, Any], short: str) -> str:
    if short not in doc["gaps"]:
        return "-"
    value = r.get(f"closure_{short}")
    return "no gap" if value is None else f"{value:.0%}"


def markdown(doc: dict[str, Any]) -> str:
    """The table: means (± the 95% half-interval over repeats), ratios to none (95% interval), closures.

    Ratios and closures are shown for G, the spike and the settling error where the path has them, and for
    the contour error on a path that has none of those (a square, an eight); compare.json has them all."""
    shorts = [s for s in GAPPED if s != "contour" and any(r[GAPPED[s]] is not None for r in doc["rows"])]
    shorts = shorts or ["contour"]
    head = ["compensator"] + [f"{s} [µm]" for s in shorts if s != "contour"] + ["max contour [µm]"]
    head += [f"{s}/none" for s in shorts] + [f"closure {s}" for s in shorts]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in doc["rows"]:
        name = f"{r['compensator']} (oracle)" if r["oracle"] else r["compensator"]
        if r["compensator"] == REFERENCE:
            name = f"{REFERENCE} (reference)"
        cells = [_um_ci(r, GAPPED[s]) for s in shorts if s != "contour"] + [_um_ci(r, "max_contour_m")]
        cells += [_ratio(r, s) for s in shorts] + [_closure(doc, r, s) for s in shorts]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    s = doc["setting"]
    lines.append("")
    lines.append(
        f"{s['repeats']} repeat(s) per row (seed {s['seed']}; varied: {s['varied']}); metrics after a "
        f"{s['run_in']['s']:.3g} s run-in."
    )
    for short, g in doc["gaps"].items():
        if short not in shorts:
            continue
        lines.append(
            f"gap in {short}: none - {REFERENCE} = {_um(g['size'])} µm (least {_um(g['least'])} µm): "
            f"{'a gap' if g['exists'] else 'no gap'}, {g['why']}"
        )
    return "\n".join(lines) + "\n"


def learning_lines(doc: dict[str, Any]) -> list[str]:
    """G per revolution of each learning compensator, first and last, against the offline network if run; its G
    over the last revolutions and their trend, and what it learned (:func:`learners.lines`)."""
    by = {r["compensator"]: r for r in doc["rows"]}
    out = []
    for name, r in by.items():
        curve = r.get("G_per_revolution_m") or []
        if curve and learns(name):
            offline = f"; nn {by['nn']['G_m'] * 1e6:.1f} µm" if "nn" in by and by["nn"]["G_m"] is not None else ""
            out.append(
                f"{name}: G per revolution after the run-in {curve[0] * 1e6:.1f} µm in the first, "
                f"{curve[-1] * 1e6:.1f} µm in revolution {len(curve)}{offline}"
            )
        if learns(name):
            out += learners.lines(r)
    return out


def learns(compensator: str) -> bool:
    """Whether a compensator by name (a sum too) has a part that learns during the run."""
    return any(COMPENSATORS.get(p).learns for p in parts(compensator) if p in COMPENSATORS)


def public(doc: dict[str, Any]) -> dict[str, Any]:
    """The document without the runs themselves, for JSON."""
    return {k: v for k, v in doc.items() if not k.startswith("_")}
