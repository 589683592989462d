"""Measured logs as CSV: the rows of a file and its numeric columns, every problem named by line and column."""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xytable.core.files import LOG_MAX_BYTES, check_input
from xytable.core.validate import InputError

MAX_LOG_ROWS = 2_400_000  # 10 min at 4 kHz, as many samples as a run may hold
MAX_COORDINATE_M = 1e3  # a kilometre: past any machine tool's travel, so a coordinate past it is not in m
MIN_SAMPLES_PER_REV = 72  # 5 degrees a sample: the fewest a measured revolution may have
PATH_COLUMNS = ("t_s", "x_m", "y_m")  # a measured path's names, units in them, as xy.csv has them
OLD_PATH_COLUMNS = ("t", "x", "y")  # as xytable wrote them before, and as a ballbar's tools often do


class CsvError(InputError):
    """A measured-path file that cannot be evaluated; the message names the line and column."""


HEADER_MAX_CHARS = 65536  # a header line longer than this is not a log's


@dataclass(frozen=True)
class Rows:
    """A CSV file checked for reading (a regular file within the size bound), and its header's names, stripped;
    :func:`numeric_columns` parses the rows."""

    path: Path
    header: list[str]


def read_rows(path: Path, *, expected: str) -> Rows:
    """A CSV file's header; a spreadsheet's byte-order mark is not part of the first name, and a file that is
    not a regular file within the bound, not UTF-8, or empty, is refused naming it (``expected`` says what its
    header should be)."""
    try:
        check_input(path, what="the log", max_bytes=LOG_MAX_BYTES)
        with open(path, encoding="utf-8-sig", newline="") as f:
            line = f.readline(HEADER_MAX_CHARS)
    except InputError as exc:
        raise CsvError(str(exc)) from None
    except UnicodeDecodeError as exc:
        raise CsvError(f"the log {path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise CsvError(f"cannot read the log {path}: {exc.strerror}") from None
    first = next(csv.reader([line]), None) if line.strip() else None
    if not first:
        raise CsvError(f"{path}: empty file, expected a header {expected}")
    return Rows(Path(path), [h.strip() for h in first])


def numeric_columns(path: Path, rows: Rows, cols: tuple[str, ...]) -> np.ndarray:
    """Columns ``cols`` of the rows after the header, (n, len(cols)), parsed by pandas' C reader; a cell that is
    not a finite number is refused with its line and column, a row beyond :data:`MAX_LOG_ROWS` by the bound."""
    import pandas as pd  # imported here: only reading a log needs it

    h = rows.header  # a name used twice is read where it first appears (pandas wants names unique)
    names = [name if name in cols and h.index(name) == i else f"\0{i}" for i, name in enumerate(h)]
    kw: dict[str, Any] = {
        "encoding": "utf-8-sig",
        "header": None,
        "skiprows": 1,
        "names": names,
        "usecols": list(cols),
        "keep_default_na": False,
        "skip_blank_lines": False,
        "engine": "c",
        "skipinitialspace": True,
        "nrows": MAX_LOG_ROWS + 1,
    }
    try:
        try:  # numbers straight to floats: 40x faster than cell by cell; any other cell is found below
            frame = pd.read_csv(path, dtype=float, **kw)
        except ValueError:
            frame = pd.read_csv(path, dtype=str, **kw)
    except pd.errors.EmptyDataError:
        frame = pd.DataFrame({c: pd.Series(dtype=float) for c in cols})
    except UnicodeDecodeError as exc:
        raise CsvError(f"the log {path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except pd.errors.ParserError as exc:
        found = re.search(r"line (\d+), saw (\d+)", str(exc))
        where = f"line {int(found.group(1)) + 1}: {found.group(2)} fields" if found else str(exc)
        raise CsvError(f"{path}: {where}, the header has {len(rows.header)}") from None
    if len(frame) > MAX_LOG_ROWS:
        raise CsvError(
            f"{path}: more than {MAX_LOG_ROWS:,} rows ({MAX_LOG_ROWS / 4000 / 60:g} min at 4 kHz): "
            "split the log, or resample it"
        )
    data = np.empty((len(frame), len(cols)))
    for j, col in enumerate(cols):
        cells = frame[col]
        text = not pd.api.types.is_float_dtype(cells.dtype)
        values = (pd.to_numeric(cells.str.strip(), errors="coerce") if text else cells).to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            cell, line = cells.iloc[bad[0]], int(bad[0]) + 2
            if not text:  # parsed as a float: nan or inf
                cell = str(values[bad[0]])
            cell = cell.strip() if isinstance(cell, str) else ""  # not text: a row short of this field
            why = "is not finite" if _is_number(cell) else "is not a number"
            raise CsvError(f"{path}: line {line}, column {col!r}: {cell!r} {why}")
        data[:, j] = values
    return data


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def path_columns(path: Path, header: list[str]) -> tuple[str, str, str]:
    """The path's three names in ``header``: those with units if it has them all, else those without; a
    missing one is named from the set the header comes closest to (the units' on a tie)."""
    for names in (PATH_COLUMNS, OLD_PATH_COLUMNS):
        if all(n in header for n in names):
            return names
    names = max((PATH_COLUMNS, OLD_PATH_COLUMNS), key=lambda ns: sum(n in header for n in ns))
    col = next(n for n in names if n not in header)
    raise CsvError(
        f"{path}: line 1: missing column {col!r} (header is {','.join(header)}; a path's columns are "
        f"{','.join(PATH_COLUMNS)} or {','.join(OLD_PATH_COLUMNS)})"
    )


def read_path_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``t_s,x_m,y_m`` (or, as xytable wrote it before, ``t,x,y``; s, m) with a header; every problem names
    the line and column."""
    rows = read_rows(path, expected=",".join(PATH_COLUMNS))
    cols = path_columns(path, rows.header)
    data = numeric_columns(path, rows, cols)
    if len(data) < MIN_SAMPLES_PER_REV:
        raise CsvError(f"{path}: too few samples for a revolution: {len(data)} (need {MIN_SAMPLES_PER_REV})")
    if np.any(np.diff(data[:, 0]) <= 0):
        bad = int(np.flatnonzero(np.diff(data[:, 0]) <= 0)[0]) + 3
        raise CsvError(f"{path}: line {bad}, column {cols[0]!r}: time does not increase")
    check_encloses(data[:, 1:], str(path))
    return data[:, 0], data[:, 1:]


def check_encloses(xy: np.ndarray, source: str) -> None:
    """Refuse a path with no area to fit a circle to: all its points at one spot or on one line; or one
    beyond any machine's travel (which would overflow the fit)."""
    far = float(np.max(np.abs(xy)))
    if not far <= MAX_COORDINATE_M:
        raise CsvError(
            f"{source}: a coordinate of {far:.3g} m, beyond the {MAX_COORDINATE_M:g} m any machine's travel "
            "is: the columns are x and y in m"
        )
    spread = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False) / math.sqrt(len(xy))
    if not spread[0] > 0:
        raise CsvError(f"{source}: every point is at ({xy[0, 0]:g}, {xy[0, 1]:g}) m: the path does not move")
    if spread[1] < 1e-6 * spread[0]:
        raise CsvError(f"{source}: the points lie on one line: the path encloses no circle")
