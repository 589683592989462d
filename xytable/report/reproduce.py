"""Section IV of the paper in one call: both cases, with and without the compensators, Figs. 6-13."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from xytable.control.nn_data import fit_report
from xytable.control.nn_weights import NNWeights, load_weights
from xytable.core.provenance import stamped
from xytable.physics.params import Params
from xytable.report.output import check_output_dir, staged_output
from xytable.report.plots import run_figures
from xytable.sim.laws import weights_for
from xytable.sim.run import RunResult, run

COMPENSATORS = ("none", "model", "nn")
FIRST_FIGURE = {"circle": 6, "steps": 10}
METRIC_COLUMNS = (
    ("rms_tracking_error_m", "RMS tracking error", 1e3, "mm"),
    ("circular_deviation_m", "circular deviation G", 1e6, "µm"),
    ("max_reversal_spike_m", "max reversal spike", 1e6, "µm"),
    ("step_settling_error_m", "mean settling error", 1e6, "µm"),
)


def claims(summary: dict[str, Any]) -> dict[str, bool]:
    """The paper's claims, checked on the numbers."""
    c, s = summary["circle"], summary["steps"]
    out: dict[str, bool] = {}
    if c["none"].get("max_reversal_spike_m") is not None:
        spike = {k: c[k]["max_reversal_spike_m"] for k in COMPENSATORS}
        dev = {k: c[k]["circular_deviation_m"] for k in COMPENSATORS}
        out["circle_nn_cuts_spike_50pct"] = spike["nn"] <= 0.5 * spike["none"]
        out["circle_nn_cuts_circular_deviation_30pct"] = dev["nn"] <= 0.7 * dev["none"]
        out["circle_nn_spike_within_15pct_of_model"] = spike["nn"] <= 1.15 * spike["model"]
        out["circle_model_cuts_spike_40pct"] = spike["model"] <= 0.6 * spike["none"]
    pairs = zip(s["nn"]["steps"], s["none"]["steps"], strict=True)
    out["steps_nn_smaller_settling_error_every_edge"] = all(
        a["settling_error_m"] < b["settling_error_m"] for a, b in pairs
    )
    out["nn_fit_within_3pct_of_fs"] = summary["nn_fit"]["rms_slip_error_fraction_of_fs"] <= 0.03
    return out


def summary_markdown(summary: dict[str, Any]) -> str:
    lines = ["| case | compensator | " + " | ".join(f"{name} [{unit}]" for _, name, _, unit in METRIC_COLUMNS) + " |"]
    lines.append("|---|---|" + "---|" * len(METRIC_COLUMNS))
    for case in ("circle", "steps"):
        for comp in COMPENSATORS:
            m = summary[case][comp]
            cells = [f"{m[key] * scale:.1f}" if m.get(key) is not None else "-" for key, _, scale, _ in METRIC_COLUMNS]
            lines.append(f"| {case} | {comp} | " + " | ".join(cells) + " |")
    fit = summary["nn_fit"]
    lines += [
        "",
        f"NN fit on a fixed velocity set: RMS error {fit['rms_slip_error_n']:.4f} N at |v| >= 2 cm/s "
        f"({100 * fit['rms_slip_error_fraction_of_fs']:.2f}% of Fs = {fit['static_force_n']} N); "
        f"{fit['rms_slip_error_near_zero_n']:.3f} N below 2 cm/s, where the 1 cm/s quantizer hides the direction.",
        "",
        "| claim | holds |",
        "|---|---|",
        *(f"| {k} | {'yes' if v else 'NO'} |" for k, v in summary["claims"].items()),
    ]
    return "\n".join(lines) + "\n"


def reproduce(
    out_dir: Path | str,
    *,
    weights: NNWeights | None = None,
    params: Params | None = None,
    durations_s: dict[str, float] | None = None,
    plant: str = "mujoco",
    replace: bool = False,
) -> dict[str, Any]:
    """Run both cases with every compensator; write figures, summary.json and summary.md, all or nothing.

    ``out_dir`` must be new or empty unless ``replace``; that is checked before anything runs."""
    check_output_dir(out_dir, replace=replace)
    weights = weights or load_weights()
    params = params or Params()
    durations_s = durations_s or {}
    results: dict[str, dict[str, RunResult]] = {}
    floors: dict[str, RunResult] = {}
    for case in ("circle", "steps"):
        results[case] = {
            comp: run(
                case,
                compensator=comp,
                plant=plant,
                params=params,
                weights=weights_for(comp, weights),
                duration_s=durations_s.get(case),
            )
            for comp in COMPENSATORS
        }
        # the sensors' floor: the same loop without friction, which no compensator can beat
        floors[case] = run(case, friction="frictionless", plant=plant, params=params, duration_s=durations_s.get(case))
    summary: dict[str, Any] = {
        case: {comp: {**r.describe(), **r.metrics} for comp, r in runs.items()} for case, runs in results.items()
    }
    summary["nn_fit"] = fit_report(weights, friction=params.friction, controller=params.controller)
    summary["weights"] = {k: weights.meta.get(k) for k in ("seed", "final_loss", "train_seconds")}
    summary["claims"] = claims(summary)
    with staged_output(out_dir, replace=replace) as tmp_dir:
        for case, runs in results.items():
            # without and with the network, as the paper's figures; the oracle and the floor join the trajectory
            run_figures(
                [runs["none"], runs["nn"]], tmp_dir, first=FIRST_FIGURE[case], extra=[runs["model"], floors[case]]
            )
        made = stamped(summary, sample_s=params.controller.sample_s)  # every case's runs: no one scenario digest
        (tmp_dir / "summary.json").write_text(json.dumps(made, indent=2) + "\n")
        (tmp_dir / "summary.md").write_text(summary_markdown(summary))
    return summary
