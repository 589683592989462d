"""Measured logs as CSV: the rows of a file and its numeric columns, every problem named by line and column."""

from __future__ import annotations

import csv
import io
import itertools
import math
from pathlib import Path

import numpy as np

from xytable.core.files import LOG_MAX_BYTES, read_text
from xytable.core.validate import InputError

MAX_LOG_ROWS = 2_400_000  # 10 min at 4 kHz, as many samples as a run may hold
MAX_COORDINATE_M = 1e3  # a kilometre: past any machine tool's travel, so a coordinate past it is not in m
MIN_SAMPLES_PER_REV = 72  # 5 degrees a sample: the fewest a measured revolution may have


class CsvError(InputError):
    """A measured-path file that cannot be evaluated; the message names the line and column."""


def read_rows(path: Path, *, expected: str) -> list[list[str]]:
    """A CSV file's rows; a spreadsheet's byte-order mark is not part of the first name, and a file that is
    not UTF-8, or empty, is refused naming it (``expected`` says what its header should be)."""
    try:
        text = read_text(path, what="the log", max_bytes=LOG_MAX_BYTES)
    except InputError as exc:
        raise CsvError(str(exc)) from None
    rows = list(itertools.islice(csv.reader(io.StringIO(text)), MAX_LOG_ROWS + 2))  # lazily: the bound holds
    if len(rows) > MAX_LOG_ROWS + 1:
        raise CsvError(f"{path}: more than {MAX_LOG_ROWS:,} rows ({MAX_LOG_ROWS / 4000 / 60:g} min at 4 kHz): "
                       "split the log, or resample it")  # fmt: skip
    if not rows:
        raise CsvError(f"{path}: empty file, expected a header {expected}")
    return rows


def numeric_columns(path: Path, rows: list[list[str]], cols: tuple[str, ...]) -> np.ndarray:
    """Columns ``cols`` of the rows after the header, (n, len(cols)); a cell that is not a finite number is
    refused with its line and column."""
    header = [h.strip() for h in rows[0]]
    idx = [header.index(c) for c in cols]
    data = np.empty((len(rows) - 1, len(cols)))
    for line, row in enumerate(rows[1:], start=2):
        for j, (col, i) in enumerate(zip(cols, idx, strict=True)):
            cell = row[i].strip() if i < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                raise CsvError(f"{path}: line {line}, column {col!r}: {cell!r} is not a number") from None
            if not math.isfinite(value):
                raise CsvError(f"{path}: line {line}, column {col!r}: {cell!r} is not finite")
            data[line - 2, j] = value
    return data


def read_path_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``t,x,y`` (s, m) with a header; every problem names the line and column."""
    rows = read_rows(path, expected="t,x,y")
    header = [h.strip() for h in rows[0]]
    for col in ("t", "x", "y"):
        if col not in header:
            raise CsvError(f"{path}: line 1: missing column {col!r} (header is {','.join(header)})")
    data = numeric_columns(path, rows, ("t", "x", "y"))
    if len(data) < MIN_SAMPLES_PER_REV:
        raise CsvError(f"{path}: too few samples for a revolution: {len(data)} (need {MIN_SAMPLES_PER_REV})")
    if np.any(np.diff(data[:, 0]) <= 0):
        bad = int(np.flatnonzero(np.diff(data[:, 0]) <= 0)[0]) + 3
        raise CsvError(f"{path}: line {bad}, column 't': time does not increase")
    check_encloses(data[:, 1:], str(path))
    return data[:, 0], data[:, 1:]


def check_encloses(xy: np.ndarray, source: str) -> None:
    """Refuse a path with no area to fit a circle to: all its points at one spot or on one line; or one
    beyond any machine's travel (which would overflow the fit)."""
    far = float(np.max(np.abs(xy)))
    if not far <= MAX_COORDINATE_M:
        raise CsvError(f"{source}: a coordinate of {far:.3g} m, beyond the {MAX_COORDINATE_M:g} m any machine's travel "
                       "is: the columns are x and y in m")  # fmt: skip
    spread = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False) / math.sqrt(len(xy))
    if not spread[0] > 0:
        raise CsvError(f"{source}: every point is at ({xy[0, 0]:g}, {xy[0, 1]:g}) m: the path does not move")
    if spread[1] < 1e-6 * spread[0]:
        raise CsvError(f"{source}: the points lie on one line: the path encloses no circle")
