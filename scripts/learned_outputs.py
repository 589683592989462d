"""The numbers docs/compensators.md states for what learners learn and how they drift, measured afresh.

    .venv/bin/python scripts/learned_outputs.py [--repeats 8]

On the analytic twin: feedforward-adaptive's theta (``metrics.json``'s
``learned``) at the end of 12 settled revolutions of two circles, on a
frictionless and on the nominal Karnopp plant, with an encoder and with the
paper's sensors; then ``compare``'s rows for ``repetitive`` with the paper's
sensors on 0.07 m at 0.3 Hz, over the path's default duration and over the
learners' default horizon (10 settled revolutions), with its trend.
"""

from __future__ import annotations

import argparse

import xytable
from xytable.paths import make_path
from xytable.physics.params import Params
from xytable.report import learners
from xytable.report.compare import compare, scenario
from xytable.sim.run_in import run_in

CIRCLES = [(0.1, 0.5), (0.06, 0.4)]  # (radius m, frequency Hz): the default circle, and issue 41's


def theta_lines() -> list[str]:
    out = []
    for radius, hz in CIRCLES:
        for sensors in ("encoder", "paper"):
            params = Params().with_changes(controller={"sensors": sensors})
            path = make_path("circle", radius_m=radius, frequency_hz=hz)
            duration = run_in(path, params).s + 12 / hz
            for friction in ("frictionless", "karnopp"):
                r = xytable.run(
                    "circle", compensator="feedforward-adaptive", friction=friction, plant="analytic",
                    radius_m=radius, frequency_hz=hz, params=params, duration_s=duration,
                )  # fmt: skip
                theta = r.metrics["learned"]["theta"]
                out.append(
                    f"theta, {radius} m at {hz} Hz, {sensors}, {friction}: x {theta['x']:.4f}, y {theta['y']:.4f}"
                )
    return out


def drift_lines(repeats: int) -> list[str]:
    s = scenario(plant="analytic", radius_m=0.07, frequency_hz=0.3, repeats=repeats)
    out = []
    for what, setting in (("default duration", s), ("learners' horizon", learners.horizon(s))):
        doc = compare(["none", "repetitive"], setting)
        r = {row["compensator"]: row for row in doc["rows"]}["repetitive"]
        out.append(
            f"repetitive, paper sensors, 0.07 m at 0.3 Hz, {what} ({doc['setting']['duration_s']:.2f} s, "
            f"{repeats} repeats): G/none {r['G_ratio']:.2f} ({r['G_ratio_lo']:.2f}-{r['G_ratio_hi']:.2f})"
        )
        out += learners.lines(r)
        why = learners.drift(r)
        measured = "flat" if r["G_trend_m_per_rev"] is not None else "no trend measured (too few revolutions)"
        out.append(f"  --require verdict on the trend: {why or measured}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=8)
    args = parser.parse_args()
    for line in theta_lines() + drift_lines(args.repeats):
        print(line)


if __name__ == "__main__":
    main()
