"""Writes the two example drive-scope exports in this folder.  Both are synthetic: written by this script from
``tests/drive_logs.py``'s independent simulation of a velocity-mode drive, in the style of two trace tools'
CSV exports (not copies of any real file).  Run ``python tests/data/make_drive_exports.py`` to rewrite them.

- ``twincat_style.csv``: a metadata preamble, ``;`` separators, decimal commas, a units row; time in ms,
  position in mm, velocity in rpm, torque in % of rated, at 1 ms.
- ``sinamics_style.csv``: a quoted preamble, ``,`` separators, channel names with their parameter numbers;
  time in ms, position in encoder counts, torque in N*m, every 4th sample of the trace (4 ms).

The machine: a ball screw of 10 mm lead, an encoder of 2^17 counts per revolution, a motor of 1.27 N*m rated.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent))

from drive_logs import export_run  # noqa: E402

LEAD_M = 0.01
COUNTS_PER_REV = 2**17
RATED_TORQUE_N_M = 1.27


def torque_n_m(force_n):
    return force_n * LEAD_M / (2 * math.pi)


def twincat(path: Path) -> None:
    t, x, v, f = export_run()
    rpm = v / LEAD_M * 60
    pct = torque_n_m(f) / RATED_TORQUE_N_M * 100
    lines = [
        "Name;Stribeck staircase (synthetic)",
        "Source;xytable tests/data/make_drive_exports.py",
        "StartTime;18.12.2026 07:30:00",
        "SampleTime;1 ms",
        "Channels;4",
        "",
        "Time;PosAct;VelAct;TorqueAct",
        "[ms];[mm];[rpm];[%]",
    ]
    comma = lambda value, digits: f"{value:.{digits}f}".replace(".", ",")  # noqa: E731
    for row in zip(t * 1e3, x * 1e3, rpm, pct, strict=True):
        lines.append(";".join((comma(row[0], 0), comma(row[1], 5), comma(row[2], 3), comma(row[3], 4))))
    path.write_text("\n".join(lines) + "\n")


def sinamics(path: Path) -> None:
    t, x, _, f = export_run()
    t, x, f = t[::4], x[::4], f[::4]
    counts = x / LEAD_M * COUNTS_PER_REV
    lines = [
        '"Trace: Stribeck staircase (synthetic)"',
        '"Device: drive_1"',
        '"Recording: 18.12.2026 07:30"',
        '"Trace clock: 4 ms"',
        "",
        '"Time [ms]","r0482 Encoder position actual value [counts]","r0080 Torque actual value [Nm]"',
    ]
    for row in zip(t * 1e3, counts, torque_n_m(f), strict=True):
        lines.append(f"{row[0]:.0f},{row[1]:.0f},{row[2]:.6f}")
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    twincat(HERE / "twincat_style.csv")
    sinamics(HERE / "sinamics_style.csv")
