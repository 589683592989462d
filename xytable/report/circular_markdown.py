"""The circular test's report as Markdown: the ISO figures, the diagnosis, an ensemble's spread."""

from __future__ import annotations

from typing import Any

from xytable.analysis.ballbar import NOISE_SE
from xytable.report.polar_plot import backlash_text, condition_lines, read_as_text, spike_text


def markdown(reports: dict[str, dict[str, Any]]) -> str:
    """A table of the figures, one row per compensator (or measured path) and direction."""
    lines = [
        "| run | direction | G [µm] | F max [µm] | F min [µm] | largest spike [µm] |",
        "|---|---|---|---|---|---|",
    ]
    for label, rep in reports.items():
        for key in ("ccw", "cw"):
            if key in rep:
                d = rep[key]
                spike = max((s["height_m"] for s in d["reversal_spikes"]), key=abs, default=float("nan"))
                cells = (d["circular_deviation_m"], d["radial_deviation_max_m"], d["radial_deviation_min_m"], spike)
                lines.append(f"| {label} | {key} | " + " | ".join(f"{c * 1e6:.1f}" for c in cells) + " |")
    lines += ["", "| run | G(b) [µm] | H [µm] | D [µm] |", "|---|---|---|---|"]
    for label, rep in reports.items():
        h = rep["hysteresis_m"]
        lines.append(
            f"| {label} | {rep['bidirectional_deviation_m'] * 1e6:.1f} | {'-' if h is None else f'{h * 1e6:.1f}'}"
            f" | {rep['mean_radial_deviation_m'] * 1e6:.1f} |"
        )
    lines += ["", *diagnosis_markdown(reports), *ensemble_markdown(reports), "", *conditions_markdown(reports)]
    return "\n".join(lines) + "\n"


def conditions_markdown(reports: dict[str, dict[str, Any]]) -> list[str]:
    """The test's conditions (the first run's: every overlaid run shares them) and D at 20 °C per run."""
    first = next(iter(reports.values()))
    lines = [
        "| condition | value |",
        "|---|---|",
        *(f"| {k} | {v} |" for k, v in condition_lines(first) if k not in ("compensator", "weights")),
    ]
    d20 = {label: rep.get("mean_radial_deviation_20c_m") for label, rep in reports.items()}
    if any(v is not None for v in d20.values()):
        lines += ["", "| run | D at 20 °C [µm] |", "|---|---|", *(f"| {k} | {_um(v)} |" for k, v in d20.items())]
    return lines


ENSEMBLE_FIGURES = {
    "ccw.circular_deviation_m": "G ccw",
    "cw.circular_deviation_m": "G cw",
    "bidirectional_deviation_m": "G(b)",
    "hysteresis_m": "H",
}
ENSEMBLE_DIAGNOSIS = {
    "diagnostics.backlash_x_pos_m": "backlash X+",
    "diagnostics.backlash_x_neg_m": "backlash X-",
    "diagnostics.backlash_y_pos_m": "backlash Y+",
    "diagnostics.backlash_y_neg_m": "backlash Y-",
    "diagnostics.spike_x_height_m": "spike X",
    "diagnostics.spike_y_height_m": "spike Y",
}


def ensemble_markdown(reports: dict[str, dict[str, Any]]) -> list[str]:
    """The ISO figures' and the diagnosis' reversal terms' spread over an ensemble's seeded repeats, where the
    runs are one."""
    runs = {label: rep["ensemble"] for label, rep in reports.items() if "ensemble" in rep}
    if not runs:
        return []
    lines = []
    for figures in (ENSEMBLE_FIGURES, ENSEMBLE_DIAGNOSIS):
        lines += [
            "",
            "| run | repeats | " + " | ".join(f"{n} [µm]" for n in figures.values()) + " |",
            "|---|---|" + "---|" * len(figures),
        ]
        for label, e in runs.items():
            cells = []
            for key in figures:
                s = e["figures"].get(key)
                cells.append("-" if s is None else f"{s['mean'] * 1e6:.1f} ± {(s['hi'] - s['mean']) * 1e6:.1f}")
            lines.append(f"| {label} | {e['repeats']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Mean ± the 95% half-interval over the seeded repeats (start phase, grid offsets); the figures "
        "above and the sheet are the first repeat's.",
    ]
    return lines


def diagnosis_markdown(reports: dict[str, dict[str, Any]]) -> list[str]:
    """The ballbar diagnosis, one row per run."""
    lines = [
        "| run | centre X / Y [µm] | scale X-Y [µm/m] | squareness [µm/m] | servo X-Y [ms] | cyclic X / Y [µm] "
        "| lateral play X / Y [µm] | straightness X / Y [µm] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, rep in reports.items():
        d = rep.get("diagnostics")
        if not d:
            continue
        pair = {
            k: f"{_um(d[k + '_x_m'])} / {_um(d[k + '_y_m'])}"
            for k in ("centre_offset", "cyclic", "lateral_play", "straightness")
        }
        sq = "-" if d["squareness_um_per_m"] is None else f"{d['squareness_um_per_m']:.1f}"
        servo = "-" if d["servo_mismatch_ms"] is None else f"{d['servo_mismatch_ms']:.3f}"
        lines.append(
            f"| {label} | {pair['centre_offset']} | {d['scale_mismatch_um_per_m']:.1f} | {sq} | {servo} | "
            f"{pair['cyclic']} | {pair['lateral_play']} | {pair['straightness']} |"
        )
    return [*lines, "", *_reversals(reports)]


def _um(v: float | None) -> str:
    return "-" if v is None else f"{v * 1e6:.1f}"


def _reversals(reports: dict[str, dict[str, Any]]) -> list[str]:
    """Backlash at each end of each axis with its noise, the friction spikes, and the largest cause."""
    lines = [
        f"| run | backlash X+ / X- [µm] | backlash Y+ / Y- [µm] | noise X+ / X- / Y+ / Y- [µm] ({NOISE_SE:g} s.e.) "
        "| read as X+ / X- / Y+ / Y- | reversal spike X / Y (friction) | largest cause (% of variance) "
        "| unexplained |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, rep in reports.items():
        d = rep.get("diagnostics")
        if not d:
            continue
        (bx, _), (by, _) = backlash_text(d, "x", unit=""), backlash_text(d, "y", unit="")
        noise = " / ".join(_um(d[f"backlash_{e}_noise_m"]) for e in ("x_pos", "x_neg", "y_pos", "y_neg"))
        top = (d.get("contributions") or [None])[0]
        share = lambda v: "-" if v is None else f"{v:.0f}%"  # noqa: E731
        cause = "-" if top is None else f"{top['cause']} ({share(top['share_percent'])})"
        lines.append(
            f"| {label} | {bx} | {by} | {noise} | {read_as_text(d)} | {spike_text(d)} | {cause} "
            f"| {share(d.get('unexplained_percent'))} |"
        )
    return [
        *lines,
        "",
        f"A backlash within its noise ({NOISE_SE:g} standard errors of its jump at the reversal, or of the lost "
        "motion held once friction's has decayed) is none the data "
        "can tell from 0; friction's lost motion is the reversal spike, a transient after each reversal.  *held>W°*: "
        "the end's lost motion held beyond W° after the reversals, once friction's has decayed; *jump*: its jump at "
        "the reversal, where the held one had not settled by 30° (a jump cannot see a drive's play: the carriage "
        "stands while the nut crosses it).  A cause's "
        "share is its share of the radial error's variance: the causes' shares and the unexplained one add up to "
        "100%.",
    ]
