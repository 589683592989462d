"""Input files, checked before they are read: a regular file under a size bound per kind, read in chunks.

A FIFO would block the command forever and a device (``/dev/zero``) would
fill the memory, so both are refused by name, as is a directory, before a
byte is read.  The file is opened non-blocking, so one swapped for a FIFO
between the check and the open cannot block either.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from xytable.core.validate import InputError

MiB = 2**20
SCENARIO_MAX_BYTES = 1 * MiB  # a scenario or sweep file: a few kB of TOML
NOMINAL_MAX_BYTES = 1 * MiB  # an identified.json: a few kB
WEIGHTS_MAX_BYTES = 16 * MiB  # a network's JSON: a 5-5-1 file is 20 kB; this admits about a million weights
METRICS_MAX_BYTES = 64 * MiB  # a run's metrics.json: a few kB, an ensemble's runs a few MB
LOG_MAX_BYTES = 512 * MiB  # a CSV log: 10 min at 4 kHz with a dozen columns is about 300 MiB
CHUNK_BYTES = 1 * MiB

_KINDS = {
    stat.S_ISDIR: "a directory",
    stat.S_ISFIFO: "a FIFO (named pipe), which would block until something writes it",
    stat.S_ISCHR: "a character device",
    stat.S_ISBLK: "a block device",
    stat.S_ISSOCK: "a socket",
}


def check_input(path: str | Path, *, what: str, max_bytes: int) -> int:
    """Refuse ``path`` unless it is a regular file of at most ``max_bytes``; its size."""
    try:
        st = os.stat(path)
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        raise InputError(f"cannot read {what} {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
    for is_kind, kind in _KINDS.items():
        if is_kind(st.st_mode):
            raise InputError(f"{what} {path} is {kind}: give a regular file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{what} {path} is not a regular file")
    if st.st_size > max_bytes:
        raise InputError(f"{what} {path} is {st.st_size / MiB:.4g} MiB, more than the {max_bytes / MiB:g} MiB allowed")
    return st.st_size


def read_bytes(path: str | Path, *, what: str, max_bytes: int) -> bytes:
    """``path``'s bytes after :func:`check_input`, read in chunks up to ``max_bytes``: a file that grows while
    it is read is refused, not followed."""
    check_input(path, what=what, max_bytes=max_bytes)
    chunks, size = [], 0
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            while chunk := f.read(CHUNK_BYTES):
                size += len(chunk)
                if size > max_bytes:
                    raise InputError(f"{what} {path} grew past the {max_bytes / MiB:g} MiB it may be while read")
                chunks.append(chunk)
    except OSError as exc:
        raise InputError(f"cannot read {what} {path}: {exc.strerror}") from None
    return b"".join(chunks)


def read_text(path: str | Path, *, what: str, max_bytes: int) -> str:
    """``path`` as UTF-8 text (a spreadsheet's byte-order mark dropped), bounded as :func:`read_bytes`."""
    raw = read_bytes(path, what=what, max_bytes=max_bytes)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def parse_toml(text: str, *, what: str) -> dict:
    """TOML ``text`` as a dict; a syntax error, or nesting deeper than the parser's recursion, is bad input
    naming ``what``."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what}: not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"{what}: TOML nested too deeply (arrays or tables inside each other)") from None
