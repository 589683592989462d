"""A run's outputs on disk: trace.npz, metrics.json and its figures, all or nothing."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis.csv_log import PATH_COLUMNS
from xytable.core.provenance import NPZ_KEY, npz_entry, stamped, write_parquet
from xytable.core.validate import InputError, InputTypeError
from xytable.report.output import staged_output
from xytable.sim.learned import npz_arrays
from xytable.sim.result import RunResult
from xytable.sim.scenario_key import FORMATS


def savez_blocks(path: Path, arrays: dict, rows: int = 1 << 16) -> None:
    """The file ``np.savez_compressed`` writes (``numpy.load`` reads it), written ``rows`` at a time: numpy's
    own writes each array whole, a copy and its compressed bytes of the run's length."""
    import zipfile

    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for name, a in arrays.items():
            with zf.open(name + ".npy", "w", force_zip64=True) as f:
                if a.ndim == 0:  # a scalar (the provenance's text) has no rows to write in blocks
                    np.lib.format.write_array(f, a, allow_pickle=False)
                    continue
                header = np.lib.format.header_data_from_array_1_0(np.empty((0, *a.shape[1:]), a.dtype))
                np.lib.format.write_array_header_2_0(f, header | {"shape": a.shape})
                for b in range(0, len(a), rows):
                    f.write(np.ascontiguousarray(a[b : b + rows]).data)


def metrics_document(result: RunResult, scenario_file: str | Path | None = None) -> dict:
    """metrics.json: the run's description and metrics, its schema version and provenance."""
    return stamped({**result.describe(), **result.metrics}, result.stamp(scenario_file))


def save_run(
    result: RunResult,
    out_dir: Path | str,
    *,
    figures: bool = True,
    formats: Sequence[str] = ("npz",),
    scenario_toml: str | None = None,
    replace: bool = False,
    scenario_file: str | Path | None = None,
) -> Path:
    """Write the trace (``formats``: npz, csv, parquet), metrics.json, the scenario file and figures, all or
    nothing.  ``csv`` also writes ``xy.csv`` (``t_s,x_m,y_m`` after the run-in), which ``xytable circular-test
    --from-csv`` reads.  Each file says what wrote it (:mod:`xytable.core.provenance`): metrics.json by its
    ``schema_version`` and ``provenance`` keys, trace.npz by its ``provenance`` array, trace.parquet by its
    schema metadata; ``scenario_file`` is named there as where the scenario was read from.  ``out_dir`` must
    be new or empty, unless ``replace``: then it is replaced as a whole."""
    formats = _checked_formats(formats)  # before anything is staged: a bad one would leave part of the run
    out = Path(out_dir)
    with staged_output(out, replace=replace) as tmp_dir:
        write_run(
            result, tmp_dir, figures=figures, formats=formats, scenario_toml=scenario_toml, scenario_file=scenario_file
        )
    return out


def _checked_formats(formats: Any) -> tuple[str, ...]:
    if isinstance(formats, str) or not isinstance(formats, Sequence):
        raise InputTypeError(f"formats must be a list of {', '.join(FORMATS)}, got {formats!r}")
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise InputError(f"formats: unknown format {unknown[0]!r}: choose from {', '.join(FORMATS)}")
    return tuple(formats)


def write_run(
    result: RunResult,
    tmp_dir: Path,
    *,
    figures: bool = True,
    formats: Sequence[str] = ("npz",),
    scenario_toml: str | None = None,
    scenario_file: str | Path | None = None,
) -> None:
    """:func:`save_run`'s files, into a staging directory.  A streamed run's trace is already in ``trace/``
    (``formats`` must then be empty), and its figures show the window its path metrics cover."""
    if result.window is not None and formats:
        raise InputError(f"a streamed run's trace is trace/*.npy already: formats {list(formats)} do not apply")
    stamp = result.stamp(scenario_file)
    if "npz" in formats:
        drive = result.drive.as_dict() if result.drive is not None else {}
        learned = npz_arrays(result.learned_per_period)
        arrays = {**result.trace.as_dict(), **drive, **learned, NPZ_KEY: npz_entry(stamp)}
        savez_blocks(tmp_dir / "trace.npz", arrays)
    if "csv" in formats or "parquet" in formats:
        frame = result.to_dataframe()
        if "csv" in formats:
            frame.to_csv(tmp_dir / "trace.csv", index=False)  # shortest floats that read back exactly
            # what a ballbar records: the path after the run-in, in the circular test's t_s,x_m,y_m
            steady = frame[frame["t_s"] >= result.run_in.s]
            xy = steady[["t_s", "x_pos_m", "y_pos_m"]].set_axis(list(PATH_COLUMNS), axis=1)
            xy.to_csv(tmp_dir / "xy.csv", index=False)
        if "parquet" in formats:
            write_parquet(frame, tmp_dir / "trace.parquet", stamp)
    (tmp_dir / "metrics.json").write_text(json.dumps(metrics_document(result, scenario_file), indent=2) + "\n")
    if scenario_toml is not None:
        (tmp_dir / "scenario.toml").write_text(scenario_toml)
    if figures:
        from xytable.report.plots import run_figures  # matplotlib loads only when figures are drawn

        run_figures([result.window or result], tmp_dir)
