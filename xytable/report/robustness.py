"""How the paper's compensators hold up on plants whose friction they were not built from.

Three compensators, each built from the nominal Karnopp friction of Table 1:
``none``; the paper's network (trained offline on that slip law); and the
slip-law ``model`` with the nominal parameters (the oracle on the nominal
plant, a model everywhere else).  Each runs the default circle (G and the
largest reversal spike, ISO 230-4) and the default steps (mean settling
error) on every plant case below, as an ensemble of seeded repeats
(:func:`xytable.batch.variants`: the paper's sensors make one run one
sample of a chaotic loop); each cell is the mean with its 95% half-interval.
The table is the baseline a better compensator must beat.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis.spread import summary
from xytable.batch import repeat_specs, run_batch
from xytable.core.provenance import stamped
from xytable.core.version import __version__
from xytable.physics.karnopp import KARNOPP
from xytable.sim.scenario import Scenario


@dataclass(frozen=True)
class Case:
    """A plant: what it changes in the scenario, as dotted keys (:meth:`Scenario.replace`)."""

    name: str
    about: str
    changes: dict[str, Any] = field(default_factory=dict)


_LEVELS_Y = {n: 1.2 * getattr(KARNOPP.params, n) for n in KARNOPP.levels}  # Y's Karnopp levels 20% higher
CASES = (
    Case("karnopp", "the paper's plant: Table 1's Karnopp friction"),
    Case("lugre", "LuGre with the same steady-state curve", {"plant.friction": "lugre"}),
    Case("mujoco-lugre", "MuJoCo's dcmotor LuGre: Gaussian Stribeck curve", {"plant.friction": "mujoco-lugre"}),
    Case(
        "continuous",
        "Simscape's Translational Friction mapped from Table 1: no stick, tanh Coulomb, Gaussian Stribeck",
        {"plant.friction": "continuous"},
    ),
    Case("friction +20%", "every Karnopp level 20% higher", {"plant.scale": 1.2}),
    Case("friction -20%", "every Karnopp level 20% lower", {"plant.scale": 0.8}),
    Case(
        "drift",
        "5 min into a -20% warm-up with tau = 5 min (levels -12.6% .. -12.7%)",
        {"plant.drift_pct": -20.0, "plant.drift_tau_s": 300.0, "plant.drift_t0_s": 300.0},
    ),
    Case("ripple", "levels +-10% along the travel, one period per 20 mm screw turn", {"plant.ripple_pct": 10.0}),
    Case(
        "mismatch",
        "Y: levels +20% and Kp 6.3/s against X's 6/s (5% servo mismatch)",
        {"plant.friction_params_y": _LEVELS_Y, "controller_y.kp_per_s": 6.3},
    ),
)
COMPENSATORS = {  # the model: the nominal slip law, never the plant's own
    "none": {"compensator.name": "none"},
    "nn": {"compensator.name": "nn"},
    "model": {"compensator.name": "model", "compensator.model_params": "nominal"},
}
PATHS = ("circle", "steps")
METRICS = {  # column: (path, metric key)
    "G_um": ("circle", "circular_deviation_m"),
    "spike_um": ("circle", "max_reversal_spike_m"),
    "settle_um": ("steps", "step_settling_error_m"),
}


def specs(cases: Sequence[Case] = CASES, base: Scenario | None = None) -> list[tuple[Case, str, str, Scenario]]:
    """Each case, compensator and path as a scenario: ``base`` (default: the defaults) with their changes."""
    base = base or Scenario()
    return [
        (case, comp, path, base.replace(**{"path.name": path, **case.changes, **changes}))
        for case in cases
        for comp, changes in COMPENSATORS.items()
        for path in PATHS
    ]


DEFAULT_REPEATS = 8


def robustness(
    cases: Sequence[Case] = CASES,
    *,
    base: Scenario | None = None,
    workers: int | None = None,
    repeats: int = DEFAULT_REPEATS,
    seed: int = 0,
    max_runs: int | None = None,
) -> list[dict]:
    """One row per plant case and compensator: G, the largest reversal spike and the settling error, in um,
    each the mean over ``repeats`` seeded repeats with its 95% half-interval (``<column>_ci``; None for one)."""
    planned = specs(cases, base)
    results = run_batch(
        [v for *_, s in planned for v in repeat_specs(s, repeats, seed)], workers=workers, max_runs=max_runs
    )
    rows: dict[tuple[str, str], dict] = {}
    for i, (case, comp, path, _) in enumerate(planned):
        group = results[i * repeats : (i + 1) * repeats]
        row = rows.setdefault(
            (case.name, comp), {"plant": case.name, "compensator": comp, "about": case.about, "repeats": repeats}
        )
        for column, (metric_path, key) in METRICS.items():
            if metric_path == path:
                values = [r.metrics.get(key) for r in group]
                given = [float(v) * 1e6 for v in values if v is not None]
                s = summary(given) if len(given) == len(values) else None
                row[column] = None if s is None else round(s["mean"], 2)
                row[f"{column}_ci"] = None if s is None or s["hi"] is None else round(s["hi"] - s["mean"], 2)
    return list(rows.values())


def markdown(rows: Sequence[dict]) -> str:
    """Plants down, metrics across, none / nn / model in each cell (um, the ensembles' means)."""
    comps = list(COMPENSATORS)
    head = "| plant | " + " | ".join(f"{c.split('_')[0]} ({' / '.join(comps)})" for c in METRICS) + " |"
    lines = [head, "|" + " --- |" * (1 + len(METRICS))]
    by = {(r["plant"], r["compensator"]): r for r in rows}
    for plant in dict.fromkeys(r["plant"] for r in rows):
        cells = [" / ".join(_fmt(by[plant, c].get(m)) for c in comps) for m in METRICS]
        lines.append(f"| {plant} | " + " | ".join(cells) + " |")
    spread = [ci for r in rows for m in METRICS if (ci := r.get(f"{m}_ci")) is not None]
    if spread:
        n = rows[0]["repeats"]
        lines += [
            "",
            f"Means over {n} seeded repeats (start phase, grid offsets); their 95% half-intervals are "
            f"{min(spread):.1f}-{max(spread):.1f} µm (robustness.json has each).",
        ]
    return "\n".join(lines) + "\n"


def _fmt(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.0f}" if value >= 100 else f"{value:.1f}"


def figure(rows: Sequence[dict], path: Path) -> None:
    """One panel per metric: the three compensators side by side on every plant."""
    import matplotlib  # here, so that the command's parser does not load it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plants = list(dict.fromkeys(r["plant"] for r in rows))
    by = {(r["plant"], r["compensator"]): r for r in rows}
    fig, axes = plt.subplots(len(METRICS), 1, figsize=(10, 8.5), sharex=True)
    x = np.arange(len(plants))
    width = 0.8 / len(COMPENSATORS)
    titles = {
        "G_um": "circular deviation G (circle)",
        "spike_um": "largest reversal spike (circle)",
        "settle_um": "mean step settling error (steps)",
    }
    for ax, metric in zip(axes, METRICS, strict=True):
        for j, (comp, colour) in enumerate(zip(COMPENSATORS, ("0.55", "tab:blue", "tab:green"), strict=True)):
            values = [by[p, comp].get(metric) or np.nan for p in plants]
            ci = [by[p, comp].get(f"{metric}_ci") or 0.0 for p in plants]
            ax.bar(x + (j - 1) * width, values, width, label=comp, color=colour, yerr=ci, capsize=2, ecolor="k")
        ax.set_ylabel("um")
        if metric == "G_um":
            ax.set_yscale("log")  # a servo mismatch makes G an order larger than friction does
        ax.set_title(titles[metric], fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(title="compensator (built from nominal Karnopp)", fontsize=8, ncol=3)
    axes[-1].set_xticks(x, plants, rotation=20)
    fig.suptitle("Robustness: the paper's compensators on plants they were not built from")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def write(rows: Sequence[dict], out_dir: Path, cases: Sequence[Case] = CASES) -> list[Path]:
    """robustness.json, robustness.md and robustness.png in ``out_dir``."""
    described = [{"name": c.name, "about": c.about, "changes": c.changes} for c in cases]
    doc = {
        "xytable": __version__,
        "units": "um",
        "metrics": {k: list(v) for k, v in METRICS.items()},
        "compensators": {k: getattr(v, "name", v) for k, v in COMPENSATORS.items()},
        "cases": described,
        "rows": list(rows),
    }
    paths = [out_dir / "robustness.json", out_dir / "robustness.md", out_dir / "robustness.png"]
    # many scenarios (cases x compensators x repeats), no one digest; no scenario key changes the sample
    made = stamped(doc, sample_s=Scenario().params.controller.sample_s)
    paths[0].write_text(json.dumps(made, indent=2) + "\n")
    paths[1].write_text(markdown(rows))
    figure(rows, paths[2])
    return paths
