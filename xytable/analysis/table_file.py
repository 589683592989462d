"""One reader for every table a command takes: a drive's log (``identify``), a measured path or a ballbar export
(``circular-test --from-csv``), as their tools write them.

The layout is read from the file's first lines: the separator (``;``, tab
or ``,``) whose rows are numbers with the same count of fields for a few
lines running; the header, the line above them with that count (any lines
before it are the preamble); a units row between the two (``[ms];[mm]``),
if there is one; and decimal commas where the separator is not a comma.  A
header name may carry its unit (``Time [ms]``, ``x (mm)``): the name is then
``Time`` and its unit ``ms``.  The rows are parsed by ``pandas.read_csv``
(its C parser, about 20 times faster than a Python loop over the cells), and
a cell that is not a number is refused with its line and column.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from xytable.analysis import log_units
from xytable.core.files import LOG_MAX_BYTES, read_bytes
from xytable.core.validate import InputError

MAX_LOG_ROWS = 2_400_000  # 10 min at 4 kHz, as many samples as a run may hold
LAYOUT_LINES = 400  # the preamble, header and units row are within the file's first lines
HEADER_MAX_CHARS = 4096  # a header longer than this is not a log's: named by its length, not quoted
_NUMBER = re.compile(r"^\s*[+-]?(\d+([.,]\d*)?|[.,]\d+)([eE][+-]?\d+)?\s*$")
_UNIT_IN_NAME = re.compile(r"^(?P<name>.*?)\s*(\[(?P<b>[^\]]+)\]|\((?P<p>[^)]+)\))$")


class TableError(InputError):
    """A table that cannot be read; the message names the file, and the line and column where there is one."""


@dataclass(frozen=True)
class Table:
    """A file's layout and header: ``names`` without their units, ``units`` by name (from the header or the
    units row; a name with none has none), line indices from 0; :meth:`values` parses columns."""

    path: Path
    raw: bytes
    encoding: str
    sep: str
    decimal: str
    header_line: int
    units_line: int | None
    start: int
    names: list[str]
    units: dict[str, str]
    cells: list[str]  # the header's names as written, units and all

    def shown_header(self) -> str:
        """The header as the file writes it, for messages."""
        return self.sep.join(self.cells)

    def name_of(self, given: str) -> str | None:
        """The column a user names, by its name (``Time``) or as the header writes it (``Time [ms]``)."""
        if given in self.names:
            return given
        return self.names[self.cells.index(given)] if given in self.cells else None

    def describe(self) -> dict[str, Any]:
        return {"separator": self.sep, "decimal": self.decimal, "preamble_lines": self.header_line}

    def values(self, used: list[str]) -> np.ndarray:
        """The ``used`` columns of every row as floats (n, len(used)); a bad cell of one is named by line and
        column (the others, a status word or a trailing separator's empty field, are not read)."""
        return _parse(self, used)


def read_table(path: Path, *, what: str = "the log") -> Table:
    """``path``'s layout and header; an empty, unreadable or shapeless file is refused by name."""
    raw = read_bytes(path, what=what, max_bytes=LOG_MAX_BYTES)
    try:
        raw.decode("utf-8-sig")  # checked whole; only the first lines are kept as text
        encoding = "utf-8-sig"
    except UnicodeDecodeError:
        encoding = "latin-1"  # a Windows trace tool's export: µ and ° as single bytes
    head = raw[: _offset(raw, LAYOUT_LINES)].decode(encoding).splitlines()  # not a 500 MiB log's every line
    if not any(line.strip() for line in head):
        raise TableError(f"{path}: empty file")
    sep, dec, h, u, start = layout(path, head)
    if len(head[h]) > HEADER_MAX_CHARS:
        raise TableError(f"{path}: line {h + 1}: a header of {len(head[h]):,} characters is not a table's")
    names, units, cells = [], {}, _fields(head[h], sep)
    for i, cell in enumerate(cells):
        name, unit = _split_unit(cell)
        name = name or f"_{i}"  # a trailing separator's empty name
        if name in names:  # a name used twice is read where it first appears (pandas wants names unique)
            name = f"{name} (column {i + 1})"
        names.append(name)
        if unit:
            units[name] = unit
    if u is not None:
        for name, unit in zip(names, _fields(head[u], sep), strict=False):
            if unit and name not in units:
                units[name] = unit
    return Table(Path(path), raw, encoding, sep, dec, h, u, start, names, units, cells)


def _split_unit(cell: str) -> tuple[str, str | None]:
    """``Time [ms]`` -> (``Time``, ``ms``): square brackets hold a unit (one pint does not know is refused where
    the column is read, by its line); parentheses one only where pint knows it (``Force (axis 1)`` is a name)."""
    m = _UNIT_IN_NAME.match(cell)
    if not m or not m.group("name"):
        return cell, None
    if m.group("b"):
        return m.group("name"), m.group("b")
    try:
        log_units.parse(m.group("p"), "")
    except InputError:
        return cell, None
    return m.group("name"), m.group("p")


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
    raise TableError(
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


def _parse(table: Table, used: list[str]) -> np.ndarray:
    import pandas as pd  # imported here: only reading a table needs it

    path, start, names = table.path, table.start, table.names
    body = table.raw[_offset(table.raw, start) :].rstrip(b"\r\n \t")  # without the blank lines that end it
    if not body:  # a header and no rows: the caller says how many it needs
        return np.empty((0, len(used)))
    rows = body.count(b"\n") + 1
    if rows > MAX_LOG_ROWS:
        raise TableError(f"{path}: more than {MAX_LOG_ROWS:,} rows (10 min at 4 kHz): split the log, or resample it")
    if body.count(table.sep.encode()) != (len(names) - 1) * rows:  # pandas would drop a long row's extra fields
        _check_fields(path, body, start, table.sep, len(names))  # (a short row fails the parse below)
    kw: dict[str, Any] = {
        "sep": table.sep,
        "header": None,
        "names": names,
        "usecols": used,
        "skip_blank_lines": False,
        "skipinitialspace": True,
        "keep_default_na": False,
        "engine": "c",
        "encoding": "utf-8" if table.encoding == "utf-8-sig" else table.encoding,  # the mark is the header's
    }
    try:  # numbers straight to floats, decimal commas and all: 20x faster than cell by cell
        frame = pd.read_csv(io.BytesIO(body), dtype=float, decimal=table.decimal, **kw)
        values = frame[used].to_numpy(dtype=float)
        if np.isfinite(values).all():
            return values
    except ValueError:  # a cell that is not a number, or a row of other fields: found and named below
        pass
    _check_fields(path, body, start, table.sep, len(names))  # a row short of fields, or an empty one
    frame = pd.read_csv(io.BytesIO(body), dtype=str, **kw)
    out = np.empty((len(frame), len(used)))
    for j, name in enumerate(used):
        col = frame[name].str.strip()
        if table.decimal == ",":
            col = col.str.replace(",", ".", regex=False)
        values = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            cell, row = frame[name].iloc[bad[0]], start + int(bad[0]) + 1
            finite = cell.strip().lower().lstrip("+-") not in ("nan", "inf", "infinity")
            why = "is not a number" if finite else "is not finite"
            raise TableError(f"{path}: line {row}, column {name!r}: {cell!r} {why}")
        out[:, j] = values
    return out


def _offset(raw: bytes, lines: int) -> int:
    """Where line index ``lines`` begins (the end if there are fewer); a newline is one byte in either encoding."""
    offset = 0
    for _ in range(lines):
        found = raw.find(b"\n", offset)
        if found < 0:
            return len(raw)
        offset = found + 1
    return offset


def _check_fields(path: Path, body: bytes, start: int, sep: str, width: int) -> None:
    """Every row has the header's count of fields, or is refused by its line (pandas would shift a long row's
    fields into the next columns).  Counted over the whole text at once, not line by line in Python."""
    b = np.frombuffer(body + b"\n", dtype=np.uint8)
    ends = np.flatnonzero(b == 10)
    counts = np.diff(np.searchsorted(np.flatnonzero(b == ord(sep)), ends), prepend=0) + 1
    empty = np.diff(np.concatenate([[-1], ends])) <= 1
    if empty.any():
        raise TableError(f"{path}: line {start + int(np.argmax(empty)) + 1}: an empty line among the rows")
    wrong = np.flatnonzero(counts != width)
    if len(wrong):
        i = int(wrong[0])
        raise TableError(f"{path}: line {start + i + 1}: {counts[i]} fields, the header has {width}")
