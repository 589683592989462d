"""The 250 us step, written once: the Python engine runs this function, the compiled engine compiles it.

A step from t_i, in the engine's order:

1. At the step's first call the command applied over it is fixed: the servo
   output held from the previous sample (or the open-loop force), through the
   motor's torque limit (the amplifier's torque, as MuJoCo's ``ctrl``).
2. Each axis' friction law gives the friction against it (MuJoCo: added to
   ``qfrc_passive`` from ``mjcb_control``, after ``mj_passive``), its force
   levels first set for this step's time and position if they drift or
   ripple (:mod:`xytable.physics.variation`).
3. At a sample's first step the servo samples the state at t_i: converters,
   compensator, PI law; the sample is recorded.
4. The plant integrates to t_{i+1}.

A command for sample k may not depend on the state at sample k: the paper's
one-sample hold delay guarantees this for the servo, and it is what lets the
stick law, which runs before the controller, know the force being applied now.

``friction_x``, ``friction_y``, ``compensate_x`` and ``compensate_y`` are
placeholders: each engine binds them to the run's law kernels
(:mod:`.kernels`).  A call repeated with the same ``(i, sub)`` (MuJoCo's
``mj_forward``) returns what the first call did and changes nothing; the
analytic twin's finer substeps pass ``sub`` > 0 and get the friction afresh
under the same command.  Once ``STATUS`` is set (the axis left its travel,
or the amplifier stayed saturated) the step does nothing more, and the
engines raise at the end of their chunk.
"""

from __future__ import annotations

import math
from typing import Any

from xytable.control.estimator import estimate
from xytable.control.servo import ESTIMATOR, INTEGRAL, measure, scale_reading, servo_law
from xytable.core.law import Words
from xytable.core.signals import A_REF, T_S, V_MEAS, V_RAW, V_REF, X_MEAS, X_REF, K
from xytable.engine.layout import (
    ACTION,
    ALL_SIGNALS,
    C_X,
    C_Y,
    CALL_STEP,
    CALL_SUB,
    CMD_STEP,
    F_X,
    F_Y,
    FAULT,
    FAULT_ARGS,
    FAULT_FRICTION_NONFINITE,
    FAULT_ID,
    FAULT_P,
    FAULT_S,
    FAULT_STEP,
    FEEDBACK,
    FEEDBACK_MOTOR,
    FLIP_AVG,
    FR_X,
    FR_Y,
    GEAR,
    HELD,
    IN_AX,
    IN_AY,
    IN_VX,
    IN_VY,
    IN_WIDTH,
    IN_X,
    IN_Y,
    LAST_LIM_X,
    LAST_LIM_Y,
    LIMIT_CYCLE_FLIPS_PER_S,
    LIMIT_CYCLE_SAT,
    MASS,
    MAX_SAT,
    N_SAMPLES,
    R_F_X,
    R_F_Y,
    R_FR_X,
    R_FR_Y,
    R_FZ_X,
    R_FZ_Y,
    R_POS_X,
    R_POS_Y,
    R_T,
    R_UC_X,
    R_UC_Y,
    R_UR_X,
    R_UR_Y,
    R_VE_X,
    R_VE_Y,
    R_VEL_X,
    R_VEL_Y,
    R_VM_X,
    R_VM_Y,
    R_XM_X,
    R_XM_Y,
    ROW_WIDTH,
    ROWS,
    SAT_AVG,
    SATURATED,
    SCALE_X,
    SCALE_Y,
    SERVO,
    SIG,
    STATUS,
    STATUS_AT,
    STATUS_COMPENSATOR,
    STATUS_LAW,
    STATUS_LIMIT_CYCLE,
    STATUS_Q_X,
    STATUS_Q_Y,
    STATUS_SATURATED,
    STATUS_TRAVEL,
    T_LIM,
    T_STEP,
    TRAVEL,
    U_C,
    U_R,
    WATCH_SAMPLES,
)
from xytable.physics.variation import vary_levels

INF = math.inf
NAN = math.nan
friction_x: Any = None  # bound by each engine to the run's kernels
friction_y: Any = None
compensate_x: Any = None
compensate_y: Any = None


def fault(ctx: Words, code: float, p: int, s: int, a0: float, a1: float, a2: float, a3: float, a4: float) -> None:
    """Record the run's first law fault (a later one in the same step is its consequence) and stop the run:
    the law's id, its block, the step, and the call's arguments, for the engine to name it and replay it."""
    if ctx[FAULT] != 0.0:
        return
    ctx[FAULT], ctx[FAULT_ID], ctx[FAULT_P], ctx[FAULT_S], ctx[FAULT_STEP] = code, ctx[p - 1], p, s, ctx[CALL_STEP]
    ctx[FAULT_ARGS], ctx[FAULT_ARGS + 1], ctx[FAULT_ARGS + 2] = a0, a1, a2
    ctx[FAULT_ARGS + 3], ctx[FAULT_ARGS + 4] = a3, a4
    ctx[STATUS] = STATUS_LAW


def servo_sample(
    ctx: Words, inp: Words, rec: Words, lay: Any, k: int, t: float, q0: float, q1: float, v0: float, v1: float, r: int
) -> None:
    """Both axes' sample k: converters, signals, compensators, PI laws; the command is held for the next sample.

    Each axis' signal block gets the sample's measurements, and the
    reference and time when a compensator of the run reads them
    (``ALL_SIGNALS``, from the laws' declarations); its u_prev, u_r_prev and
    u_c_prev words already hold the previous sample's command, which this
    sample then overwrites.
    """
    x, y = lay.x, lay.y
    ax, cpx, csx, gains0, conv0 = x.block, x.compensator_params, x.compensator_state, x.gains, x.converters
    ay, cpy, csy, gains1, conv1 = y.block, y.compensator_params, y.compensator_state, y.gains, y.converters
    gx, gy = ax + SIG, ay + SIG
    col = k * IN_WIDTH
    xm0, vm0 = measure(ctx, ax, q0, v0, conv0)
    xm1, vm1 = measure(ctx, ay, q1, v1, conv1)
    if ctx[FEEDBACK] != FEEDBACK_MOTOR:  # closed loop: the position from the carriages' linear scales
        xm0, xm1 = scale_reading(ctx[SCALE_X], conv0), scale_reading(ctx[SCALE_Y], conv1)
    # The velocity the loop reads: the converter's, or an estimator's from it, the position code and the force
    # applied over the sample now starting (held from the last sample's command).
    est0, est1 = x.estimator, y.estimator
    ve0 = estimate(ctx, ax + ESTIMATOR, xm0, vm0, ctx[F_X], est0) if est0.kind != 0.0 else vm0
    ve1 = estimate(ctx, ay + ESTIMATOR, xm1, vm1, ctx[F_Y], est1) if est1.kind != 0.0 else vm1
    ctx[gx + X_MEAS], ctx[gx + V_MEAS], ctx[gy + X_MEAS], ctx[gy + V_MEAS] = xm0, ve0, xm1, ve1
    ctx[gx + V_RAW], ctx[gy + V_RAW] = vm0, vm1
    if ctx[ALL_SIGNALS] != 0.0:
        ctx[gx + X_REF], ctx[gx + V_REF], ctx[gx + A_REF] = inp[col + IN_X], inp[col + IN_VX], inp[col + IN_AX]
        ctx[gy + X_REF], ctx[gy + V_REF], ctx[gy + A_REF] = inp[col + IN_Y], inp[col + IN_VY], inp[col + IN_AY]
        ctx[gx + T_S] = ctx[gy + T_S] = t
        ctx[gx + K] = ctx[gy + K] = k + 0.0
    uc0 = compensate_x(ctx, cpx, csx, gx) + ctx[ax + ACTION]  # ACTION: 0 but in a step-wise run
    uc1 = compensate_y(ctx, cpy, csy, gy) + ctx[ay + ACTION]
    if not (-INF < uc0 + uc1 < INF):  # NaN fails too: a learning law diverged; stop before it reaches the plant
        ctx[STATUS], ctx[STATUS_AT] = STATUS_COMPENSATOR, k + 0.0
        uc0 = uc1 = 0.0
    ur0, u0, ctx[ax + INTEGRAL] = servo_law(
        inp[col + IN_X], inp[col + IN_VX], xm0, ve0, uc0, ctx[ax + INTEGRAL], gains0
    )
    ur1, u1, ctx[ay + INTEGRAL] = servo_law(
        inp[col + IN_Y], inp[col + IN_VY], xm1, ve1, uc1, ctx[ay + INTEGRAL], gains1
    )
    ctx[ax + HELD], ctx[ax + U_R], ctx[ax + U_C] = u0, ur0, uc0
    ctx[ay + HELD], ctx[ay + U_R], ctx[ay + U_C] = u1, ur1, uc1
    rec[r + R_XM_X], rec[r + R_XM_Y], rec[r + R_VM_X], rec[r + R_VM_Y] = xm0, xm1, vm0, vm1
    rec[r + R_VE_X], rec[r + R_VE_Y] = ve0, ve1
    rec[r + R_UR_X], rec[r + R_UR_Y], rec[r + R_UC_X], rec[r + R_UC_Y] = ur0, ur1, uc0, uc1
    # A stable loop saturates the amplifier only briefly (a step's first tens of ms), in one direction.
    lim0, lim1 = gains0.force_limit_n, gains1.force_limit_n
    at0 = 1.0 if u0 >= lim0 else -1.0 if u0 <= -lim0 else 0.0
    at1 = 1.0 if u1 >= lim1 else -1.0 if u1 <= -lim1 else 0.0
    if at0 != 0.0 or at1 != 0.0:
        ctx[SATURATED] += 1.0
        if ctx[SATURATED] > ctx[MAX_SAT]:
            ctx[STATUS], ctx[STATUS_AT] = STATUS_SATURATED, k + 0.0
    else:
        ctx[SATURATED] = 0.0
    flip = 1.0 if at0 * ctx[LAST_LIM_X] < 0.0 or at1 * ctx[LAST_LIM_Y] < 0.0 else 0.0
    if at0 != 0.0:
        ctx[LAST_LIM_X] = at0
    if at1 != 0.0:
        ctx[LAST_LIM_Y] = at1
    w = 1.0 / WATCH_SAMPLES
    ctx[SAT_AVG] += w * ((1.0 if at0 != 0.0 or at1 != 0.0 else 0.0) - ctx[SAT_AVG])
    ctx[FLIP_AVG] += w * (flip - ctx[FLIP_AVG])
    if ctx[SAT_AVG] > LIMIT_CYCLE_SAT and ctx[FLIP_AVG] > LIMIT_CYCLE_FLIPS_PER_S * gains0.sample_s:  # per sample
        ctx[STATUS], ctx[STATUS_AT] = STATUS_LIMIT_CYCLE, k + 0.0


def held_command(ctx: Words, inp: Words, lay: Any, i: int) -> tuple[float, float]:
    """The forces (N, in screw units) applied over physics step ``i``, set at its first call: the servo's
    output held from the last sample, or the open-loop profile, clamped to the motor's torque limit; the
    torques for ``ctrl`` go into C_X, C_Y (MuJoCo makes ``gear * ctrl`` of them)."""
    if i == ctx[CMD_STEP]:
        return ctx[F_X], ctx[F_Y]
    if ctx[SERVO] != 0.0:
        u0, u1 = ctx[lay.x.block + HELD], ctx[lay.y.block + HELD]
    else:
        c = min(i // lay.substeps, int(ctx[N_SAMPLES]) - 1) * IN_WIDTH
        u0, u1 = inp[c + IN_X], inp[c + IN_Y]
    gear, t_lim = ctx[GEAR], ctx[T_LIM]
    c0, c1 = u0 / gear, u1 / gear
    c0 = t_lim if c0 > t_lim else -t_lim if c0 < -t_lim else c0
    c1 = t_lim if c1 > t_lim else -t_lim if c1 < -t_lim else c1
    f0, f1 = gear * c0, gear * c1
    ctx[C_X], ctx[C_Y], ctx[F_X], ctx[F_Y], ctx[CMD_STEP] = c0, c1, f0, f1, i
    return f0, f1


def step(
    ctx: Words,
    inp: Words,
    rec: Words,
    lay: Any,
    i: int,
    sub: int,
    q0: float,
    q1: float,
    v0: float,
    v1: float,
    dt: float,
) -> tuple[float, float, float, float]:
    """Physics step ``i`` (substep ``sub``) from the state (m, m/s) at its start, over ``dt`` s.

    ``lay`` is :func:`~xytable.engine.layout.run_offsets` of ``ctx``.  Returns
    the friction (N) on X and Y, and the motor torques (N.m) for ``ctrl``.
    """
    if ctx[STATUS] != 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if i == ctx[CALL_STEP] and sub == ctx[CALL_SUB]:
        return ctx[FR_X], ctx[FR_Y], ctx[C_X], ctx[C_Y]
    ctx[CALL_STEP] = i
    ctx[CALL_SUB] = sub
    x, y, substeps, n_steps = lay
    ax, fpx, fsx, vx, zx = x.block, x.friction_params, x.friction_state, x.variation, x.state_word
    ay, fpy, fsy, vy, zy = y.block, y.friction_params, y.friction_state, y.variation, y.state_word
    if i != ctx[CMD_STEP]:  # held_command, written out: the call cost the twin 12% and Python 5% (bench_against)
        if ctx[SERVO] != 0.0:
            u0, u1 = ctx[ax + HELD], ctx[ay + HELD]
        else:
            c = min(i // substeps, int(ctx[N_SAMPLES]) - 1) * IN_WIDTH
            u0, u1 = inp[c + IN_X], inp[c + IN_Y]
        gear, t_lim = ctx[GEAR], ctx[T_LIM]
        c0, c1 = u0 / gear, u1 / gear
        c0 = t_lim if c0 > t_lim else -t_lim if c0 < -t_lim else c0
        c1 = t_lim if c1 > t_lim else -t_lim if c1 < -t_lim else c1
        f0, f1 = gear * c0, gear * c1
        ctx[C_X], ctx[C_Y], ctx[F_X], ctx[F_Y], ctx[CMD_STEP] = c0, c1, f0, f1, i
    else:
        f0, f1 = ctx[F_X], ctx[F_Y]
    if vx != 0:  # drift or ripple: this step's friction levels
        vary_levels(ctx, vx, fpx, i * ctx[T_STEP], q0)
    if vy != 0:
        vary_levels(ctx, vy, fpy, i * ctx[T_STEP], q1)
    fr0 = friction_x(ctx, fpx, fsx, v0, f0, q0, ctx[ax + MASS], dt)
    fr1 = friction_y(ctx, fpy, fsy, v1, f1, q1, ctx[ay + MASS], dt)
    if not (-INF < fr0 + fr1 < INF):  # NaN fails too: the law's fault when what it was given was finite
        if not (-INF < fr0 < INF) and -INF < v0 + f0 + q0 < INF:
            fault(ctx, FAULT_FRICTION_NONFINITE, fpx, fsx, v0, f0, q0, fr0, dt)
        elif not (-INF < fr1 < INF) and -INF < v1 + f1 + q1 < INF:
            fault(ctx, FAULT_FRICTION_NONFINITE, fpy, fsy, v1, f1, q1, fr1, dt)
    if ctx[STATUS] != 0.0:  # a law's kernel failed in this step
        return 0.0, 0.0, 0.0, 0.0
    ctx[FR_X] = fr0
    ctx[FR_Y] = fr1
    k = i // substeps
    if sub == 0 and i < n_steps and k * substeps == i:
        t = i * ctx[T_STEP]  # exact sample times, not the engine's accumulated clock
        travel = ctx[TRAVEL]
        if not (-travel <= q0 <= travel and -travel <= q1 <= travel and -INF < v0 + v1 < INF):  # NaN fails too
            ctx[STATUS], ctx[STATUS_AT], ctx[STATUS_Q_X], ctx[STATUS_Q_Y] = STATUS_TRAVEL, t, q0, q1
            return 0.0, 0.0, 0.0, 0.0
        r = k * ROW_WIDTH
        rec[r + R_POS_X], rec[r + R_POS_Y], rec[r + R_VEL_X], rec[r + R_VEL_Y] = q0, q1, v0, v1
        rec[r + R_F_X], rec[r + R_F_Y], rec[r + R_FR_X], rec[r + R_FR_Y] = f0, f1, fr0, fr1
        rec[r + R_FZ_X] = ctx[zx] if zx >= 0 else NAN  # the law's state after this step's update
        rec[r + R_FZ_Y] = ctx[zy] if zy >= 0 else NAN
        if ctx[SERVO] != 0.0:
            servo_sample(ctx, inp, rec, lay, k, t, q0, q1, v0, v1, r)
        rec[r + R_T] = t  # last: a row with its time is a whole row
        ctx[ROWS] = k + 1.0
    return fr0, fr1, ctx[C_X], ctx[C_Y]
