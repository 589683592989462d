"""What every run figure shares: colours and labels, the caption, zoom insets, and the skipped-metric note."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.metrics import BLOCK
from xytable.control.nn_weights import NNWeights

if TYPE_CHECKING:
    from xytable.sim.run import RunResult

COLOURS = {"none": "tab:red", "model": "tab:green", "nn": "tab:blue", "floor": "0.45"}
LABELS = {
    "none": "w/o compensator",
    "model": "model (oracle)",
    "nn": "w/ NN compensator",
    "floor": "floor: no friction",
}
ORACLE_STYLE = {"model": "--", "floor": ":"}


def role(r: RunResult) -> str:
    """``floor`` for a run on the frictionless plant, else its compensator's name."""
    return "floor" if r.friction == "frictionless" else r.compensator


def label(r: RunResult) -> str:
    return LABELS.get(role(r), r.compensator)


def colour(r: RunResult) -> str:
    return COLOURS.get(role(r), "tab:gray")


def style(r: RunResult) -> str:
    return ORACLE_STYLE.get(role(r), "-")


def weights_digests(r: RunResult) -> list[str]:
    """The digests of the networks a run's compensators carry (nn's weights, nn-online's start)."""
    found: list[str] = []

    def visit(p: Any) -> None:
        if isinstance(p, NNWeights):
            found.append(p.digest)
        for attr in ("initial", "first", "second"):
            sub = getattr(p, attr, None)
            if sub is not None:
                visit(getattr(sub, "params", sub))

    for law in r.compensator_laws or ():
        visit(law.params)
    return sorted(set(found))


def caption_text(runs: Sequence[RunResult]) -> str:
    """The scenario in one line: path and its parameters, plant, sensors, engine, the weights' digest."""
    r = runs[0]
    p = r.path.describe()
    fields = ", ".join(f"{k} {v:g}" for k, v in p.items() if k != "name" and isinstance(v, float))
    c = r.params.controller
    digests = sorted({d for run in runs for d in weights_digests(run)})
    weights = f"weights {', '.join(digests)}" if digests else "no network"
    return (
        f"{r.path.name} ({fields}); {r.friction} friction on {r.plant}, {c.sensors} sensors, Kp {c.kp_per_s:g}, "
        f"Kv {c.kv_rad_s:g}, Ti {c.ti_s:g}; {r.engine} engine; {weights}"
    )


def caption(fig: plt.Figure, runs: Sequence[RunResult]) -> None:
    fig.text(0.005, 0.005, caption_text(runs), fontsize=6.5, color="0.35", ha="left", va="bottom")


def skipped_note(ax: plt.Axes, runs: Sequence[RunResult], family: str) -> None:
    """Say on the axes that a metric family was skipped for these runs, and why."""
    found = (r.metrics.get("skipped", {}).get(family) or r.metrics.get(f"{family}_metrics_note") for r in runs)
    notes = sorted({str(n) for n in found if n is not None})
    if notes:
        ax.text(
            0.02,
            0.02,
            f"{family} metrics skipped: {notes[0]}",
            transform=ax.transAxes,
            fontsize=7,
            color="tab:red",
            va="bottom",
        )


def reversal_time(r: RunResult, axis: int = 0, after_s: float | None = None) -> float | None:
    """The first time after the run-in (or ``after_s``) at which the axis itself reverses (its true velocity
    changes sign, where friction flips: on a lagging circle well after the reference does); None if never."""
    tr = r.trace
    v = tr.vel_m_s[:, axis]
    after = tr.t_s[1:] >= (r.run_in.s if after_s is None else after_s)
    flips = np.flatnonzero(after & (np.sign(v[1:]) != np.sign(v[:-1])) & (v[:-1] != 0) & np.isfinite(v[1:]))
    return float(tr.t_s[flips[0] + 1]) if len(flips) else None


def zoom_inset(
    ax: plt.Axes,
    lines: Sequence[tuple[np.ndarray, np.ndarray, dict]],
    t0: float,
    half_s: float,
    *,
    bounds: tuple[float, float, float, float] = (0.58, 0.08, 0.38, 0.38),
    title: str = "",
) -> plt.Axes | None:
    """An inset of ``lines`` ((x, y, style) each) over t0 +- half_s, linked to ``ax`` by a zoom box."""
    ins = ax.inset_axes(bounds)
    ys = []
    for x, y, kw in lines:
        sel = (x >= t0 - half_s) & (x <= t0 + half_s)
        if np.any(sel):
            ins.plot(x[sel], y[sel], **kw)
            ys.append(y[sel][np.isfinite(y[sel])])
    if not ys or not any(len(y) for y in ys):
        ins.remove()
        return None
    lo, hi = min(float(np.min(y)) for y in ys if len(y)), max(float(np.max(y)) for y in ys if len(y))
    pad = 0.08 * (hi - lo or 1.0)
    ins.set_xlim(t0 - half_s, t0 + half_s)
    ins.set_ylim(lo - pad, hi + pad)
    ins.tick_params(labelsize=6)
    ins.grid(alpha=0.3)
    if title:
        ins.set_title(title, fontsize=7)
    ax.indicate_inset_zoom(ins, edgecolor="0.4")
    return ins


def finish(fig: plt.Figure, path: Path) -> str:
    fig.tight_layout(rect=(0, 0.025, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    fig.clear()  # the axes and their lines' copies of the data go now, not at the next cyclic collection
    return path.name


ENVELOPE_BINS = 2000  # over twice the pixel columns of a 7 in panel at 110 dpi
XY_POINTS = 20_000  # an X-Y path at full scale: far more points than the panel has pixels along it


def envelope(x: np.ndarray, y: Any, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """A time series (``x`` sorted) as each bin's minimum and maximum, in time order: what the pixels show,
    without matplotlib's copies of a run's every sample.  ``y`` is the values, or a function of a slice of
    the samples that computes them (then no array of the run's length is made for them)."""
    y_of = y if callable(y) else (lambda s: np.asarray(y)[s])
    n = len(x)
    k = -(-n // bins)  # samples a bin
    if k <= 2:
        return np.asarray(x), np.asarray(y_of(slice(0, n)))
    m, per = n // k, max(1, BLOCK // k)  # whole bins, and bins a block
    idx, ys = [], []
    for b0 in range(0, m, per):
        b1 = min(m, b0 + per)
        whole = np.asarray(y_of(slice(b0 * k, b1 * k))).reshape(b1 - b0, k)
        lo = np.argmin(np.where(np.isnan(whole), np.inf, whole), axis=1)
        hi = np.argmax(np.where(np.isnan(whole), -np.inf, whole), axis=1)
        local = (np.arange(b1 - b0) * k)[:, None] + np.column_stack([np.minimum(lo, hi), np.maximum(lo, hi)])
        idx.append(local.ravel() + b0 * k)
        ys.append(whole.ravel()[local.ravel()])
    if m * k < n:  # the last, partial bin as it is
        idx.append(np.arange(m * k, n))
        ys.append(np.asarray(y_of(slice(m * k, n))))
    return np.asarray(x)[np.concatenate(idx)], np.concatenate(ys)


def stride(n: int, points: int = XY_POINTS) -> slice:
    """Every k-th of ``n`` samples, at most ``points`` of them: an X-Y path drawn at full scale."""
    return slice(None, None, max(1, -(-n // points)))
