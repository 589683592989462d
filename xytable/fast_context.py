"""The compiled engine's context: everything one run needs, in one float64 array.

Constants (the run, the friction law, each axis' gains, converters and
compensator), the loop's state, the driver's input (the reference or the
force profile, two columns of n_samples) and the record (n_samples rows of
:data:`~xytable.loop.ROW_WIDTH`).  The word offsets below are compile-time
constants of :mod:`xytable.fast_code`.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any, NamedTuple

import numpy as np

from xytable.compensator import N_HIDDEN, N_INPUTS, ModelCompensator, NNCompensator, mlp_5_5_1
from xytable.controller import NoCompensator
from xytable.loop import ROW_WIDTH, ServoDriver, StepLoop
from xytable.params import FrictionParams

MAGIC = 0x7879_7461_626C_6531  # "xytable1": marks a userdata that holds a context address


class FastUnavailable(RuntimeError):
    """The compiled engine cannot run here (numba missing, or a run it does not support)."""


# The friction parameters as the kernels see them inside compiled code: same names, same order.
FrictionLaw = NamedTuple("FrictionLaw", [(f.name, float) for f in fields(FrictionParams)])  # type: ignore[misc]
_N_FRICTION = len(FrictionLaw._fields)
assert _N_FRICTION == 9, "fast_code.friction_law spells out nine fields"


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
# per axis: gains (5), sensors (5), compensator kind, its friction law, the network, its input window and
# output, and the PI integral
A_GAINS, A_SENSORS, A_KIND = 0, 5, 10
A_LAW = 11
A_W1 = A_LAW + _N_FRICTION
A_B1, A_W2, A_B2 = A_W1 + N_HIDDEN * N_INPUTS, A_W1 + N_HIDDEN * N_INPUTS + N_HIDDEN, A_W1 + N_HIDDEN * (N_INPUTS + 2)
A_HIST = A_B2 + 1
A_OUT = A_HIST + N_INPUTS  # the network's output for the window in A_HIST
A_INTEGRAL = A_OUT + 1  # the integral of the velocity error, m
A_SIZE = A_INTEGRAL + 1
AXIS0, AXIS1 = _L.take(A_SIZE), _L.take(A_SIZE)
# state
CMD_STEP, C0, C1, F0, F1, HELD0, HELD1, OBSERVED, SATURATED = (_L.take() for _ in range(9))
STATUS, STATUS_AT, STATUS_Q0, STATUS_Q1 = (_L.take() for _ in range(4))  # STATUS: 0 ok, 1 travel, 2 saturation
HEADER = _L.size  # then: the driver's input (ref or force), 2 columns of n_samples; then the rows
KIND_NONE, KIND_MODEL, KIND_NN = 0.0, 1.0, 2.0  # A_KIND: which compensator


def pack(loop: StepLoop) -> np.ndarray:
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
        ctx[base + A_KIND] = KIND_NONE
    elif type(comp) is ModelCompensator:
        ctx[base + A_KIND] = KIND_MODEL
        ctx[base + A_LAW : base + A_LAW + _N_FRICTION] = [getattr(comp.friction, f) for f in FrictionLaw._fields]
    elif type(comp) is NNCompensator:
        ctx[base + A_KIND] = KIND_NN
        ctx[base + A_W1 : base + A_B1] = np.ravel(comp.w1)
        ctx[base + A_B1 : base + A_W2] = comp.b1
        ctx[base + A_W2 : base + A_B2] = comp.w2
        ctx[base + A_B2] = comp.b2
        ctx[base + A_OUT] = mlp_5_5_1(*[0.0] * N_INPUTS, comp.w1, comp.b1, comp.w2, comp.b2)  # at rest
    else:
        raise FastUnavailable(
            f"the compiled engine runs the built-in compensators only, not {type(comp).__name__}; use engine='python'"
        )
