"""The code the compiled engine is made of: numba compiles these, never Python.

:func:`control` is the ``mjcb_control`` callback; :func:`step` repeats the
order of :meth:`xytable.loop.StepLoop.stepper` on the context of
:mod:`xytable.fast_context`, calling the same kernels.  :mod:`xytable.fast`
compiles them with their globals bound to the compiled kernels, numba's
pointer helpers and this process's struct offsets; the placeholders here
only name what they use.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from xytable import compensator as _comp
from xytable import controller as _ctrl
from xytable import friction as _fric
from xytable import loop as _loop
from xytable.compensator import N_HIDDEN, N_INPUTS, mlp_5_5_1
from xytable.controller import Sensors, ServoGains, measure, servo_law
from xytable.fast_context import (
    A_B1,
    A_B2,
    A_GAINS,
    A_HIST,
    A_INTEGRAL,
    A_KIND,
    A_LAW,
    A_OUT,
    A_SENSORS,
    A_W1,
    A_W2,
    AXIS0,
    AXIS1,
    C0,
    C1,
    CMD_STEP,
    DT,
    F0,
    F1,
    FRICTION,
    GEAR,
    HEADER,
    HELD0,
    HELD1,
    INV_DT,
    KIND_MODEL,
    KIND_NONE,
    M0,
    M1,
    MAGIC,
    MAX_SAT,
    N_SAMPLES,
    N_STEPS,
    OBSERVED,
    SATURATED,
    SERVO,
    SIZE,
    STATUS,
    STATUS_AT,
    STATUS_Q0,
    STATUS_Q1,
    SUBSTEPS,
    T_LIM,
    T_STEP,
    TRAVEL,
    FrictionLaw,
)
from xytable.friction import karnopp_force, slip_force
from xytable.loop import ROW_WIDTH, motor_torque

carray: Any = None
as_f64: Any = None
as_i64: Any = None
NUSERDATA_W = USERDATA_W = TIME_W = QPOS_W = QVEL_W = CTRL_W = QFRC_W = D_WORDS = 0  # word offsets

assert ROW_WIDTH == 17, "advance() writes the 17 columns of a row by position"

# Kernels in dependency order: each is compiled with the ones before it in scope.
KERNELS = (
    _fric.slip_force,
    _fric.karnopp_force,
    _ctrl.measure,
    _ctrl.servo_law,
    _comp.mlp_5_5_1,
    _loop.motor_torque,
)


def friction_law(ctx: Any, at: int) -> Any:
    return FrictionLaw(
        ctx[at], ctx[at + 1], ctx[at + 2], ctx[at + 3], ctx[at + 4], ctx[at + 5], ctx[at + 6], ctx[at + 7], ctx[at + 8]
    )


def axis_sample(ctx: Any, a: int, x_ref: float, q: float, v: float) -> tuple[float, float, float, float, float]:
    """One axis' sample, as the stepper does it: (u, x_meas, v_meas, u_r, u_c)."""
    g = a + A_GAINS
    gains = ServoGains(ctx[g], ctx[g + 1], ctx[g + 2], ctx[g + 3], ctx[g + 4])
    s = a + A_SENSORS
    sensors = Sensors(ctx[s], ctx[s + 1], int(ctx[s + 2]), int(ctx[s + 3]), ctx[s + 4] != 0.0)
    xm, vm = measure(q, v, sensors)
    kind = ctx[a + A_KIND]
    if kind == KIND_NONE:
        uc = 0.0
    elif kind == KIND_MODEL:
        uc = slip_force(vm, friction_law(ctx, a + A_LAW))
    else:
        h = a + A_HIST
        same = vm == ctx[h]  # is the new window the old one? (as NNCompensator asks)
        for i in range(1, N_INPUTS):
            same = same and ctx[h + i] == vm
        if not same:
            for i in range(N_INPUTS - 1, 0, -1):
                ctx[h + i] = ctx[h + i - 1]
            ctx[h] = vm
            w1 = ctx[a + A_W1 : a + A_B1].reshape((N_HIDDEN, N_INPUTS))
            ctx[a + A_OUT] = mlp_5_5_1(
                ctx[h], ctx[h + 1], ctx[h + 2], ctx[h + 3], ctx[h + 4],
                w1, ctx[a + A_B1 : a + A_W2], ctx[a + A_W2 : a + A_B2], ctx[a + A_B2],
            )  # fmt: skip
        uc = ctx[a + A_OUT]
    ur, u, ctx[a + A_INTEGRAL] = servo_law(x_ref, xm, vm, ctx[a + A_INTEGRAL], uc, gains)
    return u, xm, vm, ur, uc


def advance(ctx: Any, step: int, qpos: Any, qvel: Any, ctrl: Any, qfrc: Any) -> None:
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
    fp = friction_law(ctx, FRICTION)
    q0, q1, v0, v1, f0, f1 = qpos[0], qpos[1], qvel[0], qvel[1], ctx[F0], ctx[F1]
    fr0 = karnopp_force(v0, f0, ctx[M0], ctx[DT], fp)
    fr1 = karnopp_force(v1, f1, ctx[M1], ctx[DT], fp)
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
        r = (
            HEADER + 2 * n + k * ROW_WIDTH
        )  # columns as loop.ROW_FIELDS: t, pos, vel, x/v_meas, u_r, u_c, force, friction
        ctx[r], ctx[r + 1], ctx[r + 2], ctx[r + 3], ctx[r + 4] = t, q0, q1, v0, v1
        ctx[r + 13], ctx[r + 14], ctx[r + 15], ctx[r + 16] = f0, f1, fr0, fr1
        if ctx[SERVO] != 0.0:
            u0, xm0, vm0, ur0, uc0 = axis_sample(ctx, AXIS0, ctx[HEADER + k], q0, v0)
            u1, xm1, vm1, ur1, uc1 = axis_sample(ctx, AXIS1, ctx[HEADER + n + k], q1, v1)
            ctx[HELD0], ctx[HELD1] = u0, u1
            ctx[r + 5], ctx[r + 6], ctx[r + 7], ctx[r + 8] = xm0, xm1, vm0, vm1
            ctx[r + 9], ctx[r + 10], ctx[r + 11], ctx[r + 12] = ur0, ur1, uc0, uc1
            if abs(u0) >= ctx[AXIS0 + A_GAINS + 4] or abs(u1) >= ctx[AXIS1 + A_GAINS + 4]:
                ctx[SATURATED] += 1.0
                if ctx[SATURATED] > ctx[MAX_SAT]:
                    ctx[STATUS], ctx[STATUS_AT] = 2.0, k
            else:
                ctx[SATURATED] = 0.0


def control(m_ptr: Any, d_ptr: Any) -> None:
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
    advance(
        ctx,
        step,
        carray(as_f64(dw[QPOS_W]), (2,)),
        carray(as_f64(dw[QVEL_W]), (2,)),
        carray(as_f64(dw[CTRL_W]), (2,)),
        carray(as_f64(dw[QFRC_W]), (2,)),
    )
