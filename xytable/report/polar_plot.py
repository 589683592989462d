"""The circular test's sheet (ISO 230-4): the ballbar-style polar plot beside its figures, diagnosis and conditions."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.metrics import polar
from xytable.report.figure_parts import COLOURS

STYLES = {"ccw": "-", "cw": "--"}


def _um(v: float | None, digits: int = 1) -> str:
    return "-" if v is None else f"{v * 1e6:.{digits}f} µm"


def _ring(reports: dict[str, dict]) -> float:
    """The ring spacing in µm: a 1-2-5 step above the largest excursion from the mean radius."""
    errs = [polar(d["_xy"], tuple(rep["common_centre_m"]))[1] for rep in reports.values()
            for key, d in rep.items() if key in STYLES]  # fmt: skip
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
            ax.plot(np.radians(theta[o]), 2 * ring + (r[o] - np.mean(r)) * 1e6, STYLES[key], color=colour, lw=1,
                    label=f"{label} {key}")  # fmt: skip
            for s in d["reversal_spikes"]:
                at = math.radians(s.get("peak_angle_deg", s["angle_deg"]))
                ax.plot(at, 2 * ring + s["height_m"] * 1e6, "o", color=colour, ms=4)
                if i == 0:  # the first report's spikes labelled where they are
                    where = (at, 2 * ring + s["height_m"] * 1e6)
                    ax.annotate(f"{s['axis'].upper()} {s['height_m'] * 1e6:+.0f} µm", where, fontsize=6,
                                color=colour, xytext=(3, 3), textcoords="offset points")  # fmt: skip
    ax.set_rlim(0, 3 * ring)
    ax.set_rticks([ring, 2 * ring, 3 * ring])
    ax.set_yticklabels([f"-{ring:g} µm", "mean", f"+{ring:g} µm"], fontsize=7)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.1, -0.14), ncol=3)


def sheet_lines(rep: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, value) rows of the sheet: the ISO figures, the diagnosis, the test conditions."""
    rows: list[tuple[str, str]] = [("ISO 230-4", "")]
    for key in STYLES:
        if key in rep:
            d = rep[key]
            rows.append((f"G {key}", _um(d["circular_deviation_m"])))
            rows.append((f"F {key} max / min", _pair(d["radial_deviation_max_m"], d["radial_deviation_min_m"])))
    rows += [("G(b)", _um(rep["bidirectional_deviation_m"])), ("H", _um(rep["hysteresis_m"])),
             ("D", _um(rep["mean_radial_deviation_m"]))]  # fmt: skip
    dg = rep.get("diagnostics")
    if dg:
        rows += [("", ""), ("Diagnosis", ""), *diagnosis_lines(dg)]
    c = rep["conditions"]
    rows += [("", ""), ("Conditions", "")]
    rows += [(k, str(v)) for k, v in (
        ("radius", f"{c['nominal_radius_m'] * 1e3:g} mm"), ("feed", _feed(rep)),
        ("directions", ", ".join(c["directions"])), ("sensors", c.get("sensors", "-")),
        ("compensator", c.get("compensator") or "-"), ("weights", c.get("weights_digest") or "-"),
        ("source", c.get("source", "-")), ("centring", c["centring"]), ("date", c.get("date", "-")),
    )]  # fmt: skip
    return rows


def _pair(a: float | None, b: float | None) -> str:
    return f"{_um(a)} / {_um(b)}"


def diagnosis_lines(dg: dict[str, Any]) -> list[tuple[str, str]]:
    sq, servo = dg["squareness_um_per_m"], dg["servo_mismatch_ms"]
    return [
        ("centre offset X / Y", _pair(dg["centre_offset_x_m"], dg["centre_offset_y_m"])),
        ("scale mismatch X-Y", f"{dg['scale_mismatch_um_per_m']:.1f} µm/m"),
        ("squareness", "-" if sq is None else f"{sq:.1f} µm/m ({dg['squareness_arcsec']:.1f} arcsec)"),
        ("servo mismatch X-Y", "-" if servo is None else f"{servo:.3f} ms (X lags when > 0)"),
        ("backlash X / Y", _pair(dg["backlash_x_m"], dg["backlash_y_m"])),
        (f"cyclic X / Y ({dg['cyclic_pitch_m'] * 1e3:g} mm)", _pair(dg["cyclic_x_m"], dg["cyclic_y_m"])),
        ("unexplained (rms)", _um(dg["residual_rms_m"])),
        ("diagnosed", dg["centring"].split(":")[0]),
    ]


def _feed(rep: dict[str, Any]) -> str:
    feed = rep["conditions"].get("feed_m_s") or (rep.get("diagnostics") or {}).get("feed_m_s")
    return "-" if feed is None else f"{feed:.4g} m/s ({feed * 60e3:.0f} mm/min)"


def fig_polar(reports: dict[str, dict], path: Path, *, title: str = "Circular test (ISO 230-4)") -> str:
    """The sheet: the polar plot of every report, and the first report's figures, diagnosis and conditions."""
    fig = plt.figure(figsize=(11.0, 6.8))
    ax = fig.add_axes((0.04, 0.12, 0.5, 0.78), projection="polar")
    draw_polar(ax, reports)
    ax.set_title(title, fontsize=11)
    text = fig.add_axes((0.58, 0.04, 0.4, 0.9))
    text.axis("off")
    rows = sheet_lines(next(iter(reports.values())))
    for i, (k, v) in enumerate(rows):
        y = 1.0 - i / max(len(rows), 28)
        text.text(0.0, y, k, fontsize=8, weight="bold" if not v and k else "normal", va="top")
        text.text(0.55, y, v, fontsize=8, va="top")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name
