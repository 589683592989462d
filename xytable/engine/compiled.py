"""The compiled engine: the step of :mod:`.step`, compiled by numba once per machine, for ``mjcb_control``.

It runs without the GIL and without Python per step.  Each run has its own
context and record (its input is read-only, and runs of one path may share
it); the context's address goes into the MjData's ``userdata`` next to a
magic word, so the process-global callback finds each run's state from the
``mjData*`` it is called with, ignores any other MjData, and several runs
can step at once on different threads.  The step calls each law through
the law table (:mod:`.table`): each law is compiled on its own, so a new law
(a user's own, a sum) compiles itself alone and the step is never rebuilt.
The analytic twin's integrator is compiled around the same step
(:func:`run_twin`): no MuJoCo call at all.

The step and each law's entry are cached on disk (:mod:`.diskcache`, under
``$XYTABLE_CACHE_DIR``, default ``~/.cache/xytable``), each under the key of
what its compiled code is (:mod:`.codekey`); ``docs/design.md`` has the
compile model and what it costs.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from xytable.control import estimator, servo
from xytable.core import interrupts, kernel_ids, law, progress, signals
from xytable.engine import callback, compliant_twin, diskcache, entries, kernels, layout, table, twin
from xytable.engine import step as _step
from xytable.engine import step_compliant as _compliant
from xytable.engine.codekey import code_key, files_of
from xytable.engine.context import EngineUnavailable, Setup
from xytable.engine.mjlayout import struct_layout
from xytable.engine.python_engine import Between, compliant_constants, step_in_chunks
from xytable.physics import screw

# The package's files the step is compiled from, hashed whole besides the code itself: a NamedTuple's fields
# or a class the code builds are read by name, which the code's own digest would not show.
_SOURCES = (
    servo,
    estimator,
    law,
    signals,
    layout,
    kernels,
    _step,
    _compliant,
    screw,
    twin,
    compliant_twin,
    callback,
    entries,
    table,
    sys.modules[__name__],
)
_STEP_ROOTS = (
    _step.step,
    _step.servo_sample,
    twin.integrate,
    twin.advance,
    twin.advance_batch,
    _compliant.step_compliant,
    _compliant.sample_compliant,
    compliant_twin.advance_compliant,
    compliant_twin.integrate_compliant,
    compliant_twin.advance_compliant_batch,
    callback.control,
    callback.compliant,
    layout.run_offsets,
    entries.table_friction,
    entries.table_compensator,
)
cache_dir = diskcache.cache_dir


class Compiled(NamedTuple):
    pointer: Any  # the ctypes function pointer to install
    cached: bool  # loaded from the disk cache rather than compiled now
    cpu_s: float  # the CPU time its build or load took in this process
    twin: Any  # the analytic twin's integrator, compiled around the same step (GIL released)
    twin_advance: Any  # the same, from a state and a step on: a step-wise run
    twin_batch: Any  # the same over a batch of runs of one layout: a vector environment
    twin_compliant: Any  # the compliant table's twin
    twin_compliant_advance: Any  # the same from a state and a step on: a step-wise run
    twin_compliant_batch: Any  # the same over a batch of runs of one layout: a vector environment


_lock = threading.RLock()
_failure: list[EngineUnavailable] = []
_installed = 0


def compiled() -> Compiled:
    """The step's callback and twin integrators, compiled (or loaded from the disk cache) once per process."""
    if _compiled.cache_info().currsize:  # built: the common case, every run
        return _compiled()
    with _lock:
        if _failure:
            raise _failure[0]
        try:
            # A signal while numba loads and compiles waits for it: a KeyboardInterrupt in the middle of
            # llvmlite's import left a process that then died of SIGINT after its own clean exit 130.
            with interrupts.deferred():
                return _compiled()
        except Exception as exc:  # a numba that cannot compile the step is a reason to fall back, not to crash
            why = f"the compiled engine failed to compile ({type(exc).__name__}: {str(exc)[:500]})"
            error = exc if isinstance(exc, EngineUnavailable) else EngineUnavailable(why)
            _failure.append(error)
            raise error from exc


def _offsets() -> dict[str, int]:
    lay = struct_layout()
    words = {
        "USERDATA_W": lay.userdata // 8,
        "TIME_W": lay.time // 8,
        "QPOS_W": lay.qpos // 8,
        "QVEL_W": lay.qvel // 8,
        "CTRL_W": lay.ctrl // 8,
        "QFRC_W": lay.qfrc_passive // 8,
    }
    words["D_WORDS"] = max(words.values()) + 1  # the mjData words the callback reads
    words["NUSERDATA_W"] = lay.nuserdata // 8  # in mjModel
    return words


def step_key(offsets: dict[str, int]) -> str:
    """The step's disk-cache key: its code and everything it calls, the engine's files, the struct offsets."""
    paths = sorted({str(mod.__file__) for mod in _SOURCES} | set(files_of(_STEP_ROOTS)))
    files = [Path(path).read_bytes() for path in paths]
    return code_key(
        _STEP_ROOTS, files, sorted(offsets.items()), layout.USERDATA_WORDS, table.layout_words(), diskcache.versions()
    )


@functools.cache
def _compiled() -> Compiled:
    try:
        import numba
        from numba import types as nt
    except ImportError as exc:
        raise EngineUnavailable(f"the compiled engine needs numba ({exc}); pip install numba") from None
    t0 = time.process_time()
    offsets = _offsets()
    key = step_key(offsets)
    head = diskcache.header("step", key, {"mjdata_words": offsets, "context_header": layout.HEADER.index})
    inline = functools.partial(numba.njit, inline="always")  # LLVM does not inline across numba's modules
    fric, comp = table.table_calls()
    names = {"friction_x": fric, "friction_y": fric, "compensate_x": comp, "compensate_y": comp}
    names["servo_sample"] = kernels.jit(_step.servo_sample, inline, names=names)
    sample = kernels.jit(_compliant.sample_compliant, inline, names={"servo_sample": names["servo_sample"]})
    drive_names = {"friction_x": fric, "friction_y": fric, "friction_mx": fric, "friction_my": fric}
    step_compliant = kernels.jit(_compliant.step_compliant, inline, names={**drive_names, "sample_compliant": sample})
    as_f64, as_i64 = table.pointer_casts()
    ns = {
        **offsets,
        "USERDATA_WORDS": layout.USERDATA_WORDS,
        "carray": numba.carray,
        "as_f64": as_f64,
        "as_i64": as_i64,
        "step": kernels.jit(_step.step, inline, names=names),
        "step_compliant": step_compliant,
        "run_offsets": kernels.jit(layout.run_offsets, inline),
    }
    with diskcache.numba_cache("step", key, head) as directory:
        if not diskcache.holds_build(directory):
            where = f"; then it loads from {directory.parent}" if directory is not None else " (no writable cache)"
            progress.notice(f"compiling the engine's step (once per machine: about a minute of CPU{where})...")
        try:
            cfunc, twins = _build(numba, nt, ns, directory is not None)
        except Exception:
            if directory is None:
                raise
            # A build that would not pickle, or a damaged file under a good header (truncated, emptied): build
            # it here without the cache, and set the directory aside so that the next process rebuilds it.
            diskcache.set_aside(directory)
            directory = None
            cfunc, twins = _build(numba, nt, ns, False)
    cached = bool(directory is not None and cfunc.cache_hits)
    return Compiled(cfunc.ctypes, cached, time.process_time() - t0, *twins)


def _build(numba: Any, nt: Any, ns: dict[str, Any], cache: bool) -> tuple[Any, tuple[Any, ...]]:
    inline = functools.partial(numba.njit, inline="always")
    ns = {**ns, "compliant": inline(kernels.rebind(callback.compliant, ns))}
    cfunc = numba.cfunc(nt.void(nt.voidptr, nt.voidptr), cache=cache)(kernels.rebind(callback.control, ns))
    jit = numba.njit(nogil=True, cache=cache)
    advance = jit(kernels.rebind(twin.advance, {"step": ns["step"]}))
    integrate = jit(kernels.rebind(twin.integrate, {"advance": advance}))
    batch = jit(kernels.rebind(twin.advance_batch, {"advance": advance}))
    advance_c = jit(
        kernels.with_callees(compliant_twin.advance_compliant, jit, names={"step_compliant": ns["step_compliant"]})
    )
    integrate_c = jit(kernels.rebind(compliant_twin.integrate_compliant, {"advance_compliant": advance_c}))
    batch_c = jit(kernels.rebind(compliant_twin.advance_compliant_batch, {"advance_compliant": advance_c}))
    return cfunc, (integrate, advance, batch, integrate_c, advance_c, batch_c)


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """Install the compiled callback while any run uses it; runs on several threads share it."""
    global _installed
    with _lock:
        pointer = compiled().pointer
        if _installed == 0:
            if mujoco.get_mjcb_control() is not None or mujoco.get_mjcb_passive() is not None:
                raise RuntimeError("MuJoCo callbacks are already installed: cannot start a compiled-engine run")
            mujoco.set_mjcb_control(pointer)
        _installed += 1
    try:
        yield
    finally:
        with _lock:
            _installed -= 1
            if _installed == 0:
                mujoco.set_mjcb_control(None)


def served(setup: Setup) -> Compiled:
    """The step, after each of this run's laws has its entry in the table; the run's context gets the tables."""
    built = compiled()
    for kind, fn in setup.law_kernels():
        table.ensure(kind, fn)
    setup.ctx[layout.FRICTION_TABLE] = table.address(kernel_ids.FRICTION)
    setup.ctx[layout.COMPENSATOR_TABLE] = table.address(kernel_ids.COMPENSATOR)
    return built


def entry_point(fn: Any, args: tuple[Any, ...]) -> Any:
    """``fn`` (a compiled function, already called with arguments of the types of ``args``) without numba's
    dispatch: 14.5 us a call down to 3.4, which a vector environment's step makes thousands of times a second."""
    try:
        return fn.overloads[tuple(fn.typeof_pyval(a) for a in args)].entry_point
    except (AttributeError, KeyError):  # not compiled for these types, or another numba: its dispatcher, then
        return fn


def run_twin(setup: Setup, start_m: tuple[float, float], *, fine_substeps: int) -> None:
    """The twin's integrator (:mod:`.twin`) compiled: no MuJoCo call and no Python per step."""
    if setup.compliant:
        if fine_substeps != 1:
            raise EngineUnavailable("the compliant twin repeats MuJoCo's own steps: fine_substeps must be 1")
        assert setup.drive_rec is not None
        served(setup).twin_compliant(
            setup.ctx, setup.inp.reshape(-1), setup.rec.reshape(-1), setup.drive_rec.reshape(-1),
            layout.run_offsets(setup.ctx), setup.n_steps, *map(float, start_m), *compliant_constants(setup),
        )  # fmt: skip
        return
    integrate = served(setup).twin
    fine, m0, m1, gear, h = twin.constants(setup, fine_substeps)
    q0, q1 = (float(c) for c in start_m)
    integrate(
        setup.ctx,
        setup.inp.reshape(-1),
        setup.rec.reshape(-1),
        layout.run_offsets(setup.ctx),
        setup.n_steps,
        fine,
        q0,
        q1,
        m0,
        m1,
        gear,
        h,
    )


class TwinSession:
    """A step-wise run of the compiled twin from rest at ``start_m``: the state (q, v) is kept between advances."""

    def __init__(self, setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> None:
        self._advance = served(setup).twin_advance
        self.ctx = setup.ctx
        self.state = np.array([float(start_m[0]), float(start_m[1]), 0.0, 0.0])
        self._arrays = (setup.inp.reshape(-1), setup.rec.reshape(-1), layout.run_offsets(setup.ctx))
        self._constants = twin.constants(setup, fine_substeps)

    def advance(self, n: int) -> None:
        ctx = self.ctx
        self._advance(ctx, *self._arrays, self.state, int(ctx[layout.ROWS]), n, *self._constants)

    def detach(self) -> None:
        """Nothing outside this session holds the context."""


def run_mujoco(m: mujoco.MjModel, d: mujoco.MjData, setup: Setup, *, chunk_steps: int, between: Between | None) -> None:
    """Step ``d`` (already at its start state) through the run with the compiled callback."""
    if m.nuserdata < layout.USERDATA_WORDS:
        raise EngineUnavailable(f"the model reserves fewer than {layout.USERDATA_WORDS} userdata words")
    served(setup)
    ctx = setup.ctx
    slot = d.userdata.view(np.int64)
    slot[0], slot[1] = layout.MAGIC, ctx.ctypes.data
    try:
        with installed():
            step_in_chunks(m, d, setup.n_steps, chunk_steps, between, stop=lambda: ctx[layout.STATUS] != 0.0)
    finally:
        slot[:2] = 0  # the context is about to go away: no callback may find it


class Session:
    """A step-wise run on ``d``: its context's address in the MjData's userdata while it lasts, the compiled
    callback installed for each :meth:`advance`."""

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData, setup: Setup) -> None:
        if m.nuserdata < layout.USERDATA_WORDS:
            raise EngineUnavailable(f"the model reserves fewer than {layout.USERDATA_WORDS} userdata words")
        served(setup)
        self.model, self.data, self.ctx = m, d, setup.ctx
        slot = d.userdata.view(np.int64)
        slot[0], slot[1] = layout.MAGIC, setup.ctx.ctypes.data

    def advance(self, n: int) -> None:
        # No bytecode runs in the callback, so Python raises a Ctrl-C when mj_step returns anyway.
        with installed():
            mujoco.mj_step(self.model, self.data, n)

    def detach(self) -> None:
        self.data.userdata.view(np.int64)[:2] = 0  # no callback may find a context that is going away
