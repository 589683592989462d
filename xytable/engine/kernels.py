"""Binding the step to a run's law kernels, for the Python engine and for numba.

The Python engine runs :func:`xytable.engine.step.step` with its
placeholders bound to the run's kernels themselves.  The compiled engine
binds them to calls through its law table (:mod:`.table`), so its step is
compiled once for every law.  Both engines run the same functions: numba
compiles copies of them whose globals are rebound (:func:`rebind`).
"""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

from xytable.engine import step as _step
from xytable.engine import step_compliant as _compliant


def rebind(fn: Callable[..., Any], names: dict[str, Any]) -> types.FunctionType:
    """``fn`` with some of its globals replaced (the same code object, so the same arithmetic)."""
    clone = types.FunctionType(fn.__code__, {**fn.__globals__, **names}, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__ = fn.__qualname__
    clone.__doc__ = fn.__doc__
    return clone


def python_step(
    fx: Callable[..., float], fy: Callable[..., float], cx: Callable[..., float], cy: Callable[..., float]
) -> Callable[..., tuple[float, float, float, float]]:
    """The step with its law placeholders bound to these Python kernels (the servo sample goes with it)."""
    names = {"friction_x": fx, "friction_y": fy, "compensate_x": cx, "compensate_y": cy}
    names["servo_sample"] = rebind(_step.servo_sample, names)
    return rebind(_step.step, names)


def python_step_compliant(
    fx: Callable[..., float],
    fy: Callable[..., float],
    mx: Callable[..., float],
    my: Callable[..., float],
    cx: Callable[..., float],
    cy: Callable[..., float],
) -> Callable[..., tuple[float, float, float, float, float, float]]:
    """The compliant table's step bound to these Python kernels: guideways, motor sides, compensators."""
    names = {"friction_x": fx, "friction_y": fy, "compensate_x": cx, "compensate_y": cy}
    sample = rebind(_compliant.sample_compliant, {"servo_sample": rebind(_step.servo_sample, names)})
    return rebind(
        _compliant.step_compliant, {"friction_x": fx, "friction_y": fy, "friction_mx": mx, "friction_my": my,
                                    "sample_compliant": sample}
    )  # fmt: skip


_jitted: dict[tuple[Callable[..., Any], Callable[..., Any]], Any] = {}


def jit(
    fn: Callable[..., Any],
    njit: Callable[..., Any],
    swaps: dict[Any, Any] | None = None,
    names: dict[str, Any] | None = None,
) -> Any:
    """numba-compile ``fn`` and, recursively, every plain Python function it calls through its globals.

    ``swaps`` maps a function to what compiled code calls instead (the Python engine's table lookup to the
    compiled table's call); ``names`` binds some of ``fn``'s globals first (the step's placeholders).  Without
    ``names`` the result is kept (per ``njit`` flavour), so a helper shared by several laws is compiled once.
    """
    swaps = swaps or {}
    if fn in swaps:
        return swaps[fn]
    if names is None and (fn, njit) in _jitted:
        return _jitted[fn, njit]
    compiled = njit(with_callees(fn, njit, swaps, names))
    if names is None:
        _jitted[fn, njit] = compiled
    return compiled


def with_callees(
    fn: Callable[..., Any],
    njit: Callable[..., Any],
    swaps: dict[Any, Any] | None = None,
    names: dict[str, Any] | None = None,
) -> types.FunctionType:
    """``fn`` rebound to compiled versions of the plain functions it calls (and to ``names``), for numba to
    compile as it is (a ``cfunc``)."""
    bound: dict[str, Any] = dict(names or {})
    for name in fn.__code__.co_names:
        target = fn.__globals__.get(name)
        if name not in bound and isinstance(target, types.FunctionType):
            bound[name] = jit(target, njit, swaps)
    return rebind(fn, bound)
