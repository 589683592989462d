"""Measured logs as CSV: the rows of a file and its numeric columns, every problem named by line and column."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

MIN_SAMPLES_PER_REV = 72  # 5 degrees a sample: the fewest a measured revolution may have


class CsvError(ValueError):
    """A measured-path file that cannot be evaluated; the message names the line and column."""


def read_rows(path: Path, *, expected: str) -> list[list[str]]:
    """A CSV file's rows; a spreadsheet's byte-order mark is not part of the first name, and a file that is
    not UTF-8, or empty, is refused naming it (``expected`` says what its header should be)."""
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise CsvError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise CsvError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    rows = list(csv.reader(text.splitlines()))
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
    """Refuse a path with no area to fit a circle to: all its points at one spot or on one line."""
    spread = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False) / math.sqrt(len(xy))
    if not spread[0] > 0:
        raise CsvError(f"{source}: every point is at ({xy[0, 0]:g}, {xy[0, 1]:g}) m: the path does not move")
    if spread[1] < 1e-6 * spread[0]:
        raise CsvError(f"{source}: the points lie on one line: the path encloses no circle")
