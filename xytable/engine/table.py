"""The compiled law table: each law's kernel compiled on its own, called by the step through its address.

A law's entry (:mod:`.entries`) is one ``cfunc`` of a fixed C signature per
kind, cached on disk under the key of its own code (:mod:`.codekey`,
:mod:`.diskcache`): a new law compiles itself and nothing else, in any
order, and the step never rebuilds.  Its address sits in this process's
table at the kernel's id (:mod:`xytable.core.kernel_ids`); the table is
allocated once and never moves, so runs on other threads may read it while
a new law is added.  The step is bound to :func:`table_calls`.
"""

from __future__ import annotations

import functools
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from xytable.core import kernel_ids, progress
from xytable.core.kernel_ids import CAPACITY, COMPENSATOR, FRICTION, KINDS
from xytable.engine import diskcache, entries, kernels
from xytable.engine import layout as L
from xytable.engine.codekey import code_key
from xytable.engine.context import EngineUnavailable
from xytable.engine.diskcache import read_header

# The entries' C signatures: the context (its data and length), the block's offsets, then the kernel's own.
SIGNATURES = {
    FRICTION: "float64(CPointer(float64), int64, int64, int64, float64, float64, float64, float64, float64)",
    COMPENSATOR: "float64(CPointer(float64), int64, int64, int64, int64)",
}


class Build(NamedTuple):
    """One entry made in this process: what it cost, for ``xytable bench``."""

    kind: str
    kernel: str  # module.qualname
    cpu_s: float
    cached: bool  # loaded from the disk cache


_lock = threading.RLock()
_tables = {kind: np.zeros(CAPACITY, dtype=np.int64) for kind in KINDS}
_entries: dict[tuple[str, int], Any] = {}  # every entry made, kept alive: the table holds their addresses
_failed: dict[tuple[str, int], EngineUnavailable] = {}
builds: list[Build] = []


def address(kind: str) -> int:
    """The table of ``kind``'s address, for a run's context."""
    return int(_tables[kind].ctypes.data)


def ensure(kind: str, fn: Callable[..., float]) -> None:
    """``fn``'s entry is in the table (compiled, or loaded from the disk cache, now if it was not)."""
    kid = kernel_ids.kernel_id(kind, fn)
    with _lock:
        if _tables[kind][kid] != 0:
            return
        if (kind, kid) in _failed:
            raise _failed[kind, kid]
        try:
            entry = _build(kind, fn)
        except EngineUnavailable:
            raise
        except Exception as exc:  # a law numba cannot compile: this law runs on the Python engine only
            name = f"{fn.__module__}.{fn.__qualname__}"
            _failed[kind, kid] = EngineUnavailable(
                f"the compiled engine failed to compile the {kind} kernel {name} "
                f"({type(exc).__name__}: {str(exc)[:500]})"
            )
            raise _failed[kind, kid] from exc
        _entries[kind, kid] = entry
        _tables[kind][kid] = entry.address


def layout_words() -> dict[str, Any]:
    """The offsets an entry bakes in besides its kernel's own globals: the context header's."""
    return {"header": L.HEADER.index, "capacity": CAPACITY}


def _build(kind: str, fn: Callable[..., float]) -> Any:
    import numba

    t0 = time.process_time()
    template = entries.friction_entry if kind == FRICTION else entries.compensator_entry
    # The engine's own files the entry is made of (the table call's intrinsics are here, not in the code).
    files = [Path(str(mod.__file__)).read_bytes() for mod in (entries, sys.modules[__name__])]
    key = code_key(
        [template, entries.table_compensator, fn],
        kind,
        SIGNATURES[kind],
        layout_words(),
        files,
        diskcache.versions(),
        swapped=swaps(),
    )
    head = diskcache.header(kind, key, layout_words())
    with diskcache.numba_cache(kind, key, head) as directory:
        if not diskcache.holds_build(directory):
            name = f"{fn.__module__}.{fn.__qualname__}" if fn.__module__ else fn.__qualname__
            progress.notice(f"compiling the {kind} kernel {name} (once per machine and law: a few seconds)...")
        names = {"kernel": kernels.jit(fn, numba.njit, swaps()), "carray": numba.carray}
        source = kernels.with_callees(template, numba.njit, names=names)
        try:
            entry = numba.cfunc(SIGNATURES[kind], cache=directory is not None)(source)
        except Exception:
            if directory is None:
                raise
            # A kernel defined in exec'd code may not pickle into numba's cache ("No module named '<dynamic>'"),
            # or have no file to locate it by; or a cached file is damaged: built here without the cache (a
            # damaged directory is set aside, for the next process to rebuild), never loaded stale.
            if read_header(directory) is not None:
                diskcache.set_aside(directory)
            entry = numba.cfunc(SIGNATURES[kind], cache=False)(source)
    hits = getattr(entry, "cache_hits", 0)
    cached = (sum(hits.values()) if hasattr(hits, "values") else int(hits)) > 0
    builds.append(Build(kind, f"{fn.__module__}.{fn.__qualname__}", time.process_time() - t0, cached))
    return entry


@functools.cache
def pointer_casts() -> tuple[Any, Any]:
    """numba intrinsics: an int64 address as a float64 pointer, and as an int64 pointer."""
    from numba import types as nt
    from numba.extending import intrinsic

    def cast(target: Any) -> Any:
        @intrinsic
        def to_pointer(typingctx: Any, addr: Any) -> Any:
            sig = nt.CPointer(target)(nt.int64)

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return builder.inttoptr(args[0], context.get_value_type(nt.CPointer(target)))

            return sig, codegen

        return to_pointer

    return cast(nt.float64), cast(nt.int64)


def _codegen(n_ints: int, n_floats: int) -> Any:
    """The call of the entry whose address is the first argument, with the context's data pointer and length
    before the other arguments."""
    from llvmlite import ir

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        array = context.make_array(signature.args[1])(context, builder, args[1])
        dbl, i64 = ir.DoubleType(), ir.IntType(64)
        fnty = ir.FunctionType(dbl, [dbl.as_pointer(), i64, *([i64] * n_ints), *([dbl] * n_floats)])
        target = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(target, [array.data, array.nitems, *args[2:]])

    return codegen


def _callers() -> tuple[Any, Any]:
    """numba intrinsics that call a friction and a compensator entry by address."""
    from numba import types as nt
    from numba.extending import intrinsic

    i64, f64 = nt.int64, nt.float64

    @intrinsic
    def call_friction(
        typingctx: Any, addr: Any, ctx: Any, p: Any, s: Any, v: Any, f: Any, x: Any, m: Any, dt: Any
    ) -> Any:
        return f64(i64, ctx, i64, i64, f64, f64, f64, f64, f64), _codegen(2, 5)

    @intrinsic
    def call_compensator(typingctx: Any, addr: Any, ctx: Any, p: Any, s: Any, sig: Any) -> Any:
        return f64(i64, ctx, i64, i64, i64), _codegen(3, 0)

    return call_friction, call_compensator


@functools.cache
def table_calls() -> tuple[Any, Any]:
    """The step's friction and compensator calls through the table, numba-compiled (inlined where called)."""
    import numba

    as_i64 = pointer_casts()[1]
    call_friction, call_compensator = _callers()
    ns = {
        "carray": numba.carray,
        "as_i64": as_i64,
        "CAPACITY": CAPACITY,
        "call_friction": call_friction,
        "call_compensator": call_compensator,
    }
    # The calls are inlined where the step makes them; the fault they record on a bad context is not (it is
    # never taken, and inlined into the step's four copies it cost 5 s of the step's compile).
    inline = functools.partial(numba.njit, inline="always")
    friction = inline(kernels.with_callees(entries.table_friction, numba.njit, names=ns))
    return friction, inline(kernels.with_callees(entries.table_compensator, numba.njit, names=ns))


def swaps() -> dict[Any, Any]:
    """What a kernel compiled for the table calls instead of the Python engine's lookup (a sum's parts)."""
    return {kernel_ids.call_compensator: table_calls()[1]}
