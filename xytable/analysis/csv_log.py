"""A measured path (t, x, y) from a table file, and the checks a circle fit needs of it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from xytable.analysis import log_units
from xytable.analysis.table_file import Table, TableError, read_table

MAX_COORDINATE_M = 1e3  # a kilometre: past any machine tool's travel, so a coordinate past it is not in m
MIN_SAMPLES_PER_REV = 72  # 5 degrees a sample: the fewest a measured revolution may have
PATH_COLUMNS = ("t_s", "x_m", "y_m")  # a measured path's names, units in them, as xy.csv has them
OLD_PATH_COLUMNS = ("t", "x", "y")  # as xytable wrote them before, and as a ballbar's tools often do


class CsvError(TableError):
    """A measured-path file that cannot be evaluated; the message names the line and column."""


def path_columns(table: Table) -> tuple[tuple[str, str, str], tuple[str, str, str]]:
    """The path's three names in ``table`` and their units: ``t_s,x_m,y_m`` (the units in the names), else
    ``t`` (or ``time``), ``x``, ``y`` in any case with the file's units (``Time [ms]``, a units row) or SI.  A
    missing one is named from the set the header comes closest to."""
    if all(n in table.names for n in PATH_COLUMNS):
        return PATH_COLUMNS, ("s", "m", "m")
    folded = {n.casefold(): n for n in reversed(table.names)}
    found = [next((folded[a] for a in alias if a in folded), "") for alias in (("t", "time"), ("x",), ("y",))]
    t, x, y = found
    if t and x and y:
        return (t, x, y), (table.units.get(t, "s"), table.units.get(x, "m"), table.units.get(y, "m"))
    units_named = sum(n in table.names for n in PATH_COLUMNS)
    col = next(n for n in PATH_COLUMNS if n not in table.names) if units_named else "txy"[found.index("")]
    raise CsvError(
        f"{table.path}: line {table.header_line + 1}: missing column {col!r} (header is {table.shown_header()}; a "
        f"path's columns are {','.join(PATH_COLUMNS)}, or t (or time), x, y with their units in the header, "
        "as in 'Time [ms]', or in SI)"
    )


def read_path_csv(path: Path, table: Table | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A measured path, (t (n,), xy (n, 2)) in s and m, from any table :mod:`.table_file` reads (a preamble,
    ``;`` and decimal commas, units in the header or a units row); every problem names the line and column."""
    try:  # the table's own errors are this path's
        table = table or read_table(path, what="the path")
        cols, units = path_columns(table)
        raw = table.values(list(cols))
    except TableError as exc:
        raise exc if isinstance(exc, CsvError) else CsvError(str(exc)) from None
    machine = log_units.Machine()
    where = f"{path}: line {table.header_line + 1}"
    data = (
        np.column_stack(
            [
                log_units.to_si(raw[:, j], role, unit, machine, f"{where}, column {col!r}")
                for j, (col, role, unit) in enumerate(zip(cols, ("t", "x", "x"), units, strict=True))
            ]
        )
        if len(raw)
        else raw
    )
    if len(data) < MIN_SAMPLES_PER_REV:
        raise CsvError(f"{path}: too few samples for a revolution: {len(data)} (need {MIN_SAMPLES_PER_REV})")
    if np.any(np.diff(data[:, 0]) <= 0):
        bad = int(np.flatnonzero(np.diff(data[:, 0]) <= 0)[0]) + table.start + 2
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
            "is: are x and y in the unit the header gives (or m, if it gives none)?"
        )
    spread = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False) / math.sqrt(len(xy))
    if not spread[0] > 0:
        raise CsvError(f"{source}: every point is at ({xy[0, 0]:g}, {xy[0, 1]:g}) m: the path does not move")
    if spread[1] < 1e-6 * spread[0]:
        raise CsvError(f"{source}: the points lie on one line: the path encloses no circle")
