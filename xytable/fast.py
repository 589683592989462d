"""The compiled engine: the whole 250 us loop in one numba ``cfunc`` that MuJoCo calls as ``mjcb_control``.

It runs without the GIL and without Python per step.  The friction,
converters, cascade and network are the kernels of :mod:`xytable.friction`,
:mod:`xytable.controller`, :mod:`xytable.compensator` and :mod:`xytable.loop`,
compiled unchanged; :mod:`xytable.fast_code` repeats the step order of
:meth:`xytable.loop.StepLoop.stepper`, and the tests hold the two engines to
the same trajectory.  This module compiles, caches, installs and runs it.

Everything a run needs (constants, state, the reference and the record) is
one float64 array, the *context*.  Its address goes into the MjData's
``userdata`` next to a magic word, so the process-global callback finds each
run's context from the ``mjData*`` it is called with, ignores any other
MjData, and several runs can step at once on different threads.

The compiled code is cached on disk (``$XYTABLE_CACHE_DIR``, default
``~/.cache/xytable``) under a key of the kernel sources, the struct layout and
the numba and MuJoCo versions, so only the first run on a machine compiles.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import sys
import threading
import types as pytypes
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from xytable import compensator as _compensator
from xytable import controller as _controller
from xytable import fast_code, fast_context
from xytable import friction as _friction
from xytable import loop as _loop
from xytable.fast_context import HEADER, MAGIC, SATURATED, STATUS, STATUS_AT, STATUS_Q0, STATUS_Q1, FastUnavailable
from xytable.loop import ROW_WIDTH, StepLoop, left_travel, saturated_too_long
from xytable.mjlayout import struct_layout

__all__ = ["FastUnavailable", "compiled", "installed", "run"]

# ---------------------------------------------------------------- compilation

_SOURCES = (_friction, _controller, _compensator, _loop, fast_context, fast_code, sys.modules[__name__])


def cache_dir() -> Path:
    """``$XYTABLE_CACHE_DIR``, else ``xytable`` in the user's cache directory."""
    if os.environ.get("XYTABLE_CACHE_DIR"):
        return Path(os.environ["XYTABLE_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "xytable"


def _cache_key(offsets: dict[str, int]) -> str:
    import numba

    h = hashlib.sha256()
    for mod in _SOURCES:
        h.update(Path(mod.__file__).read_bytes())  # type: ignore[arg-type]
    h.update(repr((sorted(offsets.items()), numba.__version__, mujoco.__version__, sys.version)).encode())
    return h.hexdigest()[:16]


class Compiled(NamedTuple):
    pointer: Any  # the ctypes function pointer to install
    cached: bool  # loaded from the disk cache rather than compiled now


def compiled() -> Compiled:
    """The compiled callback, from the disk cache if it is there; :class:`FastUnavailable` if it cannot be."""
    result = _compile_once()
    if isinstance(result, FastUnavailable):
        raise result
    return result


@functools.cache
def _compile_once() -> Compiled | FastUnavailable:
    """Compile (or load) once per process; a failure is kept too, so it is not retried on every run."""
    try:
        return _compile()
    except FastUnavailable as exc:
        return exc
    except Exception as exc:  # a numba that cannot compile this is a reason to fall back, not to crash
        return FastUnavailable(f"the compiled engine failed to compile ({type(exc).__name__}: {exc})")


def _compile() -> Compiled:
    try:
        import numba
        from numba import types as nt
        from numba.extending import intrinsic
    except ImportError as exc:
        raise FastUnavailable(f"the compiled engine needs numba ({exc}); pip install numba") from None

    def pointer_cast(target: Any) -> Any:
        @intrinsic
        def cast(typingctx: Any, addr: Any) -> Any:
            sig = nt.CPointer(target)(nt.int64)

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return builder.inttoptr(args[0], context.get_value_type(nt.CPointer(target)))

            return sig, codegen

        return cast

    lay = struct_layout()
    offsets = {
        "USERDATA_W": lay.userdata // 8,
        "TIME_W": lay.time // 8,
        "QPOS_W": lay.qpos // 8,
        "QVEL_W": lay.qvel // 8,
        "CTRL_W": lay.ctrl // 8,
        "QFRC_W": lay.qfrc_passive // 8,
    }
    offsets["D_WORDS"] = max(offsets.values()) + 1  # the mjData words the callback reads
    offsets["NUSERDATA_W"] = lay.nuserdata // 8  # in mjModel
    ns: dict[str, Any] = {
        **offsets,
        "carray": numba.carray,
        "as_f64": pointer_cast(nt.float64),
        "as_i64": pointer_cast(nt.int64),
    }

    def rebind(fn: Callable[..., Any]) -> Any:
        clone = pytypes.FunctionType(fn.__code__, {**fn.__globals__, **ns}, fn.__name__, fn.__defaults__)
        clone.__qualname__ = fn.__qualname__
        return clone

    for fn in (*fast_code.KERNELS, fast_code.friction_law, fast_code.axis_sample, fast_code.advance):
        ns[fn.__name__] = numba.njit(rebind(fn))
    directory = cache_dir() / f"numba-{_cache_key(offsets)}"
    cache = _writable(directory)
    old = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(directory)  # read when the cfunc's cache is set up, just below
    try:
        cfunc = numba.cfunc(nt.void(nt.voidptr, nt.voidptr), cache=cache)(rebind(fast_code.control))
    finally:
        numba.config.CACHE_DIR = old
    return Compiled(pointer=cfunc.ctypes, cached=bool(cache and cfunc.cache_hits))


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        return os.access(directory, os.W_OK)
    except OSError:
        return False


# ---------------------------------------------------------------- running

_install_lock = threading.Lock()
_installed = 0


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """Install the compiled callback while any run uses it; runs on several threads share it."""
    global _installed
    pointer = compiled().pointer
    with _install_lock:
        if _installed == 0:
            if mujoco.get_mjcb_control() is not None or mujoco.get_mjcb_passive() is not None:
                raise RuntimeError("MuJoCo callbacks are already installed: cannot start a compiled-engine run")
            mujoco.set_mjcb_control(pointer)
        _installed += 1
    try:
        yield
    finally:
        with _install_lock:
            _installed -= 1
            if _installed == 0:
                mujoco.set_mjcb_control(None)


def run(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    loop: StepLoop,
    start_m: tuple[float, float],
    *,
    chunk_steps: int,
    between: Callable[[mujoco.MjModel, mujoco.MjData], None] | None,
) -> None:
    """Run ``loop`` on ``data`` with the compiled callback; the record goes to ``loop.set_rows``."""
    from xytable.plant import raise_on_warnings, step_in_chunks

    if model.nuserdata < 2:
        raise FastUnavailable("the model reserves no userdata for the compiled engine (<size nuserdata='2'/>)")
    ctx = fast_context.pack(loop)
    mujoco.mj_resetData(model, data)
    data.qpos[:] = start_m
    slot = data.userdata.view(np.int64)
    slot[0], slot[1] = MAGIC, ctx.ctypes.data
    try:
        with installed():
            step_in_chunks(model, data, loop.n_steps, chunk_steps, between, stop=lambda: ctx[STATUS] != 0.0)
    finally:
        slot[:2] = 0  # the context is about to go away: no callback may find it
    n = loop.n_samples
    loop.set_rows(ctx[HEADER + 2 * n :].reshape(n, ROW_WIDTH))
    if ctx[STATUS] == 1.0:
        raise left_travel(ctx[STATUS_AT], ctx[STATUS_Q0], ctx[STATUS_Q1], loop.travel_m)
    if ctx[STATUS] == 2.0:
        raise saturated_too_long(int(ctx[SATURATED]), int(ctx[STATUS_AT]))
    raise_on_warnings(data)
