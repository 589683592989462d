"""Files written whole or not at all: a temporary file beside the target, renamed onto it."""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` to write; renamed onto ``path`` when the block ends, removed if it raises.

    The temporary name keeps the suffix (a writer may choose its format by it) and carries the process and
    thread, so that writers of one file never share a temporary one.  A reader sees the old file or the new.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}-{threading.get_ident()}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    """``text`` at ``path``, whole or not at all."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
