"""Figures in the style of the paper's Figs. 6-13 (position, X-Y path, velocity, friction)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.contour import path_distances_m
from xytable.analysis.metrics import polar

if TYPE_CHECKING:
    from xytable.sim.run import RunResult

COLOURS = {"none": "tab:red", "model": "tab:green", "nn": "tab:blue"}
LABELS = {"none": "w/o compensator", "model": "model (oracle)", "nn": "w/ NN compensator"}


def _label(r: RunResult) -> str:
    return LABELS.get(r.compensator, r.compensator)


def _colour(r: RunResult) -> str:
    return COLOURS.get(r.compensator, "tab:gray")


def _finish(fig: plt.Figure, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def fig_position(runs: Sequence[RunResult], path: Path, title: str) -> str:
    """X position against time with the reference, and the X error magnified below."""
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, height_ratios=(2, 1))
    ref = runs[0].trace
    ax.plot(ref.t, ref.ref[:, 0] * 1e3, "k--", lw=1, label="reference")
    for r in runs:
        tr = r.trace
        ax.plot(tr.t, tr.pos[:, 0] * 1e3, color=_colour(r), lw=1.2, label=_label(r))
        ax_err.plot(tr.t, (tr.ref[:, 0] - tr.pos[:, 0]) * 1e3, color=_colour(r), lw=1)
    ax.set_ylabel("x position [mm]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    ax_err.set_ylabel("x error [mm]")
    ax_err.set_xlabel("time [s]")
    for a in (ax, ax_err):
        a.grid(alpha=0.3)
    return _finish(fig, path)


def fig_trajectory(runs: Sequence[RunResult], path: Path, title: str) -> str:
    """The X-Y path at full scale, and beside it the contour error magnified."""
    fig, (ax, ax_err) = plt.subplots(1, 2, figsize=(11, 5))
    ref = runs[0].trace
    ax.plot(ref.ref[:, 0] * 1e3, ref.ref[:, 1] * 1e3, "k--", lw=1, label="reference")
    for r in runs:
        ax.plot(r.trace.pos[:, 0] * 1e3, r.trace.pos[:, 1] * 1e3, color=_colour(r), lw=1.2, label=_label(r))
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    if all(r.metrics.get("circular_deviation_m") is not None for r in runs):
        for r in runs:  # radial error about the fitted centre, one steady revolution
            m, tr = r.metrics, r.trace
            sel = tr.t >= m["evaluated_from_s"]
            theta, rad = polar(tr.pos[sel], tuple(m["fitted_centre_m"]))
            order = np.argsort(theta, kind="stable")
            ax_err.plot(
                theta[order],
                (rad[order] - m["fitted_radius_m"]) * 1e6,
                ".",
                ms=1,
                color=_colour(r),
                label=f"{_label(r)}: G = {m['circular_deviation_m'] * 1e6:.0f} µm",
            )
        for a in (90, 180, 270):
            ax_err.axvline(a, color="k", lw=0.5, alpha=0.4)
        ax_err.set_xlabel("angle on the circle [deg] (axis reversals at 0, 90, 180, 270)")
        ax_err.set_ylabel("radial error about the LS centre [µm]")
        ax_err.set_xlim(0, 360)
        ax_err.legend(fontsize=8, markerscale=8)
        ax_err.set_title("radial error against angle (a ballbar plot)")
    else:
        for r in runs:
            tr, p = r.trace, r.path
            geometry = {"period_s": p.period_s, "corners": p.corners(), "distance": p.distance_m}
            err = path_distances_m(tr.pos, tr.t, tr.ref, **geometry)
            ax_err.plot(tr.t, err * 1e6, color=_colour(r), lw=1, label=_label(r))
        if runs[0].path.run_in_s > 0:
            ax_err.axvspan(0.0, runs[0].path.run_in_s, color="0.9", lw=0, label="run-in (not in the metrics)")
        ax_err.set_xlabel("time [s]")
        ax_err.set_ylabel("distance to the commanded path [µm]")
        ax_err.legend(fontsize=8)
        ax_err.set_title("contour error")
    ax_err.grid(alpha=0.3)
    return _finish(fig, path)


def fig_velocity(runs: Sequence[RunResult], path: Path, title: str) -> str:
    """X velocity against time with the reference velocity, and the deviation below."""
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, height_ratios=(2, 1))
    ref = runs[0].trace
    ax.plot(ref.t, ref.ref_vel[:, 0], "k--", lw=1, label="ref. velocity")
    for r in runs:
        tr = r.trace
        ax.plot(tr.t, tr.vel[:, 0], color=_colour(r), lw=1, label=_label(r))
        ax_err.plot(tr.t, (tr.ref_vel[:, 0] - tr.vel[:, 0]) * 1e3, color=_colour(r), lw=0.8)
    ax.set_ylabel("x velocity [m/s]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper right")
    ax_err.set_ylabel("ref - actual [mm/s]")
    ax_err.set_xlabel("time [s]")
    for a in (ax, ax_err):
        a.grid(alpha=0.3)
    return _finish(fig, path)


def fig_friction(run: RunResult, path: Path, title: str) -> str:
    """The friction acting on the X axis against the compensator's output u_c."""
    tr = run.trace
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(tr.t, tr.friction[:, 0], color="k", lw=1.2, label="simulated friction F")
    ax.plot(tr.t, tr.u_c[:, 0], color=_colour(run), lw=0.9, alpha=0.8, label=f"{_label(run)} output u_c")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    return _finish(fig, path)


def run_figures(runs: Sequence[RunResult], out_dir: Path, *, first: int = 6) -> list[str]:
    """Figures for one case: position, trajectory, velocity (Figs. 6-8 or 10-12), and friction if compensated."""
    out_dir = Path(out_dir)
    case = {"circle": "case (a)", "steps": "case (b)"}.get(runs[0].scenario, runs[0].scenario)
    names = [
        fig_position(runs, out_dir / f"fig{first:02d}_x_position.png", f"X-position time response, {case}"),
        fig_trajectory(runs, out_dir / f"fig{first + 1:02d}_xy_trajectory.png", f"Position trajectory, {case}"),
        fig_velocity(runs, out_dir / f"fig{first + 2:02d}_x_velocity.png", f"Velocity time response (X), {case}"),
    ]
    compensated = [r for r in runs if r.compensator != "none"]
    if compensated:
        r = next((r for r in compensated if r.compensator == "nn"), compensated[0])
        names.append(fig_friction(r, out_dir / f"fig{first + 3:02d}_friction.png", f"Friction and compensator, {case}"))
    return names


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
    return _finish(fig, path)
