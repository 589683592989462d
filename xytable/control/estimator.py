"""Velocity estimators: a model of the axis, driven by the force it is given and corrected by the converters,
whose velocity is finer than the converters' code (Lorenz and Van Patten's observer for all-digital drives).

Per axis and sample T, with the nominal mass M and the force f applied over the last sample (the command the
drive gave, through the amplifier), the model is the engine's own semi-implicit Euler step of a mass, with an
optional constant disturbance d (the friction, then estimated as a state) and, optionally, the nominal
friction law F (Table 1's Karnopp, Eqs. 2-6, with its stick: an axis at rest under less than Fs stays at rest):

    predict:  v- = v + (T/M)(f - d - F),  x- = x + T v-,  d- = d     (one physics step a sample; over n of
              T/n, MuJoCo's substeps, x- = x + T v + (n + 1)/2n T^2 (f - d - F)/M)
    correct:  [x, v, d] = [x-, v-, d-] + L_x (x_meas - x-) + L_v (v_meas - v-)

``observer`` (Luenberger): L_v = 0, and L_x places every pole of the error's dynamics at
exp(-2 pi f_bw T), from the one bandwidth ``estimator_bandwidth_hz`` (the sensor model's
``observer_bandwidth_hz``, :mod:`xytable.physics.sensors`, where it is 0).  ``kalman``: the steady-state
Kalman gain of the same model (``scipy.linalg.solve_discrete_are``, once at set-up), with the converters'
codes as measurement noise (q^2/12 each: the position's, and the velocity's where it is a converter of its
own, the paper's) and as process noise a white force of ``estimator_force_noise_n`` a sample (the force the
model does not know; :data:`~xytable.physics.params.DEFAULT_FORCE_NOISE_N` where it is 0).  The gains are
the linear model's: F enters the prediction only, where its stick is what a model without friction gets
wrong most (it reads a stuck axis under a force as moving).
``measured`` runs none of this: the PI law reads the converter, bit for bit the loop without an estimator.
The gain designs are records of :mod:`xytable.physics.estimators`, where a user's own is one more.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from xytable.core.law import Block, Words, pack_fields
from xytable.core.validate import InputError
from xytable.physics.estimators import Design, Estimator
from xytable.physics.karnopp import karnopp_force
from xytable.physics.params import ControllerParams, FrictionParams

N_FRICTION = len(pack_fields(FrictionParams()))
ESTIMATOR_WORDS = Block(
    "est_kind",  # the estimator record's code: 0 runs no model (measured)
    "est_t_per_kg",  # T / M
    "est_x_fraction",  # (n + 1) / 2n: the share of T^2 f/M the position takes over n physics steps a sample
    "est_friction",  # 1: the model includes the nominal friction law below
    ("est_friction_params", N_FRICTION),  # its FrictionParams, in field order (physics.karnopp's offsets)
    "est_lx_x", "est_lx_v", "est_lx_d",  # the position innovation's gains
    "est_lv_x", "est_lv_v", "est_lv_d",  # the velocity innovation's gains
    "est_x", "est_v", "est_d", "est_f",  # state: the estimate, and the force applied over the coming sample
    "est_primed",  # state: 1 once started
)  # fmt: skip


(
    KIND,
    T_PER_KG,
    X_FRACTION,
    FRICTION,
    FRICTION_PARAMS,
    LX_X,
    LX_V,
    LX_D,
    LV_X,
    LV_V,
    LV_D,
    EX,
    EV,
    ED,
    EF,
    PRIMED,
) = ESTIMATOR_WORDS  # fmt: skip  (relative to the estimator's block)


def estimator_constants(ctx: Words, b: int, sample_s: float) -> EstimatorConstants:
    """The constant words of the estimator block at ``b``, read once per run."""
    return EstimatorConstants(
        ctx[b + KIND],
        ctx[b + T_PER_KG],
        ctx[b + X_FRACTION],
        sample_s,
        ctx[b + FRICTION],
        ctx[b + LX_X],
        ctx[b + LX_V],
        ctx[b + LX_D],
        ctx[b + LV_X],
        ctx[b + LV_V],
        ctx[b + LV_D],
    )


class EstimatorConstants(NamedTuple):
    """The estimator's constant words, read once per run for the kernel."""

    kind: float
    t_per_kg: float
    x_fraction: float
    t_s: float
    friction: float
    lx_x: float
    lx_v: float
    lx_d: float
    lv_x: float
    lv_v: float
    lv_d: float


def controller_estimator_words(
    c: ControllerParams, *, mass_kg: float, screw_lead_m: float, substeps: int = 1
) -> list[float]:
    """The estimator words of a controller: its model's mass is the servo's, its codes the sensors', its step the
    plant's (``substeps`` physics steps a sample), its gains the estimator record's."""
    est, sensor = c.estimator, c.sensor
    design = Design(
        sample_s=c.sample_s,
        mass_kg=mass_kg,
        disturbance=c.estimator_disturbance,
        position_code_m=c.position_code_m(screw_lead_m),
        velocity_code_m_s=sensor.converter_codes(c)[1] if sensor.converters else None,
        bandwidth_hz=c.observer_bandwidth_hz,
        force_noise_n=c.kalman_force_noise_n,
    )
    return estimator_words(est, design, friction=FrictionParams() if c.estimator_friction else None, substeps=substeps)


def estimator_words(
    est: Estimator, design: Design, *, friction: FrictionParams | None = None, substeps: int = 1
) -> list[float]:
    """One axis' estimator words, in the order of :data:`ESTIMATOR_WORDS`, at rest; ``friction``, the law's
    parameters the model includes (None: a model without friction)."""
    lx, lv = np.zeros(3), np.zeros(3)
    if est.gains is not None:
        gx, gv = _gains(est, design)
        n = 3 if design.disturbance else 2
        if gx.shape != (n,) or gv.shape != (n,):
            raise InputError(
                f"velocity estimator {est.name!r}: its gains must be two vectors of {n} (the state x, v"
                f"{', d' if design.disturbance else ''}), got shapes {gx.shape} and {gv.shape}"
            )
        if not (np.isfinite(gx).all() and np.isfinite(gv).all()):
            raise InputError(f"velocity estimator {est.name!r}: its gains must be finite, got L_x {gx} and L_v {gv}")
        lx[:n], lv[:n] = gx, gv
    mass_kg = design.mass_kg
    return ESTIMATOR_WORDS.pack(
        est_kind=est.code,
        est_t_per_kg=design.sample_s / mass_kg if mass_kg > 0 else 0.0,
        est_x_fraction=(substeps + 1) / (2 * substeps),
        est_friction=0.0 if friction is None else 1.0,
        est_friction_params=pack_fields(friction or FrictionParams()),
        est_lx_x=lx[0],
        est_lx_v=lx[1],
        est_lx_d=lx[2],
        est_lv_x=lv[0],
        est_lv_v=lv[1],
        est_lv_d=lv[2],
        est_x=0.0,
        est_v=0.0,
        est_d=0.0,
        est_f=0.0,
        est_primed=0.0,
    )


def _gains(est: Estimator, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """The record's (L_x, L_v); a gains function that raises, or returns no pair, is the user's error, named."""
    assert est.gains is not None
    try:
        gx, gv = (np.asarray(g, dtype=float) for g in est.gains(design))
    except Exception as exc:  # a user's gains function: its failure is its own, named
        raise InputError(f"velocity estimator {est.name!r}: its gains raised {type(exc).__name__}: {exc}") from None
    return gx, gv


def estimate(ctx: Words, a: int, xm: float, vm: float, f_next: float, e: EstimatorConstants) -> float:
    """Kernel: the estimate (words from ``a``, the estimator's block) one sample on, from the converters' readings
    and the force applied over the sample just ended (kept from the last call); ``f_next`` is the force over the
    coming one.  Returns the velocity (m/s)."""
    if ctx[a + PRIMED] == 0.0:  # the table starts at rest where the converter reads it
        ctx[a + PRIMED], ctx[a + EX], ctx[a + EV], ctx[a + ED], ctx[a + EF] = 1.0, xm, 0.0, 0.0, f_next
        return 0.0
    d, ve = ctx[a + ED], ctx[a + EV]
    f = ctx[a + EF] - d
    if e.friction != 0.0:  # the law's own step, stick included: a force below Fs leaves the model at rest
        f -= karnopp_force(ctx, a + FRICTION_PARAMS, 0, ve, f, 0.0, e.t_s / e.t_per_kg, e.t_s)
    vp = ve + e.t_per_kg * f
    # one physics step a sample: x+ = x + T v+; n steps of T/n: x+ = x + T v + (n + 1)/2n T^2 f/M
    xp = ctx[a + EX] + e.t_s * vp if e.x_fraction == 1.0 else ctx[a + EX] + e.t_s * (ve + e.x_fraction * (vp - ve))
    ex, ev = xm - xp, vm - vp
    ctx[a + EX] = xp + e.lx_x * ex + e.lv_x * ev
    v = vp + e.lx_v * ex + e.lv_v * ev
    ctx[a + EV] = v
    ctx[a + ED] = d + e.lx_d * ex + e.lv_d * ev
    ctx[a + EF] = f_next
    return v
