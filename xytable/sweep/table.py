"""A sweep's results as one table: a row per run, a column per swept key and per metric, unit-suffixed."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from xytable.core import provenance
from xytable.core.atomic import atomic_path

METRICS_FIRST = (
    "circular_deviation_m",
    "max_reversal_spike_m",
    "rms_contour_error_m",
    "max_contour_error_m",
    "step_settling_error_m",
    "rms_tracking_error_m",
)


def frame(values: Sequence[dict[str, Any]], keys: Sequence[str], rows: Sequence[dict[str, Any]]) -> Any:
    """The table (pandas): ``run``, the swept keys (dotted, as in the scenario file), the metrics, status."""
    import pandas as pd

    records = []
    for i, (v, row) in enumerate(zip(values, rows, strict=True)):
        records.append({"run": i, **{k: v.get(k) for k in keys}, **row})
    table = pd.DataFrame.from_records(records)
    metric_cols = [c for c in METRICS_FIRST if c in table] + sorted(
        c for c in table if c not in METRICS_FIRST and c not in ("run", "status", "error", "engine", "notes", *keys)
    )
    ordered = ["run", *keys, *metric_cols, "status", "error", "notes", "engine"]
    return table[[c for c in ordered if c in table]]


def write(table: Any, out_dir: Path, stamp: dict[str, Any] | None = None) -> list[str]:
    """results.parquet (pyarrow; ``stamp``, default the versions alone, in its schema metadata) and results.csv,
    each through a temporary file renamed into place."""
    names = []
    for name, save in (
        ("results.parquet", lambda p: provenance.write_parquet(table, p, stamp or provenance.stamp())),
        ("results.csv", lambda p: table.to_csv(p, index=False)),
    ):  # fmt: skip  (shortest exact floats)
        with atomic_path(out_dir / name) as tmp:
            save(tmp)
        names.append(name)
    return names
