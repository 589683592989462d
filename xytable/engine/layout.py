"""The words of a run's context, the driver's input columns and the record's columns, declared once.

A run's context is one float64 array (a list of floats on the Python engine):

* the header (:data:`HEADER`): run constants and the loop's state;
* one block per axis: the servo's words (:data:`~xytable.control.servo.SERVO_WORDS`),
  the axis' own words (:data:`AXIS`), its signal block
  (:data:`~xytable.core.signals.SIGNALS`), then its friction law's parameters
  and state and its compensator's parameters and state, whose sizes the laws
  declare.

The offsets of an axis' blocks are run-specific; :mod:`.context` writes them
into the axis words ``fp``, ``fs``, ``cp``, ``cs`` and the engines hand them
to the step as one :class:`RunLayout` (:func:`run_offsets`).  Nothing here is
counted by hand: every offset is a position in one of these declarations.
"""

from __future__ import annotations

from typing import NamedTuple

from xytable.control.estimator import EstimatorConstants
from xytable.control.servo import SERVO_WORDS, Converters, Gains, servo_constants
from xytable.core.law import Block, Words
from xytable.core.signals import SIGNALS, U_C_PREV, U_PREV, U_R_PREV

MAGIC = 0x7879_7461_626C_6532  # "xytable2": marks a userdata that holds a context address
USERDATA_WORDS = 2  # mjData.userdata: MAGIC, then the context's address

HEADER = Block(
    "size", "n_steps", "n_samples", "substeps", "t_step", "inv_dt", "travel", "gear", "t_lim", "servo", "max_sat",
    "inp_addr", "rec_addr", "axis_x", "axis_y", "all_signals",
    # the compliant table (xytable.engine.step_compliant): which plant, which feedback, the motor side's record,
    # and the carriages' positions at a sample for a closed loop's linear scales
    "plant", "feedback", "drive_rec_addr", "scale_x", "scale_y", "fm_x", "fm_y", "fd_x", "fd_y",
    # state
    "call_step", "call_sub", "cmd_step", "c_x", "c_y", "f_x", "f_y", "fr_x", "fr_y",
    "saturated", "status", "status_at", "status_q_x", "status_q_y", "rows",
    # the limit-cycle watch: moving averages of "saturated" and of "flipped from one limit to the other",
    # and each axis' last limit (+1, -1, or 0 when not saturated)
    "sat_avg", "flip_avg", "last_lim_x", "last_lim_y",
    # the compiled engine's law tables (addresses of int64 arrays of entry points; 0 on the Python engine)
    "friction_table", "compensator_table",
    # a law kernel that raised (or a friction law's non-finite output): which kind, its id and words, the
    # physics step, and the call's arguments, so that the error can name the law and replay the call
    "fault", "fault_id", "fault_p", "fault_s", "fault_step", ("fault_args", 5),
)  # fmt: skip
(
    SIZE, N_STEPS, N_SAMPLES, SUBSTEPS, T_STEP, INV_DT, TRAVEL, GEAR, T_LIM, SERVO, MAX_SAT,
    INP_ADDR, REC_ADDR, AXIS_X, AXIS_Y, ALL_SIGNALS,
    PLANT, FEEDBACK, DRIVE_REC_ADDR, SCALE_X, SCALE_Y, FM_X, FM_Y, FD_X, FD_Y,
    CALL_STEP, CALL_SUB, CMD_STEP, C_X, C_Y, F_X, F_Y, FR_X, FR_Y,
    SATURATED, STATUS, STATUS_AT, STATUS_Q_X, STATUS_Q_Y, ROWS,
    SAT_AVG, FLIP_AVG, LAST_LIM_X, LAST_LIM_Y,
    FRICTION_TABLE, COMPENSATOR_TABLE,
    FAULT, FAULT_ID, FAULT_P, FAULT_S, FAULT_STEP, FAULT_ARGS,
) = HEADER  # fmt: skip
STATUS_TRAVEL, STATUS_SATURATED, STATUS_COMPENSATOR, STATUS_LIMIT_CYCLE = 1.0, 2.0, 3.0, 4.0  # 0: the run is fine
PLANT_RIGID, PLANT_COMPLIANT = 0.0, 1.0
FEEDBACK_MOTOR, FEEDBACK_SCALE = 0.0, 1.0  # where the position loop reads: semi-closed (and rigid), closed
STATUS_LAW = 5.0  # a law's kernel raised, or a friction law's output was not finite: FAULT says which
FAULT_FRICTION_RAISED, FAULT_COMPENSATOR_RAISED, FAULT_FRICTION_NONFINITE = 1.0, 2.0, 3.0
FAULT_UNSERVED = 4.0  # the compiled step met a context without its law tables: xytable's own bug
# A limit cycle of saturation: over about WATCH_SAMPLES (0.1 s) the amplifier is saturated on more than
# LIMIT_CYCLE_SAT of the samples and jumps from one limit to the other more than LIMIT_CYCLE_FLIPS_PER_S
# times a second.  A stable loop saturates in one direction for tens of ms after a step, and never flips.
WATCH_SAMPLES = 400.0
LIMIT_CYCLE_SAT = 0.25
LIMIT_CYCLE_FLIPS_PER_S = 50.0

# After the servo's words: the axis' mass and where its law blocks start;
# then its signal block.  The command held for the next sample and its parts
# live in the signal block's u_prev, u_r_prev and u_c_prev words: written
# after the compensator has read them, they are the previous sample's when
# it reads them next.
# ``vary``: where the axis' friction variation block starts (0: none); ``fz``: the friction state word
# the record keeps (-1: the law has none); ``action``: a force (N) added to the compensator's output, set
# between samples by a step-wise caller (xytable.Simulation), 0 in a whole run.
# On the compliant table ``mass_kg`` is the carriage's, ``motor_kg`` the rotor's in screw units, ``fpm``/``fsm``
# the motor side's friction law blocks, and the screw's stiffness (N/m), damping (N.s/m) and dead band (m).
AXIS = Block(
    "mass_kg", "fp", "fs", "cp", "cs", "vary", "fz", "action",
    "motor_kg", "fpm", "fsm", "screw_k", "screw_c", "screw_lo", "screw_hi",
)  # fmt: skip
_A = len(SERVO_WORDS)
MASS, FP, FS, CP, CS, VARY, FZ, ACTION, MOTOR_KG, FPM, FSM, SCREW_K, SCREW_C, SCREW_LO, SCREW_HI = (
    _A + i for i in AXIS
)
SIG = _A + len(AXIS)  # the signal block
HELD, U_R, U_C = SIG + U_PREV, SIG + U_R_PREV, SIG + U_C_PREV
AXIS_FIXED = SIG + len(SIGNALS)  # words before the law blocks

# The driver's input, per sample: the reference (or an open-loop force profile in the first two columns).
INPUTS = Block("x_ref", "y_ref", "x_ref_vel", "y_ref_vel", "x_ref_acc", "y_ref_acc")
IN_X, IN_Y, IN_VX, IN_VY, IN_AX, IN_AY = INPUTS
IN_WIDTH = len(INPUTS)

# One recorded row per sample: t, then X and Y of each field.
ROW_FIELDS = ("pos", "vel", "pos_meas", "vel_meas", "vel_est", "u_r", "u_c", "force", "friction", "friction_state")
ROW = Block("t", *(f"{axis}_{f}" for f in ROW_FIELDS for axis in "xy"))
(
    R_T, R_POS_X, R_POS_Y, R_VEL_X, R_VEL_Y, R_XM_X, R_XM_Y, R_VM_X, R_VM_Y, R_VE_X, R_VE_Y,
    R_UR_X, R_UR_Y, R_UC_X, R_UC_Y, R_F_X, R_F_Y, R_FR_X, R_FR_Y, R_FZ_X, R_FZ_Y,
) = ROW  # fmt: skip
ROW_WIDTH = len(ROW)
# The compliant table's second record, per sample: the motor side and the screw's force (on the carriage).
DRIVE_FIELDS = ("motor_pos", "motor_vel", "motor_friction", "screw_force")
DRIVE_ROW = Block(*(f"{axis}_{f}" for f in DRIVE_FIELDS for axis in "xy"))
D_MPOS_X, D_MPOS_Y, D_MVEL_X, D_MVEL_Y, D_MFR_X, D_MFR_Y, D_SCREW_X, D_SCREW_Y = DRIVE_ROW
DRIVE_WIDTH = len(DRIVE_ROW)


class AxisLayout(NamedTuple):
    """One axis' constants, read once per run: where its blocks start, and its servo's constants."""

    block: int  # the axis block
    friction_params: int
    friction_state: int
    compensator_params: int
    compensator_state: int
    variation: int  # the variation block, 0: none
    state_word: int  # the friction state word the record keeps, -1: none
    motor_friction_params: int  # the compliant table's motor-side law, 0: none
    motor_friction_state: int
    gains: Gains
    converters: Converters
    estimator: EstimatorConstants


class RunLayout(NamedTuple):
    """The run's constants, handed to the step (numba compiles NamedTuples as tuples: names at no cost)."""

    x: AxisLayout
    y: AxisLayout
    substeps: int  # physics steps per sample
    n_steps: int  # physics steps in all


def axis_layout(ctx: Words, a: int) -> AxisLayout:
    gains, converters, estimator = servo_constants(ctx, a)
    return AxisLayout(
        a,
        int(ctx[a + FP]),
        int(ctx[a + FS]),
        int(ctx[a + CP]),
        int(ctx[a + CS]),
        int(ctx[a + VARY]),
        int(ctx[a + FZ]),
        int(ctx[a + FPM]),
        int(ctx[a + FSM]),
        gains,
        converters,
        estimator,
    )


def run_offsets(ctx: Words) -> RunLayout:
    """The run's constants, read once."""
    return RunLayout(
        axis_layout(ctx, int(ctx[AXIS_X])), axis_layout(ctx, int(ctx[AXIS_Y])), int(ctx[SUBSTEPS]), int(ctx[N_STEPS])
    )
