"""Outputs read back: a run's directory (:func:`load_run`) and a sweep's table (:func:`load_sweep`).

They read what every version of xytable wrote.  Files from xytable 0.2 hold no
stamp (``schema_version`` and ``provenance``) and their ``trace.npz`` names its
arrays without units; those read with a :class:`DeprecationWarning` that says
what was mapped (:meth:`~xytable.engine.trace.Trace.from_arrays`).  The keys
of ``metrics.json`` and the columns of a sweep's table have only been added
to since 0.2, never renamed (the CHANGELOG lists every change of an output).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xytable.core.files import METRICS_MAX_BYTES, SCENARIO_MAX_BYTES, read_text
from xytable.core.provenance import read_stamp
from xytable.core.validate import InputError
from xytable.engine.layout import IN_WIDTH, ROW_WIDTH
from xytable.engine.trace import DriveTrace, Trace

TRACE_FILES = ("trace.npz", "trace", "trace.parquet", "trace.csv")  # the first one present is read
SWEEP_FILES = ("results.parquet", "results.csv")


@dataclass(frozen=True)
class SavedRun:
    """A run read back from the directory :func:`xytable.save_run` (or ``xytable run``) wrote.

    ``trace`` is None where the run wrote none; a streamed run's is memory-mapped, so reading it pages in only
    what is read.  ``stamp`` is metrics.json's ``schema_version`` and ``provenance``, None for files written
    before there was one (xytable 0.2).
    """

    directory: Path
    metrics: dict[str, Any]
    trace: Trace | None
    scenario_toml: str | None
    stamp: dict[str, Any] | None
    drive: DriveTrace | None = None  # the compliant table's motor side, where the run wrote it


def load_run(directory: str | Path) -> SavedRun:
    """The run in ``directory``: metrics.json, the trace (trace.npz, a streamed ``trace/``, trace.parquet or
    trace.csv, the first present) and scenario.toml where it was written.

    Raises
    ------
    InputError
        ``directory`` is not a run's output (it has no metrics.json), or a file in it is not what it should be.
    """
    d = _directory(directory, "run", "metrics.json")
    metrics = _json(d / "metrics.json")
    stamp = metrics.pop("schema_version", None), metrics.pop("provenance", None)
    if stamp[0] is None:
        _warn_unstamped(d / "metrics.json")
    with warnings.catch_warnings(record=True) as caught:  # an old layout's warning, raised again as the caller's
        warnings.simplefilter("always")
        found = next((d / name for name in TRACE_FILES if (d / name).exists()), None)
        trace = _trace(found) if found is not None else None
    for w in caught:
        warnings.warn(w.message, w.category, stacklevel=2)
    scenario = d / "scenario.toml"
    return SavedRun(
        directory=d,
        metrics=metrics,
        trace=trace,
        scenario_toml=read_text(scenario, what="the run's scenario file", max_bytes=SCENARIO_MAX_BYTES)
        if scenario.is_file()
        else None,
        stamp=None if stamp[0] is None else {"schema_version": stamp[0], "provenance": stamp[1]},
        drive=_drive(found) if found is not None and not found.is_dir() else None,
    )


def load_sweep(directory: str | Path) -> Any:
    """A sweep's table (results.parquet, else results.csv) as a pandas DataFrame: one row per point, its axes
    by their dotted keys and its metrics by their unit-suffixed names.  ``frame.attrs["stamp"]`` is what wrote
    it (None for a table from before the stamps)."""
    import pandas as pd

    d = _directory(directory, "sweep", *SWEEP_FILES)
    path = next(d / name for name in SWEEP_FILES if (d / name).is_file())
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
        stamp = read_stamp(path) if path.suffix == ".parquet" else _sweep_stamp(d)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the sweep's table {path}: {exc}") from None
    if stamp is None:
        _warn_unstamped(path)
    frame.attrs["stamp"] = stamp
    return frame


def _directory(directory: str | Path, what: str, *needs: str) -> Path:
    if not isinstance(directory, str | Path):
        raise InputError(f"load_{what} takes a directory (str or Path), got {type(directory).__name__}")
    d = Path(directory)
    if not d.exists():
        raise InputError(f"{d} does not exist: give the {what}'s output directory")
    if not d.is_dir():
        raise InputError(f"{d} is not a directory: give the {what}'s output directory")
    if not any((d / name).is_file() for name in needs):
        raise InputError(f"{d} holds no {' or '.join(needs)}: it is not a {what}'s output directory")
    return d


def _json(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(read_text(path, what=path.name, max_bytes=METRICS_MAX_BYTES))
    except json.JSONDecodeError as exc:
        raise InputError(f"{path} is not JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path} holds a {type(doc).__name__}, not an object")
    return doc


def _sweep_stamp(d: Path) -> dict[str, Any] | None:
    sweep = d / "sweep.json"
    return read_stamp(sweep) if sweep.is_file() else None


def _warn_unstamped(path: Path) -> None:
    warnings.warn(
        f"{path} has no schema_version: it was written before outputs had one (by xytable 0.2), and a later "
        "version may stop reading it; run it again to write today's layout",
        DeprecationWarning,
        stacklevel=3,
    )


def _trace(path: Path) -> Trace:
    what = f"trace {path}"
    try:
        if path.suffix == ".npz":
            return Trace.load(path)
        if path.is_dir():
            return _streamed(path)
        import pandas as pd

        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"cannot read the {what}: {exc}") from None
    return Trace.from_columns({c: frame[c].to_numpy() for c in frame.columns}, what=what)


def _drive(path: Path) -> DriveTrace | None:
    """The motor side a compliant run's trace file holds, or None (a rigid run's)."""
    try:
        if path.suffix == ".npz":
            with np.load(path) as data:
                return DriveTrace.from_arrays({k: data[k] for k in data.files})
        import pandas as pd

        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"cannot read the trace {path}: {exc}") from None
    return DriveTrace.from_arrays({c: frame[c].to_numpy() for c in frame.columns})


def _streamed(d: Path) -> Trace:
    """A streamed run's ``trace/``: record.npy and reference.npy (columns.json names their columns), mapped."""
    record = np.load(d / "record.npy", mmap_mode="r")
    reference = np.load(d / "reference.npy", mmap_mode="r")
    if record.ndim != 2 or record.shape[1] != ROW_WIDTH or reference.shape != (len(record), IN_WIDTH):
        raise InputError(f"{d}: record.npy {record.shape} and reference.npy {reference.shape} are not one run's")
    return Trace.from_record(record, reference, servo=True)  # views of the maps, not copies
