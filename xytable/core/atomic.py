"""Files written whole or not at all: a temporary file beside the target, renamed onto it."""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from pathlib import Path

from xytable.core import interrupts


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, tag: str | None = None, output: bool = False) -> Iterator[Path]:
    """A temporary path beside ``path`` to write; renamed onto ``path`` when the block ends, removed if it raises.

    The temporary name keeps the suffix (a writer may choose its format by it) and carries the process and
    thread, so that writers of one file never share a temporary one; or ``tag`` (``.v.partial.mp4``), for a
    file that one writer makes and a user may see appear.  A reader sees the old file or the new.  With
    ``output``, the file is a command's output: once it is in place a signal no longer undoes the command
    (:func:`~xytable.core.interrupts.committing`).
    """
    path = Path(path)
    mark = tag or f"{os.getpid()}-{threading.get_ident()}.tmp"
    tmp = path.with_name(f".{path.stem}.{mark}{path.suffix}")
    try:
        yield tmp
        with interrupts.committing(path) if output else contextlib.nullcontext():
            os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: str | os.PathLike, text: str, *, output: bool = False) -> None:
    """``text`` at ``path``, whole or not at all (``output``: as :func:`atomic_path`'s)."""
    with atomic_path(path, output=output) as tmp:
        tmp.write_text(text)
