"""This process's table of law kernels: each kernel's id is the word before its law's block in a run's context.

The id is only a position in this process's table, so it is never compiled
into anything: the compiled engine looks each id up in a table of compiled
entry points (:mod:`xytable.engine.table`), the Python engine in this one.
A sum of compensators (:mod:`xytable.control.compose`) calls its parts
through :func:`call_compensator`, which each engine binds to its own lookup.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

FRICTION, COMPENSATOR = "friction", "compensator"
KINDS = (FRICTION, COMPENSATOR)
CAPACITY = 4096  # kernels of one kind in one process: the compiled table is allocated once, at this size

_lock = threading.Lock()
_ids: dict[str, list[Callable[..., float]]] = {FRICTION: [], COMPENSATOR: []}


def kernel_id(kind: str, fn: Callable[..., float]) -> int:
    """``fn``'s id in this process: its position among the kernels of ``kind`` seen so far."""
    with _lock:
        table = _ids[kind]
        for i, known in enumerate(table):
            if known is fn:
                return i
        if len(table) >= CAPACITY:
            raise RuntimeError(f"more than {CAPACITY} {kind} kernels in one process")
        table.append(fn)
        return len(table) - 1


def kernel_at(kind: str, i: int) -> Callable[..., float]:
    """The kernel whose id is ``i``."""
    return _ids[kind][i]


def call_compensator(ctx: Any, p: int, s: int, sig: int) -> float:
    """Kernel: the compensator whose block starts at ``p`` (its id in the word before it), state at ``s``.
    This body is the Python engine's; the compiled engine binds the name to its table's call."""
    return _ids[COMPENSATOR][int(ctx[p - 1])](ctx, p, s, sig)
