"""A law's kernel that failed, named the same whichever engine ran it.

The Python engine has the exception itself; the compiled engine has the
context's fault words (:func:`xytable.engine.step.fault`): the kernel's id,
its block and the call's arguments, with which the call is replayed in
Python on a copy of the context to recover the exception, its message and
its line.  Either way the run ends in one :class:`LawError`.
"""

from __future__ import annotations

import traceback
import types
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from xytable.control.compose import FIRST, SECOND_P, SumLaw
from xytable.core import kernel_ids
from xytable.core.kernel_ids import COMPENSATOR, FRICTION
from xytable.engine import layout as L


class LawError(RuntimeError):
    """A law's kernel raised, or a friction law returned a non-finite force: the law's fault, named."""


def _blocks(setup: Any) -> dict[int, tuple[str, Any, str]]:
    """(kind, law, axis) by the offset of its block in the context: every law of the run, a sum's parts too.
    The offset names a law where its kernel would not (one kernel may serve both axes, or two laws)."""
    ctx = setup.ctx
    out: dict[int, tuple[str, Any, str]] = {}

    def add(p: int, kind: str, law: Any, axis: str) -> None:
        out[p] = (kind, law, axis)
        if isinstance(law, SumLaw):
            add(p + FIRST, kind, law.params.first, axis)
            add(p + int(ctx[p + SECOND_P]), kind, law.params.second, axis)

    for axis, a, key in zip("XY", setup.axes, (L.AXIS_X, L.AXIS_Y), strict=True):
        block = int(ctx[key])
        add(int(ctx[block + L.FP]), FRICTION, a.friction, axis)
        if a.compensator is not None:
            add(int(ctx[block + L.CP]), COMPENSATOR, a.compensator, axis)
    return out


def _where(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    last = frames[-1]
    line = f": {last.line.strip()}" if last.line else ""
    return f" at {Path(last.filename).name}:{last.lineno}{line}"


def _message(kind: str, law: Any, axis: str, what: str, ctx: Any, step: float) -> str:
    t = step * float(ctx[L.T_STEP])
    return f"the {kind} law {law.name!r} on {axis} {what} (t = {t:.6f} s)"


def from_exception(exc: BaseException, setup: Any) -> BaseException:
    """The Python engine's: a :class:`LawError` for the law whose kernel raised (the innermost law kernel on
    the traceback, by its block's offset), else ``exc`` itself (the fault is xytable's own)."""
    if not isinstance(exc, Exception):
        return exc
    blocks = _blocks(setup)
    kernels = {law.kernel.__code__: block for block in blocks.values() for law in [block[1]]}
    found = None
    tb = exc.__traceback__
    while tb is not None:  # the innermost law kernel: a sum's part rather than the sum
        code = tb.tb_frame.f_code
        if code in kernels:
            p = tb.tb_frame.f_locals.get(code.co_varnames[1]) if code.co_argcount > 1 else None  # (ctx, p, ...)
            found = blocks.get(p, kernels[code]) if isinstance(p, int) else kernels[code]
        tb = tb.tb_next
    if found is None:
        return exc
    kind, law, axis = found
    what = f"raised {type(exc).__name__}: {str(exc)[:300]}{_where(exc)}"
    error = LawError(_message(kind, law, axis, what, setup.ctx, float(setup.ctx[L.CALL_STEP])))
    error.__cause__ = exc
    return error


def reraise(exc: BaseException, setup: Any) -> NoReturn:
    """Raise what :func:`from_exception` makes of ``exc`` (called from the engine's ``except`` clause)."""
    raise from_exception(exc, setup)


def from_context(ctx: np.ndarray, setup: Any | None) -> LawError:
    """The compiled engine's: the law the fault words name, its exception recovered by a replay in Python."""
    code, kid, p, s = float(ctx[L.FAULT]), int(ctx[L.FAULT_ID]), int(ctx[L.FAULT_P]), int(ctx[L.FAULT_S])
    if code == L.FAULT_UNSERVED:
        raise RuntimeError("the compiled step was given a context without this process's law tables (served())")
    kind = COMPENSATOR if code == L.FAULT_COMPENSATOR_RAISED else FRICTION
    args = [float(a) for a in ctx[L.FAULT_ARGS : L.FAULT_ARGS + 5]]
    kernel = kernel_ids.kernel_at(kind, kid)
    axis = "X" if p < int(ctx[L.AXIS_Y]) else "Y"
    block = _blocks(setup).get(p) if setup is not None else None
    law = block[1] if block is not None else types.SimpleNamespace(name=f"{kernel.__module__}.{kernel.__qualname__}")
    if code == L.FAULT_FRICTION_NONFINITE:
        v, f, x, out = args[:4]
        what = f"returned {out!r} N (v = {v:.6g} m/s, applied force {f:.6g} N, x = {x:.6g} m)"
    else:
        what = _replay(kernel, kind, ctx, p, s, args)
    return LawError(_message(kind, law, axis, what, ctx, float(ctx[L.FAULT_STEP])))


def _replay(kernel: Any, kind: str, ctx: np.ndarray, p: int, s: int, args: list[float]) -> str:
    """What the kernel raises when its failing call is made again in Python, on a copy of the context."""
    copy = ctx.copy()
    call_args = args if kind == FRICTION else [int(args[0])]
    try:
        kernel(copy, p, s, *call_args)
    except Exception as exc:
        return f"raised {type(exc).__name__}: {str(exc)[:300]}{_where(exc)}"
    return "raised an exception in its compiled kernel (its call replayed in Python did not raise)"
