"""Binding the step to a run's law kernels, for the Python engine and for numba.

The Python engine runs :func:`xytable.engine.step.step` with its
placeholders bound to the kernels themselves.  The compiled engine binds
them to *dispatchers*: each law's parameter block is preceded by a word
holding its kernel's id (:func:`kernel_id`), and the dispatcher calls the
kernel with that id.  So one compiled callback serves every run in the
process, whatever its laws, and runs with different laws can step at once on
different threads.
"""

from __future__ import annotations

import hashlib
import threading
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

from xytable.control.compensators import COMPENSATORS
from xytable.engine import step as _step
from xytable.physics.friction import FRICTION_LAWS

FRICTION, COMPENSATOR = "friction", "compensator"
SIGNATURES = {
    FRICTION: "ctx, p, s, v, f_applied, x, mass_kg, dt_s",
    COMPENSATOR: "ctx, p, s, sig",
}
_lock = threading.Lock()
_ids: dict[str, list[Callable[..., float]]] = {FRICTION: [], COMPENSATOR: []}


def kernel_id(kind: str, fn: Callable[..., float]) -> int:
    """This process's id for a kernel: its position in the table of kernels seen so far."""
    with _lock:
        table = _ids[kind]
        for i, known in enumerate(table):
            if known is fn:
                return i
        table.append(fn)
        return len(table) - 1


def forget_beyond(n_friction: int, n_compensator: int) -> None:
    """Drop the kernels seen after the first ones (a law the compiled engine could not compile)."""
    with _lock:
        del _ids[FRICTION][n_friction:]
        del _ids[COMPENSATOR][n_compensator:]


def kernels(kind: str) -> tuple[Callable[..., float], ...]:
    with _lock:
        return tuple(_ids[kind])


def rebind(fn: Callable[..., Any], names: dict[str, Any]) -> types.FunctionType:
    """``fn`` with some of its globals replaced (the same code object, so the same arithmetic)."""
    clone = types.FunctionType(fn.__code__, {**fn.__globals__, **names}, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = fn.__qualname__
    clone.__doc__ = fn.__doc__
    return clone


def python_step(fx: Callable[..., float], fy: Callable[..., float], cx: Callable[..., float],
                cy: Callable[..., float]) -> Callable[..., tuple[float, float, float, float]]:  # fmt: skip
    """The step with its law placeholders bound to these Python kernels (the servo sample goes with it)."""
    names = {"friction_x": fx, "friction_y": fy, "compensate_x": cx, "compensate_y": cy}
    names["servo_sample"] = rebind(_step.servo_sample, names)
    return rebind(_step.step, names)


def dispatcher_source(kind: str, n: int) -> str:
    """Python source of a function that calls kernel ``k<id>`` for the id in the word before ``p``."""
    args = SIGNATURES[kind]
    lines = [f"def dispatch_{kind}({args}):", "    kind = ctx[p - 1]"]
    for i in range(n):
        lines += [f"    if kind == {i}.0:", f"        return k{i}({args})"]
    lines.append("    return math.nan")
    return "\n".join(lines) + "\n"


def source_digest(fns: tuple[Callable[..., Any], ...]) -> str:
    """A digest of the kernels, for the disk cache key: the files they (and the functions they call) live in,
    and the values of the numbers they read from their globals (offsets may be computed at import)."""
    h = hashlib.sha256()
    files: set[str] = set()
    for fn in fns:
        for f in _closure(fn):
            h.update(f"{f.__module__}.{f.__qualname__}".encode())
            path = f.__code__.co_filename
            if path not in files:
                files.add(path)
                try:
                    h.update(Path(path).read_bytes())
                except OSError:  # defined where no file holds it (an interactive session)
                    h.update(f.__code__.co_code + repr(f.__code__.co_consts).encode())
            g = f.__globals__
            h.update(repr(sorted((n, g[n]) for n in f.__code__.co_names if isinstance(g.get(n), int | float))).encode())
    return h.hexdigest()[:16]


def _closure(fn: Callable[..., Any]) -> list[types.FunctionType]:
    """``fn`` and the plain Python functions it calls through its globals, depth first."""
    out: list[types.FunctionType] = []

    def visit(f: Any) -> None:
        if not isinstance(f, types.FunctionType) or f in out:
            return
        out.append(f)
        for name in f.__code__.co_names:
            visit(f.__globals__.get(name))

    visit(fn)
    return out


_jitted: dict[tuple[Callable[..., Any], Callable[..., Any]], Any] = {}


def jit(fn: Callable[..., Any], njit: Callable[..., Any], names: dict[str, Any] | None = None) -> Any:
    """numba-compile ``fn`` and, recursively, every plain Python function it calls through its globals.

    ``names`` binds some of its globals first (the step's placeholders); without them the result is kept
    (per ``njit`` flavour), so a kernel shared by several laws is compiled once.
    """
    if names is None and (fn, njit) in _jitted:
        return _jitted[fn, njit]
    bound: dict[str, Any] = dict(names or {})
    for name in fn.__code__.co_names:
        target = fn.__globals__.get(name)
        if name not in bound and isinstance(target, types.FunctionType):
            bound[name] = jit(target, njit)
    compiled = njit(rebind(fn, bound))
    if names is None:
        _jitted[fn, njit] = compiled
    return compiled


def _seed() -> None:
    """The built-in laws take the first ids, in registry order, so their callback is the same in every process."""
    for friction in FRICTION_LAWS.builtin():  # not plugins: one numba cannot compile must not count as built in
        kernel_id(FRICTION, friction.kernel)
    for compensator in COMPENSATORS.builtin():
        kernel_id(COMPENSATOR, compensator.kernel)


_seed()
BUILT_IN = (len(_ids[FRICTION]), len(_ids[COMPENSATOR]))  # how many of each kind the registries hold
