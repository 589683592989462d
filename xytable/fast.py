"""The compiled engine: the whole 250 us loop in one numba ``cfunc`` that MuJoCo calls as ``mjcb_control``.

It runs without the GIL and without Python per step.  The friction,
converters, cascade and network are the kernels of :mod:`xytable.friction`,
:mod:`xytable.controller`, :mod:`xytable.compensator` and :mod:`xytable.loop`,
compiled unchanged; the step order below repeats
:meth:`xytable.loop.StepLoop.stepper`, and the tests hold the two engines to
the same trajectory.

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
import math
import os
import sys
import threading
import types as pytypes
from collections.abc import Callable, Iterator
from dataclasses import fields
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from xytable import compensator as _comp
from xytable import controller as _ctrl
from xytable import friction as _fric
from xytable import loop as _loop
from xytable.compensator import N_HIDDEN, N_INPUTS, ModelCompensator, NNCompensator, mlp_5_5_1
from xytable.controller import NoCompensator, Sensors, ServoGains, measure, servo_law
from xytable.friction import karnopp_force, slip_force
from xytable.loop import ROW_WIDTH, ServoDriver, StepLoop, left_travel, motor_torque, saturated_too_long
from xytable.mjlayout import struct_layout
from xytable.params import FrictionParams

MAGIC = 0x7879_7461_626C_6531  # "xytable1": marks a userdata that holds a context address


class FastUnavailable(RuntimeError):
    """The compiled engine cannot run here (numba missing, or a run it does not support)."""


# The friction parameters as the kernels see them inside compiled code: same names, same order.
FrictionLaw = NamedTuple("FrictionLaw", [(f.name, float) for f in fields(FrictionParams)])  # type: ignore[misc]
_N_FRICTION = len(FrictionLaw._fields)
assert _N_FRICTION == 9, "_law() below spells out nine fields"


class _Layout:
    """Word offsets into the context; variable parts follow the fixed header."""

    def __init__(self) -> None:
        self.size = 0

    def take(self, n: int = 1) -> int:
        at, self.size = self.size, self.size + n
        return at


_L = _Layout()
# run constants
SIZE, N_STEPS, N_SAMPLES, SUBSTEPS, T_STEP, INV_DT, DT = (_L.take() for _ in range(7))
TRAVEL, GEAR, T_LIM, M0, M1, SERVO, MAX_SAT = (_L.take() for _ in range(7))
FRICTION = _L.take(_N_FRICTION)
# per axis: gains (5), sensors (5), compensator kind, its friction law, the network, its history
A_GAINS, A_SENSORS, A_KIND = 0, 5, 10
A_LAW = 11
A_W1 = A_LAW + _N_FRICTION
A_B1, A_W2, A_B2 = A_W1 + N_HIDDEN * N_INPUTS, A_W1 + N_HIDDEN * N_INPUTS + N_HIDDEN, A_W1 + N_HIDDEN * (N_INPUTS + 2)
A_HIST = A_B2 + 1
A_SIZE = A_HIST + N_INPUTS
AXIS0, AXIS1 = _L.take(A_SIZE), _L.take(A_SIZE)
# state
CMD_STEP, C0, C1, F0, F1, HELD0, HELD1, I0, I1, OBSERVED, SATURATED = (_L.take() for _ in range(11))
STATUS, STATUS_AT, STATUS_Q0, STATUS_Q1 = (_L.take() for _ in range(4))  # STATUS: 0 ok, 1 travel, 2 saturation
HEADER = _L.size  # then: the driver's input (ref or force), 2 columns of n_samples; then the rows
KIND = {"none": 0, "model": 1, "nn": 2}


def _pack(loop: StepLoop) -> np.ndarray:
    """The context of ``loop``'s run; raises :class:`FastUnavailable` for what the compiled engine lacks."""
    n = loop.n_samples
    ctx = np.empty(HEADER + 2 * n + n * ROW_WIDTH)
    ctx[:HEADER] = 0.0
    ctx[SIZE], ctx[N_STEPS], ctx[N_SAMPLES], ctx[SUBSTEPS] = ctx.size, loop.n_steps, n, loop.substeps
    ctx[T_STEP], ctx[DT], ctx[INV_DT] = loop.timestep_s, loop.timestep_s, 1.0 / loop.timestep_s
    ctx[TRAVEL], ctx[GEAR], ctx[T_LIM] = loop.travel_m, loop.gear, loop.torque_limit
    ctx[M0], ctx[M1] = loop.mass_kg
    ctx[FRICTION : FRICTION + _N_FRICTION] = [getattr(loop.friction_params, f) for f in FrictionLaw._fields]
    ctx[CMD_STEP] = ctx[OBSERVED] = -1.0
    drv = loop.driver
    if isinstance(drv, ServoDriver):
        ctx[SERVO], ctx[MAX_SAT] = 1.0, drv.max_saturated_samples
        for base, axis in zip((AXIS0, AXIS1), drv.axes, strict=True):
            ctx[base + A_GAINS : base + A_GAINS + 5] = axis.gains
            ctx[base + A_SENSORS : base + A_SENSORS + 5] = axis.sensors
            _pack_compensator(ctx, base, axis.compensator)
        inputs = drv.ref
    else:
        inputs = drv.force_n
    ctx[HEADER : HEADER + n] = inputs[:n, 0]
    ctx[HEADER + n : HEADER + 2 * n] = inputs[:n, 1]
    ctx[HEADER + 2 * n :] = np.nan
    return ctx


def _pack_compensator(ctx: np.ndarray, base: int, comp: Any) -> None:
    if type(comp) is NoCompensator:
        ctx[base + A_KIND] = KIND["none"]
    elif type(comp) is ModelCompensator:
        ctx[base + A_KIND] = KIND["model"]
        ctx[base + A_LAW : base + A_LAW + _N_FRICTION] = [getattr(comp.friction, f) for f in FrictionLaw._fields]
    elif type(comp) is NNCompensator:
        ctx[base + A_KIND] = KIND["nn"]
        ctx[base + A_W1 : base + A_B1] = np.ravel(comp.w1)
        ctx[base + A_B1 : base + A_W2] = comp.b1
        ctx[base + A_W2 : base + A_B2] = comp.w2
        ctx[base + A_B2] = comp.b2
    else:
        raise FastUnavailable(
            f"the compiled engine runs the built-in compensators only, not {type(comp).__name__}; use engine='python'"
        )


# ---------------------------------------------------------------- compiled code
# These functions are compiled with numba, their globals bound to the compiled
# kernels, numba's pointer helpers and this process's struct offsets (see
# compiled()); the placeholders here only name what they use.  They are never
# called as Python.
carray: Any = None
as_f64: Any = None
as_i64: Any = None
NUSERDATA_W = USERDATA_W = TIME_W = QPOS_W = QVEL_W = CTRL_W = QFRC_W = D_WORDS = 0  # word offsets


def _law(ctx: Any, at: int) -> Any:
    return FrictionLaw(
        ctx[at], ctx[at + 1], ctx[at + 2], ctx[at + 3], ctx[at + 4], ctx[at + 5], ctx[at + 6], ctx[at + 7], ctx[at + 8]
    )


def _axis_sample(ctx: Any, a: int, x_ref: float, q: float, v: float) -> tuple[float, float, float, float, float]:
    """One axis' sample, as the stepper does it: (u, x_meas, v_meas, u_r, u_c)."""
    g = a + A_GAINS
    gains = ServoGains(ctx[g], ctx[g + 1], ctx[g + 2], ctx[g + 3], ctx[g + 4])
    s = a + A_SENSORS
    sensors = Sensors(ctx[s], ctx[s + 1], int(ctx[s + 2]), int(ctx[s + 3]), ctx[s + 4] != 0.0)
    xm, vm = measure(q, v, sensors)
    kind = ctx[a + A_KIND]
    if kind == 0.0:
        uc = 0.0
    elif kind == 1.0:
        uc = slip_force(vm, _law(ctx, a + A_LAW))
    else:
        h = a + A_HIST
        for i in range(N_INPUTS - 1, 0, -1):
            ctx[h + i] = ctx[h + i - 1]
        ctx[h] = vm
        w1 = ctx[a + A_W1 : a + A_B1].reshape((N_HIDDEN, N_INPUTS))
        uc = mlp_5_5_1(
            ctx[h], ctx[h + 1], ctx[h + 2], ctx[h + 3], ctx[h + 4],
            w1, ctx[a + A_B1 : a + A_W2], ctx[a + A_W2 : a + A_B2], ctx[a + A_B2],
        )  # fmt: skip
    integral = ctx[I0] if a == AXIS0 else ctx[I1]
    ur, u, integral = servo_law(x_ref, xm, vm, integral, uc, gains)
    if a == AXIS0:
        ctx[I0] = integral
    else:
        ctx[I1] = integral
    return u, xm, vm, ur, uc


def _step(ctx: Any, step: int, qpos: Any, qvel: Any, ctrl: Any, qfrc: Any) -> None:
    substeps, n = int(ctx[SUBSTEPS]), int(ctx[N_SAMPLES])
    if step != ctx[CMD_STEP]:
        if ctx[SERVO] != 0.0:
            u0, u1 = ctx[HELD0], ctx[HELD1]
        else:
            k = min(step // substeps, n - 1)
            u0, u1 = ctx[HEADER + k], ctx[HEADER + n + k]
        gear, t_lim = ctx[GEAR], ctx[T_LIM]
        ctx[C0] = motor_torque(u0, gear, t_lim)
        ctx[C1] = motor_torque(u1, gear, t_lim)
        ctx[F0], ctx[F1] = gear * ctx[C0], gear * ctx[C1]
        ctx[CMD_STEP] = step
    law = _law(ctx, FRICTION)
    q0, q1, v0, v1, f0, f1 = qpos[0], qpos[1], qvel[0], qvel[1], ctx[F0], ctx[F1]
    fr0 = karnopp_force(v0, f0, ctx[M0], ctx[DT], law)
    fr1 = karnopp_force(v1, f1, ctx[M1], ctx[DT], law)
    qfrc[0] -= fr0
    qfrc[1] -= fr1
    ctrl[0], ctrl[1] = ctx[C0], ctx[C1]
    if step != ctx[OBSERVED] and step % substeps == 0 and step < ctx[N_STEPS]:
        ctx[OBSERVED] = step
        k = step // substeps
        t = step * ctx[T_STEP]
        travel = ctx[TRAVEL]
        if not (-travel <= q0 <= travel and -travel <= q1 <= travel and math.isfinite(v0 + v1)):
            ctx[STATUS], ctx[STATUS_AT], ctx[STATUS_Q0], ctx[STATUS_Q1] = 1.0, t, q0, q1
            return
        r = HEADER + 2 * n + k * ROW_WIDTH
        ctx[r], ctx[r + 1], ctx[r + 2], ctx[r + 3], ctx[r + 4] = t, q0, q1, v0, v1
        ctx[r + 13], ctx[r + 14], ctx[r + 15], ctx[r + 16] = f0, f1, fr0, fr1
        if ctx[SERVO] != 0.0:
            u0, xm0, vm0, ur0, uc0 = _axis_sample(ctx, AXIS0, ctx[HEADER + k], q0, v0)
            u1, xm1, vm1, ur1, uc1 = _axis_sample(ctx, AXIS1, ctx[HEADER + n + k], q1, v1)
            ctx[HELD0], ctx[HELD1] = u0, u1
            ctx[r + 5], ctx[r + 6], ctx[r + 7], ctx[r + 8] = xm0, xm1, vm0, vm1
            ctx[r + 9], ctx[r + 10], ctx[r + 11], ctx[r + 12] = ur0, ur1, uc0, uc1
            if abs(u0) >= ctx[AXIS0 + A_GAINS + 4] or abs(u1) >= ctx[AXIS1 + A_GAINS + 4]:
                ctx[SATURATED] += 1.0
                if ctx[SATURATED] > ctx[MAX_SAT]:
                    ctx[STATUS], ctx[STATUS_AT] = 2.0, k
            else:
                ctx[SATURATED] = 0.0


def _control(m_ptr: Any, d_ptr: Any) -> None:
    """mjcb_control: find this MjData's context, or leave the MjData alone."""
    mw = carray(m_ptr, (NUSERDATA_W + 1,), np.int64)
    if mw[NUSERDATA_W] < 2:
        return
    dw = carray(d_ptr, (D_WORDS,), np.int64)
    ud = carray(as_i64(dw[USERDATA_W]), (2,), np.int64)
    if ud[0] != MAGIC:
        return
    ctx = carray(as_f64(ud[1]), (1,))
    ctx = carray(as_f64(ud[1]), (int(ctx[SIZE]),))
    if ctx[STATUS] != 0.0:
        return
    df = carray(d_ptr, (D_WORDS,), np.float64)
    step = int(df[TIME_W] * ctx[INV_DT] + 0.5)
    _step(
        ctx,
        step,
        carray(as_f64(dw[QPOS_W]), (2,)),
        carray(as_f64(dw[QVEL_W]), (2,)),
        carray(as_f64(dw[CTRL_W]), (2,)),
        carray(as_f64(dw[QFRC_W]), (2,)),
    )


# ---------------------------------------------------------------- compilation

# Kernels in dependency order: each is compiled with the ones before it in scope.
KERNELS = (
    _fric.slip_force,
    _fric.karnopp_force,
    _ctrl.measure,
    _ctrl.servo_law,
    _comp.mlp_5_5_1,
    _loop.motor_torque,
)
_SOURCES = (_fric, _ctrl, _comp, _loop, sys.modules[__name__])


def cache_dir() -> Path:
    root = os.environ.get("XYTABLE_CACHE_DIR") or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return Path(root) / ("xytable" if "XYTABLE_CACHE_DIR" not in os.environ else "")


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
        "NUSERDATA_W": lay.nuserdata // 8,
        "USERDATA_W": lay.userdata // 8,
        "TIME_W": lay.time // 8,
        "QPOS_W": lay.qpos // 8,
        "QVEL_W": lay.qvel // 8,
        "CTRL_W": lay.ctrl // 8,
        "QFRC_W": lay.qfrc_passive // 8,
    }
    offsets["D_WORDS"] = max(offsets.values()) + 1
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

    for fn in (*KERNELS, _law, _axis_sample, _step):
        ns[fn.__name__] = numba.njit(rebind(fn))
    directory = cache_dir() / f"numba-{_cache_key(offsets)}"
    cache = _writable(directory)
    old = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(directory)  # read when the cfunc's cache is set up, just below
    try:
        cfunc = numba.cfunc(nt.void(nt.voidptr, nt.voidptr), cache=cache)(rebind(_control))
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
    ctx = _pack(loop)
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
