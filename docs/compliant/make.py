"""Regenerate docs/compliant/: the compliant feed drive's measurements, tables.md and tables.json.

* the axial mode against its closed form, for MuJoCo's integrators and steps;
* the twin against MuJoCo in the closed loop, on held-out scenarios;
* every compensator under both feedbacks, preloaded and with 5 um of play: G of the tool and of the motor,
  each over seeded repeats with its 95% interval;
* the ballbar's backlash on the simulated circular test of the drive with play, and the lost motion held
  over the half-circle against the arc left out after each reversal (``held.py``).

From the checkout::

    python docs/compliant/make.py            # about ten minutes on 2 cores (the compiled engine)
    python docs/compliant/make.py --quick    # one repeat, one circle: a look, not the page's numbers
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # this checkout's xytable, not an installed one

import numpy as np  # noqa: E402
from held import held_lines, held_rows  # noqa: E402  (beside this script)

from xytable import Params  # noqa: E402
from xytable.analysis.loop_drive import analyse_drive, closed_matrix  # noqa: E402
from xytable.analysis.metrics import circle_metrics  # noqa: E402
from xytable.analysis.mode import measure_mode  # noqa: E402
from xytable.analysis.spread import summary  # noqa: E402
from xytable.batch import run_batch, variant  # noqa: E402
from xytable.control.compensators import COMPENSATORS  # noqa: E402
from xytable.physics.compliant_model import compliant_axes, load_compliant_model  # noqa: E402
from xytable.physics.drive import axis_drives, drive  # noqa: E402
from xytable.sim.circular_test import simulate  # noqa: E402
from xytable.sim.ensemble import variants  # noqa: E402
from xytable.sim.run import run  # noqa: E402
from xytable.sim.scenario import Scenario  # noqa: E402

INTEGRATORS = ("Euler", "implicitfast", "discrete", "RK4")
SUBSTEPS = (1, 2, 4, 8, 16)
CIRCLES = [(0.1, 0.5), (0.05, 0.8)]  # radius m, Hz: the default circle, and a small fast one (v^2/R = 1.3)
FEEDBACKS = ("semi-closed", "closed")
DRIVES = ("preloaded", "backlash-5um")
REPEATS, SEED = 4, 0
BACKLASH_UM = (3.0, 5.0, 10.0)
BACKLASH_CIRCLES = [(0.1, 0.1), (0.05, 0.05), (0.15, 0.15), (0.15, 0.2), (0.1, 0.314)]  # radius m, feed m/s
KV_SWEEP = (40.0, 1000.0, 1500.0, 2500.0)
SENSORS = ("paper", "encoder")
ENDS = ("x_pos", "x_neg", "y_pos", "y_neg")
LABELS = ("X+", "X-", "Y+", "Y-")  # the same ends, as the report labels them
LOOPS = {"Table 1 (Kv 40 rad/s)": {}, "Kv 251 rad/s, Kp 30/s": {"kv_rad_s": 251.0, "kp_per_s": 30.0}}
TWIN_CASES = [
    dict(path="circle", radius_m=0.037, frequency_hz=0.8, drive="backlash-5um", feedback="semi-closed"),
    dict(path="square", compensator="nn", drive="backlash-10um", feedback="closed"),
    dict(path="eight", friction="lugre", drive="preloaded", feedback="closed", compensator="feedforward"),
]


def modes() -> list[dict]:
    rows = []
    for integrator in INTEGRATORS:
        for n in SUBSTEPS:
            model = load_compliant_model(substeps=n, integrator=integrator)
            for name, axis in zip("XY", compliant_axes(model, Params(), drive("preloaded")), strict=True):
                m = measure_mode(model, axis)
                rows.append({"integrator": integrator, "substeps": n, "axis": name, "omega_h": m.omega_h,
                             "closed_form_hz": m.closed_form_hz, "measured_hz": m.measured_hz,
                             "error": m.error, "kept_per_cycle": m.kept_per_cycle})  # fmt: skip
    return rows


def twins(duration_s: float) -> list[dict]:
    rows = []
    for case in TWIN_CASES:
        kw = {k: v for k, v in case.items() if k != "path"}
        mj = run(case["path"], plant="compliant", duration_s=duration_s, metrics=False, **kw)
        tw = run(case["path"], plant="compliant-analytic", duration_s=duration_s, metrics=False, **kw)
        assert mj.drive is not None and tw.drive is not None
        rows.append({**case, "duration_s": duration_s,
                     "carriage_max_m": float(np.abs(mj.trace.pos_m - tw.trace.pos_m).max()),
                     "motor_max_m": float(np.abs(mj.drive.motor_pos_m - tw.drive.motor_pos_m).max())})  # fmt: skip
    return rows


def loops() -> list[dict]:
    """The mode in the linear loop (xytable loop --plant compliant): per Kv, with the encoder (the paper's
    converters refuse a Kv past about 1300 rad/s for their code size alone)."""
    rows = []
    for kv in KV_SWEEP:
        params = Params().with_changes(controller={"sensors": "encoder", "kv_rad_s": kv})
        for fb in FEEDBACKS:
            for name, a in analyse_drive(params, "preloaded", fb)["axes"].items():
                rows.append({"kv_rad_s": kv, "feedback": fb, "axis": name, **a})
    return rows


def onset(axis: int, feedback: str = "semi-closed") -> float:
    """The lowest Kv (rad/s, to 1 rad/s) at which the compliant table's closed loop on ``axis`` has a pole on
    or outside the unit circle (encoder sensors), by bisection."""
    mech = axis_drives(Params(), drive("preloaded"))[axis]

    def unstable(kv: float) -> bool:
        params = Params().with_changes(controller={"sensors": "encoder", "kv_rad_s": kv})
        return bool(np.max(np.abs(np.linalg.eigvals(closed_matrix(params, axis, mech, feedback)))) >= 1.0)

    lo, hi = 40.0, 6000.0
    while hi - lo > 1.0:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def _circle(r: Any, pos: np.ndarray) -> tuple[float, float]:
    """G and the largest reversal spike of ``pos`` over the run's steady revolutions (m)."""
    m = circle_metrics(
        r.trace.t_s, pos, period_s=r.path.period_s, settle_s=r.run_in.s, nominal_radius_m=r.path.radius_m
    )
    return float(m["circular_deviation_m"]), float(m["max_reversal_spike_m"])


def compensators(circles: list, repeats: int) -> list[dict]:
    """G and the spike of the tool (the carriage) and of the motor, per sensor, compensator, feedback, drive
    and circle, over seeded repeats."""
    names = [c.name for c in COMPENSATORS.builtin()]
    draws = variants(repeats, SEED)
    specs, keys = [], []
    for key in itertools.product(circles, SENSORS, FEEDBACKS, DRIVES, names):
        (radius, hz), sensors, fb, dr, comp = key
        base = Scenario.from_names(
            "circle", radius_m=radius, frequency_hz=hz, compensator=comp, plant="compliant-analytic", drive=dr,
            feedback=fb, **{"controller.sensors": sensors},
        )  # fmt: skip
        specs += [base if v is None else variant(base, *v) for v in draws]
        keys += [key] * len(draws)
    rows: dict[tuple, dict[str, list[float]]] = {}
    for key, r in zip(keys, run_batch(specs), strict=True):
        row = rows.setdefault(key, {"tool_g": [], "motor_g": [], "tool_spike": [], "motor_spike": []})
        for side, pos in (("tool", r.trace.pos_m), ("motor", r.drive.motor_pos_m)):
            g, spike = _circle(r, pos)
            row[f"{side}_g"].append(g)
            row[f"{side}_spike"].append(spike)
    out = []
    for ((radius, hz), sensors, fb, dr, comp), v in rows.items():
        where = {"radius_m": radius, "frequency_hz": hz, "sensors": sensors, "feedback": fb, "drive": dr}
        out.append({**where, "compensator": comp, **{f"{k}_m": summary(x) for k, x in v.items()}})
    return out


def backlash(sizes: tuple, circles: list) -> list[dict]:
    """The ballbar's backlash per end on the circular test of the drive with play (encoder sensors, the twin,
    equal to MuJoCo's table): at Kv 251 on every circle, at Table 1's gains on the first and the last."""
    rows = []
    for i, ((radius, feed), (loop, gains)) in enumerate(itertools.product(circles, LOOPS.items())):
        if not gains and 0 < i // len(LOOPS) < len(circles) - 1:
            continue
        params = Params().with_changes(controller={"sensors": "encoder", **gains})
        for fb in FEEDBACKS:
            for b in sizes:
                rep = simulate(compensator="none", radius_m=radius, feed_m_s=feed, params=params,
                               plant="compliant-analytic", drive=f"backlash-{b:g}um", feedback=fb)  # fmt: skip
                d = rep["diagnostics"]
                ends = {
                    e: (d[f"backlash_{e}_m"], d[f"backlash_{e}_noise_m"]) for e in ("x_pos", "x_neg", "y_pos", "y_neg")
                }
                rows.append({"radius_m": radius, "feed_m_s": feed, "loop": loop, "feedback": fb,
                             "backlash_m": b * 1e-6, "found": ends, "after_deg": d["backlash_after_deg"],
                             "g_m": rep["bidirectional_deviation_m"]})  # fmt: skip
    return rows


def _pm(s: dict, scale: float = 1e6) -> str:
    if s["lo"] is None:
        return f"{s['mean'] * scale:.1f}"
    return f"{s['mean'] * scale:.1f} ({s['lo'] * scale:.1f}–{s['hi'] * scale:.1f})"


def _nan(x: float, fmt: str, missing: str = "–") -> str:
    return missing if np.isnan(x) else format(x, fmt)


def mode_lines(rows: list[dict]) -> list[str]:
    out = ["### The axial mode, measured against its closed form", "",
           "| integrator | steps a sample | axis | ω·h | closed form Hz | measured Hz | error | amplitude kept |",
           "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        out.append(
            f"| {r['integrator']} | {r['substeps']} | {r['axis']} | {r['omega_h']:.3f} | {r['closed_form_hz']:.2f} | "
            f"{_nan(r['measured_hz'], '.2f', 'diverged')} | {_nan(r['error'] * 100, '+.3f')}% | "
            f"{_nan(r['kept_per_cycle'], '.4f')} |"
        )
    return out


def twin_lines(rows: list[dict]) -> list[str]:
    out = ["### The twin against MuJoCo, closed loop (paper sensors)", "",
           "| path | drive | feedback | other keys | s | carriage, max m | rotor, max m |",
           "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        other = ", ".join(
            f"{k} {v}" for k, v in r.items() if k in ("compensator", "friction", "radius_m", "frequency_hz")
        )
        out.append(
            f"| {r['path']} | {r['drive']} | {r['feedback']} | {other} | {r['duration_s']:g} | "
            f"{r['carriage_max_m']:.1e} | {r['motor_max_m']:.1e} |"
        )
    return out


def loop_lines(rows: list[dict]) -> list[str]:
    out = ["### The mode in the loop (encoder sensors, the preloaded drive)", "",
           "| Kv rad/s | feedback | axis | velocity loop at the mode, dB (rigid) | velocity loop GM dB (if stable) | "
           "largest closed-loop pole | stable |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        gm, stable = r["velocity_loop"]["gain_margin_db"], "yes" if r["stable"] else "no"
        out.append(
            f"| {r['kv_rad_s']:g} | {r['feedback']} | {r['axis'].upper()} | "
            f"{r['velocity_loop_gain_at_resonance_db']:.1f} ({r['rigid_velocity_loop_gain_at_resonance_db']:.1f}) | "
            f"{'–' if gm is None or not r['stable'] else f'{gm:.1f}'} | {r['largest_pole_radius']:.4f} | {stable} |"
        )
    return out


def compensator_lines(data: dict) -> list[str]:
    out = [f"### Every compensator on the compliant table: µm, mean (95% interval) of {data['repeats']} repeats",
           "", "The compliant twin (equal to MuJoCo, above).  *tool*: the carriage, what a ballbar measures; "
           "*motor*: the rotor in screw units, what its encoder sees.  Each cell: tool / motor.", ""]  # fmt: skip
    head = " | ".join(f"{fb}, {dr}" for fb in FEEDBACKS for dr in DRIVES)
    for (radius, hz), sensors in itertools.product(data["circles"], SENSORS):
        rows = [
            r for r in data["compensators"] if (r["radius_m"], r["frequency_hz"], r["sensors"]) == (radius, hz, sensors)
        ]
        for what in ("g", "spike"):
            title = "G" if what == "g" else "the largest reversal spike"
            out += [f"**{title}, {radius * 1000:g} mm at {hz:g} Hz, {sensors} sensors**", "",
                    f"| compensator | {head} |", "|---|" + "---|" * (len(FEEDBACKS) * len(DRIVES))]  # fmt: skip
            for comp in dict.fromkeys(r["compensator"] for r in rows):
                cells = []
                for fb, dr in itertools.product(FEEDBACKS, DRIVES):
                    r = next(x for x in rows if (x["compensator"], x["feedback"], x["drive"]) == (comp, fb, dr))
                    cells.append(f"{_pm(r[f'tool_{what}_m'])} / {_pm(r[f'motor_{what}_m'])}")
                out.append(f"| {comp} | " + " | ".join(cells) + " |")
            out.append("")
    return out


def backlash_lines(rows: list[dict]) -> list[str]:
    out = ["### The ballbar's backlash on the drive with play (encoder sensors, none)", "",
           "Each end's backlash and its noise, µm, as `xytable circular-test` reports them; *after*: the arc "
           "after the reversals the held lost motion was read beyond, per end (– where friction's lost motion "
           "did not settle by 30°, and the jump at the reversal was read).", "",
           "| circle | loop | feedback | play µm | X+ | X− | Y+ | Y− | after X+ / X− / Y+ / Y− | G µm |",
           "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        ends = " | ".join(f"{m * 1e6:.2f} ± {n * 1e6:.2f}" for m, n in r["found"].values())
        after = " / ".join("–" if r["after_deg"][e] is None else f"{r['after_deg'][e]:g}°" for e in LABELS)
        circle = f"{r['radius_m'] * 1e3:g} mm at {r['feed_m_s']:g} m/s"
        out.append(f"| {circle} | {r['loop']} | {r['feedback']} | {r['backlash_m'] * 1e6:g} | {ends} | {after} "
                   f"| {r['g_m'] * 1e6:.1f} |")  # fmt: skip
    return out


def markdown(data: dict) -> str:
    out = ["<!-- written by docs/compliant/make.py: edit that, not this -->", ""]
    onset_line = (
        "The lowest Kv at which the loop is unstable (semi-closed, encoder), by bisection to 1 rad/s: "
        + ", ".join(f"{axis.upper()} {kv:.0f} rad/s" for axis, kv in data["onset_kv_rad_s"].items())
    )
    out += [*mode_lines(data["modes"]), "", *loop_lines(data["loops"]), "", onset_line + ".", ""]
    out += [*twin_lines(data["twins"]), ""]
    out += compensator_lines(data)
    out += [*backlash_lines(data["backlash"]), ""]
    out += held_lines(data["held"])
    return "\n".join(out) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat, one circle, one play: a look")
    args = parser.parse_args()
    circles, repeats = (CIRCLES[:1], 1) if args.quick else (CIRCLES, REPEATS)
    data = {
        "circles": circles,
        "repeats": repeats,
        "modes": modes(),
        "loops": loops(),
        "onset_kv_rad_s": {"x": onset(0), "y": onset(1)},
        "twins": twins(1.0 if args.quick else 3.0),
        "compensators": compensators(circles, repeats),
        "backlash": backlash(
            BACKLASH_UM[1:2] if args.quick else BACKLASH_UM, BACKLASH_CIRCLES[:1] if args.quick else BACKLASH_CIRCLES
        ),
        "held": held_rows(args.quick),
    }
    if args.quick:
        print(markdown(data))
        return
    (HERE / "tables.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    (HERE / "tables.md").write_text(markdown(data))
    print(f"wrote {HERE / 'tables.md'} and tables.json")


if __name__ == "__main__":
    main()
