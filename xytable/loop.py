"""What happens at each 250 us step, shared by the MuJoCo plant and the analytic twin.

A step from t_i runs in the engine's order:

1. The force the driver applies over this step goes through the motor's
   torque limit, and the Karnopp friction against it is computed (MuJoCo:
   added to ``qfrc_passive`` from ``mjcb_control``, after ``mj_passive``).
2. At a sample's first step the driver samples the state at t_i and the
   sample is recorded.
3. The plant integrates to t_{i+1}.

A driver's command for sample k may not depend on the state at sample k: the
paper's one-sample zero-order-hold delay guarantees this for the servo, and it
is what lets the stick law, which runs before the controller, know the force
being applied now.

:meth:`StepLoop.stepper` is the one Python implementation of this; the
compiled engine (:mod:`xytable.fast`) repeats its order on the same kernels,
and the tests hold the two to the same trajectory.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from xytable.controller import AxisServo, measure, servo_law
from xytable.friction import karnopp_force
from xytable.params import FrictionParams

TRACE_FIELDS = ("ref", "ref_vel", "pos", "vel", "pos_meas", "vel_meas", "u_r", "u_c", "force", "friction")
# One recorded sample is a row: t, then X and Y of each of these.  The Python
# engine packs each row into bytes (less memory than a tuple of floats, and
# no conversion afterwards); the compiled one writes an array.
ROW_FIELDS = ("pos", "vel", "pos_meas", "vel_meas", "u_r", "u_c", "force", "friction")
ROW_WIDTH = 1 + 2 * len(ROW_FIELDS)
ROW = struct.Struct(f"={ROW_WIDTH}d")  # native doubles, as numpy reads them
NO_SIGNALS = (math.nan,) * 8  # x_meas, v_meas, u_r, u_c of an open-loop run


class DivergenceError(RuntimeError):
    """The closed loop left the table's travel or produced a non-finite state."""


def left_travel(t_s: float, q0: float, q1: float, travel_m: float) -> DivergenceError:
    return DivergenceError(
        f"the loop diverged at t = {t_s:.4f} s: position ({q0:.4g}, {q1:.4g}) m left the "
        f"+-{travel_m} m travel; check the gains"
    )


def saturated_too_long(samples: int, k: int) -> DivergenceError:
    return DivergenceError(
        f"the loop diverged: the amplifier has been saturated for {samples} samples in a row "
        f"(sample {k}); the gains kp/kv/ti make the cascade unstable"
    )


def motor_torque(f_n: float, gear_rad_per_m: float, limit_n_m: float) -> float:
    """Kernel: the amplifier's torque (N.m) for a carriage force, clamped to its limit."""
    c = f_n / gear_rad_per_m
    if c > limit_n_m:
        return limit_n_m
    if c < -limit_n_m:
        return -limit_n_m
    return c


@dataclass
class Trace:
    """Per-sample record of a run: ``t`` is (n,), every other field (n, 2) with columns X, Y.

    ``force`` is the force applied over the sample and ``friction`` the
    friction acting against it; both in N at the carriage.
    """

    t: np.ndarray
    ref: np.ndarray
    ref_vel: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    pos_meas: np.ndarray
    vel_meas: np.ndarray
    u_r: np.ndarray
    u_c: np.ndarray
    force: np.ndarray
    friction: np.ndarray

    @classmethod
    def from_rows(cls, rows: np.ndarray, ref: np.ndarray, ref_vel: np.ndarray) -> Trace:
        """From recorded rows (n, ROW_WIDTH); samples never reached are NaN."""
        cols = {f: rows[:, 1 + 2 * i : 3 + 2 * i] for i, f in enumerate(ROW_FIELDS)}
        return cls(t=rows[:, 0], ref=ref, ref_vel=ref_vel, **cols)

    def as_dict(self) -> dict[str, np.ndarray]:
        return {"t": self.t, **{f: getattr(self, f) for f in TRACE_FIELDS}}


class ServoDriver:
    """The two-axis cascade servo following a sampled reference ``ref`` (n, 2) in m.

    A stable loop saturates the amplifier only briefly (a step's first tens of
    ms); ``max_saturated_samples`` in a row means the gains make the loop
    unstable, and the run stops with a :class:`DivergenceError`.
    """

    def __init__(
        self, *, axes: tuple[AxisServo, AxisServo], ref: np.ndarray, max_saturated_samples: int = 2000
    ) -> None:
        self.axes = axes
        self.ref = np.asarray(ref, dtype=float)
        self.max_saturated_samples = max_saturated_samples


class ForceDriver:
    """Open loop: a given force profile (n, 2) in N, applied without delay."""

    def __init__(self, force_n: np.ndarray) -> None:
        self.force_n = np.asarray(force_n, dtype=float)


Driver = ServoDriver | ForceDriver
Stepper = Callable[[int, float, float, float, float, float], tuple[float, float, float, float]]


def _column(a: np.ndarray, i: int) -> memoryview:
    """Column ``i`` of an (n, 2) array as a memoryview: per-sample element access at a tenth of numpy's cost."""
    return memoryview(np.ascontiguousarray(a[:, i], dtype=float))


class StepLoop:
    """One run: the driver, the friction law and the record, for ``n_samples`` samples.

    ``substeps`` physics steps make one control sample; step i belongs to sample i // substeps.
    """

    def __init__(
        self,
        *,
        driver: Driver,
        friction: FrictionParams,
        mass_kg: tuple[float, float],
        timestep_s: float,
        substeps: int,
        n_samples: int,
        travel_m: float,
        gear_rad_per_m: float,
        torque_limit_n_m: float,
        ref_vel: np.ndarray | None = None,
    ) -> None:
        self.driver = driver
        self.friction_params = friction
        self.mass_kg = mass_kg
        self.timestep_s = timestep_s
        self.substeps = substeps
        self.n_samples = n_samples
        self.n_steps = n_samples * substeps
        self.travel_m = travel_m
        self.gear = gear_rad_per_m
        self.torque_limit = torque_limit_n_m
        nan = np.full((n_samples, 2), np.nan)
        self.ref = driver.ref if isinstance(driver, ServoDriver) else nan  # recorded with the trace
        self.ref_vel = nan.copy() if ref_vel is None else np.array(ref_vel, dtype=float)
        self.rows: list[bytes] = []  # packed with ROW
        self._matrix: np.ndarray | None = None  # rows written by the compiled engine

    @property
    def trace(self) -> Trace:
        """The record so far, one row per sample; samples not reached are NaN."""
        if self._matrix is not None:
            return Trace.from_rows(self._matrix, self.ref, self.ref_vel)
        rows = np.full((self.n_samples, ROW_WIDTH), np.nan)
        if self.rows:
            n = len(self.rows)
            rows[:n] = np.frombuffer(b"".join(self.rows), dtype=np.float64).reshape(n, ROW_WIDTH)
        return Trace.from_rows(rows, self.ref, self.ref_vel)

    def set_rows(self, matrix: np.ndarray) -> None:
        """Take the record (n_samples, ROW_WIDTH) that the compiled engine wrote, NaN where not reached."""
        self._matrix = matrix

    def stepper(self) -> Stepper:
        """A fresh per-step function ``(step, q0, q1, v0, v1, dt) -> (F0, F1, c0, c1)``.

        Given the state at physics step ``step`` (m, m/s), it returns the
        friction (N) acting over the next ``dt`` seconds and the motor torques
        (N.m) for ``ctrl``.  Calls repeated for the same step (MuJoCo's
        ``mj_forward``, or the twin's finer substeps) give the same command
        and observe nothing again.  All state lives in the closure: this runs
        every 250 us, where attribute lookups and method calls add up.
        """
        self.rows = rows = []
        self._matrix = None
        append, pack = rows.append, ROW.pack
        drv = self.driver
        servo = isinstance(drv, ServoDriver)
        n_samples, n_steps, substeps, t_step = self.n_samples, self.n_steps, self.substeps, self.timestep_s
        gear, t_lim, travel = self.gear, self.torque_limit, self.travel_m
        fp, (m0, m1) = self.friction_params, self.mass_kg
        if servo:
            ax, ay = drv.axes
            g0, g1, s0, s1 = ax.gains, ay.gains, ax.sensors, ay.sensors
            comp0, comp1 = ax.compensator, ay.compensator
            comp0.reset()
            comp1.reset()
            ref0, ref1 = _column(drv.ref, 0), _column(drv.ref, 1)
            max_saturated = drv.max_saturated_samples
            lim0, lim1 = g0.force_limit_n, g1.force_limit_n
        else:
            force0, force1 = _column(drv.force_n, 0), _column(drv.force_n, 1)
        held0 = held1 = i0 = i1 = 0.0  # servo output (N), integrals of the velocity error (m)
        cmd_step = observed = -1
        c0 = c1 = f0 = f1 = 0.0  # torques (N.m) and the forces MuJoCo makes of them (N)
        saturated = 0
        isfinite = math.isfinite

        def step_fn(step: int, q0: float, q1: float, v0: float, v1: float, dt: float) -> tuple[float, ...]:
            nonlocal held0, held1, i0, i1, cmd_step, observed, c0, c1, f0, f1, saturated
            if step != cmd_step:
                if servo:
                    u0, u1 = held0, held1
                else:
                    k = min(step // substeps, n_samples - 1)
                    u0, u1 = force0[k], force1[k]
                c0 = motor_torque(u0, gear, t_lim)
                c1 = motor_torque(u1, gear, t_lim)
                f0, f1 = gear * c0, gear * c1  # what MuJoCo applies: gear * ctrl
                cmd_step = step
            fr0 = karnopp_force(v0, f0, m0, dt, fp)
            fr1 = karnopp_force(v1, f1, m1, dt, fp)
            if step != observed and step % substeps == 0 and step < n_steps:
                observed = step
                k = step // substeps
                t = step * t_step  # exact sample times, not the engine's accumulated clock
                if not (-travel <= q0 <= travel and -travel <= q1 <= travel and isfinite(v0 + v1)):
                    raise left_travel(t, q0, q1, travel)
                if servo:
                    xm0, vm0 = measure(q0, v0, s0)
                    xm1, vm1 = measure(q1, v1, s1)
                    uc0 = comp0(vm0)
                    uc1 = comp1(vm1)
                    ur0, held0, i0 = servo_law(ref0[k], xm0, vm0, i0, uc0, g0)
                    ur1, held1, i1 = servo_law(ref1[k], xm1, vm1, i1, uc1, g1)
                    if abs(held0) >= lim0 or abs(held1) >= lim1:
                        saturated += 1
                        if saturated > max_saturated:
                            raise saturated_too_long(saturated, k)
                    else:
                        saturated = 0
                    append(pack(t, q0, q1, v0, v1, xm0, xm1, vm0, vm1, ur0, ur1, uc0, uc1, f0, f1, fr0, fr1))
                else:
                    append(pack(t, q0, q1, v0, v1, *NO_SIGNALS, f0, f1, fr0, fr1))
            return fr0, fr1, c0, c1

        return step_fn
