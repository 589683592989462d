"""Reading a measured log in ``xytable bench``: the CSV reader (pandas' C parser) against reading it cell by cell
in Python, as the reader did before (and as a script of one's own would), on the same file."""

from __future__ import annotations

import csv
import math
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def cell_by_cell(path: Path) -> np.ndarray:
    """``t_s,x_m,y_m`` by the standard library: csv.reader, then float() and a finiteness check per cell."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    data = np.empty((len(rows) - 1, 3))
    for i, row in enumerate(rows[1:]):
        for j in range(3):
            value = float(row[j].strip())
            if not math.isfinite(value):
                raise ValueError(f"line {i + 2}: not finite")
            data[i, j] = value
    return data


def csv_bench(*, rows: int, rounds: int) -> dict[str, Any]:
    """Seconds to read a ``rows``-row circle log both ways (median of ``rounds``), and their ratio."""
    from xytable.analysis.csv_log import read_path_csv

    t = np.arange(rows) * 250e-6
    xy = 0.1 * np.column_stack([np.cos(math.pi * t), np.sin(math.pi * t)])
    times: dict[str, list[float]] = {"cell_by_cell_s": [], "reader_s": []}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "log.csv"
        with path.open("w") as f:
            f.write("t_s,x_m,y_m\n")
            np.savetxt(f, np.column_stack([t, xy]), delimiter=",", fmt="%.10g")
        ours = read_path_csv(path)  # warm: pandas imported once, as in any session that reads logs
        assert np.array_equal(np.column_stack(ours), cell_by_cell(path)), "the readers disagree"
        for _ in range(rounds):
            for key, fn in (("cell_by_cell_s", cell_by_cell), ("reader_s", read_path_csv)):
                t0 = time.perf_counter()
                fn(path)
                times[key].append(time.perf_counter() - t0)
    out: dict[str, Any] = {"rows": rows, **{k: statistics.median(v) for k, v in times.items()}}
    out["speedup"] = out["cell_by_cell_s"] / out["reader_s"]
    return out


def format_csv(r: dict[str, Any]) -> str:
    return (
        f"csv read: a {r['rows']:,}-row t_s,x_m,y_m log in {r['reader_s']:.3f} s, against "
        f"{r['cell_by_cell_s']:.3f} s cell by cell: x{r['speedup']:.1f}"
    )
