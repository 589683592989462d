"""The Python engine: the step of :mod:`.step` run by CPython, from a MuJoCo callback or the twin's loop.

It is the reference the compiled engine is held to, and the one that runs
where numba does not.  The context is a list of floats here (element access
at a fraction of numpy's cost); the input and the record are memoryviews of
the run's arrays, so the record needs no conversion afterwards.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Callable, Iterator
from typing import Any

import mujoco
import numpy as np

from xytable.core import interrupts
from xytable.engine import compliant_twin, faults, twin
from xytable.engine import layout as L
from xytable.engine.context import EngineUnavailable, Setup
from xytable.engine.kernels import python_step, python_step_compliant, rebind
from xytable.engine.mjlayout import struct_layout

# mjfGeneric: void (*)(const mjModel*, mjData*)
CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
Between = Callable[[mujoco.MjModel, mujoco.MjData], None]


@contextlib.contextmanager
def installed_callback(control: Any) -> Iterator[None]:
    """Install MuJoCo's process-global control callback for one run, and always remove it."""
    if mujoco.get_mjcb_passive() is not None or mujoco.get_mjcb_control() is not None:
        raise RuntimeError(
            "MuJoCo callbacks are already installed: one Python-engine run at a time per process "
            "(xytable.batch runs many in worker processes)"
        )
    try:
        mujoco.set_mjcb_control(control)
        yield
    finally:
        mujoco.set_mjcb_control(None)


def step_in_chunks(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    n_steps: int,
    chunk_steps: int,
    between: Between | None,
    *,
    stop: Callable[[], bool],
) -> None:
    """``mj_step(m, d, n)`` for ``n_steps`` in chunks, with ``between`` after each, until ``stop()``.

    Ctrl-C and SIGTERM are raised between chunks (:mod:`xytable.core.interrupts`), never inside the
    callback, where ctypes would swallow them and the run would go on a sample short.
    """
    done = 0
    with interrupts.deferred() as check:
        while done < n_steps:
            n = min(chunk_steps, n_steps - done)
            mujoco.mj_step(m, d, n)
            done += n
            check()
            if stop():
                return
            if between is not None:
                between(m, d)


def _views(
    setup: Setup,
) -> tuple[
    list[float], memoryview[float], memoryview[float], L.RunLayout, Callable[..., tuple[float, float, float, float]]
]:
    ctx: list[float] = setup.ctx.tolist()
    return (
        ctx,
        _doubles(setup.inp),
        _doubles(setup.rec),
        L.run_offsets(ctx),
        python_step(*setup.python_kernels()),
    )


def _doubles(a: np.ndarray) -> memoryview[float]:
    """A float64 array as a flat memoryview of its doubles, without a copy (bytes first: a view casts only so)."""
    return a.reshape(-1).data.cast("B").cast("d")


def mujoco_callback(d: mujoco.MjData, setup: Setup) -> tuple[Any, list[float], list[BaseException]]:
    """A ctypes ``mjcb_control`` stepping ``setup`` on ``d``, the context (a list) it works on, and its errors.

    The caller copies the list back into ``setup.ctx`` when it stops stepping.
    """
    if setup.compliant:
        return _compliant_callback(d, setup)
    ctx, inp, rec, lay, step_fn = _views(setup)
    # memoryviews: element access costs a tenth of numpy's in the per-step callback
    qpos, qvel, ctrl, qfrc = (_doubles(a) for a in (d.qpos, d.qvel, d.ctrl, d.qfrc_passive))
    clock = memoryview((ctypes.c_double * 1).from_address(d._address + struct_layout().time)).cast("B").cast("d")
    dt = setup.timestep_s
    inv_dt = 1.0 / dt
    address = d._address
    failure: list[BaseException] = []

    # mjcb_control runs after mj_passive has filled qfrc_passive and before
    # mj_fwdAcceleration sums it, so friction added here acts on this step
    # exactly as from mjcb_passive.  ctypes cannot raise through MuJoCo, so an
    # error is kept, the callback goes quiet, and the run stops at the end of
    # the chunk.
    def control(_m: int, d_: int) -> None:
        if d_ != address or failure:  # callbacks are process-global: leave other MjData alone
            return
        try:
            q0, q1 = qpos
            v0, v1 = qvel
            fr0, fr1, ctrl[0], ctrl[1] = step_fn(
                ctx, inp, rec, lay, int(clock[0] * inv_dt + 0.5), 0, q0, q1, v0, v1, dt
            )
            qfrc[0] -= fr0
            qfrc[1] -= fr1
        except BaseException as exc:
            failure.append(exc)

    return CALLBACK(control), ctx, failure


def compliant_views(setup: Setup) -> tuple[list[float], Any, Any, Any, L.RunLayout, Callable[..., Any]]:
    assert setup.drive_rec is not None
    ctx: list[float] = setup.ctx.tolist()
    step_fn = python_step_compliant(*setup.python_kernels()[:2], *setup.motor_kernels(), *setup.python_kernels()[2:])
    return ctx, _doubles(setup.inp), _doubles(setup.rec), _doubles(setup.drive_rec), L.run_offsets(ctx), step_fn


def _compliant_callback(d: mujoco.MjData, setup: Setup) -> tuple[Any, list[float], list[BaseException]]:
    """The compliant table's ``mjcb_control``: four bodies, the rotor and carriage of X, then of Y."""
    ctx, inp, rec, drec, lay, step_fn = compliant_views(setup)
    qpos, qvel, ctrl, qfrc = (_doubles(a) for a in (d.qpos, d.qvel, d.ctrl, d.qfrc_passive))
    clock = memoryview((ctypes.c_double * 1).from_address(d._address + struct_layout().time)).cast("B").cast("d")
    dt, address = setup.timestep_s, d._address
    inv_dt = 1.0 / dt
    failure: list[BaseException] = []

    def control(_m: int, d_: int) -> None:
        if d_ != address or failure:
            return
        try:
            s = (qpos[0], qpos[1], qvel[0], qvel[1], qpos[2], qpos[3], qvel[2], qvel[3])
            p0, p1, p2, p3, ctrl[0], ctrl[1] = step_fn(ctx, inp, rec, drec, lay, int(clock[0] * inv_dt + 0.5), 0, s, dt)
            qfrc[0] += p0
            qfrc[1] += p1
            qfrc[2] += p2
            qfrc[3] += p3
        except BaseException as exc:
            failure.append(exc)

    return CALLBACK(control), ctx, failure


def run_mujoco(m: mujoco.MjModel, d: mujoco.MjData, setup: Setup, *, chunk_steps: int, between: Between | None) -> None:
    """Step ``d`` (already at its start state) through the run with a ctypes ``mjcb_control``."""
    control, ctx, failure = mujoco_callback(d, setup)
    try:
        with installed_callback(control):
            step_in_chunks(m, d, setup.n_steps, chunk_steps, between, stop=lambda: bool(failure) or ctx[L.STATUS] != 0)
    finally:
        setup.ctx[:] = ctx
    if failure:
        raise faults.from_exception(failure[0], setup)


def run_twin(setup: Setup, start_m: tuple[float, float], *, fine_substeps: int) -> None:
    """The twin's integrator (:mod:`.twin`) in CPython, ``fine_substeps`` per physics step."""
    if setup.compliant:
        _run_compliant_twin(setup, start_m, fine_substeps)
        return
    ctx, inp, rec, lay, step_fn = _views(setup)
    integrate = rebind(twin.integrate, {"advance": rebind(twin.advance, {"step": step_fn})})
    fine, m0, m1, gear, h = twin.constants(setup, fine_substeps)
    on_copy(setup, ctx, integrate, ctx, inp, rec, lay, setup.n_steps, fine, *map(float, start_m), m0, m1, gear, h)


def _run_compliant_twin(setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> None:
    if fine_substeps != 1:
        raise EngineUnavailable("the compliant twin repeats MuJoCo's own steps: fine_substeps must be 1")
    ctx, inp, rec, drec, lay, step_fn = compliant_views(setup)
    advance = rebind(compliant_twin.advance_compliant, {"step_compliant": step_fn})
    integrate = rebind(compliant_twin.integrate_compliant, {"advance_compliant": advance})
    on_copy(setup, ctx, integrate, ctx, inp, rec, drec, lay, setup.n_steps, *map(float, start_m),
            *compliant_constants(setup))  # fmt: skip


def on_copy(setup: Setup, ctx: list, fn: Any, *args: Any) -> None:
    """``fn(*args)`` on ``ctx``, a list copy of ``setup.ctx``, copied back after it, and after a fault before
    the fault is raised as the step's own error."""
    try:
        fn(*args)
    except Exception as exc:
        setup.ctx[:] = ctx
        faults.reraise(exc, setup)
    finally:
        setup.ctx[:] = ctx


def compliant_constants(setup: Setup) -> tuple[Any, float, float]:
    """The compliant twin's inverse inertias (rotor, carriage of X then Y), gear and step."""
    inv = np.array([1.0 / m for a in setup.axes for m in (a.drive.motor_kg, a.mass_kg)])  # type: ignore[union-attr]
    return inv, float(setup.ctx[L.GEAR]), setup.timestep_s


class TwinSession:
    """A step-wise run of the twin in CPython: its context a list copied back into ``setup.ctx`` after each
    :meth:`advance`, its state (q, v) kept between them."""

    def __init__(self, setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> None:
        self.setup = setup
        self.ctx, inp, rec, lay, step_fn = _views(setup)
        self._advance = rebind(twin.advance, {"step": step_fn})
        self._arrays = (inp, rec, lay)
        self.state = [float(start_m[0]), float(start_m[1]), 0.0, 0.0]
        self._constants = twin.constants(setup, fine_substeps)

    def advance(self, n: int) -> None:
        ctx = self.ctx
        with interrupts.deferred():
            on_copy(self.setup, ctx, self._advance, ctx, *self._arrays, self.state, int(ctx[L.ROWS]), n,
                    *self._constants)  # fmt: skip

    def detach(self) -> None:
        """Nothing outside this session holds the context."""


class Session:
    """A step-wise run on ``d``: the ctypes callback installed for each :meth:`advance`, its context a list
    copied back into ``setup.ctx`` after each."""

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, setup: Setup) -> None:
        self.model, self.data, self.setup = m, d, setup
        self._callback, self.ctx, self._failure = mujoco_callback(d, setup)

    def advance(self, n: int) -> None:
        # The callback runs bytecode, in which a Ctrl-C would be swallowed: it is deferred to after the chunk.
        with interrupts.deferred():
            try:
                with installed_callback(self._callback):
                    mujoco.mj_step(self.model, self.data, n)
            finally:
                self.setup.ctx[:] = self.ctx
        if self._failure:
            raise faults.from_exception(self._failure[0], self.setup)

    def detach(self) -> None:
        """Nothing holds the context but this session."""
