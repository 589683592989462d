"""The sampled cascade servo of Eqs. 10-12 and its 12-bit converters, as kernels on one axis' words.

Per sample (250 us):

    x_m = Q_pos(x),  v_m = Q_vel(v)               12-bit converters (or an encoder, or ideal)
    v_ref = Kp (x_d - x_m)                        P position loop, Eq. 11
    u_r = M Kv [(v_ref - v_m) + (1/Ti) integral (v_ref - v_m) dt]     PI velocity loop, Eq. 12
    u = sat(u_r + u_c)                            Eq. 10, amplifier limit

and ``u`` is applied one sample later (zero-order hold with one sample of
computation delay).  Forces are at the carriage, in N.  The axis' words
(:data:`SERVO_WORDS`) sit in the run's context; the constant ones are read
once per run (:func:`servo_constants`) and handed to the kernels as tuples.
"""

from __future__ import annotations

from typing import NamedTuple

from xytable.control.estimator import (
    ESTIMATOR_WORDS,
    EstimatorConstants,
    controller_estimator_words,
    estimator_constants,
)
from xytable.core.law import Block, Words
from xytable.physics.params import ControllerParams
from xytable.physics.sensors import READ_CONVERTERS, READ_COUNTS, READ_TRUE

SERVO_WORDS = Block(
    "kp_per_s",  # position-loop gain
    "gain_n_s_per_m",  # M * Kv: velocity error to force
    "ti_s",  # integral time
    "sample_s",
    "velocity_ff",  # velocity feedforward gain, 0..1
    "force_limit_n",  # amplifier limit at the carriage
    "position_resolution_m",
    "velocity_resolution_m_s",
    "code_lo",  # lowest converter code, -2**(bits-1)
    "code_hi",  # highest, 2**(bits-1) - 1
    "sensor",  # the sensor record's reading: SENSOR_IDEAL, SENSOR_PAPER (converters) or SENSOR_ENCODER
    "encoder_step_m",  # lead / counts per revolution
    "velocity_alpha",  # the encoder velocity filter's coefficient, 1 - exp(-T / tau); 1: no filter
    "grid_offset_codes",  # the table's zero against the position converter's grid, in codes
    "integral_m",  # state: the integral of the velocity error
    "encoder_last_m",  # state: the encoder's previous reading
    "encoder_velocity_m_s",  # state: the filtered encoder velocity
    "encoder_primed",  # state: 1 once the encoder has a previous reading
    ("estimator", len(ESTIMATOR_WORDS)),  # the velocity estimator's block (xytable.control.estimator)
)
(
    KP, GAIN, TI, SAMPLE, VEL_FF, FORCE_LIMIT, RES_X, RES_V, CODE_LO, CODE_HI, SENSOR, ENC_STEP, VEL_ALPHA,
    GRID_OFFSET, INTEGRAL, ENC_LAST, ENC_VEL, ENC_PRIMED, ESTIMATOR,
) = SERVO_WORDS  # fmt: skip
# the kernel's readings, each the sensor record's (xytable.physics.sensors)
SENSOR_IDEAL, SENSOR_PAPER, SENSOR_ENCODER = READ_TRUE, READ_CONVERTERS, READ_COUNTS


def servo_words(
    c: ControllerParams, *, mass_kg: float, force_limit_n: float, screw_lead_m: float, substeps: int = 1
) -> list[float]:
    """One axis' servo words, in the order of :data:`SERVO_WORDS`, with the integral and encoder at rest;
    ``substeps``, the plant's physics steps a sample, for the velocity estimator's model."""
    sensor = c.sensor
    (lo, hi), (code_x, code_v) = sensor.code_range(c), sensor.converter_codes(c)
    return SERVO_WORDS.pack(
        kp_per_s=c.kp_per_s,
        gain_n_s_per_m=mass_kg * c.kv_rad_s,
        ti_s=c.ti_s,
        sample_s=c.sample_s,
        velocity_ff=c.velocity_ff,
        force_limit_n=force_limit_n,
        position_resolution_m=code_x,
        velocity_resolution_m_s=code_v,
        code_lo=lo,
        code_hi=hi,
        sensor=sensor.reading,
        encoder_step_m=sensor.encoder_step_m(c, screw_lead_m),
        velocity_alpha=c.velocity_filter_alpha,
        grid_offset_codes=c.grid_offset,
        integral_m=0.0,
        encoder_last_m=0.0,
        encoder_velocity_m_s=0.0,
        encoder_primed=0.0,
        estimator=controller_estimator_words(c, mass_kg=mass_kg, screw_lead_m=screw_lead_m, substeps=substeps),
    )


class Gains(NamedTuple):
    """The servo law's constants (numba compiles a NamedTuple as it does a tuple)."""

    kp_per_s: float
    gain_n_s_per_m: float  # M * Kv
    ti_s: float
    sample_s: float
    velocity_ff: float
    force_limit_n: float


class Converters(NamedTuple):
    """The converters' constants."""

    position_resolution_m: float
    velocity_resolution_m_s: float
    code_lo: float
    code_hi: float
    sensor: float
    encoder_step_m: float
    velocity_alpha: float
    inv_sample_per_s: float  # 0 on an open-loop axis, which has no servo
    grid_offset_codes: float


def servo_constants(ctx: Words, a: int) -> tuple[Gains, Converters, EstimatorConstants]:
    """The servo's constant words of axis ``a``, read once per run for the kernels below."""
    gains = Gains(ctx[a + KP], ctx[a + GAIN], ctx[a + TI], ctx[a + SAMPLE], ctx[a + VEL_FF], ctx[a + FORCE_LIMIT])
    dt = ctx[a + SAMPLE]
    converters = Converters(
        ctx[a + RES_X],
        ctx[a + RES_V],
        ctx[a + CODE_LO],
        ctx[a + CODE_HI],
        ctx[a + SENSOR],
        ctx[a + ENC_STEP],
        ctx[a + VEL_ALPHA],
        1.0 / dt if dt > 0.0 else 0.0,
        ctx[a + GRID_OFFSET],
    )
    return gains, converters, estimator_constants(ctx, a + ESTIMATOR, dt)


def measure(ctx: Words, a: int, x: float, v: float, converters: Converters) -> tuple[float, float]:
    """Kernel: what axis ``a``'s sensors read for position ``x`` (m) and velocity ``v`` (m/s).

    ``paper``: two mid-tread converters that round to the nearest level and
    saturate at the end codes (written out for both, with ``// 1.0`` for the
    floor: this runs every 250 us, where a call costs more than the
    arithmetic).  ``encoder``: the position rounded to the encoder's step,
    the velocity its difference over one sample through the first-order
    filter (0 at the first sample: the axis starts at rest).  The position's
    grid is offset by ``grid_offset`` codes (``+ 0.0`` leaves a float as it is,
    so the paper's 0 is bit for bit the loop without the offset).
    """
    rp, rv, lo, hi, sensor, step, alpha, inv_dt, off = converters
    if sensor == SENSOR_PAPER:
        cx = (x / rp + off + 0.5) // 1.0
        cv = (v / rv + 0.5) // 1.0
        cx = lo if cx < lo else hi if cx > hi else cx
        return (cx - off) * rp, (lo if cv < lo else hi if cv > hi else cv) * rv
    if sensor == SENSOR_IDEAL:
        return x, v
    xm = ((x / step + off + 0.5) // 1.0 - off) * step
    if ctx[a + ENC_PRIMED] == 0.0:
        ctx[a + ENC_PRIMED] = 1.0
        vm = 0.0
    else:
        vm = ctx[a + ENC_VEL] + alpha * ((xm - ctx[a + ENC_LAST]) * inv_dt - ctx[a + ENC_VEL])
    ctx[a + ENC_LAST], ctx[a + ENC_VEL] = xm, vm
    return xm, vm


def scale_reading(x: float, converters: Converters) -> float:
    """Kernel: what a linear scale on the carriage reads for position ``x`` (m), the closed loop's position:
    the position converter (``paper``) or the encoder's step (``encoder``) as :func:`measure` reads the
    motor, so that the two feedbacks differ only in where the position is read."""
    rp, _, lo, hi, sensor, step, _, _, off = converters
    if sensor == SENSOR_PAPER:
        cx = (x / rp + off + 0.5) // 1.0
        return ((lo if cx < lo else hi if cx > hi else cx) - off) * rp
    if sensor == SENSOR_IDEAL:
        return x
    return ((x / step + off + 0.5) // 1.0 - off) * step


def servo_law(
    x_ref: float, v_ref: float, x_meas: float, v_meas: float, u_c: float, integral: float, gains: Gains
) -> tuple[float, float, float]:
    """Kernel: Eqs. 10-12 for one sample; returns (u_r, u, the new integral of the velocity error in m).

    ``v_ref`` is the reference velocity, fed forward with the gain ``velocity_ff`` (0 in the paper).
    """
    kp, gain, ti, dt, kff, lim = gains
    ev = kp * (x_ref - x_meas) + kff * v_ref - v_meas
    de = ev * dt
    u_r = gain * (ev + (integral + de) / ti)
    u = u_r + u_c
    if u > lim:
        u = lim
    elif u < -lim:
        u = -lim
    # Conditional integration: the integrator stops while the amplifier is
    # saturated in the direction it would push, so steps do not wind it up.
    if u == u_r + u_c or (u > 0.0) != (ev > 0.0):
        integral += de
    return u_r, u, integral
