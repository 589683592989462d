"""A run's context, input and record, packed from the laws' declarations.

:class:`Setup` is what both engines execute: the context (:mod:`.layout`),
the driver's input columns, the record they fill, and the axes' laws, whose
kernels the step's placeholders stand for.  Each law block is preceded by one word, its
kernel's id (:func:`~xytable.core.kernel_ids.kernel_id`), by which each
engine finds the law's kernel (the compiled one, in its law table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.control.servo import SERVO_WORDS, servo_words
from xytable.core.kernel_ids import COMPENSATOR, FRICTION, kernel_id
from xytable.core.law import CompensatorLaw, FrictionLaw
from xytable.core.signals import ALWAYS_WRITTEN
from xytable.core.validate import InputError
from xytable.engine import layout as L
from xytable.physics.params import ControllerParams
from xytable.physics.variation import Variation


class EngineUnavailable(InputError, RuntimeError):
    """The chosen engine cannot run here (numba missing, or a run it does not support)."""


@dataclass(frozen=True)
class AxisSetup:
    """One axis of a run: its mass as the plant sees it, its friction law, and its servo (None: open loop)."""

    mass_kg: float
    friction: FrictionLaw
    controller: ControllerParams | None = None
    servo_mass_kg: float = 0.0  # M in M*Kv: the controller's idea of the axis inertia
    force_limit_n: float = 0.0
    compensator: CompensatorLaw | None = None
    variation: Variation | None = None  # drift and ripple during the run (fixed factors are in ``friction``)
    drive: DriveSetup | None = None  # the compliant table's motor side and screw; None: the rigid table


@dataclass(frozen=True)
class DriveSetup:
    """One axis' compliant drive: the rotor in screw units, its friction law, and the screw's spring and damper
    (``mass_kg`` of the :class:`AxisSetup` is then the carriage's, ``friction`` the guideway's)."""

    motor_kg: float
    motor_friction: FrictionLaw
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    lo_m: float
    hi_m: float


@dataclass
class Setup:
    """Everything one run needs, as arrays; ``rec`` is NaN where a sample has not been reached."""

    ctx: np.ndarray
    inp: np.ndarray  # (n_samples, IN_WIDTH)
    rec: np.ndarray  # (n_samples, ROW_WIDTH); rows past ctx[ROWS] are NaN once the run has finished
    axes: tuple[AxisSetup, AxisSetup]
    timestep_s: float
    substeps: int
    mark_unreached: bool = True  # a streamed run's files are removed on failure instead: no pages touched
    drive_rec: np.ndarray | None = None  # (n_samples, DRIVE_WIDTH) on the compliant table: the motor side

    @property
    def compliant(self) -> bool:
        return self.ctx[L.PLANT] == L.PLANT_COMPLIANT

    @property
    def n_samples(self) -> int:
        return len(self.inp)

    @property
    def n_steps(self) -> int:
        return self.n_samples * self.substeps

    @property
    def servo(self) -> bool:
        return self.ctx[L.SERVO] != 0.0

    def python_kernels(self) -> tuple[Any, Any, Any, Any]:
        """Friction X, Y and compensator X, Y as the Python engine runs them (each law's Python bindings)."""
        fx, fy = (a.friction.python_kernel() for a in self.axes)
        cx, cy = (a.compensator.python_kernel() if a.compensator is not None else None for a in self.axes)
        return fx, fy, cx, cy

    def motor_kernels(self) -> tuple[Any, Any]:
        """The motor side's friction X, Y as the Python engine runs them (None on the rigid table)."""
        mx, my = (a.drive.motor_friction.python_kernel() if a.drive is not None else None for a in self.axes)
        return mx, my

    def law_kernels(self) -> list[tuple[str, Any]]:
        """(kind, kernel) for each kernel the run calls through the law table: its laws', a sum's parts too."""
        out: list[tuple[str, Any]] = []
        for axis in self.axes:
            out += [(FRICTION, fn) for fn in axis.friction.kernels()]
            if axis.drive is not None:
                out += [(FRICTION, fn) for fn in axis.drive.motor_friction.kernels()]
            if axis.compensator is not None:
                out += [(COMPENSATOR, fn) for fn in axis.compensator.kernels()]
        return out

    def compensator_state(self, axis: int) -> np.ndarray:
        """A copy of axis ``axis``'s compensator state words as the run left them (a learnt law's weights)."""
        law = self.axes[axis].compensator
        if law is None:
            return np.empty(0)
        a = int(self.ctx[(L.AXIS_X, L.AXIS_Y)[axis]])
        start = int(self.ctx[a + L.CS])
        return self.ctx[start : start + len(law.state_words())].copy()

    def finish(self) -> None:
        """Mark the rows the run did not complete (it stopped early, or failed) as NaN."""
        if self.mark_unreached:
            self.rec[int(self.ctx[L.ROWS]) :] = np.nan
            if self.drive_rec is not None:
                self.drive_rec[int(self.ctx[L.ROWS]) :] = np.nan


def _law_block(kind: str, law: Any) -> tuple[list[float], list[float]]:
    if law is None:
        return [], []
    return [float(kernel_id(kind, law.kernel)), *law.param_words()], law.state_words()


def _axis_words(axis: AxisSetup, at: int, screw_lead_m: float, substeps: int) -> list[float]:
    """The axis block starting at context word ``at``."""
    if axis.controller is not None:
        servo = servo_words(
            axis.controller,
            mass_kg=axis.servo_mass_kg,
            force_limit_n=axis.force_limit_n,
            screw_lead_m=screw_lead_m,
            substeps=substeps,
        )
    else:
        servo = [0.0] * len(SERVO_WORDS)
    fp, fs = _law_block(FRICTION, axis.friction)
    cp, cs = _law_block(COMPENSATOR, axis.compensator)
    vary = axis.variation.words(axis.friction) if axis.variation is not None else []
    d = axis.drive
    fpm, fsm = _law_block(FRICTION, d.motor_friction if d is not None else None)
    fixed = L.AXIS_FIXED
    starts = np.cumsum([at + fixed, len(fp), len(fs), len(cp), len(cs), len(vary), len(fpm)])
    own = [
        axis.mass_kg,
        starts[0] + 1,
        starts[1],
        starts[2] + 1,
        starts[3],
        starts[4] if vary else 0,
        starts[1] if fs else -1,
        0.0,
        *(
            (d.motor_kg, starts[5] + 1, starts[6], d.stiffness_n_per_m, d.damping_n_s_per_m, d.lo_m, d.hi_m)
            if d is not None
            else (0.0,) * 7
        ),
    ]
    signals = [0.0] * (fixed - len(servo) - len(own))
    return [*servo, *own, *signals, *fp, *fs, *cp, *cs, *vary, *fpm, *fsm]


def check_breakaway(law: FrictionLaw, force_limit_n: float, *, worst: float = 1.0, axis: str = "") -> None:
    """A friction level at or above the amplifier's limit would hold the axis for ever: the input's fault.
    ``worst`` is the largest factor drift and ripple put on the levels during the run."""
    for name in law.levels:
        value = getattr(law.params, name) * worst
        if value >= force_limit_n:
            on = f" on {axis}" if axis else ""
            why = f", at its largest with drift and ripple (x{worst:.3g})" if worst != 1.0 else ""
            raise InputError(
                f"friction law {law.name!r}{on}: {name} = {value:g} N{why} is at or above the amplifier's "
                f"{force_limit_n:.4g} N limit, so the axis could never break away"
            )


def pack(
    *,
    axes: tuple[AxisSetup, AxisSetup],
    inputs: np.ndarray,
    timestep_s: float,
    substeps: int,
    travel_m: float,
    gear_rad_per_m: float,
    torque_limit_n_m: float,
    max_saturated_samples: int = 2000,
    record: np.ndarray | None = None,
    feedback: float = L.FEEDBACK_MOTOR,
    drive_record: np.ndarray | None = None,
) -> Setup:
    """The run's arrays: ``inputs`` (n, IN_WIDTH) is the reference, or (n, 2) forces for an open-loop run;
    ``record`` and, on the compliant table, ``drive_record`` the caller's own records (a batch's rows)."""
    servo = axes[0].controller is not None
    for axis in axes:  # a law whose discrete form is unstable on this axis at this step is refused here
        axis.friction.check(axis.mass_kg, timestep_s)
        if axis.drive is not None:
            axis.drive.motor_friction.check(axis.drive.motor_kg, timestep_s)
        if servo:
            check_breakaway(axis.friction, axis.force_limit_n)
    n = len(inputs)
    if inputs.shape[1] == L.IN_WIDTH and inputs.flags.c_contiguous and inputs.dtype == np.float64:
        inp = inputs  # the step only reads it: no copy, and it may be shared between runs
    else:
        inp = np.zeros((n, L.IN_WIDTH))
        inp[:, : inputs.shape[1]] = inputs
        inp.flags.writeable = False  # as a shared reference is: one type for the compiled twin
    header = [0.0] * len(L.HEADER)
    ax = len(header)
    lead = 2.0 * math.pi / gear_rad_per_m  # the encoder sits on the screw
    x_words = _axis_words(axes[0], ax, lead, substeps)
    y_words = _axis_words(axes[1], ax + len(x_words), lead, substeps)
    ctx = np.array(header + x_words + y_words)
    # its pages are touched by the step; finish() fills what it did not reach.  A streamed run's is a file's map.
    rec = np.empty((n, L.ROW_WIDTH)) if record is None else record
    if rec.shape != (n, L.ROW_WIDTH) or rec.dtype != np.float64 or not rec.flags.c_contiguous:
        raise InputError(f"record must be a C-contiguous float64 array of shape {(n, L.ROW_WIDTH)}")
    ctx[L.SIZE], ctx[L.N_STEPS], ctx[L.N_SAMPLES], ctx[L.SUBSTEPS] = ctx.size, n * substeps, n, substeps
    ctx[L.T_STEP], ctx[L.INV_DT], ctx[L.TRAVEL] = timestep_s, 1.0 / timestep_s, travel_m
    ctx[L.GEAR], ctx[L.T_LIM], ctx[L.SERVO] = gear_rad_per_m, torque_limit_n_m, servo
    ctx[L.MAX_SAT] = max_saturated_samples
    ctx[L.INP_ADDR], ctx[L.REC_ADDR] = inp.ctypes.data, rec.ctypes.data  # exact: addresses are < 2^53
    ctx[L.AXIS_X], ctx[L.AXIS_Y] = ax, ax + len(x_words)
    ctx[L.CALL_STEP] = ctx[L.CMD_STEP] = -1.0
    ctx[L.ALL_SIGNALS] = servo and any(
        a.compensator is not None and not set(a.compensator.reads) <= set(ALWAYS_WRITTEN) for a in axes
    )
    drive_rec = None
    if axes[0].drive is not None:  # the compliant table: both axes have a drive
        if axes[1].drive is None:
            raise InputError("a compliant run needs the drive of both axes")
        drive_rec = np.empty((n, L.DRIVE_WIDTH)) if drive_record is None else drive_record
        if drive_rec.shape != (n, L.DRIVE_WIDTH) or drive_rec.dtype != np.float64 or not drive_rec.flags.c_contiguous:
            raise InputError(f"drive_record must be a C-contiguous float64 array of shape {(n, L.DRIVE_WIDTH)}")
        ctx[L.PLANT], ctx[L.FEEDBACK], ctx[L.DRIVE_REC_ADDR] = L.PLANT_COMPLIANT, feedback, drive_rec.ctypes.data
    elif feedback != L.FEEDBACK_MOTOR:
        raise InputError("the closed loop's linear scale is the compliant table's: the rigid table has one position")
    setup = Setup(ctx=ctx, inp=inp, rec=rec, axes=axes, timestep_s=timestep_s, substeps=substeps)
    setup.drive_rec = drive_rec
    return setup
