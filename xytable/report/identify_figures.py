"""The identified Stribeck curve: the plateaus' points and the fitted slip law, per axis and direction."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.identify import slip
from xytable.report.figure_parts import finish


def stribeck_figure(axes: dict[str, dict[str, Any]], path: Path) -> str:
    """One panel per axis: |F| against |v| on a log speed axis, both directions, points (where the fit had
    plateaus) and fit."""
    fig, panels = plt.subplots(1, len(axes), figsize=(5.5 * len(axes), 4.2), squeeze=False)
    for ax, (name, res) in zip(panels[0], axes.items(), strict=True):
        for direction, sign, colour in (("positive", 1.0, "tab:blue"), ("negative", -1.0, "tab:red")):
            pts = [p for p in res["points"] if np.sign(p["v_m_s"]) == sign]
            steady = [p for p in pts if p["steady"]]
            other = [p for p in pts if not p["steady"]]
            fit = res[direction]
            corr = [sign * p.get("friction_n", p["force_n"]) for p in steady]  # the force less M a
            if steady:
                err = [1.96 * p.get("friction_se_n", 0.0) for p in steady]  # 95%, as the fit's intervals
                ax.errorbar(
                    [abs(p["v_m_s"]) for p in steady],
                    corr,
                    yerr=err,
                    fmt="o",
                    color=colour,
                    ms=4,
                    capsize=2,
                    label=f"{direction} plateaus (95%)",
                )
                ax.set_xscale("log")
            if other:
                ax.semilogx(
                    [abs(p["v_m_s"]) for p in other],
                    [sign * p["force_n"] for p in other],
                    "x",
                    color=colour,
                    ms=5,
                    label=f"{direction}: not steady, left out",
                )
            v_lo, v_hi = fit["speed_range_m_s"]
            v = np.geomspace(v_lo, v_hi, 200)
            law = (fit["static_n"], fit["drop_n"], fit["stribeck_m_s"], fit["viscous_n_s_per_m"])
            text = f"fit: Fs {law[0]:.3f} N, dF {law[1]:.3f} N, x_cr {law[2] * 1e3:.0f} mm/s, B {law[3]:.2f} N s/m"
            ax.semilogx(v, slip(v, *law), "-", color=colour, lw=1, label=text)
        ax.set_xlabel("|v| [m/s]")
        ax.set_ylabel("|F| [N]")
        how = "fitted to the loop's simulation error" if "fit" in res else "through the plateaus"
        ax.set_title(f"{name.upper()} axis: friction at steady sliding, {how}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best", framealpha=0.8)
    return finish(fig, path)
