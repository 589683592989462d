"""Friction feedforward: the slip law on the velocity the axis will have, predicted through the loop.

The paper's compensators read the measured velocity, which the 1 cm/s
converter holds at 0 around every reversal, so they cannot know the
direction of motion when it matters.  The reference knows it.  But the axis
lags its reference through the servo, so the reference velocity reverses
before the axis does.  This law runs a model of the sampled loop on the
reference (:mod:`xytable.control.loop_model`) and evaluates the slip law
(Eqs. 4-6, nominal parameters) at the model's velocity, whose sign changes
when the loop, not the reference, reverses.  By name, the model is the run's
servo and axis mass.

``feedforward-adaptive`` also learns the friction's level, which the
nominal curve gets wrong on a warm or worn table: feedback-error learning
(Kawato) takes the feedback force u_r as the error of the feedforward and
moves the curve's scale theta along its gradient.  u_r also carries the
inertial force, and the model knows it (its own command), so it is taken
out first:

    d theta/dt = rate ((u_r - M a_model) / Fs) (F_slip(v_model) / Fs).

Left in, it averages out over a revolution only if the curve's velocity is
the axis' own (the integral of M dv/dt F(v) over a periodic orbit is that of
d Phi(v), Phi' = F), and within a revolution it swings theta by about
rate M dv F / Fs^2; clipped at 0 on a frictionless plant the swing left
theta at 0.19 (X) and 0.36 (Y) (measured), and the earlier first-order
predictor's phase error left 0.35 and 0.54.  theta is kept in [0, 2]: what
the law adds is bounded by twice the nominal friction.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from xytable.control import loop_model
from xytable.control.loop_model import LoopModel, inertial_force
from xytable.control.loop_model import advance as advance_loop
from xytable.core.law import Block, CompensatorLaw, Fixed, Words
from xytable.core.signals import U_R_PREV, V_REF, X_REF
from xytable.core.validate import InputTypeError, check_number
from xytable.physics.karnopp import slip_force
from xytable.physics.params import FrictionParams

N_FRICTION = len(dataclasses.fields(FrictionParams))


@dataclass(frozen=True)
class FeedforwardParams:
    """The friction curve fed forward (nominal Table 1) and the servo loop it predicts through."""

    friction: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    loop: LoopModel = dataclasses.field(default_factory=LoopModel)  # by name, the run's
    # Feedback-error learning of the friction's level (0: off): the scale theta on the curve follows
    # d theta/dt = rate ((u_r - M a_model) / Fs) (F_slip(v_model) / Fs), kept in [THETA_MIN, THETA_MAX].
    adapt_rate_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.friction, FrictionParams):
            raise InputTypeError(f"FeedforwardParams.friction must be a FrictionParams, got {self.friction!r}")
        if not isinstance(self.loop, LoopModel):
            raise InputTypeError(f"FeedforwardParams.loop must be a LoopModel, got {self.loop!r}")
        check_number("FeedforwardParams", "adapt_rate_per_s", self.adapt_rate_per_s, positive=True)


# The slip law's words first (so slip_force reads them at p), the loop model's, then the learning step.
# State: the model's, then theta and the last curve (N).
WORDS = Block(("friction", N_FRICTION), ("loop", len(loop_model.WORDS)), "adapt")
_, LOOP_AT, ADAPT = WORDS
STATE = Block(("model", len(loop_model.STATE)), "theta", "last")
MODEL_AT, THETA, LAST = STATE
THETA_MIN, THETA_MAX = 0.0, 2.0


def pack(p: FeedforwardParams) -> list[float]:
    """The slip law's words first (so :func:`slip_force` reads them at ``p``), then the loop model's."""
    friction = [getattr(p.friction, f.name) for f in dataclasses.fields(FrictionParams)]
    fs = p.friction.static_pos_n
    return WORDS.pack(friction=friction, loop=p.loop.words(), adapt=p.adapt_rate_per_s * p.loop.sample_s / (fs * fs))


def feedforward_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: the (scaled) slip law at the loop model's velocity (N)."""
    theta = ctx[s + THETA]
    if ctx[p + ADAPT] != 0.0:  # u_r of the last sample less its inertial part, against that sample's curve
        residual = ctx[sig + U_R_PREV] - inertial_force(ctx, p + LOOP_AT, s + MODEL_AT)
        theta += ctx[p + ADAPT] * residual * ctx[s + LAST]
        theta = THETA_MIN if theta < THETA_MIN else THETA_MAX if theta > THETA_MAX else theta
        ctx[s + THETA] = theta
    v = advance_loop(ctx, p + LOOP_AT, s + MODEL_AT, ctx[sig + X_REF], ctx[sig + V_REF])
    curve = slip_force(ctx, p, v)
    ctx[s + LAST] = curve
    return theta * curve


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the prediction runs through the run's own servo loop, on the run's nominal friction if it has
    one (an identified law)."""
    nominal = {} if run.nominal_friction is None else {"friction": run.nominal_friction}
    return law.with_params(loop=LoopModel.of_run(run), **nominal)  # type: ignore[return-value]


def _initial_state(_p: FeedforwardParams) -> list[float]:
    return STATE.pack(model=[0.0] * len(loop_model.STATE), theta=1.0, last=0.0)


FEEDFORWARD = CompensatorLaw(
    name="feedforward",
    kernel=feedforward_compensation,
    params=FeedforwardParams(),
    doc="the nominal slip law at the velocity a model of the servo loop predicts from the reference",
    pack=pack,
    state_size=Fixed(len(STATE)),
    initial_state=_initial_state,
    reads=("x_ref", "v_ref", "u_r_prev"),
    for_run=for_run,
    takes_nominal=True,
)

FEEDFORWARD_ADAPTIVE = dataclasses.replace(
    FEEDFORWARD,
    name="feedforward-adaptive",
    params=FeedforwardParams(adapt_rate_per_s=2.0),
    doc="feedforward whose friction level is learnt from the feedback u_r (feedback-error learning, 2/s)",
    learns=True,
)
