"""The compliant table's step: the rigid step's command and servo sample on two bodies per axis.

Each axis is a rotor (in screw units) and a carriage on the screw's spring
(:mod:`xytable.physics.screw`).  MuJoCo applies the spring from the
tendon; this step applies the screw's damper and the friction on each side:
the motor side's law at the rotor's velocity, the guideway's at the
carriage's.  Each law is handed the other forces on its own body (Karnopp's
stick needs them): the motor's and the screw's on the rotor, the screw's on
the carriage.  The servo reads the rotor's velocity, and the rotor's
position (semi-closed loop) or the carriage's linear scale (closed loop);
the record is the carriage's, the second record (``drive``) the rotor's.

A call repeated with the same ``(i, sub)`` returns what the first did, as
:func:`xytable.engine.step.step` does.
"""

from __future__ import annotations

import math
from typing import Any

from xytable.core.law import Words
from xytable.engine.layout import (
    C_X,
    C_Y,
    CALL_STEP,
    CALL_SUB,
    D_MFR_X,
    D_MFR_Y,
    D_MPOS_X,
    D_MPOS_Y,
    D_MVEL_X,
    D_MVEL_Y,
    D_SCREW_X,
    D_SCREW_Y,
    DRIVE_WIDTH,
    FAULT_FRICTION_NONFINITE,
    FD_X,
    FD_Y,
    FM_X,
    FM_Y,
    FR_X,
    FR_Y,
    MASS,
    MOTOR_KG,
    R_F_X,
    R_F_Y,
    R_FR_X,
    R_FR_Y,
    R_FZ_X,
    R_FZ_Y,
    R_POS_X,
    R_POS_Y,
    R_T,
    R_VEL_X,
    R_VEL_Y,
    ROW_WIDTH,
    ROWS,
    SCALE_X,
    SCALE_Y,
    SCREW_C,
    SCREW_HI,
    SCREW_K,
    SCREW_LO,
    SERVO,
    STATUS,
    STATUS_AT,
    STATUS_Q_X,
    STATUS_Q_Y,
    STATUS_TRAVEL,
    T_STEP,
    TRAVEL,
)
from xytable.engine.step import fault, held_command
from xytable.physics.screw import damper, spring
from xytable.physics.variation import vary_levels

INF = math.inf
NAN = math.nan
friction_x: Any = None  # the guideways' laws, bound by each engine
friction_y: Any = None
friction_mx: Any = None  # the motor sides' laws
friction_my: Any = None
servo_sample: Any = None  # xytable.engine.step.servo_sample, bound with its placeholders


def screw_forces(ctx: Words, a: int, qm: float, qc: float, vm: float, vc: float) -> tuple[float, float]:
    """The screw's spring (as MuJoCo's tendon computes it) and damper on axis block ``a`` (N, + lengthens)."""
    stretch, rate = qm + -1.0 * qc, vm + -1.0 * vc  # the tendon's length: coefficients (1, -1) times positions
    lo, hi = ctx[a + SCREW_LO], ctx[a + SCREW_HI]
    s = spring(stretch, ctx[a + SCREW_K], lo, hi)
    return s, damper(stretch, rate, s, ctx[a + SCREW_C], lo, hi)


def sample_compliant(
    ctx: Words, inp: Words, rec: Words, drec: Words, lay: Any, i: int, state: Any, forces: Any
) -> None:
    """At a sample's step: the travel check, both records, the servo on the rotors (or the scales)."""
    qm0, qc0, vm0, vc0, qm1, qc1, vm1, vc1 = state
    f0, f1, fr0, fr1, fm0, fm1, sc0, sc1 = forces
    k = i // lay.substeps
    t = i * ctx[T_STEP]
    travel = ctx[TRAVEL]
    if not (-travel <= qc0 <= travel and -travel <= qc1 <= travel and -INF < vc0 + vc1 + vm0 + vm1 < INF):
        ctx[STATUS], ctx[STATUS_AT], ctx[STATUS_Q_X], ctx[STATUS_Q_Y] = STATUS_TRAVEL, t, qc0, qc1
        return
    r, d = k * ROW_WIDTH, k * DRIVE_WIDTH
    rec[r + R_POS_X], rec[r + R_POS_Y], rec[r + R_VEL_X], rec[r + R_VEL_Y] = qc0, qc1, vc0, vc1
    rec[r + R_F_X], rec[r + R_F_Y], rec[r + R_FR_X], rec[r + R_FR_Y] = f0, f1, fr0, fr1
    zx, zy = lay.x.state_word, lay.y.state_word
    rec[r + R_FZ_X] = ctx[zx] if zx >= 0 else NAN
    rec[r + R_FZ_Y] = ctx[zy] if zy >= 0 else NAN
    drec[d + D_MPOS_X], drec[d + D_MPOS_Y], drec[d + D_MVEL_X], drec[d + D_MVEL_Y] = qm0, qm1, vm0, vm1
    drec[d + D_MFR_X], drec[d + D_MFR_Y], drec[d + D_SCREW_X], drec[d + D_SCREW_Y] = fm0, fm1, sc0, sc1
    if ctx[SERVO] != 0.0:
        ctx[SCALE_X], ctx[SCALE_Y] = qc0, qc1
        servo_sample(ctx, inp, rec, lay, k, t, qm0, qm1, vm0, vm1, r)
    rec[r + R_T] = t  # last: a row with its time is a whole row
    ctx[ROWS] = k + 1.0


def step_compliant(
    ctx: Words, inp: Words, rec: Words, drec: Words, lay: Any, i: int, sub: int, state: Any, dt: float
) -> tuple[float, float, float, float, float, float]:
    """Physics step ``i`` from ``state`` = (rotor, carriage, rotor rate, carriage rate) of X, then of Y (m,
    m/s).  Returns the forces (N) this step adds to the rotor and carriage of X, then of Y (the damper and the
    friction, to ``qfrc_passive``), and the motor torques (N.m) for ``ctrl``."""
    if ctx[STATUS] != 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    qm0, qc0, vm0, vc0, qm1, qc1, vm1, vc1 = state
    x, y = lay.x, lay.y
    ax, ay = x.block, y.block
    if not (i == ctx[CALL_STEP] and sub == ctx[CALL_SUB]):  # a repeated call (mj_forward) returns the first's
        ctx[CALL_STEP], ctx[CALL_SUB] = i, sub
        s0, d0 = screw_forces(ctx, ax, qm0, qc0, vm0, vc0)
        s1, d1 = screw_forces(ctx, ay, qm1, qc1, vm1, vc1)
        f0, f1 = held_command(ctx, inp, lay, i)
        if x.variation != 0:  # drift or ripple: the guideways' levels this step
            vary_levels(ctx, x.variation, x.friction_params, i * ctx[T_STEP], qc0)
        if y.variation != 0:
            vary_levels(ctx, y.variation, y.friction_params, i * ctx[T_STEP], qc1)
        fr0 = friction_x(ctx, x.friction_params, x.friction_state, vc0, -s0 - d0, qc0, ctx[ax + MASS], dt)
        fr1 = friction_y(ctx, y.friction_params, y.friction_state, vc1, -s1 - d1, qc1, ctx[ay + MASS], dt)
        fm0 = friction_mx(
            ctx, x.motor_friction_params, x.motor_friction_state, vm0, f0 + s0 + d0, qm0, ctx[ax + MOTOR_KG], dt
        )
        fm1 = friction_my(
            ctx, y.motor_friction_params, y.motor_friction_state, vm1, f1 + s1 + d1, qm1, ctx[ay + MOTOR_KG], dt
        )
        g0, g1, m0, m1 = -s0 - d0, -s1 - d1, f0 + s0 + d0, f1 + s1 + d1  # each side's other forces
        if not (-INF < fr0 + fr1 + fm0 + fm1 < INF):  # NaN fails too: the first law whose inputs were finite
            if not (-INF < fr0 < INF) and -INF < vc0 + g0 + qc0 < INF:
                fault(ctx, FAULT_FRICTION_NONFINITE, x.friction_params, x.friction_state, vc0, g0, qc0, fr0, dt)
            elif not (-INF < fr1 < INF) and -INF < vc1 + g1 + qc1 < INF:
                fault(ctx, FAULT_FRICTION_NONFINITE, y.friction_params, y.friction_state, vc1, g1, qc1, fr1, dt)
            elif not (-INF < fm0 < INF) and -INF < vm0 + m0 + qm0 < INF:
                fault(ctx, FAULT_FRICTION_NONFINITE, x.motor_friction_params, x.motor_friction_state, vm0, m0, qm0,
                      fm0, dt)  # fmt: skip
            elif not (-INF < fm1 < INF) and -INF < vm1 + m1 + qm1 < INF:
                fault(ctx, FAULT_FRICTION_NONFINITE, y.motor_friction_params, y.motor_friction_state, vm1, m1, qm1,
                      fm1, dt)  # fmt: skip
        if ctx[STATUS] != 0.0:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        ctx[FR_X], ctx[FR_Y], ctx[FM_X], ctx[FM_Y], ctx[FD_X], ctx[FD_Y] = fr0, fr1, fm0, fm1, d0, d1
        k = i // lay.substeps
        if sub == 0 and i < lay.n_steps and k * lay.substeps == i:
            forces = (f0, f1, fr0, fr1, fm0, fm1, g0, g1)
            sample_compliant(ctx, inp, rec, drec, lay, i, state, forces)
            if ctx[STATUS] != 0.0:
                return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    fr0, fr1, fm0, fm1, d0, d1 = ctx[FR_X], ctx[FR_Y], ctx[FM_X], ctx[FM_Y], ctx[FD_X], ctx[FD_Y]
    return d0 - fm0, -d0 - fr0, d1 - fm1, -d1 - fr1, ctx[C_X], ctx[C_Y]
