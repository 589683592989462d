"""A sweep's figures: each metric against the swept key with the most values, a line per combination of the
other keys; and a heatmap where two numeric keys are swept over a grid."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from xytable.sweep.table import METRICS_FIRST

SCALE = {"_m": (1e6, "µm")}  # metrics in m are drawn in µm


def _numeric(frame: Any, key: str) -> bool:
    return bool(frame[key].map(lambda v: isinstance(v, int | float) and not isinstance(v, bool)).all())


def _unit(metric: str) -> tuple[float, str]:
    return SCALE["_m"] if metric.endswith("_m") else (1.0, "")


def _name(metric: str) -> str:
    """``max_reversal_spike_m`` as ``max reversal spike``: the unit goes in brackets."""
    return (metric[:-2] if metric.endswith("_m") else metric).replace("_", " ")


def _key_label(key: str, value: Any) -> str:
    table, _, field = key.rpartition(".")
    return f"{table if field == 'name' else field} {value}"


def figures(frame: Any, keys: list[str], out_dir: Path) -> list[str]:
    """Line figures (and heatmaps) per metric that has values; returns the file names."""
    numeric = [k for k in keys if _numeric(frame, k) and frame[k].nunique() >= 2]
    if not numeric:
        return []
    x = max(numeric, key=lambda k: frame[k].nunique())
    others = [k for k in keys if k != x]
    names = []
    for metric in [m for m in METRICS_FIRST if m in frame and frame[m].notna().any()][:3]:
        names.append(_lines(frame, x, others, metric, out_dir))
        pair = [k for k in numeric if k != x and frame[k].nunique() >= 3]
        if pair:
            names.append(_heatmap(frame, x, pair[0], [k for k in others if k != pair[0]], metric, out_dir))
    return names


def _lines(frame: Any, x: str, others: list[str], metric: str, out_dir: Path) -> str:
    scale, unit = _unit(metric)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    groups = frame.groupby(others, sort=True) if others else [((), frame)]
    for label, group in groups:
        label = label if isinstance(label, tuple) else (label,)
        g = group.sort_values(x)
        text = ", ".join(_key_label(k, v) for k, v in zip(others, label, strict=True)) or _name(metric)
        (line,) = ax.plot(g[x], g[metric] * scale, "o-", ms=3, lw=1.2, label=text)
        if f"{metric}_lo" in g and g[f"{metric}_lo"].notna().all():  # an ensemble's 95% interval
            ax.fill_between(
                g[x], g[f"{metric}_lo"] * scale, g[f"{metric}_hi"] * scale, color=line.get_color(), alpha=0.2, lw=0
            )
    failed = frame[frame["status"] != "ok"]
    if len(failed):
        ax.text(
            0.01,
            0.01,
            f"{len(failed)} runs failed (results.csv says why)",
            transform=ax.transAxes,
            fontsize=7,
            color="tab:red",
        )
    ax.set_xlabel(x)
    ax.set_ylabel(f"{_name(metric)} [{unit}]" if unit else _name(metric))
    ax.set_title(f"{_name(metric)} against {x} ({len(frame)} runs)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2)
    fig.tight_layout()
    name = f"{metric}_vs_{x.replace('.', '_')}.png"
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    return name


def _heatmap(frame: Any, x: str, y: str, others: list[str], metric: str, out_dir: Path) -> str:
    scale, unit = _unit(metric)
    groups = list(frame.groupby(others, sort=True)) if others else [((), frame)]
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 4), squeeze=False)
    for ax, (label, group) in zip(axes[0], groups, strict=True):
        grid = group.pivot_table(index=y, columns=x, values=metric, aggfunc="mean")
        image = ax.imshow(grid.to_numpy() * scale, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(grid.columns)), [f"{v:g}" for v in grid.columns], fontsize=7, rotation=45)
        ax.set_yticks(range(len(grid.index)), [f"{v:g}" for v in grid.index], fontsize=7)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        label = label if isinstance(label, tuple) else (label,)
        ax.set_title(", ".join(_key_label(k, v) for k, v in zip(others, label, strict=True)), fontsize=8)
        fig.colorbar(image, ax=ax, label=f"{_name(metric)} [{unit}]" if unit else _name(metric))
    fig.tight_layout()
    name = f"{metric}_map_{x.replace('.', '_')}_{y.replace('.', '_')}.png"
    fig.savefig(out_dir / name, dpi=110)
    plt.close(fig)
    return name
