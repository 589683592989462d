"""The figures of ``xytable compare``: bars with their intervals, a polar overlay, learning curves, a feed sweep."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
from matplotlib.projections.polar import PolarAxes

from xytable.analysis.metrics import fit_circle, polar, steady_revolutions
from xytable.report.compare import REFERENCE, learns


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def bars(doc: dict[str, Any], path: Path) -> Path:
    """Each metric that applies, one bar per compensator with its 95% interval over the repeats, the
    frictionless reference as a dashed line."""
    rows = [r for r in doc["rows"] if r["compensator"] != REFERENCE]
    ref = next(r for r in doc["rows"] if r["compensator"] == REFERENCE)
    keys = [k for k in ("G_m", "spike_m", "settle_m") if ref.get(k) is not None] or ["max_contour_m"]
    titles = {
        "G_m": "circular deviation G",
        "spike_m": "largest reversal spike",
        "settle_m": "mean settling error",
        "max_contour_m": "largest contour error",
    }
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 4.2), squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        names = [r["compensator"] for r in rows]
        values = [(r[key] or np.nan) * 1e6 for r in rows]
        colours = [
            "0.55" if n == "none" else "tab:green" if r["oracle"] else "tab:blue"
            for n, r in zip(names, rows, strict=True)
        ]
        spread = [
            [(r[key] - r[f"{key}_lo"]) * 1e6 if r[f"{key}_lo"] is not None else 0.0 for r in rows],
            [(r[f"{key}_hi"] - r[key]) * 1e6 if r[f"{key}_hi"] is not None else 0.0 for r in rows],
        ]
        ax.bar(range(len(rows)), values, color=colours, yerr=spread, capsize=3, ecolor="k")
        ax.axhline(ref[key] * 1e6, ls="--", color="k", lw=1, label=f"{REFERENCE} {ref[key] * 1e6:.1f} µm")
        ax.set_xticks(range(len(rows)), names, rotation=35, ha="right", fontsize=8)
        ax.set_ylabel("µm")
        ax.set_title(titles[key], fontsize=10)
        ax.legend(fontsize=8)
    s = doc["setting"]
    fig.suptitle(
        f"{s['path']['name']}, {s['sensors']} sensors, {s['friction']} plant, {s['repeats']} repeat(s), "
        "95% intervals (green: oracle)",
        fontsize=10,
    )
    return _save(fig, path)


def _style(name: str, i: int) -> tuple[str | None, str]:
    """The line style (None: matplotlib's default) and colour of the ``i``-th run: the reference dashed black."""
    return ("--", "k") if name == REFERENCE else (None, f"C{i}")


def polar_overlay(doc: dict[str, Any], path: Path) -> Path:
    """The radial error of the last revolutions about each run's own centre, magnified, one line each."""
    fig = plt.figure(figsize=(6.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    if not isinstance(ax, PolarAxes):
        raise TypeError(f"a polar subplot is a PolarAxes, got {type(ax).__name__}")
    curves = []
    for name, result in doc["_results"].items():
        tr, p = result.trace, result.path
        sel = steady_revolutions(tr.t_s, p.period_s, settle_s=result.run_in.s)
        theta, r = polar(tr.pos_m[sel], fit_circle(tr.pos_m[sel])[:2])
        curves.append((name, theta, (r - r.mean()) * 1e6))
    span = max(float(np.max(np.abs(c[2]))) for c in curves) or 1.0
    ring = next(
        m * 10 ** math.floor(math.log10(span)) for m in (1, 2, 5, 10) if m * 10 ** math.floor(math.log10(span)) >= span
    )
    for i, (name, theta, err) in enumerate(curves):
        o = np.argsort(theta)
        ls, color = _style(name, i)
        ax.plot(np.radians(theta[o]), 2 * ring + err[o], lw=1, label=name, ls=ls, color=color)
    ax.set_rlim(0, 3 * ring)
    ax.set_rticks([ring, 2 * ring, 3 * ring])
    ax.set_yticklabels([f"-{ring:g} µm", "mean", f"+{ring:g} µm"], fontsize=7)
    ax.set_title("radial error about each run's centre", fontsize=10)
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(-0.1, -0.14), ncol=3)
    return _save(fig, path)


def learning_curves(doc: dict[str, Any], path: Path) -> Path | None:
    """G per revolution of the learning compensators (the mean over the repeats), with none and the
    frictionless reference for scale."""
    rows = [r for r in doc["rows"] if r.get("G_per_revolution_m")]
    learning = [r for r in rows if learns(r["compensator"])]
    if not learning:
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in [*learning, *(r for r in rows if r["compensator"] == "none")]:
        g = np.array(r["G_per_revolution_m"]) * 1e6
        ax.plot(np.arange(1, len(g) + 1), g, "o-", ms=3, label=r["compensator"])
    ref = next(r for r in doc["rows"] if r["compensator"] == REFERENCE)
    ax.axhline(ref["G_m"] * 1e6, ls="--", color="k", lw=1, label=f"{REFERENCE} (steady)")
    ax.set_xlabel("revolution after the run-in")
    ax.set_ylabel("G of that revolution, µm")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    ax.set_title("learning: circular deviation per revolution", fontsize=10)
    return _save(fig, path)


def feed_sweep(sweep: Sequence[dict[str, Any]], path: Path) -> Path:
    """G's ratio to none against feed, with its 95% interval, one line per compensator and the reference
    (none is 1; below 1 helps).  A ratio is defined at every feed, where a gap closure is not."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    names = [r["compensator"] for r in sweep[0]["rows"] if r["compensator"] != "none"]
    feeds = [d["feed_m_s"] for d in sweep]
    for i, name in enumerate(names):
        rows = [next(r for r in d["rows"] if r["compensator"] == name) for d in sweep]
        ys = np.array([np.nan if r["G_ratio"] is None else r["G_ratio"] for r in rows])
        ls, color = _style(name, i)
        ax.plot(feeds, ys, marker="o", label=name, ls=ls, color=color)
        lo = [r["G_ratio_lo"] for r in rows]
        if all(v is not None for v in lo):
            ax.fill_between(feeds, lo, [r["G_ratio_hi"] for r in rows], alpha=0.15, color=color)
    ax.axhline(1.0, color="0.5", lw=1)
    ax.set_xscale("log")
    ax.set_xticks(feeds, [f"{f:g}" for f in feeds])
    ax.minorticks_off()
    ax.set_xlabel("feed, m/s")
    ax.set_ylabel("G / G of none (95% interval)")
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))  # 2, not 2 x 10^0
    ax.yaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    ax.legend(fontsize=8)
    ax.set_title(f"feed sweep on R = {sweep[0]['radius_m'] * 1e3:g} mm, {sweep[0]['sensors']} sensors", fontsize=10)
    return _save(fig, path)
