"""The compiled engine: the step of :mod:`.step`, compiled by numba into one ``cfunc`` for ``mjcb_control``.

It runs without the GIL and without Python per step.  Each run has its own
context and record (its input is read-only, and runs of one path may share
it); the context's address goes into the
MjData's ``userdata`` next to a magic word, so the process-global callback
finds each run's state from the ``mjData*`` it is called with, ignores any
other MjData, and several runs can step at once on different threads.  The
callback calls each law through a dispatcher over every kernel this process
has seen (:mod:`.kernels`); a law never seen before (a user's own) makes a
new callback, which replaces the installed one even while other runs use it,
since it serves their kernels too.  The analytic twin's integrator is
compiled around the same step (:func:`run_twin`): no MuJoCo call at all.

The compiled code is cached on disk (``$XYTABLE_CACHE_DIR``, default
``~/.cache/xytable``) under a key of the engine's sources, the kernels', the
struct layout and the numba and MuJoCo versions, so only the first run on a
machine compiles.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import pickle
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from xytable.control import servo
from xytable.core import interrupts, law, signals
from xytable.engine import callback, kernels, layout, twin
from xytable.engine import step as _step
from xytable.engine.context import EngineUnavailable, Setup
from xytable.engine.mjlayout import struct_layout
from xytable.engine.python_engine import Between, step_in_chunks

_SOURCES = (servo, law, signals, layout, kernels, _step, twin, callback, sys.modules[__name__])
_STEP_ROOTS = (_step.step, _step.servo_sample, twin.integrate, twin.advance, twin.advance_batch, callback.control,
               layout.run_offsets)  # fmt: skip


def cache_dir() -> Path:
    """``$XYTABLE_CACHE_DIR``, else ``xytable`` in the user's cache directory."""
    if os.environ.get("XYTABLE_CACHE_DIR"):
        return Path(os.environ["XYTABLE_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "xytable"


class Compiled(NamedTuple):
    pointer: Any  # the ctypes function pointer to install
    cached: bool  # loaded from the disk cache rather than compiled now
    kernels: tuple[int, int]  # how many friction and compensator kernels it dispatches
    twin: Any  # the analytic twin's integrator, compiled around the same step (GIL released)
    twin_advance: Any  # the same, from a state and a step on: a step-wise run
    twin_batch: Any  # the same over a batch of runs of one layout: a vector environment


_lock = threading.RLock()
_built: list[Compiled] = []  # every callback made, kept alive: a replaced one may still be running
_failure: list[EngineUnavailable] = []
_installed = 0


def compiled() -> Compiled:
    """A callback that serves every kernel seen so far, from the disk cache if it is there."""
    with _lock:
        if _failure:
            raise _failure[0]
        need = (len(kernels.kernels(kernels.FRICTION)), len(kernels.kernels(kernels.COMPENSATOR)))
        if not _built or _built[-1].kernels != need:
            try:
                # A signal while numba loads and compiles waits for it: a KeyboardInterrupt in the middle of
                # llvmlite's import left a process that then died of SIGINT after its own clean exit 130.
                with interrupts.deferred():
                    _built.append(_compile(need))
            except Exception as exc:  # a numba that cannot compile this is a reason to fall back, not to crash
                error = (
                    exc
                    if isinstance(exc, EngineUnavailable)
                    else EngineUnavailable(
                        f"the compiled engine failed to compile ({type(exc).__name__}: {str(exc)[:500]})"
                    )
                )
                good = _built[-1].kernels if _built else kernels.BUILT_IN
                if need == kernels.BUILT_IN or need == good:  # the built-in laws themselves fail to compile
                    _failure.append(error)
                    raise error from exc
                # a new law numba cannot compile: forget its kernels, so the other laws keep running compiled
                kernels.forget_beyond(*good)
                raise error from exc
            if _installed:
                mujoco.set_mjcb_control(_built[-1].pointer)
        return _built[-1]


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


def _cache_key(offsets: dict[str, int], fns: tuple[Any, ...]) -> str:
    import numba

    h = hashlib.sha256()
    for mod in _SOURCES:
        h.update(Path(mod.__file__).read_bytes())  # type: ignore[arg-type]
    # The step's own callees (the estimator, the servo law...) as well as the laws': an edit of any file
    # the compiled code comes from must miss the cache, or word offsets compiled in go stale (a segfault).
    h.update(kernels.source_digest(fns + _STEP_ROOTS).encode())
    h.update(repr((sorted(offsets.items()), numba.__version__, mujoco.__version__, sys.version)).encode())
    return h.hexdigest()[:16]


def _pointer_casts() -> tuple[Any, Any]:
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


def _dispatcher(kind: str, njit: Any) -> Any:
    """Friction laws, small and called every physics step, are inlined into the step.  Compensators are
    compiled each on its own and kept, so that a new law compiles itself and the dispatcher, not every law
    again: with all twelve inlined one build took a minute, now 12-18 s, for 0-3% of a step."""
    import numba

    flavour = njit if kind == kernels.FRICTION else numba.njit
    jitted = {f"k{i}": kernels.jit(f, flavour) for i, f in enumerate(kernels.kernels(kind))}
    ns: dict[str, Any] = {"math": math, **jitted}
    exec(kernels.dispatcher_source(kind, len(jitted)), ns)  # generated: one branch per kernel id
    return njit(ns[f"dispatch_{kind}"])


@functools.cache
def _inline_njit() -> Any:
    """numba's njit, inlining at numba's IR level, for the step and the friction laws: LLVM does not inline
    calls between separately compiled functions, and the step is a few hundred cycles."""
    import numba

    return functools.partial(numba.njit, inline="always")


def _compile(need: tuple[int, int]) -> Compiled:
    try:
        import numba
        from numba import types as nt
    except ImportError as exc:
        raise EngineUnavailable(f"the compiled engine needs numba ({exc}); pip install numba") from None
    offsets = _offsets()
    fns = kernels.kernels(kernels.FRICTION) + kernels.kernels(kernels.COMPENSATOR)
    directory = cache_dir() / f"numba-{_cache_key(offsets, fns)}"
    inline = _inline_njit()
    fric, comp = _dispatcher(kernels.FRICTION, inline), _dispatcher(kernels.COMPENSATOR, inline)
    names = {"friction_x": fric, "friction_y": fric, "compensate_x": comp, "compensate_y": comp}
    names["servo_sample"] = kernels.jit(_step.servo_sample, inline, names)
    as_f64, as_i64 = _pointer_casts()
    ns = {
        **offsets,
        "USERDATA_WORDS": layout.USERDATA_WORDS,
        "carray": numba.carray,
        "as_f64": as_f64,
        "as_i64": as_i64,
        "step": kernels.jit(_step.step, inline, names),
        "run_offsets": kernels.jit(layout.run_offsets, numba.njit),
    }
    cache = _writable(directory)
    config: Any = numba.config  # its settings are made from the environment at import (globals()): checkers see none
    old = config.CACHE_DIR
    config.CACHE_DIR = str(directory)  # read when each cache is set up, just below
    try:
        try:
            cfunc, twins = _build(numba, nt, ns, cache)
        except (ModuleNotFoundError, pickle.PicklingError):
            if not cache:
                raise
            # A law of the user's own, defined after the first run of the process (or in exec'd code), can
            # make numba's cache fail to pickle the build ("No module named '<dynamic>'"): build it uncached.
            cache = False
            cfunc, twins = _build(numba, nt, ns, cache)
    finally:
        config.CACHE_DIR = old
    return Compiled(cfunc.ctypes, bool(cache and cfunc.cache_hits), need, *twins)


def _build(numba: Any, nt: Any, ns: dict[str, Any], cache: bool) -> tuple[Any, tuple[Any, Any, Any]]:
    cfunc = numba.cfunc(nt.void(nt.voidptr, nt.voidptr), cache=cache)(kernels.rebind(callback.control, ns))
    jit = numba.njit(nogil=True, cache=cache)
    advance = jit(kernels.rebind(twin.advance, {"step": ns["step"]}))
    integrate = jit(kernels.rebind(twin.integrate, {"advance": advance}))
    batch = jit(kernels.rebind(twin.advance_batch, {"advance": advance}))
    return cfunc, (integrate, advance, batch)


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        return os.access(directory, os.W_OK)
    except OSError:
        return False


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
    """The callback, after checking that it serves this run's kernels under the ids their blocks carry."""
    built = compiled()
    for kind, fn, kid in setup.law_kernels():
        known = kernels.kernels(kind)
        if kid >= len(known) or known[kid] is not fn:  # a law another thread's failed compile dropped
            raise EngineUnavailable(f"the compiled engine no longer serves the {kind} kernel {fn.__name__}; rerun")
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
    integrate = served(setup).twin
    fine, m0, m1, gear, h = twin.constants(setup, fine_substeps)
    q0, q1 = (float(c) for c in start_m)
    integrate(setup.ctx, setup.inp.reshape(-1), setup.rec.reshape(-1), layout.run_offsets(setup.ctx),
              setup.n_steps, fine, q0, q1, m0, m1, gear, h)  # fmt: skip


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
