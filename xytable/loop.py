"""What happens at each 250 us step, shared by the MuJoCo plant and the analytic twin.

A step at time t_i runs in the engine's order:

1. ``friction``: the force the driver applies over this step, and the
   Karnopp friction against it (MuJoCo: in ``mjcb_passive``).
2. ``observe``: the driver samples the state at t_i (MuJoCo: in
   ``mjcb_control``, which also writes the command into ``ctrl``).
3. The plant integrates to t_{i+1}.

A driver's command for sample k may not depend on the state at sample k: the
paper's one-sample zero-order-hold delay guarantees this for the servo, and it
is what lets the stick law, which runs before the controller, know the force
being applied now.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from xytable.controller import AxisServo
from xytable.friction import karnopp_force
from xytable.params import FrictionParams

TRACE_FIELDS = ("ref", "ref_vel", "pos", "vel", "pos_meas", "vel_meas", "u_r", "u_c", "force", "friction")


class DivergenceError(RuntimeError):
    """The closed loop left the table's travel or produced a non-finite state."""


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
    def empty(cls, n: int) -> Trace:
        return cls(t=np.full(n, np.nan), **{f: np.full((n, 2), np.nan) for f in TRACE_FIELDS})

    def as_dict(self) -> dict[str, np.ndarray]:
        return {"t": self.t, **{f: getattr(self, f) for f in TRACE_FIELDS}}


class Driver(Protocol):
    """Whatever sets the axis forces: the servo, or an open-loop force profile."""

    def command(self, k: int) -> tuple[float, float]:
        """Force (N) per axis applied over sample k; independent of the state at sample k."""
        ...

    def observe(self, k: int, q: tuple[float, float], v: tuple[float, float], trace: Trace) -> None:
        """Take the measurements of sample k and record the driver's own signals."""
        ...


class ServoDriver:
    """The two-axis cascade servo following a sampled reference, with the one-sample hold delay.

    A stable loop saturates the amplifier only briefly (a step's first tens of
    ms); ``max_saturated_samples`` in a row means the gains make the loop
    unstable, and the run stops with a :class:`DivergenceError`.
    """

    def __init__(
        self, *, axes: tuple[AxisServo, AxisServo], ref: np.ndarray, max_saturated_samples: int = 2000
    ) -> None:
        self.axes = axes
        self.ref = ref
        self._held = (0.0, 0.0)
        self.max_saturated_samples = max_saturated_samples
        self._saturated = 0

    def command(self, k: int) -> tuple[float, float]:
        return self._held

    def observe(self, k: int, q: tuple[float, float], v: tuple[float, float], trace: Trace) -> None:
        ax, ay = self.axes
        ref = self.ref[k]
        self._held = u = (ax.update(ref[0], q[0], v[0]), ay.update(ref[1], q[1], v[1]))
        if abs(u[0]) >= ax.force_limit_n or abs(u[1]) >= ay.force_limit_n:
            self._saturated += 1
            if self._saturated > self.max_saturated_samples:
                raise DivergenceError(
                    f"the loop diverged: the amplifier has been saturated for {self._saturated} samples in a row "
                    f"(sample {k}); the gains kp/kv/ti make the cascade unstable"
                )
        else:
            self._saturated = 0
        trace.pos_meas[k] = (ax.x_meas, ay.x_meas)
        trace.vel_meas[k] = (ax.v_meas, ay.v_meas)
        trace.u_r[k] = (ax.u_r, ay.u_r)
        trace.u_c[k] = (ax.u_c, ay.u_c)


class ForceDriver:
    """Open loop: a given force profile (n, 2) in N, applied without delay."""

    def __init__(self, force_n: np.ndarray) -> None:
        self.force_n = force_n

    def command(self, k: int) -> tuple[float, float]:
        f = self.force_n[k]
        return (float(f[0]), float(f[1]))

    def observe(self, k: int, q: tuple[float, float], v: tuple[float, float], trace: Trace) -> None:
        pass


class StepLoop:
    """Drives one run: the driver, the friction law and the trace, for ``n_samples`` samples.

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
        ref: np.ndarray | None = None,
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
        self.trace = Trace.empty(n_samples)
        if ref is not None:
            self.trace.ref[:] = ref
        if ref_vel is not None:
            self.trace.ref_vel[:] = ref_vel
        self._cmd_step = -1
        self._cmd = self.ctrl = (0.0, 0.0)
        self._observed = -1

    def command(self, step: int) -> tuple[float, float]:
        """The force (N) applied over physics step ``step``; the driver is asked once per step.

        The force goes through the motor as MuJoCo applies it: torque
        ``ctrl = f / gear`` clamped to the amplifier limit, then ``gear * ctrl``,
        so both plants see the same floating-point force.  ``self.ctrl`` holds
        the torques (N.m).
        """
        if step != self._cmd_step:
            f0, f1 = self.driver.command(min(step // self.substeps, self.n_samples - 1))
            g, lim = self.gear, self.torque_limit
            c0 = min(max(f0 / g, -lim), lim)
            c1 = min(max(f1 / g, -lim), lim)
            self.ctrl = (c0, c1)
            self._cmd = (g * c0, g * c1)
            self._cmd_step = step
        return self._cmd

    def friction(
        self, step: int, v0: float, v1: float, dt_s: float, record: bool = True
    ) -> tuple[float, float, float, float]:
        """Applied forces and friction (N) over the interval ``dt_s`` from step ``step``: (f0, f1, F0, F1)."""
        f0, f1 = self.command(step)
        p, (m0, m1) = self.friction_params, self.mass_kg
        fr0 = karnopp_force(v0, f0, m0, dt_s, p)
        fr1 = karnopp_force(v1, f1, m1, dt_s, p)
        if record and step % self.substeps == 0 and step < self.n_steps:
            k = step // self.substeps
            self.trace.friction[k] = (fr0, fr1)
            self.trace.force[k] = (f0, f1)
        return f0, f1, fr0, fr1

    def observe(self, step: int, t: float, q0: float, q1: float, v0: float, v1: float) -> None:
        """Sample the state at step ``step``; only the first call at a sample's first step counts."""
        if step % self.substeps or step == self._observed or step >= self.n_steps:
            return
        self._observed = step
        k = step // self.substeps
        lim = self.travel_m
        if not (-lim <= q0 <= lim and -lim <= q1 <= lim) or not (math.isfinite(v0) and math.isfinite(v1)):
            raise DivergenceError(
                f"the loop diverged at t = {t:.4f} s: position ({q0:.4g}, {q1:.4g}) m left the "
                f"+-{lim} m travel; check the gains"
            )
        tr = self.trace
        tr.t[k] = step * self.timestep_s  # exact sample times, not the engine's accumulated clock
        tr.pos[k] = (q0, q1)
        tr.vel[k] = (v0, v1)
        self.driver.observe(k, (q0, q1), (v0, v1), tr)
