"""The compiled engine's disk cache: one directory per build, named by its full key, with a header.

A build (the step, or one law's entry) is keyed by what its compiled code is
(:mod:`.codekey`), so two builds that differ in anything numba freezes in
never share a directory.  numba writes its own files there, each to a
temporary name and then renamed, so several processes may build one entry
at once.  The header (``header.json``, written the same way, last) says
which key and layout the build is for; a directory whose header does not
match what this process would build is never loaded: it is set aside and
built again.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import threading
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import mujoco

FORMAT = 2  # of the directory's layout and header: a change makes every old entry a stranger


def cache_dir() -> Path:
    """``$XYTABLE_CACHE_DIR``, else ``xytable`` in the user's cache directory."""
    if os.environ.get("XYTABLE_CACHE_DIR"):
        return Path(os.environ["XYTABLE_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "xytable"


def versions() -> dict[str, str]:
    """What else the compiled code depends on, in every key."""
    import llvmlite
    import numba

    return {
        "numba": numba.__version__,
        "llvmlite": llvmlite.__version__,
        "mujoco": mujoco.__version__,
        "python": sys.version,
        "format": str(FORMAT),
    }


def header(kind: str, key: str, layout: dict[str, Any]) -> dict[str, Any]:
    return {"kind": kind, "key": key, "layout": layout, **versions()}


_lock = threading.RLock()  # numba's CACHE_DIR is process-global: one build points it at its directory at a time


@contextlib.contextmanager
def numba_cache(kind: str, key: str, head: dict[str, Any]) -> Iterator[Path | None]:
    """numba's cache pointed at this build's directory while the build is made or loaded; yields the directory
    (None: no writable cache, so build without one).  The header is written once the build is whole."""
    with _lock, _pointed(kind, key, head) as directory:
        yield directory


@contextlib.contextmanager
def _pointed(kind: str, key: str, head: dict[str, Any]) -> Iterator[Path | None]:
    import numba

    directory: Path | None = cache_dir() / f"{kind}-{key}"
    if directory is not None and not _usable(directory, head):
        directory = None
    config: Any = numba.config  # its settings are made from the environment at import: checkers see none
    old = config.CACHE_DIR
    if directory is not None:
        config.CACHE_DIR = str(directory)  # read when each function's cache is set up, inside the block
    try:
        yield directory
    finally:
        config.CACHE_DIR = old
    if directory is not None and read_header(directory) != head:
        _write_atomic(directory / "header.json", json.dumps(head, indent=1, sort_keys=True))


def holds_build(directory: Path | None) -> bool:
    """Whether numba's index of a build is in ``directory``: a load, not a compile, is to come."""
    return directory is not None and any(directory.rglob("*.nbi"))


def read_header(directory: Path) -> dict[str, Any] | None:
    try:
        found = json.loads((directory / "header.json").read_text())
    except (OSError, ValueError):
        return None
    return found if isinstance(found, dict) else None


def _usable(directory: Path, head: dict[str, Any]) -> bool:
    """The directory exists, is writable and is this build's (a stranger's is set aside first)."""
    found = read_header(directory)
    if found is not None and found != head:
        set_aside(directory)
    # Without a header, another process is building it (or died doing so): numba's own files are each whole or
    # absent, and the directory's name is the full key of their code, so what is there is this build's.
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(directory, os.W_OK)


def set_aside(directory: Path) -> None:
    """Move a directory whose header does not match out of the way (atomic), then remove it."""
    stale = directory.with_name(f".stale-{directory.name}-{uuid.uuid4().hex[:8]}")
    with contextlib.suppress(OSError):
        os.rename(directory, stale)
        shutil.rmtree(stale, ignore_errors=True)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError:  # a read-only or full cache: the build still runs, it is not kept
        with contextlib.suppress(OSError):
            tmp.unlink()
