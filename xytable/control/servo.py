"""The sampled cascade servo of Eqs. 10-12 and its 12-bit converters, as kernels on one axis' words.

Per sample (250 us):

    x_m = Q_pos(x),  v_m = Q_vel(v)               12-bit converters
    v_ref = Kp (x_d - x_m)                        P position loop, Eq. 11
    u_r = M Kv [(v_ref - v_m) + (1/Ti) integral (v_ref - v_m) dt]     PI velocity loop, Eq. 12
    u = sat(u_r + u_c)                            Eq. 10, amplifier limit

and ``u`` is applied one sample later (zero-order hold with one sample of
computation delay).  Forces are at the carriage, in N.  The axis' words
(:data:`SERVO_WORDS`) sit in the run's context; the constant ones are read
once per run (:func:`servo_constants`) and handed to the kernels as tuples.
"""

from __future__ import annotations

from xytable.core.law import Block, Words
from xytable.physics.params import ControllerParams

SERVO_WORDS = Block(
    "kp_per_s",  # position-loop gain
    "gain_n_s_per_m",  # M * Kv: velocity error to force
    "ti_s",  # integral time
    "sample_s",
    "force_limit_n",  # amplifier limit at the carriage
    "position_resolution_m",
    "velocity_resolution_m_s",
    "code_lo",  # lowest converter code, -2**(bits-1)
    "code_hi",  # highest, 2**(bits-1) - 1
    "quantize",  # 0: ideal sensors
    "integral_m",  # state: the integral of the velocity error
)
KP, GAIN, TI, SAMPLE, FORCE_LIMIT, RES_X, RES_V, CODE_LO, CODE_HI, QUANTIZE, INTEGRAL = SERVO_WORDS


def servo_words(c: ControllerParams, *, mass_kg: float, force_limit_n: float) -> list[float]:
    """One axis' servo words, in the order of :data:`SERVO_WORDS`, with the integral at rest."""
    half = 2 ** (c.adc_bits - 1)
    return [
        c.kp_per_s,
        mass_kg * c.kv_rad_s,
        c.ti_s,
        c.sample_s,
        force_limit_n,
        c.position_resolution_m,
        c.velocity_resolution_m_s,
        -half,
        half - 1,
        1.0 if c.quantize else 0.0,
        0.0,
    ]


Gains = tuple[float, float, float, float, float]  # kp, M*Kv, Ti, sample, force limit: the words' order
Converters = tuple[float, float, float, float, float]  # resolutions, end codes, quantize: the words' order


def servo_constants(ctx: Words, a: int) -> tuple[Gains, Converters]:
    """The servo's constant words of axis ``a``, read once per run into two tuples for the kernels below."""
    gains = (ctx[a + KP], ctx[a + GAIN], ctx[a + TI], ctx[a + SAMPLE], ctx[a + FORCE_LIMIT])
    converters = (ctx[a + RES_X], ctx[a + RES_V], ctx[a + CODE_LO], ctx[a + CODE_HI], ctx[a + QUANTIZE])
    return gains, converters


def measure(x: float, v: float, converters: Converters) -> tuple[float, float]:
    """Kernel: what the converters read for position ``x`` (m) and velocity ``v`` (m/s).

    Each is a mid-tread converter: it rounds to the nearest level and
    saturates at the end codes.  Written out for both rather than as a helper
    called twice, and with ``// 1.0`` for the floor: this runs every 250 us,
    where a call costs more than the arithmetic.
    """
    rp, rv, lo, hi, quantize = converters
    if quantize == 0.0:
        return x, v
    cx = (x / rp + 0.5) // 1.0
    cv = (v / rv + 0.5) // 1.0
    return (lo if cx < lo else hi if cx > hi else cx) * rp, (lo if cv < lo else hi if cv > hi else cv) * rv


def servo_law(
    x_ref: float, x_meas: float, v_meas: float, u_c: float, integral: float, gains: Gains
) -> tuple[float, float, float]:
    """Kernel: Eqs. 10-12 for one sample; returns (u_r, u, the new integral of the velocity error in m)."""
    kp, gain, ti, dt, lim = gains
    ev = kp * (x_ref - x_meas) - v_meas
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
