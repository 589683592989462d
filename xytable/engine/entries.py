"""The law table's two ends, numba-compiled only: a law's entry point, and the step's call through the table.

Each law's kernel is compiled on its own into an entry of one fixed C
signature per kind (:data:`xytable.engine.table.SIGNATURES`), whose address
goes into this process's table at the kernel's id.  The step calls a law as
``table[id]`` with the id in the word before the law's block, so the step
is compiled once, whatever laws a run has.  An entry catches whatever its
kernel raises (a ``cfunc`` cannot pass an exception on) and records it in
the context's fault words: the step then stops, and the engine names the
law (:mod:`.faults`).
"""

from __future__ import annotations

from typing import Any

from xytable.core.law import Words
from xytable.engine.layout import (
    COMPENSATOR_TABLE,
    FAULT_COMPENSATOR_RAISED,
    FAULT_FRICTION_RAISED,
    FAULT_UNSERVED,
    FRICTION_TABLE,
)
from xytable.engine.step import fault

# bound when compiled (:mod:`.table`): numba's carray, pointer casts, the table calls, the law's kernel
carray: Any = None
as_i64: Any = None
call_friction: Any = None
call_compensator: Any = None
kernel: Any = None
CAPACITY = 0


def friction_entry(ptr: Any, n: int, p: int, s: int, v: float, f: float, x: float, m: float, dt: float) -> float:
    ctx = carray(ptr, (n,))
    try:
        return kernel(ctx, p, s, v, f, x, m, dt)
    except Exception:
        fault(ctx, FAULT_FRICTION_RAISED, p, s, v, f, x, m, dt)
        return 0.0


def compensator_entry(ptr: Any, n: int, p: int, s: int, sig: int) -> float:
    ctx = carray(ptr, (n,))
    try:
        return kernel(ctx, p, s, sig)
    except Exception:
        fault(ctx, FAULT_COMPENSATOR_RAISED, p, s, sig + 0.0, 0.0, 0.0, 0.0, 0.0)
        return 0.0


def table_friction(ctx: Words, p: int, s: int, v: float, f: float, x: float, m: float, dt: float) -> float:
    """The friction law whose block starts at ``p``, through this process's table."""
    table = int(ctx[FRICTION_TABLE])
    entry = carray(as_i64(table), (CAPACITY,))[int(ctx[p - 1])] if table != 0 else 0
    if entry == 0:  # a context the engine did not serve: a fault, never a call to address 0
        fault(ctx, FAULT_UNSERVED, p, s, v, f, x, m, dt)
        return 0.0
    return call_friction(entry, ctx, p, s, v, f, x, m, dt)


def table_compensator(ctx: Words, p: int, s: int, sig: int) -> float:
    """The compensator whose block starts at ``p``, through this process's table."""
    table = int(ctx[COMPENSATOR_TABLE])
    entry = carray(as_i64(table), (CAPACITY,))[int(ctx[p - 1])] if table != 0 else 0
    if entry == 0:
        fault(ctx, FAULT_UNSERVED, p, s, sig + 0.0, 0.0, 0.0, 0.0, 0.0)
        return 0.0
    return call_compensator(entry, ctx, p, s, sig)
