"""What a velocity estimator does on the circle: the radial error in polar form, and the estimate against the
true velocity and the converter's code at a reversal."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.metrics import polar
from xytable.report.figure_parts import finish
from xytable.sim.result import RunResult

MAGNIFY_UM = 0.4  # the polar plot's radial error is drawn at this many mm of radius per um, about a unit ring


def polar_figure(runs: Sequence[tuple[str, RunResult]], path: Path, title: str) -> str:
    """Each run's settled radial error about its least-squares circle, magnified on a polar axis (the
    ballbar's view): a ring of constant radius is a perfect circle."""
    fig = plt.figure(figsize=(6.2, 6.4))
    ax = fig.add_subplot(projection="polar")
    for (name, r), colour in zip(runs, ("tab:red", "tab:blue", "tab:green", "0.4"), strict=False):
        m, tr = r.metrics, r.trace
        i0 = int(np.searchsorted(tr.t_s, m["evaluated_from_s"]))
        theta, rad = polar(tr.pos_m[i0:], tuple(m["fitted_centre_m"]))
        err_um = (rad - m["fitted_radius_m"]) * 1e6
        ax.plot(
            np.radians(theta),
            100.0 + MAGNIFY_UM * err_um,
            ".",
            ms=0.6,
            color=colour,
            label=f"{name}: G = {m['circular_deviation_m'] * 1e6:.0f} µm",
        )
    ax.set_ylim(0, 100.0 + MAGNIFY_UM * 400)
    ticks = [-200, 0, 200, 400]
    ax.set_yticks([100.0 + MAGNIFY_UM * t for t in ticks], [f"{t:+d} µm" for t in ticks], fontsize=7)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, markerscale=10, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=1)
    return finish(fig, path)


def reversal_figure(run: RunResult, path: Path, title: str, half_s: float = 0.06) -> str:
    """X's true velocity, the converter's reading and the estimate, about the first settled reversal of X (the
    axis', not the reference's: the position loop lags it by about 1/Kp)."""
    tr = run.trace
    m = run.metrics
    late = np.flatnonzero(tr.t_s >= m["evaluated_from_s"])
    v = tr.vel_m_s[late, 0]
    flips = late[np.flatnonzero(np.sign(v[1:]) != np.sign(v[:-1]))]
    t0 = float(tr.t_s[flips[0]]) if len(flips) else float(tr.t_s[late[0]])
    s = (tr.t_s > t0 - half_s) & (tr.t_s < t0 + half_s)
    fig, ax = plt.subplots(figsize=(7, 3.8))
    ax.step(
        tr.t_s[s] - t0, tr.vel_meas_m_s[s, 0] * 1e3, where="post", color="0.6", lw=0.8, label="converter (1 cm/s code)"
    )
    ax.plot(tr.t_s[s] - t0, tr.vel_m_s[s, 0] * 1e3, color="k", lw=1.2, label="true velocity")
    ax.plot(tr.t_s[s] - t0, tr.vel_est_m_s[s, 0] * 1e3, color="tab:blue", lw=1, label="estimate the loop read")
    ax.set_xlabel("time from X's reversal [s]")
    ax.set_ylabel("X velocity [mm/s]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return finish(fig, path)
