"""Ballbar exports in: radius against angle (``angle_deg,radius_mm`` or ``angle_deg,deviation_um``), as paths.

A ballbar records the bar's length against its angle, not time.  The passes
become (t, xy) paths about the origin, with t the angle travelled over the
feed, so that the circular test and its diagnosis read them as they read a
logged path.  Without ``feed_m_s`` the time is nominal (1 m/s) and says so:
the servo mismatch, which is a time, is then not reported.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from xytable.analysis import csv_log
from xytable.analysis.csv_log import MIN_SAMPLES_PER_REV, CsvError

FORMATS = ("angle_deg,radius_mm", "angle_deg,deviation_um")
NOMINAL_FEED_M_S = 1.0  # the time axis of an export read without --feed: a placeholder, flagged


def read_rows(path: Path) -> csv_log.Rows:
    return csv_log.read_rows(path, expected=f"{' or '.join(FORMATS)}, or {','.join(csv_log.PATH_COLUMNS)}")


def is_export(header: list[str]) -> bool:
    return "angle_deg" in header


def read_export(
    path: Path, rows: csv_log.Rows, *, radius_m: float, feed_m_s: float | None, direction: str | None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The passes of an export's ``rows``, each (t (n,), xy (n, 2)); problems name line and column."""
    header = rows.header
    value = next((c for c in ("radius_mm", "deviation_um") if c in header), None)
    if value is None:
        raise CsvError(
            f"{path}: line 1: an export needs a radius_mm or deviation_um column beside angle_deg "
            f"(header is {','.join(header)}; formats read: {' or '.join(FORMATS)}, or "
            f"{','.join(csv_log.PATH_COLUMNS)})"
        )
    data = _numbers(path, rows, ("angle_deg", value))
    angle = np.unwrap(np.radians(data[:, 0]))
    r = data[:, 1] * 1e-3 if value == "radius_mm" else radius_m + data[:, 1] * 1e-6
    if np.any(r <= 0):
        raise CsvError(f"{path}: line {int(np.argmax(r <= 0)) + 2}, column {value!r}: the radius is not positive")
    passes = _split(path, angle, direction)
    feed = feed_m_s or NOMINAL_FEED_M_S
    out = []
    for sel in passes:
        a = angle[sel]
        xy = np.column_stack([r[sel] * np.cos(a), r[sel] * np.sin(a)])
        out.append((np.abs(a - a[0]) * radius_m / feed, xy))
    return out


def _numbers(path: Path, rows: csv_log.Rows, cols: tuple[str, str]) -> np.ndarray:
    data = csv_log.numeric_columns(path, rows, cols)
    if len(data) < MIN_SAMPLES_PER_REV:
        raise CsvError(f"{path}: too few samples for a revolution: {len(data)} (need {MIN_SAMPLES_PER_REV})")
    return data


def _split(path: Path, angle: np.ndarray, direction: str | None) -> list[slice]:
    """One pass, or two where the angle turns back; a given direction must agree with the angle's sense."""
    step = np.sign(np.diff(angle))
    if np.any(step == 0):
        raise CsvError(f"{path}: line {int(np.argmax(step == 0)) + 3}, column 'angle_deg': the angle repeats")
    turns = np.flatnonzero(step[1:] != step[:-1]) + 1
    if len(turns) > 1:
        raise CsvError(f"{path}: the angle turns back {len(turns)} times; an export holds one pass per direction")
    passes = [slice(0, len(angle))] if not len(turns) else [slice(0, turns[0] + 1), slice(turns[0], len(angle))]
    if direction is not None:
        sense = "ccw" if step[0] > 0 else "cw"
        if len(passes) > 1 or sense != direction:
            raise CsvError(
                f"{path}: --direction {direction}, but the angle runs {sense} first"
                f"{' and then back' if len(passes) > 1 else ''}"
            )
    return passes
