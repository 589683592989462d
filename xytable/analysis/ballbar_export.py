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

from xytable.analysis import log_units
from xytable.analysis.csv_log import MIN_SAMPLES_PER_REV, PATH_COLUMNS, CsvError
from xytable.analysis.table_file import Table

FORMATS = ("angle_deg,radius_mm", "angle_deg,deviation_um")
NOMINAL_FEED_M_S = 1.0  # the time axis of an export read without --feed: a placeholder, flagged
# a column's names: with its unit in the name, or bare with the unit in the header (angle [deg]) or this default
COLUMNS = {"angle": ("angle_deg", "deg"), "radius": ("radius_mm", "mm"), "deviation": ("deviation_um", "um")}


def _column(table: Table, kind: str) -> tuple[str, str] | None:
    """The name and unit of the export's ``kind`` column, if the table has one."""
    named, default = COLUMNS[kind]
    if named in table.names:
        return named, default
    folded = {n.casefold(): n for n in reversed(table.names)}
    name = folded.get(kind)
    if name is None or (name not in table.units and kind != "angle"):  # a length needs its unit: mm or um?
        return None
    return name, table.units.get(name, default)


def is_export(table: Table) -> bool:
    return _column(table, "angle") is not None


def read_export(
    path: Path, table: Table, *, radius_m: float, feed_m_s: float | None, direction: str | None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The passes of an export, each (t (n,), xy (n, 2)); problems name line and column."""
    angle_col, radius = _column(table, "angle"), _column(table, "radius")
    value = radius or _column(table, "deviation")
    if angle_col is None or value is None:
        raise CsvError(
            f"{path}: line {table.header_line + 1}: an export needs a radius_mm or deviation_um column beside "
            f"angle_deg (header is {table.shown_header()}; formats read: {' or '.join(FORMATS)}, or "
            f"{','.join(PATH_COLUMNS)})"
        )
    data = table.values([angle_col[0], value[0]])
    if len(data) < MIN_SAMPLES_PER_REV:
        raise CsvError(f"{path}: too few samples for a revolution: {len(data)} (need {MIN_SAMPLES_PER_REV})")
    where = f"{path}: line {table.header_line + 1}, column"
    degrees = log_units.parse(angle_col[1], f"{where} {angle_col[0]!r}").to("deg").magnitude
    metres = log_units.scale("x", value[1], log_units.Machine(), f"{where} {value[0]!r}")
    angle = np.unwrap(np.radians(data[:, 0] * degrees))
    r = data[:, 1] * metres if radius is not None else radius_m + data[:, 1] * metres  # else a deviation
    if np.any(r <= 0):
        line = int(np.argmax(r <= 0)) + table.start + 1
        raise CsvError(f"{path}: line {line}, column {value[0]!r}: the radius is not positive")
    passes = _split(path, angle, direction, table.start, angle_col[0])
    feed = feed_m_s or NOMINAL_FEED_M_S
    out = []
    for sel in passes:
        a = angle[sel]
        xy = np.column_stack([r[sel] * np.cos(a), r[sel] * np.sin(a)])
        out.append((np.abs(a - a[0]) * radius_m / feed, xy))
    return out


def _split(path: Path, angle: np.ndarray, direction: str | None, start: int, column: str) -> list[slice]:
    """One pass, or two where the angle turns back; a given direction must agree with the angle's sense."""
    step = np.sign(np.diff(angle))
    if np.any(step == 0):
        raise CsvError(f"{path}: line {int(np.argmax(step == 0)) + start + 2}, column {column!r}: the angle repeats")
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
