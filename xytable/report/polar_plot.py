"""The circular test's sheet (ISO 230-4): the ballbar-style polar plot beside its figures, diagnosis and conditions."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.ballbar import NOISE_SE
from xytable.analysis.metrics import polar
from xytable.report.figure_parts import COLOURS

STYLES = {"ccw": "-", "cw": "--"}


def _um(v: float | None, digits: int = 1) -> str:
    return "-" if v is None else f"{v * 1e6:.{digits}f} µm"


def _ring(reports: dict[str, dict]) -> float:
    """The ring spacing in µm: a 1-2-5 step above the largest excursion from the mean radius."""
    errs = [
        polar(d["_xy"], tuple(rep["common_centre_m"]))[1]
        for rep in reports.values()
        for key, d in rep.items()
        if key in STYLES
    ]
    span = max(float(np.max(np.abs(e - np.mean(e)))) for e in errs) or 1e-9
    decade = 10 ** math.floor(math.log10(span * 1e6))
    return next(m * decade for m in (1, 2, 5, 10) if m * decade >= span * 1e6)


def draw_polar(ax: Any, reports: dict[str, dict]) -> None:
    """The radial error, magnified, about the mean radius; cw and ccw overlaid; spikes marked where they are."""
    ring = _ring(reports)
    for i, (label, rep) in enumerate(reports.items()):
        colour = COLOURS.get(label, f"C{i}")
        for key in STYLES:
            if key not in rep:
                continue
            d = rep[key]
            theta, r = polar(d["_xy"], tuple(rep["common_centre_m"]))
            o = np.argsort(theta)
            ax.plot(
                np.radians(theta[o]),
                2 * ring + (r[o] - np.mean(r)) * 1e6,
                STYLES[key],
                color=colour,
                lw=1,
                label=f"{label} {key}",
            )
            for s in d["reversal_spikes"]:
                at = math.radians(s.get("peak_angle_deg", s["angle_deg"]))
                ax.plot(at, 2 * ring + s["height_m"] * 1e6, "o", color=colour, ms=4)
                if i == 0:  # the first report's spikes labelled where they are
                    where = (at, 2 * ring + s["height_m"] * 1e6)
                    ax.annotate(
                        f"{s['axis'].upper()} {s['height_m'] * 1e6:+.0f} µm",
                        where,
                        fontsize=6,
                        color=colour,
                        xytext=(3, 3),
                        textcoords="offset points",
                    )
    ax.set_rlim(0, 3 * ring)
    ax.set_rticks([ring, 2 * ring, 3 * ring])
    ax.set_yticklabels([f"-{ring:g} µm", "mean", f"+{ring:g} µm"], fontsize=7)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, -0.14), ncol=3)


def sheet_lines(rep: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, value) rows of the sheet: the ISO figures, the diagnosis, the test conditions."""
    rows: list[tuple[str, str]] = [("ISO 230-4", "")]
    for key in STYLES:
        if key in rep:
            d = rep[key]
            rows.append((f"G {key}", _um(d["circular_deviation_m"])))
            rows.append((f"F {key} max / min", _pair(d["radial_deviation_max_m"], d["radial_deviation_min_m"])))
    both = all(k in rep for k in STYLES)  # G(b) and H compare the two directions
    rows += [
        ("G(b)", _um(rep["bidirectional_deviation_m"] if both else None)),
        ("H", _um(rep["hysteresis_m"])),
        ("D", _um(rep["mean_radial_deviation_m"])),
    ]
    if rep.get("mean_radial_deviation_20c_m") is not None:
        rows.append(("D at 20 °C", _um(rep["mean_radial_deviation_20c_m"])))
    dg = rep.get("diagnostics")
    if dg:
        rows += [("", ""), ("Diagnosis", ""), *diagnosis_lines(dg)]
        rows += [("", ""), ("Largest causes (% of variance)", ""), *cause_lines(dg)]
    rows += [("", ""), ("Conditions", ""), *condition_lines(rep)]
    return rows


def condition_lines(rep: dict[str, Any]) -> list[tuple[str, str]]:
    """The test's conditions, as a ballbar report lists them; what the test did not record is '-'."""
    c, test = rep["conditions"], rep["conditions"].get("test") or {}
    rate, capture, overshoot = c.get("sample_rate_hz"), c.get("run_in_deg"), c.get("run_out_deg")
    temps = [test.get(k) for k in ("machine_temp_c", "air_temp_c")]
    expansion = test.get("expansion_um_per_m_c")
    return [
        (k, str(v))
        for k, v in (
            ("machine", test.get("machine", "-")),
            ("operator", test.get("operator", "-")),
            ("date", c.get("date", "-")),
            ("temperature machine / air", " / ".join("-" if t is None else f"{t:g} °C" for t in temps)),
            ("expansion coefficient", "-" if expansion is None else f"{expansion:g} µm/m/°C"),
            ("bar length (radius)", f"{c['nominal_radius_m'] * 1e3:g} mm"),
            ("feed", _feed(rep)),
            ("sample rate", "-" if rate is None else f"{rate:.0f} Hz"),
            ("capture / overshoot arc", "-" if capture is None else f"{capture:.0f}° / {overshoot:.0f}°"),
            ("directions", ", ".join(c["directions"])),
            ("plant", _plant(c)),
            ("sensors", c.get("sensors", "-")),
            ("compensator", c.get("compensator") or "-"),
            ("weights", c.get("weights_digest") or "-"),
            ("source", c.get("source", "-")),
            ("centring", c["centring"]),
        )
    ]


def _plant(c: dict[str, Any]) -> str:
    """The simulated table, with its drive's variant and feedback where it has one; '-' for a measured path."""
    plant, drive = c.get("plant"), c.get("drive")
    if plant is None:
        return "-"
    return str(plant) if not drive else f"{plant}, {drive.get('drive')}, {drive.get('feedback')}"


def cause_lines(dg: dict[str, Any], top: int = 5) -> list[tuple[str, str]]:
    """The ``top`` causes by their share of the radial error's variance (:func:`xytable.analysis.ballbar.diagnose`),
    each with the peak-to-valley it makes alone, and the unexplained residual's share: with it they add up to
    100%."""
    rows = [
        (f"{i}.", f"{_percent(c['share_percent'])} {c['cause']} (p-v {c['pv_m'] * 1e6:.0f} µm)")
        for i, c in enumerate(dg.get("contributions", [])[:top], start=1)
    ]  # a rank per row, runs side by side
    if "unexplained_percent" in dg:
        rows.append(("unexplained", _percent(dg["unexplained_percent"])))
    return rows


def _percent(v: float | None) -> str:
    return "-" if v is None else f"{v:.0f}%"


def _pair(a: float | None, b: float | None) -> str:
    return f"{_um(a)} / {_um(b)}"


def backlash_text(dg: dict[str, Any], axis: str, unit: str = " µm") -> tuple[str, str]:
    """An axis' backlash at each end, and their noise: "none above its noise" where neither end exceeds its own
    (:data:`~xytable.analysis.ballbar.NOISE_SE` standard errors), else which end does."""
    ends = [("+", f"backlash_{axis}_pos"), ("-", f"backlash_{axis}_neg")]
    values = [dg.get(f"{key}_m") for _, key in ends]
    noises = [dg.get(f"{key}_noise_m") for _, key in ends]
    above = [
        f"{axis.upper()}{sign}"
        for (sign, _), v, n in zip(ends, values, noises, strict=True)
        if v is not None and n is not None and abs(v) > n
    ]
    known = all(v is not None and n is not None for v, n in zip(values, noises, strict=True))
    verdict = f"{', '.join(above)} above noise" if above else "none above its noise" if known else ""
    value = f"{_num(values[0])} / {_num(values[1])}{unit}" + (f": {verdict}" if verdict else "")
    return value, f"{_num(noises[0])} / {_num(noises[1])}{unit}"


def read_as_text(dg: dict[str, Any]) -> str:
    """How each end's backlash was read: ``held>W°``, the lost motion held beyond W degrees after the
    reversals (:mod:`xytable.analysis.ballbar_hold`), or ``jump``, at the reversal, where that had not
    settled (a jump cannot see a drive's play: its carriage stands while the nut crosses it)."""
    after = dg.get("backlash_after_deg")
    if not after:
        return "-"
    return " / ".join("jump" if after.get(k) is None else f"held>{after[k]:g}°" for k in ("X+", "X-", "Y+", "Y-"))


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v * 1e6:.1f}"


def spike_text(dg: dict[str, Any]) -> str:
    """The fitted reversal spikes per axis: their mean height and their decay length."""
    if dg.get("spike_x_height_m") is None:
        return "-"
    heights = f"{dg['spike_x_height_m'] * 1e6:+.0f} / {dg['spike_y_height_m'] * 1e6:+.0f} µm"
    return f"{heights}, decay {dg['spike_x_decay_deg']:.1f} / {dg['spike_y_decay_deg']:.1f}°"


def diagnosis_lines(dg: dict[str, Any]) -> list[tuple[str, str]]:
    sq, servo = dg["squareness_um_per_m"], dg["servo_mismatch_ms"]
    one_way = "squareness_or_servo_m" in dg  # one direction: their sum, which it cannot split
    either = [("squareness or servo (one way)", _um(dg["squareness_or_servo_m"]))] if one_way else []
    (bx, nx), (by, ny) = backlash_text(dg, "x"), backlash_text(dg, "y")
    return [
        ("centre offset X / Y", _pair(dg["centre_offset_x_m"], dg["centre_offset_y_m"])),
        ("scale mismatch X-Y", f"{dg['scale_mismatch_um_per_m']:.1f} µm/m"),
        ("squareness", "-" if sq is None else f"{sq:.1f} µm/m ({dg['squareness_arcsec']:.1f} arcsec)"),
        ("servo mismatch X-Y", "-" if servo is None else f"{servo:.3f} ms (X lags when > 0)"),
        *either,
        ("backlash X+ / X-", bx),
        ("backlash Y+ / Y-", by),
        (f"backlash noise X+ / X- ({NOISE_SE:g} s.e.)", nx),
        (f"backlash noise Y+ / Y- ({NOISE_SE:g} s.e.)", ny),
        ("backlash read as X+ / X- / Y+ / Y-", read_as_text(dg)),
        ("reversal spike X / Y (friction)", spike_text(dg)),
        ("lateral play X / Y", _pair(dg["lateral_play_x_m"], dg["lateral_play_y_m"])),
        ("straightness X / Y", _pair(dg["straightness_x_m"], dg["straightness_y_m"])),
        (f"cyclic X / Y ({dg['cyclic_pitch_m'] * 1e3:g} mm)", _pair(dg["cyclic_x_m"], dg["cyclic_y_m"])),
        ("unexplained (rms)", _um(dg["residual_rms_m"])),
        ("diagnosed", dg["centring"].split(":")[0]),
    ]


def sheet_table(reports: dict[str, dict]) -> tuple[list[str], list[list[str]]]:
    """Every report's sheet lines side by side: the labels, then one column of values per report ('' where a
    report has no such line), in the first report's order with any other report's own lines after."""
    lines = [sheet_lines(rep) for rep in reports.values()]
    labels = [k for k, _ in lines[0]]
    for rows in lines[1:]:
        for k, _ in rows:
            if k and k not in labels:
                labels.append(k)
    values = [dict(rows) for rows in lines]
    width = 34 if len(reports) > 1 else 60  # characters a value column holds on the sheet
    cut = lambda v: v if len(v) <= width else v[: width - 1] + "…"  # noqa: E731
    return labels, [[cut(v.get(k, "")) if k else "" for k in labels] for v in values]


def _feed(rep: dict[str, Any]) -> str:
    feed = rep["conditions"].get("feed_m_s") or (rep.get("diagnostics") or {}).get("feed_m_s")
    return "-" if feed is None else f"{feed:.4g} m/s ({feed * 60e3:.0f} mm/min)"


def fig_polar(reports: dict[str, dict], path: Path, *, title: str = "Circular test (ISO 230-4)") -> str:
    """The sheet: the polar plot of every report, and beside it every report's figures, diagnosis and
    conditions, a column each."""
    labels, columns = sheet_table(reports)
    n = len(columns)
    width = 11.0 + 2.6 * (n - 1)
    fig = plt.figure(figsize=(width, 8.2))
    ax = fig.add_axes((0.04 * 11 / width, 0.12, 0.5 * 11 / width, 0.78), projection="polar")
    draw_polar(ax, reports)
    ax.set_title(title, fontsize=11)
    left = 0.58 * 11 / width
    text = fig.add_axes((left, 0.02, 0.99 - left, 0.95))
    text.axis("off")
    value_w = (1.0 - 0.42) / n
    if n > 1:
        for j, name in enumerate(reports):
            text.text(0.42 + j * value_w, 1.0, name, fontsize=7.5, weight="bold", va="bottom")
    rows = max(len(labels), 40)
    for i, k in enumerate(labels):
        y = 1.0 - (i + 0.5) / rows
        heading = bool(k) and not any(col[i] for col in columns)
        text.text(0.0, y, k, fontsize=7, weight="bold" if heading else "normal", va="top")
        for j, col in enumerate(columns):
            text.text(0.42 + j * value_w, y, col[i], fontsize=7, va="top")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name
