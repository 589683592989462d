"""Progress bars for long work, from tqdm: on stderr, shown on a terminal only, silenced by ``--quiet``.

tqdm is maintained, knows terminals (and notebooks), and gives rate and ETA;
``disable=None`` is its own rule for "not a TTY".  ``XYTABLE_QUIET=1`` (what
``--quiet`` sets) turns every bar off.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")
QUIET_ENV = "XYTABLE_QUIET"


def quiet() -> bool:
    return os.environ.get(QUIET_ENV, "") not in ("", "0")


def set_quiet(value: bool) -> None:
    if value:
        os.environ[QUIET_ENV] = "1"
    else:
        os.environ.pop(QUIET_ENV, None)


def notice(text: str) -> None:
    """One line on stderr before long work that shows no bar (a compile), on a terminal and unless quiet."""
    import sys

    if not quiet() and sys.stderr.isatty():
        print(f"xytable: {text}", file=sys.stderr, flush=True)


def bar(total: int | None = None, desc: str = "", unit: str = "it", **kwargs: Any) -> Any:
    """A tqdm bar to ``update()`` by hand (``with bar(...) as b:``)."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=True if quiet() else None, leave=False, **kwargs)


def track(items: Iterable[T], total: int | None = None, desc: str = "", unit: str = "it") -> Iterator[T]:
    """``items``, with a bar while they are consumed."""
    with bar(total=total, desc=desc, unit=unit) as b:
        for item in items:
            yield item
            b.update(1)
