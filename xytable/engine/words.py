"""What the layers above the engine read and write of a run, by name: no caller indexes the context itself.

The step-wise API and the Gymnasium environments need a few things of a
running context (the command held for the next sample, the agent's force,
how many samples are done, whether the run stopped) and of its record and
input (an axis pair of columns).  They ask for them here by name, so the
context's layout (:mod:`.layout`) stays the engine's own.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.engine import layout as L

# Per-axis words a caller may read or write: "held", the force command (N) held for the next sample; "action",
# a force (N) added to the compensator's output, written between samples by a step-wise caller.
_AXIS_WORDS = {"held": L.HELD, "action": L.ACTION}
# The record's columns by field: X then Y (t alone); the same names as a trace's arrays without units.
_RECORD = {
    "t": (L.R_T, 1),
    "pos": (L.R_POS_X, 2),
    "vel": (L.R_VEL_X, 2),
    "pos_meas": (L.R_XM_X, 2),
    "vel_meas": (L.R_VM_X, 2),
    "vel_est": (L.R_VE_X, 2),
    "friction": (L.R_FR_X, 2),
    "meas": (L.R_XM_X, 4),
}
# The input's columns: the reference's position, velocity and acceleration, X then Y; "ref_state", x, y, vx, vy
_INPUT = {"ref": (L.IN_X, 2), "ref_vel": (L.IN_VX, 2), "ref_acc": (L.IN_AX, 2), "ref_state": (L.IN_X, 4)}
RECORD_WIDTH = L.ROW_WIDTH  # floats per recorded sample
# The compliant table's second record (the motor side), by field, X then Y: a drive trace's names without units.
_DRIVE = {"motor_pos": (L.D_MPOS_X, 2), "motor_vel": (L.D_MVEL_X, 2)}
DRIVE_WIDTH = L.DRIVE_WIDTH  # floats per sample of the drive record


def axis_words(ctx: Any, name: str) -> tuple[int, int]:
    """The context words of ``name`` ("held" or "action") on X and on Y."""
    word = _AXIS_WORDS[name]
    return int(ctx[L.AXIS_X]) + word, int(ctx[L.AXIS_Y]) + word


def record_columns(field: str) -> slice:
    """The record's columns of ``field`` (X and Y; "t" alone; "meas": x_m, y_m, vx_m, vy_m)."""
    start, n = _RECORD[field]
    return slice(start, start + n)


def drive_columns(field: str) -> slice:
    """The compliant table's drive record's columns of ``field`` (X and Y): "motor_pos", "motor_vel"."""
    start, n = _DRIVE[field]
    return slice(start, start + n)


def input_columns(field: str) -> slice:
    """The input's columns of ``field`` ("ref", "ref_vel", "ref_acc"; "ref_state": x, y, vx, vy)."""
    start, n = _INPUT[field]
    return slice(start, start + n)


def input_column(field: str, axis: int) -> int:
    """One axis' column of ``field`` in the input."""
    return _INPUT[field][0] + axis


def samples_done(ctxs: np.ndarray) -> np.ndarray:
    """Samples recorded so far, per context (a batch's contexts are rows)."""
    return ctxs[..., L.ROWS].astype(np.intp)


def stopped(ctxs: np.ndarray) -> np.ndarray:
    """Whether each run stopped (diverged, or a law failed): its status word is set."""
    return ctxs[..., L.STATUS] != 0.0


def run_layout(ctx: Any) -> Any:
    """The run's constants as the compiled batch takes them."""
    return L.run_offsets(ctx)
