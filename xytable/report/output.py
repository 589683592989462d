"""All-or-nothing output directories: nothing half-written on bad input or a failed run."""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def staged_output(out_dir: Path | str) -> Iterator[Path]:
    """Yield a temporary directory; if the block succeeds, move every file in it into ``out_dir``.

    The temporary directory sits beside ``out_dir`` when its parent exists, so
    the moves are renames.  On an exception nothing reaches ``out_dir``.
    """
    out = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix=".xytable-", dir=out.parent if out.parent.exists() else None) as tmp:
        staging = Path(tmp)
        yield staging
        out.mkdir(parents=True, exist_ok=True)
        for f in sorted(staging.iterdir()):
            shutil.move(f, out / f.name)
