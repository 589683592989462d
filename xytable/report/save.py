"""A run's outputs on disk: trace.npz, metrics.json and its figures, all or nothing."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from xytable.core.validate import InputError
from xytable.report.output import staged_output
from xytable.sim.run import RunResult


def savez_blocks(path: Path, arrays: dict, rows: int = 1 << 16) -> None:
    """The file ``np.savez_compressed`` writes (``numpy.load`` reads it), written ``rows`` at a time: numpy's
    own writes each array whole, a copy and its compressed bytes of the run's length."""
    import zipfile

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for name, a in arrays.items():
            with zf.open(name + ".npy", "w", force_zip64=True) as f:
                header = np.lib.format.header_data_from_array_1_0(np.empty((0, *a.shape[1:]), a.dtype))
                np.lib.format.write_array_header_2_0(f, header | {"shape": a.shape})
                for b in range(0, len(a), rows):
                    f.write(np.ascontiguousarray(a[b : b + rows]).data)


def metrics_document(result: RunResult) -> dict:
    return {**result.describe(), **result.metrics}


def save_run(
    result: RunResult, out_dir: Path | str, *, figures: bool = True, formats: Sequence[str] = ("npz",),
    scenario_toml: str | None = None, replace: bool = False,
) -> Path:  # fmt: skip
    """Write the trace (``formats``: npz, csv, parquet), metrics.json, the scenario file and figures, all or
    nothing.  ``csv`` also writes ``xy.csv`` (``t,x,y`` after the run-in), which ``xytable circular-test
    --from-csv`` reads.  ``out_dir`` must be new or empty, unless ``replace``: then it is replaced as a whole."""
    out = Path(out_dir)
    with staged_output(out, replace=replace) as tmp_dir:
        write_run(result, tmp_dir, figures=figures, formats=formats, scenario_toml=scenario_toml)
    return out


def write_run(
    result: RunResult, tmp_dir: Path, *, figures: bool = True, formats: Sequence[str] = ("npz",),
    scenario_toml: str | None = None,
) -> None:  # fmt: skip
    """:func:`save_run`'s files, into a staging directory.  A streamed run's trace is already in ``trace/``
    (``formats`` must then be empty), and its figures show the window its path metrics cover."""
    if result.window is not None and formats:
        raise InputError(f"a streamed run's trace is trace/*.npy already: formats {list(formats)} do not apply")
    if "npz" in formats:
        savez_blocks(tmp_dir / "trace.npz", result.trace.as_dict())
    if "csv" in formats or "parquet" in formats:
        frame = result.to_dataframe()
        if "csv" in formats:
            frame.to_csv(tmp_dir / "trace.csv", index=False)  # shortest floats that read back exactly
            # what a ballbar records: the path after the run-in, in the circular test's t,x,y
            steady = frame[frame["t_s"] >= result.run_in.s]
            xy = steady[["t_s", "x_pos_m", "y_pos_m"]].set_axis(["t", "x", "y"], axis=1)
            xy.to_csv(tmp_dir / "xy.csv", index=False)
        if "parquet" in formats:
            frame.to_parquet(tmp_dir / "trace.parquet", index=False)
    (tmp_dir / "metrics.json").write_text(json.dumps(metrics_document(result), indent=2) + "\n")
    if scenario_toml is not None:
        (tmp_dir / "scenario.toml").write_text(scenario_toml)
    if figures:
        from xytable.report.plots import run_figures  # matplotlib loads only when figures are drawn

        run_figures([result.window or result], tmp_dir)
