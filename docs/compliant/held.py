"""docs/compliant/make.py's table of the lost motion held over the half-circle
(:func:`xytable.analysis.ballbar_hold.held_lost_motion`), against the arc left
out after each reversal: on the drive with play, preloaded and on the rigid
table, semi-closed, with the encoder sensors and no compensator, on circles of
0.05 to 0.99 m/s² (v²/R)."""

from __future__ import annotations

import numpy as np

from xytable import Params
from xytable.analysis.ballbar_hold import AFTER_DEG, held_lost_motion
from xytable.analysis.metrics import polar
from xytable.sim.circular_test import simulate

CIRCLES = [(0.05, 0.05), (0.1, 0.1), (0.15, 0.15), (0.15, 0.2), (0.1, 0.314)]  # radius m, feed m/s
STIFF = {"kv_rad_s": 251.0, "kp_per_s": 30.0}
# The twins (equal to MuJoCo's tables to the bit, docs/compliant.md), for speed: the rigid one and the drive
TABLES = [("analytic", None), *(("compliant-analytic", d) for d in ("preloaded", "backlash-3um", "backlash-5um",
                                                                   "backlash-10um"))]  # fmt: skip


def _cases(quick: bool) -> list[tuple[str, dict, tuple[float, float], str, str | None, str]]:
    """(loop, gains, circle, plant, drive, feedback): every table on every circle at Kv 251, Table 1's gains on
    the 0.1 m/s circle, and the closed loop with 5 um of play."""
    circles = CIRCLES[1:2] if quick else CIRCLES
    out = [("Kv 251", STIFF, c, p, d, "semi-closed") for c in circles for p, d in TABLES]
    if not quick:
        out += [("Table 1", {}, CIRCLES[1], p, d, "semi-closed") for p, d in TABLES]
    out.append(("Kv 251", STIFF, CIRCLES[1], "compliant", "backlash-5um", "closed"))
    return out


def held_rows(quick: bool = False) -> list[dict]:
    """Per case, each axis' held lost motion (the mean of its two ends, m) at each arc of :data:`AFTER_DEG`."""
    rows = []
    for loop, gains, (radius, feed), plant, drive, feedback in _cases(quick):
        params = Params().with_changes(controller={"sensors": "encoder", **gains})
        kw = {} if drive is None else {"drive": drive, "feedback": feedback}
        rep = simulate(compensator="none", radius_m=radius, feed_m_s=feed, params=params, plant=plant, **kw)
        passes = {}
        for way in ("ccw", "cw"):
            theta, r = polar(rep[way]["_xy"], (0.0, 0.0))
            passes[way] = (theta, r - radius)
        held = {}
        for after in AFTER_DEG:
            ends = held_lost_motion(passes, radius_m=radius, feed_m_s=feed, pitch_m=params.table.screw_lead_m,
                                    after_deg=after)  # fmt: skip
            held[after] = {axis: float(np.mean([ends[f"backlash_{axis}_{e}"][0] for e in ("pos", "neg")]))
                           for axis in "xy"}  # fmt: skip
        rows.append({"loop": loop, "radius_m": radius, "feed_m_s": feed, "plant": plant, "drive": drive,
                     "feedback": feedback, "held_m": held})  # fmt: skip
    return rows


def held_lines(rows: list[dict]) -> list[str]:
    head = " | ".join(f"{a:g}°" for a in AFTER_DEG)
    out = ["### The lost motion held over the half-circle, against the arc left out after each reversal", "",
           "X / Y, µm: each axis' mean over its two ends (`xytable.analysis.ballbar_hold`); encoder sensors, "
           "no compensator.  The diagnosis takes each end's at the arc where it settles "
           "(`xytable.analysis.ballbar_hold.settled_holds`); this shows every arc.", "",
           f"| loop | circle | v²/R m/s² | table | feedback | {head} |",
           "|---|---|---|---|---|" + "---|" * len(AFTER_DEG)]  # fmt: skip
    for r in rows:
        cells = " | ".join(f"{h['x'] * 1e6:.2f} / {h['y'] * 1e6:.2f}" for h in r["held_m"].values())
        table = "rigid" if r["drive"] is None else r["drive"]
        circle = f"{r['radius_m'] * 1e3:g} mm at {r['feed_m_s']:g} m/s"
        accel = r["feed_m_s"] ** 2 / r["radius_m"]
        feedback = "–" if r["drive"] is None else r["feedback"]
        out.append(f"| {r['loop']} | {circle} | {accel:.2f} | {table} | {feedback} | {cells} |")
    return out
