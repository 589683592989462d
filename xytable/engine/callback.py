"""The compiled engine's ``mjcb_control``: numba compiles this, never Python.

:mod:`.compiled` binds its globals: numba's pointer helpers, this process's
struct offsets, and :func:`xytable.engine.step.step` compiled with its law
placeholders bound to the dispatchers.  The placeholders here only name what
it uses.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.engine.layout import (
    DRIVE_REC_ADDR,
    DRIVE_WIDTH,
    IN_WIDTH,
    INP_ADDR,
    INV_DT,
    MAGIC,
    N_SAMPLES,
    PLANT,
    REC_ADDR,
    ROW_WIDTH,
    SIZE,
    T_STEP,
)

carray: Any = None
as_f64: Any = None
as_i64: Any = None
step: Any = None
step_compliant: Any = None
run_offsets: Any = None
NUSERDATA_W = USERDATA_W = TIME_W = QPOS_W = QVEL_W = CTRL_W = QFRC_W = D_WORDS = USERDATA_WORDS = 0


def control(m_ptr: Any, d_ptr: Any) -> None:
    """Find this MjData's context through its userdata, or leave the MjData alone."""
    mw = carray(m_ptr, (NUSERDATA_W + 1,), np.int64)
    if mw[NUSERDATA_W] < USERDATA_WORDS:
        return
    dw = carray(d_ptr, (D_WORDS,), np.int64)
    ud = carray(as_i64(dw[USERDATA_W]), (2,), np.int64)
    if ud[0] != MAGIC:
        return
    ctx = carray(as_f64(ud[1]), (1,))
    ctx = carray(as_f64(ud[1]), (int(ctx[SIZE]),))
    n = int(ctx[N_SAMPLES])
    inp = carray(as_f64(int(ctx[INP_ADDR])), (n * IN_WIDTH,))
    rec = carray(as_f64(int(ctx[REC_ADDR])), (n * ROW_WIDTH,))
    df = carray(d_ptr, (D_WORDS,), np.float64)
    if ctx[PLANT] != 0.0:
        compliant(ctx, inp, rec, dw, int(df[TIME_W] * ctx[INV_DT] + 0.5))
        return
    qpos = carray(as_f64(dw[QPOS_W]), (2,))
    qvel = carray(as_f64(dw[QVEL_W]), (2,))
    i = int(df[TIME_W] * ctx[INV_DT] + 0.5)
    fr0, fr1, c0, c1 = step(ctx, inp, rec, run_offsets(ctx), i, 0, qpos[0], qpos[1], qvel[0], qvel[1], ctx[T_STEP])
    ctrl = carray(as_f64(dw[CTRL_W]), (2,))
    qfrc = carray(as_f64(dw[QFRC_W]), (2,))
    qfrc[0] -= fr0
    qfrc[1] -= fr1
    ctrl[0] = c0
    ctrl[1] = c1


def compliant(ctx: Any, inp: Any, rec: Any, dw: Any, i: int) -> None:
    """The compliant table's four bodies: the rotor and carriage of X, then of Y."""
    drec = carray(as_f64(int(ctx[DRIVE_REC_ADDR])), (int(ctx[N_SAMPLES]) * DRIVE_WIDTH,))
    qpos = carray(as_f64(dw[QPOS_W]), (4,))
    qvel = carray(as_f64(dw[QVEL_W]), (4,))
    s = (qpos[0], qpos[1], qvel[0], qvel[1], qpos[2], qpos[3], qvel[2], qvel[3])
    p0, p1, p2, p3, c0, c1 = step_compliant(ctx, inp, rec, drec, run_offsets(ctx), i, 0, s, ctx[T_STEP])
    ctrl = carray(as_f64(dw[CTRL_W]), (2,))
    qfrc = carray(as_f64(dw[QFRC_W]), (4,))
    qfrc[0] += p0
    qfrc[1] += p1
    qfrc[2] += p2
    qfrc[3] += p3
    ctrl[0] = c0
    ctrl[1] = c1
