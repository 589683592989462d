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

``feedforward-adaptive`` also learns the friction's level theta, which the
nominal curve gets wrong on a warm or worn table, from the feedback force
u_r.  Less the model's inertial force M a_model (its own command), u_r is
the loop's answer to every force on the axis but the servo's: the friction,
and what the compensators add, u - u_r.  Two more copies of the loop, at
rest on a zero reference (:func:`answer`), give its answer to u - u_r and
to the nominal curve F = F_slip(v_model) acting as a friction; the first
taken out leaves e, the answer to the friction alone (exactly, on a linear
axis with the model's loop), and theta is e's fit to the second, a, with
the curve as the instrument, over the last 1/rate (2/s: 0.5 s):

    theta = sum_k w_k e_k F_k / sum_k w_k a_k F_k,   w_k = exp(-rate (t - t_k)),

kept in [0, 2], so that what the law adds is bounded by twice the nominal
friction.  Its fixed point is that of feedback-error learning (Kawato:
d theta/dt = rate (u_r - M a_model) F / Fs^2, which stops where the residual
no longer correlates with F), but e does not depend on theta, so the fit
follows the last 0.5 s of data instead of forgetting its start at the
gradient's pace: that kept 1.6% of theta = 1 on a frictionless plant when
a circle's metrics began, 2.96 s in (G 4.6 um on 0.06 m at 0.4 Hz with an
encoder, none's 0.003 um; 21 um on 0.15 m at 0.77 m/s), and now theta is
under 1e-4 there.  The start is a prior of PRIOR_S of data: theta stays 1
until the loop has answered.  The inertial force must be taken out: it
averages out of the correlation with F over a revolution only if the
curve's velocity is the axis' own, and within one it swung the gradient's
theta by about rate M dv F / Fs^2 (left in, theta settled at 0.19 (X) and
0.36 (Y) on a frictionless plant, and at 0.35 and 0.54 with an earlier
first-order predictor's phase error).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from xytable.control import loop_model
from xytable.control.loop_model import ALPHA, KP, KV, SAMPLE, TI, LoopModel, inertial_force
from xytable.control.loop_model import advance as advance_loop
from xytable.core.law import Block, CompensatorLaw, Fixed, Words
from xytable.core.signals import U_PREV, U_R_PREV, V_REF, X_REF
from xytable.core.validate import InputTypeError, check_number
from xytable.physics.karnopp import slip_force
from xytable.physics.params import FrictionParams

N_FRICTION = len(dataclasses.fields(FrictionParams))


@dataclass(frozen=True)
class FeedforwardParams:
    """The friction curve fed forward (nominal Table 1) and the servo loop it predicts through."""

    friction: FrictionParams = dataclasses.field(default_factory=FrictionParams)
    loop: LoopModel = dataclasses.field(default_factory=LoopModel)  # by name, the run's
    # Learning of the friction's level (0: off): theta on the curve is the fit of the loop's answer to the
    # friction over the last 1/rate s (weights exp(-rate age)), kept in [THETA_MIN, THETA_MAX].
    adapt_rate_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.friction, FrictionParams):
            raise InputTypeError(f"FeedforwardParams.friction must be a FrictionParams, got {self.friction!r}")
        if not isinstance(self.loop, LoopModel):
            raise InputTypeError(f"FeedforwardParams.loop must be a LoopModel, got {self.loop!r}")
        check_number("FeedforwardParams", "adapt_rate_per_s", self.adapt_rate_per_s, positive=True)


# The slip law's words first (so slip_force reads them at p), the loop model's, then the learning's: a
# sample's weight over Fs^2 (0: no learning) and what the sums keep of their past, exp(-rate T).
WORDS = Block(("friction", N_FRICTION), ("loop", len(loop_model.WORDS)), "adapt", "keep")
_, LOOP_AT, ADAPT, KEEP = WORDS
# The loop at rest on a zero reference, answering a force d on the axis (its words in N: the loop model's
# in m/s and m/s^2 times the mass, which cancels): its position and velocity, its velocity-error integral,
# its own feedback force of the last sample, its filtered velocity.
ANSWER = Block("x", "v", "integral", "force", "vm")
AX, AV, AINTEGRAL, AFORCE, AVM = ANSWER
# State: the model's, theta and the last curve (N), the loop's answers to u - u_r and to the curve, and the
# fit's weighted sums (over Fs^2).  theta stays the 7th word (RunResult.compensator_states[axis][6]).
STATE = Block(
    ("model", len(loop_model.STATE)), "theta", "last", ("to_extra", len(ANSWER)), ("to_curve", len(ANSWER)),
    "num", "den",
)  # fmt: skip
MODEL_AT, THETA, LAST, TO_EXTRA, TO_CURVE, NUM, DEN = STATE
THETA_MIN, THETA_MAX = 0.0, 2.0
THETA_START = 1.0  # the nominal curve, until the loop has answered
PRIOR_S = 0.005  # what the start is worth: this long of data at the curve's static level


def pack(p: FeedforwardParams) -> list[float]:
    """The slip law's words first (so :func:`slip_force` reads them at ``p``), the loop model's, the learning's."""
    friction = [getattr(p.friction, f.name) for f in dataclasses.fields(FrictionParams)]
    fs = p.friction.static_pos_n
    keep = math.exp(-p.adapt_rate_per_s * p.loop.sample_s)
    return WORDS.pack(friction=friction, loop=p.loop.words(), adapt=(1.0 - keep) / (fs * fs), keep=keep)


def answer(ctx: Words, q: int, a: int, force: float) -> None:
    """Kernel: the loop (words at ``q``) at rest on a zero reference, state at ``a``, one sample on, with
    ``force`` (N) on the axis over the interval now starting beside its own last feedback force; its feedback
    force of this sample is then ``ctx[a + AFORCE]``.  :func:`loop_model.advance` with x_ref = v_ref = 0 and
    every word times the mass."""
    t, x, v = ctx[q + SAMPLE], ctx[a + AX], ctx[a + AV]
    vm = ctx[a + AVM] + ctx[q + ALPHA] * (v - ctx[a + AVM])
    e = -ctx[q + KP] * x - vm
    integral = ctx[a + AINTEGRAL] + t * e
    v1 = v + t * (ctx[a + AFORCE] + force)
    ctx[a + AX], ctx[a + AV], ctx[a + AINTEGRAL], ctx[a + AVM] = x + t * v1, v1, integral, vm
    ctx[a + AFORCE] = ctx[q + KV] * (e + integral / ctx[q + TI])


def feedforward_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: the (scaled) slip law at the loop model's velocity (N)."""
    theta = ctx[s + THETA]
    adapt = ctx[p + ADAPT]
    if adapt != 0.0:  # the last sample's answer to the friction, against that sample's curve
        residual = ctx[sig + U_R_PREV] - inertial_force(ctx, p + LOOP_AT, s + MODEL_AT)
        to_friction = residual - ctx[s + TO_EXTRA + AFORCE]
        last, keep = ctx[s + LAST], ctx[p + KEEP]
        num = keep * ctx[s + NUM] + adapt * to_friction * last
        den = keep * ctx[s + DEN] - adapt * ctx[s + TO_CURVE + AFORCE] * last
        ctx[s + NUM], ctx[s + DEN] = num, den
        if den > 0.0:
            theta = num / den
            theta = THETA_MIN if theta < THETA_MIN else THETA_MAX if theta > THETA_MAX else theta
            ctx[s + THETA] = theta
        # the forces over the interval now starting: u - u_r of the last sample, and its curve
        answer(ctx, p + LOOP_AT, s + TO_EXTRA, ctx[sig + U_PREV] - ctx[sig + U_R_PREV])
        answer(ctx, p + LOOP_AT, s + TO_CURVE, last)
    v = advance_loop(ctx, p + LOOP_AT, s + MODEL_AT, ctx[sig + X_REF], ctx[sig + V_REF])
    curve = slip_force(ctx, p, v)
    ctx[s + LAST] = curve
    return theta * curve


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the prediction runs through the run's own servo loop, on the run's nominal friction if it has
    one (an identified law)."""
    nominal = {} if run.nominal_friction is None else {"friction": run.nominal_friction}
    return law.with_params(loop=LoopModel.of_run(run), **nominal)  # type: ignore[return-value]


def _initial_state(p: FeedforwardParams) -> list[float]:
    prior = 1.0 - math.exp(-p.adapt_rate_per_s * PRIOR_S)  # PRIOR_S s of data with a = F = Fs
    answer_at_rest = [0.0] * len(ANSWER)
    return STATE.pack(
        model=[0.0] * len(loop_model.STATE),
        theta=THETA_START,
        last=0.0,
        to_extra=answer_at_rest,
        to_curve=answer_at_rest,
        num=prior * THETA_START,
        den=prior,
    )


def learned(_p: FeedforwardParams, state: Any) -> dict[str, float]:
    """What feedforward-adaptive has learned: theta, the friction's level on the nominal curve (1: nominal)."""
    return {"theta": float(state[THETA])}


FEEDFORWARD = CompensatorLaw(
    name="feedforward",
    kernel=feedforward_compensation,
    params=FeedforwardParams(),
    doc="the nominal slip law at the velocity a model of the servo loop predicts from the reference",
    pack=pack,
    state_size=Fixed(len(STATE)),
    initial_state=_initial_state,
    reads=("x_ref", "v_ref", "u_r_prev", "u_prev"),
    for_run=for_run,
    takes_nominal=True,
)

FEEDFORWARD_ADAPTIVE = dataclasses.replace(
    FEEDFORWARD,
    name="feedforward-adaptive",
    params=FeedforwardParams(adapt_rate_per_s=2.0),
    doc="feedforward whose friction level is fitted to the loop's answer to friction over the last 0.5 s (2/s)",
    learns=True,
    reports=learned,
)
