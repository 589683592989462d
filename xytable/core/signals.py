"""What a compensator may read, per axis and control sample: one word each in its signal block.

A compensator kernel reads ``ctx[sig + V_MEAS]`` and so on.  The measured
values are those of the current sample; the commands are those of the
previous sample (the one being applied now).
"""

from __future__ import annotations

SIGNALS = (
    "x_meas",  # measured position, m
    "v_meas",  # the velocity the loop reads, m/s: the converter's, or its estimator's where the run has one
    "x_ref",  # reference position, m
    "v_ref",  # reference velocity, m/s
    "a_ref",  # reference acceleration, m/s^2
    "u_prev",  # the command u of the previous sample (after the amplifier limit), N
    "u_r_prev",  # the feedback part u_r of the previous sample, N
    "u_c_prev",  # the compensator's own output of the previous sample, N
    "t_s",  # time of this sample, s
    "k",  # sample index
    "v_raw",  # the velocity converter's own reading, m/s (v_meas itself without an estimator)
)
X_MEAS, V_MEAS, X_REF, V_REF, A_REF, U_PREV, U_R_PREV, U_C_PREV, T_S, K, V_RAW = range(len(SIGNALS))
# What the step writes at every sample whatever the laws declare; the reference and time words are
# written only for runs whose compensators declare that they read them.
ALWAYS_WRITTEN = ("x_meas", "v_meas", "v_raw", "u_prev", "u_r_prev", "u_c_prev")
