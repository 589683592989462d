"""A drive's log as its trace tool writes it: a metadata preamble, its own separators, decimal commas, column
names and units, its own sample rate, and rows that jitter, repeat or leave gaps.

The layout is read from the file's first lines: the separator (``;``, tab
or ``,``) whose rows are numbers with the same count of fields for a few
lines running; the header, the line above them with that count (any lines
before it are the preamble); a units row between the two (``[ms];[mm]``),
if there is one; and decimal commas where the separator is not a comma.
The rows are then parsed by ``pandas.read_csv`` (its C parser, about 20
times faster than a Python loop over the cells), and a cell that is not a
number is refused with its line and column.

``columns`` maps each role (``t``, ``x``, ``v``, ``force``, ``current``, each
with ``_x``/``_y`` for two axes, and ``ref_x``/``ref_y``) to the header's
name; unmapped, a role is read from the name xytable writes it under
(``t_s``, ``x_pos_meas_m``, ``x_force_n``, ``x_ref_m``: :data:`WRITTEN`), else
from its own (``t``, ``x_x``: xytable's logs before); ``units`` gives each
role's unit (a family's, ``x=mm``, applies to ``x_x`` and ``x_y``), else the
units row's, else SI.  Time must increase: a row repeating the previous row's
time is dropped and named; a step over :data:`GAP` samples splits the log
into pieces, named; the jitter is reported.  The sample must lie within :data:`SAMPLE_RANGE_S`.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis import log_units
from xytable.analysis.csv_log import MAX_LOG_ROWS
from xytable.core.files import LOG_MAX_BYTES, read_bytes
from xytable.core.validate import InputError

SAMPLE_RANGE_S = (10e-6, 10e-3)
GAP = 1.5  # a step longer than this many samples is a gap: the log is split there
LAYOUT_LINES = 400  # the preamble, header and units row are within the file's first lines
ROLES = ("t", "x", "v", "force", "current", "ref")
_NUMBER = re.compile(r"^\s*[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?\s*$")


# the names xytable writes a role under (trace.csv's, identify's log.csv: units in them), read before the role's
# own name (as xytable's logs had it before, and hand-written logs have it); --columns names a log's own instead
WRITTEN = {
    "t": ("t_s",),
    **{
        f"{role}_{a}": tuple(f"{a}_{n}" for n in names)
        for a in "xy"
        for role, names in (
            ("x", ("pos_meas_m", "pos_m")),
            ("v", ("vel_meas_m_s", "vel_m_s")),
            ("force", ("force_n",)),
            ("ref", ("ref_m",)),
        )
    },
}

CONVERTS = {
    "counts_per_m": "a position in counts",
    "counts_per_rev": "a position in counts",
    "lead_m": "a position in rev, a velocity in rpm, or a force as N*m or %",
    "kt_n_per_a": "a current in A",
    "rated_torque_n_m": "a force in % of the rated torque",
}


class LogError(InputError):
    """A log that cannot be read as the options describe it; the message names the file and line."""


@dataclass(frozen=True)
class LogSpec:
    """How to read the user's logs: role -> header name, role (or family) -> unit, and the machine's constants."""

    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    machine: log_units.Machine = field(default_factory=log_units.Machine)

    def names_of(self, role: str) -> tuple[str, ...]:
        """The header names that may hold ``role``, the first one present read: the one ``columns`` maps it to,
        else xytable's (:data:`WRITTEN`), then the role's own."""
        return (self.columns[role],) if role in self.columns else (*WRITTEN.get(role, ()), role)

    def header_in(self, role: str, header: list[str]) -> str | None:
        return next((n for n in self.names_of(role) if n in header), None)

    def unit_of(self, role: str, name: str, file_units: dict[str, str]) -> str:
        """The unit of ``role``, read from the column ``name``: the option's, the units row's, else SI."""
        family = role.split("_")[0]
        for key in (role, family):
            if key in self.units:
                return self.units[key]
        return file_units.get(name) or log_units.ROLE_UNITS[family]


@dataclass
class Log:
    """One file's columns by role, in SI; the file's line of each row; its gap-free pieces; what was found."""

    path: str
    data: dict[str, np.ndarray]
    lines: np.ndarray
    sample_s: float
    pieces: list[slice]
    report: dict[str, Any]


def _fields(line: str, sep: str) -> list[str]:
    return [c.strip().strip('"') for c in line.rstrip("\r\n").split(sep)]


def _numeric(cells: list[str]) -> bool:
    cells = [c for c in cells if c != ""]
    return len(cells) >= 2 and all(_NUMBER.match(c) for c in cells)


def layout(path: Path, head: list[str]) -> tuple[str, str, int, int | None, int]:
    """(separator, decimal, header line index, units line index or None, first data line index) of a file."""
    for sep in (";", "\t", ","):
        rows = [_fields(line, sep) for line in head]
        for i in range(len(rows) - 2):
            k = len(rows[i])
            if k < 2 or not all(len(rows[j]) == k and _numeric(rows[j]) for j in (i, i + 1, i + 2)):
                continue
            above = [j for j in range(i) if any(rows[j])]  # the non-blank lines before the rows
            if not above or len(rows[above[-1]]) != k:
                break
            header, units = above[-1], None
            if len(above) > 1 and len(rows[above[-2]]) == k and _units_row(rows[header]):
                header, units = above[-2], above[-1]
            comma = sep != "," and any("," in c for c in rows[i])
            return sep, "," if comma else ".", header, units, i
    for sep in (";", "\t", ","):  # fewer than three good rows: the header above the first row of numbers, if
        rows = [_fields(line, sep) for line in head]  # any, else the first line, so that a bad cell is named
        numeric = [i for i, row in enumerate(rows) if _numeric(row)]
        above = [j for j in range(numeric[0] if numeric else len(rows)) if any(rows[j]) and len(rows[j]) >= 2]
        if above and not _numeric(rows[above[-1]]):
            header = above[-1] if numeric else above[0]
            return sep, ".", header, None, header + 1
    raise LogError(
        f"{path}: no header followed by rows of numbers (separated by ';', tab or ',') in its first "
        f"{LAYOUT_LINES} lines"
    )


def _units_row(cells: list[str]) -> bool:
    """A row of units under the header: every cell empty or bracketed (``[ms]``, which is then read as a unit
    and refused by its line if pint does not know it), or every cell a unit pint knows (``mm``, ``%``)."""
    if not any(cells) or _numeric(cells):
        return False
    if all(c == "" or (c.startswith("[") and c.endswith("]")) for c in cells):
        return True
    try:
        for c in cells:
            if c:
                log_units.parse(c, "")
    except InputError:
        return False
    return True


def _parse(path: Path, text: str, sep: str, dec: str, start: int, names: list[str], used: list[str]) -> np.ndarray:
    """The ``used`` columns of the rows from line index ``start`` as floats (n, len(used)); a bad cell of one is
    named by line and column (the others, a status word or a trailing separator's empty field, are not read)."""
    import pandas as pd  # imported here: only reading a log needs it

    lines = text.splitlines()
    while lines and not lines[-1].strip():  # a final newline or two: nothing
        lines.pop()
    for i, line in enumerate(lines[start:], start=start + 1):  # pandas would shift a long row's fields
        if not line.strip():
            raise LogError(f"{path}: line {i}: an empty line among the rows")
        if line.count(sep) != len(names) - 1:
            raise LogError(f"{path}: line {i}: {line.count(sep) + 1} fields, the header has {len(names)}")
    text = "\n".join(lines)

    kw: dict[str, Any] = {
        "sep": sep,
        "decimal": dec,
        "header": None,
        "skiprows": start,
        "names": names,
        "skip_blank_lines": False,
        "engine": "c",
        "nrows": MAX_LOG_ROWS + 1,
    }
    try:
        frame = pd.read_csv(io.StringIO(text), dtype=str, keep_default_na=False, **kw)
    except pd.errors.ParserError as exc:
        found = re.search(r"line (\d+), saw (\d+)", str(exc))
        where = f"line {start + int(found.group(1))}: {found.group(2)} fields" if found else str(exc)
        raise LogError(f"{path}: {where}, the header has {len(names)}") from None
    if len(frame) > MAX_LOG_ROWS:
        raise LogError(f"{path}: more than {MAX_LOG_ROWS:,} rows: split the log, or resample it")
    out = np.empty((len(frame), len(used)))
    for j, name in enumerate(used):
        col = frame[name].str.strip()
        if dec == ",":
            col = col.str.replace(",", ".", regex=False)
        values = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            cell, row = frame[name].iloc[bad[0]], start + int(bad[0]) + 1
            if not isinstance(cell, str):  # pandas' NaN for a field the row does not have
                raise LogError(f"{path}: line {row}: fewer fields than the header's {len(names)}")
            raise LogError(f"{path}: line {row}, column {name!r}: {cell!r} is not a number")
        out[:, j] = values
    return out


def read_log(path: Path, spec: LogSpec, roles: tuple[str, ...]) -> Log:
    """The ``roles`` (those the file has, of the ones asked) of one log, in SI; problems name the line."""
    raw = read_bytes(path, what="the log", max_bytes=LOG_MAX_BYTES)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")  # a Windows trace tool's export: µ and ° as single bytes
    head = text.splitlines()[:LAYOUT_LINES]
    if not any(line.strip() for line in head):
        raise LogError(f"{path}: empty file")
    sep, dec, h, u, start = layout(path, head)
    header = _fields(head[h], sep)
    file_units = dict(zip(header, _fields(head[u], sep), strict=False)) if u is not None else {}
    found = {r: spec.header_in(r, header) for r in roles}
    present = {r: name for r, name in found.items() if name is not None}
    mapped = [r for r in spec.columns if r in roles and r not in present]
    if mapped:
        r = mapped[0]
        raise LogError(
            f"{path}: line {h + 1}: --columns {r}={spec.columns[r]}: no such column (header is {sep.join(header)})"
        )
    names = [n if n else f"_{i}" for i, n in enumerate(header)]
    used = list(dict.fromkeys(present.values()))
    values = _parse(path, text, sep, dec, start, names, used)
    data, units = {}, {}
    for role, name in present.items():
        unit = spec.unit_of(role, name, file_units)
        units[role] = unit
        given = role in spec.units or role.split("_")[0] in spec.units
        what = f"{path}: line {u + 1}, column {name!r}" if u is not None and not given else f"{path}: column {name!r}"
        data[role] = log_units.to_si(values[:, used.index(name)], role.split("_")[0], unit, spec.machine, what)
    lines = np.arange(len(values)) + start + 1
    report = {
        "log": str(path),
        "sha256": hashlib.sha256(raw).hexdigest(),
        "rows": len(values),
        "separator": sep,
        "decimal": dec,
        "preamble_lines": h,
        "units": units,
        "columns": {r: n for r, n in present.items()},
        "header_line": h + 1,
    }
    if "t" not in data:
        wanted = " or ".join(map(repr, sorted(spec.names_of("t"), key=len)))
        raise LogError(f"{path}: line {h + 1}: no time column {wanted} (header is {sep.join(header)})")
    return _timed(path, data, lines, report)


def _timed(path: Path, data: dict[str, np.ndarray], lines: np.ndarray, report: dict[str, Any]) -> Log:
    t = data["t"]
    if len(t) < 2:
        raise LogError(f"{path}: {len(t)} rows: a log needs at least two")
    steps = np.diff(t)
    back = np.flatnonzero(steps < 0)
    if len(back):
        i = int(back[0]) + 1
        raise LogError(f"{path}: line {lines[i]}: time goes backwards ({t[i]:.9g} s after {t[i - 1]:.9g} s)")
    dup = np.flatnonzero(steps == 0) + 1
    if len(dup):
        keep = np.ones(len(t), dtype=bool)
        keep[dup] = False
        report["duplicated_rows"] = [int(v) for v in lines[dup]]
        data, lines = {k: v[keep] for k, v in data.items()}, lines[keep]
        t, steps = data["t"], np.diff(data["t"])
    dt = float(np.median(steps))
    lo, hi = SAMPLE_RANGE_S
    if not lo <= dt <= hi:
        raise LogError(
            f"{path}: a sample of {dt * 1e6:.4g} us, outside the {lo * 1e6:g} us to {hi * 1e3:g} ms the "
            "fit reads: is the time column's unit right (--units t=ms)?"
        )
    gaps = np.flatnonzero(steps > GAP * dt) + 1
    cuts = [0, *gaps.tolist(), len(t)]
    pieces = [slice(a, b) for a, b in itertools.pairwise(cuts) if b - a >= 2]
    inside = steps[steps <= GAP * dt]
    report.update(
        {
            "sample_s": dt,
            "jitter_pct": float(np.max(np.abs(inside - dt)) / dt * 100) if len(inside) else 0.0,
            "gaps": [{"line": int(lines[g]), "s": float(steps[g - 1])} for g in gaps],
        }
    )
    return Log(str(path), data, lines, dt, pieces, report)


def read_logs(paths: list[Path], spec: LogSpec, roles: tuple[str, ...]) -> list[Log]:
    """Several logs of one machine: each read, checked, and at one sample rate (within 1%)."""
    logs = [read_log(p, spec, roles) for p in paths]
    used = {(role.split("_")[0], unit) for log in logs for role, unit in log.report["units"].items()}
    unused = log_units.unused(used, spec.machine)
    if unused:
        read = ", ".join(sorted(f"{r} in {u}" for r, u in used))
        raise LogError(
            f"--{log_units.OPTIONS[unused[0]]} converts {CONVERTS[unused[0]]}; no column read is in one ({read})"
        )
    seen: dict[str, str] = {}
    for log in logs:
        if log.report["sha256"] in seen:  # its plateaus twice would halve every interval's variance
            raise LogError(
                f"{log.path} is the same log as {seen[log.report['sha256']]} (their SHA-256 agree): give each run once"
            )
        seen[log.report["sha256"]] = log.path
    first = logs[0]
    for log in logs[1:]:
        if abs(log.sample_s / first.sample_s - 1) > 0.01:
            raise LogError(
                f"{log.path}: sampled at {log.sample_s * 1e6:.4g} us, {first.path} at "
                f"{first.sample_s * 1e6:.4g} us: fit logs of one sample rate together"
            )
    return logs
