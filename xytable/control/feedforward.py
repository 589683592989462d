"""Friction feedforward: the slip law on the velocity the axis will have, predicted from the reference.

The paper's compensators read the measured velocity, which the 1 cm/s
converter holds at 0 around every reversal, so they cannot know the
direction of motion when it matters.  The reference knows it.  But the
axis lags its reference through the position loop, so the reference
velocity reverses before the axis does; this law passes it through the
closed position loop's model, Kp / (s + Kp) (the velocity loop taken as
fast), and evaluates the slip law (Eqs. 4-6, nominal parameters) there:

    v_lag[k] = v_lag[k-1] + (1 - exp(-Kp T)) (v_ref[k] - v_lag[k-1])
    v_pred = kff v_ref + (1 - kff) v_lag,   u_c = F_slip(v_pred)

so its sign changes when the axis actually reverses (with the servo's
velocity feedforward kff the loop is (Kp + kff s) / (s + Kp)).  By name,
``Kp``, ``kff`` and ``T`` are the run's servo's.

``feedforward-adaptive`` also learns the friction's level, which the
nominal curve gets wrong on a warm or worn table: feedback-error learning
(Kawato) takes the feedback force u_r as the error of the feedforward and
moves the curve's scale theta along its gradient, d theta/dt = rate (u_r/Fs)
(F_slip/Fs).  Over a steady circle the inertial part of u_r is uncorrelated
with the friction's sign, so what theta learns is the level.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from xytable.core.law import CompensatorLaw, Words
from xytable.core.signals import U_R_PREV, V_REF
from xytable.physics.karnopp import slip_force
from xytable.physics.params import FrictionParams

N_FRICTION = len(dataclasses.fields(FrictionParams))


@dataclass(frozen=True)
class FeedforwardParams:
    """The friction curve fed forward (nominal Table 1) and the position loop it predicts through."""

    friction: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    kp_per_s: float = 6.0
    sample_s: float = 250e-6
    velocity_ff: float = 0.0  # the servo's: with it the loop is (Kp + kff s) / (s + Kp)
    # Feedback-error learning of the friction's level (0: off): the scale theta on the curve follows
    # d theta/dt = rate (u_r / Fs) (F_slip(v_pred) / Fs), kept in [0.2, 3].
    adapt_rate_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.friction, FrictionParams):
            raise TypeError(f"FeedforwardParams.friction must be a FrictionParams, got {self.friction!r}")
        if isinstance(self.velocity_ff, bool) or not 0.0 <= self.velocity_ff <= 1.0:
            raise ValueError(f"FeedforwardParams.velocity_ff must be in 0..1, got {self.velocity_ff!r}")
        for name in ("kp_per_s", "sample_s", "adapt_rate_per_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
                raise ValueError(f"FeedforwardParams.{name} must be a finite number >= 0, got {value!r}")
            if value == 0 and name != "adapt_rate_per_s":
                raise ValueError(f"FeedforwardParams.{name} must be positive, got {value!r}")


def pack(p: FeedforwardParams) -> list[float]:
    """The slip law's words first (so :func:`slip_force` reads them at ``p``), then the predictor's gain."""
    friction = [float(getattr(p.friction, f.name)) for f in dataclasses.fields(FrictionParams)]
    fs = p.friction.static_pos_n
    lag = 1.0 - math.exp(-p.kp_per_s * p.sample_s)
    return [*friction, lag, p.adapt_rate_per_s * p.sample_s / (fs * fs), float(p.velocity_ff)]


# After the slip law's words: the predictor's coefficient, the learning step, the servo's velocity feedforward.
GAIN, ADAPT, KFF = N_FRICTION, N_FRICTION + 1, N_FRICTION + 2
V_LAG, THETA, LAST = 0, 1, 2  # state: the lagged reference velocity (m/s), the level's scale, the last curve (N)
THETA_MIN, THETA_MAX = 0.2, 3.0


def feedforward_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: advance the predicted velocity one sample and return the (scaled) slip law there (N)."""
    theta = ctx[s + THETA]
    if ctx[p + ADAPT] != 0.0:  # u_r of the last sample, against the curve it was computed with
        theta += ctx[p + ADAPT] * ctx[sig + U_R_PREV] * ctx[s + LAST]
        theta = THETA_MIN if theta < THETA_MIN else THETA_MAX if theta > THETA_MAX else theta
        ctx[s + THETA] = theta
    v_ref = ctx[sig + V_REF]
    lagged = ctx[s + V_LAG] + ctx[p + GAIN] * (v_ref - ctx[s + V_LAG])
    ctx[s + V_LAG] = lagged
    kff = ctx[p + KFF]
    curve = slip_force(ctx, p, lagged if kff == 0.0 else kff * v_ref + (1.0 - kff) * lagged)
    ctx[s + LAST] = curve
    return theta * curve


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the prediction runs through the run's own position loop, on the run's nominal friction if
    it has one (an identified law)."""
    c = run.servo
    nominal = {} if run.nominal_friction is None else {"friction": run.nominal_friction}
    return law.with_params(kp_per_s=c.kp_per_s, sample_s=c.sample_s, velocity_ff=c.velocity_ff, **nominal)  # type: ignore[return-value]


FEEDFORWARD = CompensatorLaw(
    name="feedforward",
    kernel=feedforward_compensation,
    params=FeedforwardParams(),
    doc="the nominal slip law on the reference velocity passed through the position loop's model",
    pack=pack,
    state_size=lambda _p: 3,
    initial_state=lambda _p: [0.0, 1.0, 0.0],
    reads=("v_ref", "u_r_prev"),
    for_run=for_run,
)

FEEDFORWARD_ADAPTIVE = dataclasses.replace(
    FEEDFORWARD,
    name="feedforward-adaptive",
    params=FeedforwardParams(adapt_rate_per_s=0.5),
    doc="feedforward whose friction level is learnt from the feedback u_r (feedback-error learning, 0.5/s)",
)
