"""Figures in the style of the paper's Figs. 6-13 (position, X-Y path, velocity, friction).

Each ``*_figure`` builds and returns the figure (the tests read its axes);
``fig_*`` saves it.  Every figure carries a caption with the scenario and the
network's digest, errors are in µm, and a zoom inset shows a reversal (or,
on the steps, the settling) where the curves are told apart.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis.contour import distance_function
from xytable.analysis.metrics import BLOCK, polar
from xytable.paths.families import CircleFamily, StepsFamily
from xytable.report.figure_parts import (
    caption,
    colour,
    envelope,
    finish,
    label,
    reversal_time,
    skipped_note,
    stride,
    style,
    zoom_inset,
)

if TYPE_CHECKING:
    from xytable.sim.run import RunResult

INSET_HALF_S = 0.04  # +-40 ms about a reversal: a tenth of the paper's circle, the glitch and its decay


def _is_steps(runs: Sequence[RunResult]) -> bool:
    return runs[0].path.family(StepsFamily) is not None


def _settling_inset(ax: plt.Axes, runs: Sequence[RunResult], scale: float) -> None:
    """On the steps: the end of the first X step's interval, where each run has stuck with its settling error."""
    r = runs[0]
    t_end = 0.5 * r.path.period_s
    lines = [(x.trace.t_s, x.trace.pos_m[:, 0] * scale, {"color": colour(x), "lw": 1, "ls": style(x)}) for x in runs]
    lines.append((r.trace.t_s, r.trace.ref_m[:, 0] * scale, {"color": "k", "lw": 0.8, "ls": "--"}))
    zoom_inset(ax, lines, 0.75 * t_end, 0.24 * t_end, bounds=(0.55, 0.25, 0.4, 0.4), title="settled: µm apart")


def position_figure(runs: Sequence[RunResult], title: str, floor: RunResult | None = None) -> plt.Figure:
    """X position against time with the reference and a zoom inset; below, in µm, the error that friction
    adds (each run's position against the frictionless ``floor``'s), or the X error if there is no floor."""
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, height_ratios=(2, 1.2))
    ref = runs[0].trace
    ax.plot(*envelope(ref.t_s, lambda s: ref.ref_m[s, 0] * 1e3), "k--", lw=1, label="reference")
    for r in runs:
        tr = r.trace
        ax.plot(
            *envelope(tr.t_s, lambda s, tr=tr: tr.pos_m[s, 0] * 1e3),
            color=colour(r),
            ls=style(r),
            lw=1.2,
            label=label(r),
        )
        base = floor.trace.pos_m[:, 0] if floor is not None else tr.ref_m[:, 0]
        error = lambda s, tr=tr, base=base: (base[s] - tr.pos_m[s, 0]) * 1e6  # noqa: E731
        ax_err.plot(*envelope(tr.t_s, error), color=colour(r), ls=style(r), lw=1)
    if _is_steps(runs):
        _settling_inset(ax, runs, 1e3)
        ax_err.set_yscale("symlog", linthresh=10.0)  # the edges' millimetres and the settled micrometres
    else:
        t0 = reversal_time(runs[0])
        if t0 is not None:
            lines = [(r.trace.t_s, r.trace.pos_m[:, 0] * 1e3, {"color": colour(r), "lw": 1}) for r in runs]
            zoom_inset(ax, lines, t0, INSET_HALF_S, bounds=(0.62, 0.55, 0.34, 0.4), title="X reversal [mm]")
    ax.set_ylabel("x position [mm]")
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=8)
    if floor is not None:
        ax_err.set_ylabel("friction's error: x_floor - x [µm]")
    else:
        ax_err.set_ylabel("x error ref - actual [µm]")
    ax_err.set_xlabel("time [s]")
    for a in (ax, ax_err):
        a.grid(alpha=0.3)
    caption(fig, runs)
    return fig


RADIAL_CELLS = (1440, 480)  # angle x radius: finer than the panel's pixels, so the cells draw as the points


def _radial_cells(pos: np.ndarray, centre: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The radial scatter (angle in degrees, radius in m) as the centres of the cells of a grid finer than
    the pixels that its points touch, found a block at a time: the picture of every sample, at the cost of
    the grid rather than of the run's length."""
    blocks = [slice(b, b + BLOCK) for b in range(0, len(pos), BLOCK)]
    lo, hi = np.inf, -np.inf  # the radii's range first, then the cells they fill
    for b in blocks:
        rad = polar(pos[b], centre)[1]
        lo, hi = min(lo, float(np.nanmin(rad))), max(hi, float(np.nanmax(rad)))
    na, nr = RADIAL_CELLS
    occupied = np.zeros((na, nr), bool)
    for b in blocks:
        theta, rad = polar(pos[b], centre)
        ok = np.isfinite(rad)
        ia = np.minimum((theta[ok] * (na / 360.0)).astype(np.int32), na - 1)
        ir = np.minimum(((rad[ok] - lo) * (nr / max(hi - lo, 1e-300))).astype(np.int32), nr - 1)
        occupied[ia, ir] = True
    ia, ir = np.nonzero(occupied)
    return (ia + 0.5) * (360.0 / na), lo + (ir + 0.5) * ((hi - lo) / nr)


def _radial_panel(ax: plt.Axes, runs: Sequence[RunResult]) -> None:
    for r in runs:  # radial error about the fitted centre, the steady revolutions
        m, tr = r.metrics, r.trace
        i0 = int(np.searchsorted(tr.t_s, m["evaluated_from_s"]))
        theta, rad = _radial_cells(tr.pos_m[i0:], tuple(m["fitted_centre_m"]))
        ax.plot(
            theta,
            (rad - m["fitted_radius_m"]) * 1e6,
            ".",
            ms=1,
            color=colour(r),
            label=f"{label(r)}: G = {m['circular_deviation_m'] * 1e6:.0f} µm",
        )
    for a in (90, 180, 270):
        ax.axvline(a, color="k", lw=0.5, alpha=0.4)
    ax.set_xlabel("angle on the circle [deg] (axis reversals at 0, 90, 180, 270)")
    ax.set_ylabel("radial error about the LS centre [µm]")
    ax.set_xlim(0, 360)
    ax.legend(fontsize=7, markerscale=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    ax.set_title("radial error against angle")


def _contour_panel(ax: plt.Axes, runs: Sequence[RunResult]) -> None:
    for r in runs:
        tr, p = r.trace, r.path
        geometry = {"period_s": p.period_s, "corners": p.corners(), "distance": p.distance_m}
        measure = distance_function(tr.pos_m[:1], tr.t_s, tr.ref_m, **geometry)
        error = lambda s, tr=tr, measure=measure: measure(tr.pos_m[s]) * 1e6  # noqa: E731
        ax.plot(*envelope(tr.t_s, error), color=colour(r), ls=style(r), lw=1, label=label(r))
    if runs[0].run_in.s > 0:
        ax.axvspan(0.0, runs[0].run_in.s, color="0.9", lw=0, label="run-in (not in the metrics)")
    if _is_steps(runs):
        ax.set_yscale("symlog", linthresh=10.0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance to the commanded path [µm]")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    ax.set_title("contour error against time")


def trajectory_figure(runs: Sequence[RunResult], title: str) -> plt.Figure:
    """The X-Y path at full scale, and beside it the error magnified: radial against angle on the circle
    (every run, the oracle and the floor among them), contour error against time elsewhere."""
    fig, (ax, ax_err) = plt.subplots(1, 2, figsize=(11, 5.6))
    ref = runs[0].trace
    k = stride(len(ref.t_s))
    ax.plot(ref.ref_m[k, 0] * 1e3, ref.ref_m[k, 1] * 1e3, "k--", lw=1, label="reference")
    for r in runs:
        k = stride(len(r.trace.t_s))
        ax.plot(
            r.trace.pos_m[k, 0] * 1e3, r.trace.pos_m[k, 1] * 1e3, color=colour(r), ls=style(r), lw=1.1, label=label(r)
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3)
    ax.grid(alpha=0.3)
    measured = all(r.metrics.get("circular_deviation_m") is not None for r in runs)
    if runs[0].path.family(CircleFamily) is not None and measured:
        _radial_panel(ax_err, runs)
    else:
        _contour_panel(ax_err, runs)
        skipped_note(ax_err, runs, "circle")
    ax_err.grid(alpha=0.3)
    caption(fig, runs)
    return fig


def velocity_figure(runs: Sequence[RunResult], title: str) -> plt.Figure:
    """X velocity against time with the reference velocity and a reversal inset; the deviation below."""
    fig, (ax, ax_err) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, height_ratios=(2, 1.2))
    ref = runs[0].trace
    ax.plot(*envelope(ref.t_s, ref.ref_vel_m_s[:, 0]), "k--", lw=1, label="ref. velocity")
    for r in runs:
        tr = r.trace
        ax.plot(*envelope(tr.t_s, tr.vel_m_s[:, 0]), color=colour(r), ls=style(r), lw=1, label=label(r))
        error = lambda s, tr=tr: (tr.ref_vel_m_s[s, 0] - tr.vel_m_s[s, 0]) * 1e3  # noqa: E731
        ax_err.plot(*envelope(tr.t_s, error), color=colour(r), ls=style(r), lw=0.8)
    t0 = reversal_time(runs[0])
    if t0 is not None:
        lines = [(r.trace.t_s, r.trace.vel_m_s[:, 0] * 1e3, {"color": colour(r), "lw": 1}) for r in runs]
        zoom_inset(ax, lines, t0, INSET_HALF_S, bounds=(0.62, 0.55, 0.34, 0.4), title="at the reversal [mm/s]")
    ax.set_ylabel("x velocity [m/s]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower left")
    ax_err.set_ylabel("ref - actual [mm/s]")
    ax_err.set_xlabel("time [s]")
    for a in (ax, ax_err):
        a.grid(alpha=0.3)
    caption(fig, runs)
    return fig


def friction_figure(run: RunResult, title: str) -> plt.Figure:
    """The friction acting on the X axis against the compensator's output u_c, with a reversal inset."""
    tr = run.trace
    fig, ax = plt.subplots(figsize=(7, 4.4))
    ax.plot(*envelope(tr.t_s, tr.friction_n[:, 0]), color="k", lw=1.2, label="simulated friction F")
    ax.plot(*envelope(tr.t_s, tr.u_c_n[:, 0]), color=colour(run), lw=0.9, alpha=0.8, label=f"{label(run)} output u_c")
    steps = _is_steps([run])  # on the steps: the return stroke's reversal, where the network holds the axis
    t0 = reversal_time(run, after_s=0.5 * run.path.period_s if steps else None)
    if t0 is not None:
        lines: list[tuple[np.ndarray, np.ndarray, dict[str, Any]]] = [
            (tr.t_s, tr.friction_n[:, 0], {"color": "k", "lw": 1}),
            (tr.t_s, tr.u_c_n[:, 0], {"color": colour(run)}),
        ]
        half = 4 * INSET_HALF_S if steps else INSET_HALF_S / 2
        zoom_inset(ax, lines, t0 + (half if steps else 0.0), half, bounds=(0.6, 0.1, 0.36, 0.36), title="at a reversal")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    caption(fig, [run])
    return fig


def run_figures(
    runs: Sequence[RunResult], out_dir: Path, *, first: int = 6, extra: Sequence[RunResult] = ()
) -> list[str]:
    """Figures for one case: position, trajectory, velocity (Figs. 6-8 or 10-12), and friction if compensated.

    ``extra`` runs (the model oracle, the frictionless floor) join the trajectory figure, where their
    errors are read against the others'; the floor (the run on the frictionless plant) is also what the
    position figure's lower panel subtracts, to show the error friction adds.
    """
    floor = next((r for r in extra if r.friction == "frictionless"), None)
    out_dir = Path(out_dir)
    case = {"circle": "case (a)", "steps": "case (b)"}.get(runs[0].scenario, runs[0].scenario)
    figures = [  # built, saved and closed one at a time: one figure's memory at once
        (f"fig{first:02d}_x_position.png", lambda: position_figure(runs, f"X-position time response, {case}", floor)),
        (
            f"fig{first + 1:02d}_xy_trajectory.png",
            lambda: trajectory_figure([*runs, *extra], f"Position trajectory, {case}"),
        ),
        (f"fig{first + 2:02d}_x_velocity.png", lambda: velocity_figure(runs, f"Velocity time response (X), {case}")),
    ]
    compensated = [r for r in runs if r.compensator != "none"]
    if compensated:
        r = next(
            (r for r in compensated if r.compensator_laws and r.compensator_laws[0].uses_network), compensated[0]
        )  # the network's run where there is one: the paper's Fig. 9 and 13
        title = f"Friction and compensator, {case}"
        figures.append((f"fig{first + 3:02d}_friction.png", lambda: friction_figure(r, title)))
    return [finish(make(), out_dir / name) for name, make in figures]
