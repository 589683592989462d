"""The ballbar-style polar plot of ``xytable circular-test``."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.metrics import polar
from xytable.report.figure_parts import COLOURS, finish


def fig_polar(reports: dict[str, dict], path: Path, *, title: str = "Circular test (ISO 230-4)") -> str:
    """Ballbar-style polar plot: the radial error, magnified, about the nominal circle; cw and ccw overlaid."""
    errs = [
        polar(d["_xy"], tuple(rep["common_centre_m"]))[1] - rep["conditions"]["nominal_radius_m"]
        for rep in reports.values()
        for key, d in rep.items()
        if key in ("cw", "ccw")
    ]
    span = max(float(np.max(np.abs(e - np.mean(e)))) for e in errs) or 1e-9
    decade = 10 ** math.floor(math.log10(span * 1e6))
    scale_um = next(m * decade for m in (1, 2, 5, 10) if m * decade >= span * 1e6)  # ring spacing, um
    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    styles = {"ccw": "-", "cw": "--"}
    for i, (label, rep) in enumerate(reports.items()):
        colour = COLOURS.get(label, f"C{i}")
        for key in ("ccw", "cw"):
            if key not in rep:
                continue
            d = rep[key]
            theta, r = polar(d["_xy"], tuple(rep["common_centre_m"]))
            o = np.argsort(theta)
            err_um = (r[o] - np.mean(r)) * 1e6
            ax.plot(
                np.radians(theta[o]), 2 * scale_um + err_um, styles[key], color=colour, lw=1, label=f"{label} {key}"
            )
            for s in d["reversal_spikes"]:
                ax.plot(np.radians(s["angle_deg"]), 2 * scale_um + s["height_m"] * 1e6, "o", color=colour, ms=4)
    ax.set_rlim(0, 3 * scale_um)
    ax.set_rticks([scale_um, 2 * scale_um, 3 * scale_um])
    ax.set_yticklabels([f"-{scale_um:g} µm", "mean", f"+{scale_um:g} µm"], fontsize=7)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.1, -0.12), ncol=3)
    return finish(fig, path)
