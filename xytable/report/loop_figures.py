"""``xytable loop``'s outputs: loop.json, and Bode, Nyquist and the model's step beside the simulated one."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from xytable.analysis import loop, loop_drive
from xytable.core.provenance import stamped
from xytable.physics.params import Params
from xytable.report.loop import STEP_WINDOW_S, Steps, loop_report, not_simulated, simulated_steps

LOOPS = (("velocity_open", "velocity loop $L_v$", "tab:blue"), ("position_open", "position loop $L_x$", "tab:red"))


def _omega(sample_s: float) -> np.ndarray:
    return np.logspace(-1, np.log10(0.999 * np.pi / sample_s), 2000)  # up to Nyquist


def _caption(fig: plt.Figure, params: Params) -> None:
    c = params.controller
    text = f"Kp {c.kp_per_s:g}/s, Kv {c.kv_rad_s:g} rad/s, Ti {c.ti_s:g} s, T {c.sample_s * 1e6:g} µs, "
    text += f"{c.sensors} sensors"
    if c.estimator.models:
        text += f", velocity from the {c.velocity_estimator}{c.estimator.at(c.observer_bandwidth_hz)}" + (
            " with a disturbance state" if c.estimator_disturbance else ""
        )
        text += " and Table 1's friction in its model (not in these linear margins)" if c.estimator_friction else ""
    if params.controller_y is not None:
        y = params.controller_y
        text += f"; Y: Kp {y.kp_per_s:g}, Kv {y.kv_rad_s:g}, Ti {y.ti_s:g}"
    fig.text(0.01, 0.005, text, fontsize=7, color="0.3")


def _save(fig: plt.Figure, path: Path) -> str:
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def bode(params: Params, report: dict[str, Any], path: Path) -> str:
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for axis, name in enumerate("xy"):
        tf_loop = loop.axis_loop(params, axis)
        w = _omega(tf_loop.sample_s)
        for attr, label, colour in LOOPS:
            h = loop.frequency_response(getattr(tf_loop, attr), w)
            style = "-" if axis == 0 else "--"
            ax_m.semilogx(w, 20 * np.log10(np.abs(h)), style, color=colour, lw=1.2, label=f"{label}, {name.upper()}")
            ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(h))), style, color=colour, lw=1.2)
            m = report["axes"][name][attr.replace("_open", "_loop")]
            if m["crossover_rad_s"] and axis == 0:
                ax_m.axvline(m["crossover_rad_s"], color=colour, lw=0.6, alpha=0.6)
                text = f"PM {m['phase_margin_deg']:.1f}° at {m['crossover_rad_s']:.1f} rad/s"
                at = (m["crossover_rad_s"], m["phase_margin_deg"] - 180)
                offset = (5, 8 if attr == "velocity_open" else -14)
                ax_p.annotate(text, at, fontsize=7, color=colour, xytext=offset, textcoords="offset points")
    if "compliant" in report:
        _drive_curves(params, report["compliant"], ax_m, ax_p)
    ax_m.axhline(0, color="k", lw=0.6)
    ax_p.axhline(-180, color="k", lw=0.6)
    ax_m.set_ylabel("magnitude [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_m.set_title("Open loops of the sampled cascade (exact one-sample delay, 250 µs)")
    ax_m.legend(fontsize=7, loc="lower left")
    ax_p.set_ylim(-400, 0)
    for a in (ax_m, ax_p):
        a.grid(alpha=0.3, which="both")
    _caption(fig, params)
    return _save(fig, path)


def _drive_curves(params: Params, drive: dict[str, Any], ax_m: Any, ax_p: Any) -> None:
    """The compliant table's velocity loops, thin, with each axis' resonance marked."""
    for axis, name in enumerate("xy"):
        dl = loop_drive.drive_loop(params, axis, drive["drive"], drive["feedback"])
        w = _omega(params.controller.sample_s)
        h = loop_drive.responses(params, axis, dl.mech, drive["feedback"], w)[0]
        label = f"$L_v$ on the compliant table ({drive['drive']}), {name.upper()}"
        style = "-" if axis == 0 else "--"
        ax_m.semilogx(w, 20 * np.log10(np.abs(h)), style, color="tab:green", lw=0.8, label=label)
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(h))), style, color="tab:green", lw=0.8)
        ax_m.axvline(2 * np.pi * dl.mech.mode_hz, color="tab:green", lw=0.5, ls=":")
        a = drive["axes"][name]
        ax_m.annotate(
            f"{name.upper()} mode {a['resonance_hz']:.0f} Hz, antiresonance {a['antiresonance_hz']:.0f} Hz",
            (2 * np.pi * dl.mech.mode_hz, a["velocity_loop_gain_at_resonance_db"]),
            fontsize=7, color="tab:green", xytext=(-150, 10 - 12 * axis), textcoords="offset points",
        )  # fmt: skip


def nyquist(params: Params, report: dict[str, Any], path: Path) -> str:
    fig, ax = plt.subplots(figsize=(6, 6))
    tf_loop = loop.axis_loop(params, 0)
    w = _omega(tf_loop.sample_s)
    for attr, label, colour in LOOPS:
        h = loop.frequency_response(getattr(tf_loop, attr), w)
        ax.plot(h.real, h.imag, color=colour, lw=1.2, label=f"{label}, X")
        ax.plot(h.real, -h.imag, color=colour, lw=0.8, ls=":")
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
    ax.plot(circle.real, circle.imag, color="0.6", lw=0.6, label="|L| = 1")
    ax.plot([-1], [0], "k+", ms=12, mew=2, label="-1")
    ax.set_xlim(-3, 1.5)
    ax.set_ylim(-3, 1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    margins = report["axes"]["x"]
    pm = [margins[loop]["phase_margin_deg"] for loop in ("velocity_loop", "position_loop")]
    pm_text = ["no crossover" if v is None else f"{v:.1f}°" for v in pm]  # |L| never crosses 1: no margin
    ax.set_title(f"Nyquist, X: PM {pm_text[0]} (velocity), {pm_text[1]} (position)", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    _caption(fig, params)
    return _save(fig, path)


def step(params: Params, report: dict[str, Any], steps: Steps | None, path: Path) -> str:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for axis, ax in enumerate(axes):
        name = "xy"[axis]
        info, sim = report["axes"][name]["step"], report["axes"][name]["simulated_step"]
        if steps is None or info is None or sim is None:
            ax.text(0.5, 0.5, "unstable: no step response", ha="center", transform=ax.transAxes, color="tab:red")
            ax.set_title(f"{name.upper()}: unstable", fontsize=9)
            continue
        t_sim, y_sim = steps[axis]
        t, y = loop.step_response(loop.axis_loop(params, axis), STEP_WINDOW_S)
        ax.plot(t, y, "k-", lw=2.5, alpha=0.35, label="transfer function (python-control)")
        ax.plot(t_sim, y_sim, color="tab:red", lw=1, label=f"simulated, frictionless, {sim['sensors']} sensors")
        ax.axhspan(1 - loop.SETTLING_BAND, 1 + loop.SETTLING_BAND, color="tab:green", alpha=0.12, label="±2% band")
        ax.set_title(
            f"{name.upper()}: overshoot {_fig(info['overshoot_pct'], 1, '.1f')}% / {sim['overshoot_pct']:.1f}%, "
            f"settling {_fig(info['settling_time_s'], 1e3, '.0f')} / {sim['settling_time_s'] * 1e3:.0f} ms "
            "(model / simulated)",
            fontsize=9,
        )
        ax.set_xlabel(f"time after the {sim['step_m'] * 1e3:.2f} mm step [s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("x / x_ref")
    if steps is not None:
        axes[0].legend(fontsize=7, loc="lower right")
    _caption(fig, params)
    return _save(fig, path)


def disturbance(params: Params, report: dict[str, Any], path: Path) -> str:
    """What a force on the axis does (a friction step, with the sign flipped), and the position loop's S and T."""
    fig, (ax_d, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    for axis, name in enumerate("xy"):
        entry = report["axes"][name]
        if entry["disturbance"] is None:
            continue
        lp = loop.axis_loop(params, axis)
        style = "-" if axis == 0 else "--"
        t, x = loop.disturbance_step(lp, STEP_WINDOW_S)
        peak = entry["disturbance"]["step_peak_m_per_n"] * 1e6
        ax_d.plot(t, x * 1e6, style, color="tab:red", lw=1.2, label=f"{name.upper()}: peak {peak:.1f} µm/N")
        w = _omega(lp.sample_s)
        for system, label, colour, key in (
            (lp.sensitivity, "|S|", "tab:blue", "ms"),
            (lp.complementary, "|T|", "tab:green", "mt"),
        ):
            h = np.abs(loop.frequency_response(system, w))
            m = entry["sensitivity"][key]
            ax_s.semilogx(
                w,
                20 * np.log10(h),
                style,
                color=colour,
                lw=1.2,
                label=f"{label}, {name.upper()}: max {m:.3f} ({20 * np.log10(m):+.2f} dB)",
            )
    ax_d.set_xlabel("time after a 1 N step of the force on the axis [s]")
    ax_d.set_ylabel("x [µm]")
    ax_d.set_title("Disturbance to position (f_dist to x; friction enters as -F)", fontsize=9)
    ax_s.set_xlabel("frequency [rad/s]")
    ax_s.set_ylabel("magnitude [dB]")
    ax_s.set_title("Position loop: sensitivity S and complementary sensitivity T", fontsize=9)
    ax_s.set_ylim(-40, 6)
    for a in (ax_d, ax_s):
        a.grid(alpha=0.3, which="both")
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
        else:  # an unstable loop: no response to draw
            a.text(0.5, 0.5, "unstable: no response", ha="center", transform=a.transAxes, color="tab:red")
    _caption(fig, params)
    return _save(fig, path)


def _fig(value: float | None, scale: float, spec: str) -> str:
    """A step figure as the title shows it; python-control's is None where the step never settled."""
    return "—" if value is None else format(value * scale, spec)


def draw(params: Params, report: dict[str, Any], steps: Steps | None, out_dir: Path) -> list[str]:
    return [
        bode(params, report, out_dir / "bode.png"),
        nyquist(params, report, out_dir / "nyquist.png"),
        step(params, report, steps, out_dir / "step.png"),
        disturbance(params, report, out_dir / "disturbance.png"),
    ]


def write(params: Params, out_dir: Path, drive: tuple[str, str] | None = None) -> list[str]:
    """loop.json, bode.png, nyquist.png, step.png and disturbance.png in ``out_dir``; returns their names.
    ``drive`` (its name, the feedback): the compliant table's loops too, in loop.json and the Bode plot."""
    why = not_simulated(params)
    steps = simulated_steps(params) if why is None else None
    report = loop_report(params, steps, *([why] if why else []))
    if drive is not None:
        report["compliant"] = loop_drive.analyse_drive(params, *drive)
    made = stamped(report, sample_s=params.controller.sample_s)  # the servo's loop: no scenario, no run
    (out_dir / "loop.json").write_text(json.dumps(made, indent=2) + "\n")
    return ["loop.json", *draw(params, report, steps, out_dir)]
