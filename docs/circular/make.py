"""Regenerate docs/circular/: the example sheet, and backlash.md / backlash.json.

The sheet (report.json, report.md, report.html, polar.png) is ``xytable circular-test --compensator none,nn
--repeats 8`` on Table 1's plant.  backlash.md is the diagnosis of that plant (friction, no backlash) on
several circles, both sensor models, with and without the network, each over seeded repeats; and a geometric
backlash injected into its passes, with and without friction.  From the checkout::

    python docs/circular/make.py            # about a minute on 2 cores (the compiled engine)
    python docs/circular/make.py --quick    # one repeat, two circles: a look, not the page's numbers
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # this checkout's xytable, not an installed one

import numpy as np  # noqa: E402

from xytable import Params  # noqa: E402
from xytable.analysis import ballbar  # noqa: E402
from xytable.analysis.circular import evaluate_paths  # noqa: E402
from xytable.analysis.metrics import polar  # noqa: E402
from xytable.analysis.spread import summary  # noqa: E402
from xytable.batch import run_batch  # noqa: E402
from xytable.cli import main  # noqa: E402
from xytable.sim.circular_test import pass_runs, report_of  # noqa: E402
from xytable.sim.ensemble import offset_params, variants  # noqa: E402
from xytable.sim.scenario import Scenario  # noqa: E402

CIRCLES = [(0.05, 0.02), (0.1, 0.1), (0.1, 0.314), (0.15, 0.5)]  # radius m, feed m/s
SENSORS = ("paper", "encoder")
COMPENSATORS = ("none", "nn")
REPEATS, SEED = 3, 0
INJECTED_UM = (3.0, 5.0, 10.0)
INJECTED_INTO = [("encoder", "karnopp"), ("encoder", "frictionless"), ("paper", "karnopp")]  # on the default circle
ENDS = {"x_pos": "X+", "x_neg": "X-", "y_pos": "Y+", "y_neg": "Y-"}


def sheet() -> None:
    """The example sheet, as circular-test writes it."""
    with tempfile.TemporaryDirectory() as tmp:
        argv = ["circular-test", "--compensator", "none,nn", "--repeats", "8", "--out", f"{tmp}/ct", "--quiet"]
        argv += ["--machine", "xytable (simulated, Table 1)", "--operator", "xytable circular-test"]
        if main(argv) != 0:
            raise SystemExit("circular-test failed")
        for name in ("report.json", "report.md", "report.html", "polar.png"):
            shutil.copy(Path(tmp) / "ct" / name, HERE / name)


def reports(sensors: str, compensator: str, radius: float, feed: float, friction: str = "karnopp") -> list[dict]:
    """Every seeded repeat's report (circular-test --repeats keeps the first, and the figures' spread)."""
    params = Params().with_changes(controller={"sensors": sensors})
    calls = [
        pass_runs(
            compensator=compensator,
            radius_m=radius,
            feed_m_s=feed,
            friction=friction,
            params=params if v is None else offset_params(params, v[1]),
            start_phase=0.0 if v is None else v[0],
        )
        for v in variants(REPEATS, SEED)
    ]
    results = run_batch([Scenario.from_names(**c) for pair in calls for c in pair])
    return [report_of(results[2 * i : 2 * i + 2], feed_m_s=feed) for i in range(len(calls))]


def held_steps(rep: dict) -> dict[str, float]:
    """The steps held over the half-circle that the fit outside +-8 degrees of the reversals gives (the old
    diagnosis' backlash): backlash and friction's lost motion together."""
    passes = {k: polar(rep[k]["_xy"], (0.0, 0.0)) for k in ("ccw", "cw")}
    radius = rep["conditions"]["nominal_radius_m"]
    th = np.concatenate([p[0] for p in passes.values()])
    dr = np.concatenate([p[1] for p in passes.values()]) - radius
    s = np.concatenate([np.full(len(p[0]), 1.0 if k == "ccw" else -1.0) for k, p in passes.items()])
    a = ballbar.columns(np.radians(th), s, radius, rep["diagnostics"]["feed_m_s"], 0.02)
    keep = ~ballbar.near_reversal(th, ballbar.EXCLUDE_DEG)
    coef, *_ = np.linalg.lstsq(a[keep], dr[keep], rcond=None)
    return {end: float(coef[ballbar.TERMS.index(f"backlash_{end}")]) for end in ENDS}


def spread(values: list[float]) -> dict:
    s = summary(values)
    return {"mean": s["mean"], "half_interval": None if s["hi"] is None else s["hi"] - s["mean"]}


def rigid_table(circles: list[tuple[float, float]]) -> list[dict]:
    rows = []
    for sensors in SENSORS:
        for radius, feed in circles:
            for compensator in COMPENSATORS:
                reps = reports(sensors, compensator, radius, feed)
                dg = [r["diagnostics"] for r in reps]
                row = {
                    "sensors": sensors,
                    "compensator": compensator,
                    "radius_m": radius,
                    "feed_m_s": feed,
                    "repeats": len(reps),
                    "backlash_m": {e: spread([d[f"backlash_{e}_m"] for d in dg]) for e in ENDS},
                    "noise_m": {e: spread([d[f"backlash_{e}_noise_m"] for d in dg]) for e in ENDS},
                    "worst_backlash_over_noise": max(
                        abs(d[f"backlash_{e}_m"]) / d[f"backlash_{e}_noise_m"] for d in dg for e in ENDS
                    ),
                    "held_steps_m": {e: spread([held_steps(r)[e] for r in reps]) for e in ENDS},
                    "spike_height_m": {a: spread([d[f"spike_{a}_height_m"] for d in dg]) for a in "xy"},
                    "spike_decay_deg": {a: spread([d[f"spike_{a}_decay_deg"] for d in dg]) for a in "xy"},
                    "spike_decay_s": {
                        a: spread([next(s["decay_s"] for s in d["reversal_spikes"] if s["axis"] == a) for d in dg])
                        for a in "xy"
                    },
                    "unexplained_percent": spread([d["unexplained_percent"] for d in dg]),
                    "largest_cause": dg[0]["contributions"][0]["cause"],
                    "G_b_m": spread([r["bidirectional_deviation_m"] for r in reps]),
                }
                rows.append(row)
                worst = row["worst_backlash_over_noise"]
                print(f"{sensors} {compensator} {radius} m {feed} m/s: worst |b| / noise {worst:.2f}")
    return rows


def inject(xy: np.ndarray, s: float, b_m: float) -> np.ndarray:
    """The pass with a geometric backlash b at every end: each axis b / 2 behind in its direction of motion."""
    theta = np.arctan2(xy[:, 1], xy[:, 0])
    vx, vy = -s * np.sin(theta), s * np.cos(theta)
    return xy - b_m / 2 * np.column_stack([np.sign(vx), np.sign(vy)])


def recovery() -> list[dict]:
    rows = []
    radius, feed = 0.1, 0.314
    for sensors, friction in INJECTED_INTO:
        reps = reports(sensors, "none", radius, feed, friction)
        for b_um in INJECTED_UM:
            found = []
            for rep in reps:
                paths = [
                    (rep[k]["_t"], inject(rep[k]["_xy"], 1.0 if k == "ccw" else -1.0, b_um * 1e-6))
                    for k in ("ccw", "cw")
                ]
                d = evaluate_paths(paths, nominal_radius_m=radius, reference_centre=(0.0, 0.0), pitch_m=0.02)[
                    "diagnostics"
                ]
                found.append(d)
            rows.append(
                {
                    "sensors": sensors,
                    "friction": friction,
                    "injected_m": b_um * 1e-6,
                    "repeats": len(reps),
                    "backlash_m": {e: spread([d[f"backlash_{e}_m"] for d in found]) for e in ENDS},
                    "noise_m": {e: spread([d[f"backlash_{e}_noise_m"] for d in found]) for e in ENDS},
                    "worst_error_percent": max(
                        100 * abs(d[f"backlash_{e}_m"] / (b_um * 1e-6) - 1) for d in found for e in ENDS
                    ),
                    "least_backlash_over_noise": min(
                        abs(d[f"backlash_{e}_m"]) / d[f"backlash_{e}_noise_m"] for d in found for e in ENDS
                    ),
                }
            )
            print(f"{sensors} {friction} {b_um} um: worst error {rows[-1]['worst_error_percent']:.1f}%")
    return rows


def _um(v: dict, digits: int = 1) -> str:
    hi = v["half_interval"]
    return f"{v['mean'] * 1e6:.{digits}f}" + ("" if hi is None else f" ± {hi * 1e6:.{digits}f}")


def markdown(rigid: list[dict], injected: list[dict]) -> str:
    lines = [
        "# Backlash and friction on the rigid table",
        "",
        "Generated by `python docs/circular/make.py` (do not edit): the diagnosis of Table 1's plant, which has",
        f"Karnopp friction and no backlash, over {REPEATS} seeded repeats (start phase, grid offsets; seed {SEED}).",
        "Each cell is the mean ± the 95% half-interval over the repeats.  **backlash** is each end's (X+, X-, Y+,",
        f"Y-), with its **noise** ({ballbar.NOISE_SE:g} standard errors of its jump at the reversal, or of its",
        "lost motion held once friction's has decayed); **worst |b| /",
        "noise** is the largest over every end and repeat (at most 1: no backlash above its noise).  **held** is",
        "what the old diagnosis reported as backlash: each end's step held over the half-circle, fitted outside",
        "±8° of the reversals, which takes friction's lost motion.  **spike** is the friction term's height per",
        "axis (the mean over its ends and directions) and its decay length.",
        "",
        "| sensors | compensator | circle | G(b) [µm] | backlash X+ / X- / Y+ / Y- [µm] | noise [µm] "
        "| worst \\|b\\| / noise | held X+ / Y+ [µm] | spike X / Y [µm] | decay X / Y [°] | unexplained [%] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rigid:
        b = " / ".join(_um(r["backlash_m"][e]) for e in ENDS)
        n = " / ".join(f"{r['noise_m'][e]['mean'] * 1e6:.2f}" for e in ENDS)
        held = " / ".join(_um(r["held_steps_m"][e], 0) for e in ("x_pos", "y_pos"))
        spike = " / ".join(_um(r["spike_height_m"][a], 0) for a in "xy")
        decay = " / ".join(f"{r['spike_decay_deg'][a]['mean']:.1f}" for a in "xy")
        circle = f"{r['radius_m'] * 1e3:g} mm at {r['feed_m_s']:g} m/s"
        lines.append(
            f"| {r['sensors']} | {r['compensator']} | {circle} | {_um(r['G_b_m'], 0)} | {b} | {n} | "
            f"{r['worst_backlash_over_noise']:.2f} | {held} | {spike} | {decay} | "
            f"{r['unexplained_percent']['mean']:.0f} |"
        )
    lines += [
        "",
        "## A geometric backlash injected into the table's passes",
        "",
        "Each axis put b / 2 behind in its direction of motion, at every end, on the passes of the default circle",
        "(100 mm at 0.314 m/s, compensator none) of each repeat, then diagnosed as a measured path about the",
        "commanded centre.  **worst error** is the largest |found / b - 1| over every end and repeat; **least b /",
        "noise** the smallest ratio of what is found to its noise.",
        "",
        "| sensors | friction | b [µm] | found X+ / X- / Y+ / Y- [µm] | noise [µm] | worst error [%] "
        "| least b / noise |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in injected:
        found = " / ".join(_um(r["backlash_m"][e], 2) for e in ENDS)
        n = " / ".join(f"{r['noise_m'][e]['mean'] * 1e6:.2f}" for e in ENDS)
        lines.append(
            f"| {r['sensors']} | {r['friction']} | {r['injected_m'] * 1e6:g} | {found} | {n} | "
            f"{r['worst_error_percent']:.1f} | {r['least_backlash_over_noise']:.0f} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat, two circles, printed; docs/ untouched")
    args = parser.parse_args()
    if args.quick:
        REPEATS = 1
        rigid, injected = rigid_table(CIRCLES[1:3]), recovery()
        print(markdown(rigid, injected))
    else:
        sheet()
        rigid, injected = rigid_table(CIRCLES), recovery()
        (HERE / "backlash.json").write_text(json.dumps({"rigid_table": rigid, "injected": injected}, indent=2) + "\n")
        (HERE / "backlash.md").write_text(markdown(rigid, injected))
