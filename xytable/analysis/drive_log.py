"""A drive's log as its trace tool writes it: its own column names and units, its own sample rate, and rows that
jitter, repeat or leave gaps.  The file's layout (a preamble, separators, decimal commas, a units row or units
in the header) is :mod:`xytable.analysis.table_file`'s to read, as for every table a command takes.

``columns`` maps each role (``t``, ``x``, ``v``, ``force``, ``current``, each
with ``_x``/``_y`` for two axes, and ``ref_x``/``ref_y``) to the header's
name; unmapped, a role is read from the name xytable writes it under
(``t_s``, ``x_pos_meas_m``, ``x_force_n``, ``x_ref_m``: :data:`WRITTEN`), else
from its own (``t``, ``x_x``: xytable's logs before; ``Time`` for ``t``), in
any case; ``units`` gives each role's unit (a family's, ``x=mm``, applies to
``x_x`` and ``x_y``), else the file's (its header's or units row's), else SI.
Time must increase: a row repeating the previous row's time is dropped and
named; a step over :data:`GAP` samples splits the log into pieces, named; the
jitter is reported.  The sample must lie within :data:`SAMPLE_RANGE_S`.
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis import log_units
from xytable.analysis.table_file import Table, TableError, read_table

SAMPLE_RANGE_S = (10e-6, 10e-3)
MAX_SPEED_M_S = 20.0  # past any feed drive's rapid traverse (a linear motor's is about 5 m/s): a unit's error
GAP = 1.5  # a step longer than this many samples is a gap: the log is split there
ROLES = ("t", "x", "v", "force", "current", "ref")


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


class LogError(TableError):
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

    def header_in(self, role: str, table: Table) -> str | None:
        """The table's column for ``role``: the one ``columns`` names (by its name or as the header writes it,
        unit and all), else as :meth:`names_of` spells it, in any case, and ``Time`` for ``t``."""
        if role in self.columns:
            return table.name_of(self.columns[role])
        header = table.names
        exact = next((n for n in self.names_of(role) if n in header), None)
        if exact is not None:
            return exact
        folded = {n.casefold(): n for n in reversed(header)}  # the first of names equal but for case
        wanted = (*self.names_of(role), *(("time",) if role == "t" else ()))
        return next((folded[n.casefold()] for n in wanted if n.casefold() in folded), None)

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


def read_log(path: Path, spec: LogSpec, roles: tuple[str, ...]) -> Log:
    """The ``roles`` (those the file has, of the ones asked) of one log, in SI; problems name the line."""
    table = read_table(path)
    h = table.header_line
    found = {r: spec.header_in(r, table) for r in roles}
    present = {r: name for r, name in found.items() if name is not None}
    mapped = [r for r in spec.columns if r in roles and r not in present]
    if mapped:
        r = mapped[0]
        raise LogError(
            f"{path}: line {h + 1}: --columns {r}={spec.columns[r]}: no such column (header is {table.shown_header()})"
        )
    if "t" not in present:
        wanted = " or ".join(map(repr, sorted(spec.names_of("t"), key=len)))
        raise LogError(f"{path}: line {h + 1}: no time column {wanted} (header is {table.shown_header()})")
    used = list(dict.fromkeys(present.values()))
    values = table.values(used)
    data, units = {}, {}
    for role, name in present.items():
        unit = spec.unit_of(role, name, table.units)
        units[role] = unit
        given = role in spec.units or role.split("_")[0] in spec.units
        what = _where(table, name, given)
        data[role] = log_units.to_si(values[:, used.index(name)], role.split("_")[0], unit, spec.machine, what)
    lines = np.arange(len(values)) + table.start + 1
    report = {
        "log": str(path),
        "sha256": hashlib.sha256(table.raw).hexdigest(),
        "rows": len(values),
        **table.describe(),
        "units": units,
        "columns": {r: n for r, n in present.items()},
        "header_line": h + 1,
    }
    return _timed(path, data, lines, report)


def _where(table: Table, name: str, given: bool) -> str:
    """Where a column's unit came from, for a message about it: the option, the units row or the header."""
    if given or name not in table.units:
        return f"{table.path}: column {name!r}"
    line = table.units_line if table.units_line is not None else table.header_line
    return f"{table.path}: line {line + 1}, column {name!r}"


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


def check_speed(log: Log, role: str) -> None:
    """A position or velocity column past any feed drive's speed was read in the wrong unit: said so, naming the
    column and the unit it was read in, whatever a fit would have made of it."""
    values, family = log.data[role], role.split("_")[0]
    if len(values) < 2:
        return
    speed = np.abs(values) if family == "v" else np.abs(np.diff(values)) / log.sample_s
    fastest = float(np.percentile(speed, 99))  # a glitch of a sample or two is not the column's unit
    if fastest > MAX_SPEED_M_S:
        name, unit = log.report["columns"][role], log.report["units"][role]
        raise LogError(
            f"{log.path}: column {name!r}, read in {unit}, moves at {fastest:.3g} m/s, past any feed drive's "
            f"{MAX_SPEED_M_S:g} m/s: a likely unit error; give its unit (--units {family}=mm, or "
            f"'{name} [mm]' in the header)"
        )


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
