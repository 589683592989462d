"""The paper's "adaptive" network: the 5-5-1 tanh network learning in the loop, without the friction law.

Feedback-error learning (Kawato; Gomi and Kawato): the feedback controller's
output u_r is what the feedforward network failed to supply, so it is the
network's error signal.  Less, here, its inertial part, the force a model of
the loop commands on the reference (:mod:`xytable.control.loop_model`): on a
0.5 Hz circle that is 17 N against Fs = 3.8 N, and the network would
otherwise spend itself on inertia.  Every sample, with
e = (u_r - M a_model) / output_scale of the
previous sample, clipped to +-1.5 (a start-up transient must not teach it),
and the network's gradient at the inputs it had then,

    w <- (1 - eta lambda) w + eta e dy/dw,   each weight clipped to +-w_max

(a leakage and a projection keep the weights bounded), then the network is
evaluated on the new window of measured velocities.  It starts from the
offline weights (``initial``) or from scratch: output layer at zero, so
u_c = 0 at first, and the hidden layer at a small seeded draw that breaks
the symmetry between its units.

What it adds is clipped to +-``max_output_n``, twice the nominal static
friction: a network that has learnt the quantized velocity's chatter
otherwise drives the amplifier into a limit cycle of saturation (measured
with the paper's sensors on six of eight slow circles, feeds 0.03-0.13 m/s,
within 0.7-13 s).  Within that bound the loop stays linear and stable, so
the network cannot break it, whatever it learns.

A velocity code coarser than the input scale cannot show the network
friction's step at v = 0, and its teacher u_r then carries the loop's own
reaction to the code (M Kv times its error), which the network learns as
negative damping.  There it learns nothing and adds nothing
(``velocity_code_m_s``, by name the run's sensors'): with the paper's 1 cm/s
code, learning made G 1.4-3.2 times none's on eight slow circles, within
the bound (measured).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.control import loop_model
from xytable.control.learning import learner_bound_n
from xytable.control.loop_model import LoopModel, inertial_force
from xytable.control.loop_model import advance as advance_loop
from xytable.control.nn import mlp_forward
from xytable.control.nn_weights import NNWeights
from xytable.core.law import Block, CompensatorLaw, Fixed, Words
from xytable.core.signals import U_R_PREV, V_MEAS, V_REF, X_REF
from xytable.core.validate import InputError, InputTypeError, check_number

N_IN, N_HID = 5, 5
TEACH_MAX = 1.5  # the teacher's bound, in output scales (5.7 N)
N_W = N_HID * N_IN + N_HID + N_HID + 1  # W1, b1, W2, b2
W1, B1, W2, B2 = 0, N_HID * N_IN, N_HID * N_IN + N_HID, N_HID * N_IN + 2 * N_HID  # the MLP kernel's layout
HEADER = (2.0, float(N_HID), float(N_IN), float(N_HID), 1.0)  # layers, widest layer, sizes: what it reads first


@dataclass(frozen=True)
class NNOnlineParams:
    """Learning rate per sample, leakage, bound, scales, start, the loop it predicts through, its bound."""

    learning_rate: float = 1e-2
    leakage: float = 1e-4  # lambda: the pull of every weight towards 0, per unit of eta
    weight_bound: float = 100.0
    # 3 mm/s, steeper than the offline 0.1: friction's step at v = 0 is what the network must represent, and
    # an input this steep makes it one tanh wide.  Measured with an encoder over 20 revolutions (G, um, against
    # the offline network): 0.02 levelled at 28-31 on the default circle (offline 16), 0.003 at 13-16; on
    # LuGre 88 (offline 118), on drift 14 (49); better than 0.02 on five circles of 0.02-0.15 m.
    input_scale_m_s: float = 0.003
    output_scale_n: float = 3.8
    initial: NNWeights | None = None  # None: from scratch
    seed: int = 0
    # The teacher is u_r less its inertial part, the force a model of the loop commands on the reference
    # (xytable.control.loop_model): friction is what the network should learn, not inertia.  By name the
    # model is the run's servo and axis; its mass 0 (a law given as an object) teaches with u_r alone.
    loop: LoopModel = dataclasses.field(default_factory=lambda: LoopModel(mass_kg=0.0))
    max_output_n: float = 7.6  # what it may add: 2 Fs of Table 1 (by name, of the run's nominal friction)
    velocity_code_m_s: float = 0.0  # the velocity step it reads (by name, the run's sensors'); coarser than
    # input_scale_m_s, it cannot learn and adds nothing

    def __post_init__(self) -> None:
        for name in ("learning_rate", "weight_bound", "input_scale_m_s", "output_scale_n"):
            check_number("NNOnlineParams", name, getattr(self, name), positive=True, allow_zero=False)
        check_number("NNOnlineParams", "leakage", self.leakage, positive=True)
        check_number("NNOnlineParams", "velocity_code_m_s", self.velocity_code_m_s, positive=True)
        check_number("NNOnlineParams", "max_output_n", self.max_output_n, positive=True, allow_zero=False)
        if not isinstance(self.loop, LoopModel):
            raise InputTypeError(f"NNOnlineParams.loop must be a LoopModel, got {self.loop!r}")
        if self.learning_rate > 0.1:
            raise InputError(f"NNOnlineParams.learning_rate must be at most 0.1 per sample, got {self.learning_rate}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"NNOnlineParams.seed must be a whole number >= 0, got {self.seed!r}")
        if self.initial is not None and self.initial.sizes != [N_IN, N_HID, 1]:
            raise InputError(f"nn-online is the 5-5-1 network; the initial weights are {self.initial.sizes}")


WORDS = Block("eta", "decay", "bound", "inv_in", "out_scale", "max_out", ("loop", len(loop_model.WORDS)))
ETA, DECAY, BOUND, INV_IN, OUT_SCALE, MAX_OUT, LOOP_AT = WORDS
# State: the network as the MLP kernel (xytable.control.nn) reads it, its header then its weights; the window;
# the kernel's scratch rows, whose first is the hidden row of the last evaluation; the samples seen; the loop
# model's.
STATE = Block(("net", len(HEADER)), ("weights", N_W), ("window", N_IN), ("scratch", 2 * N_HID), "count",
              ("model", len(loop_model.STATE)))  # fmt: skip
NET, WEIGHTS, WINDOW, HIDDEN, COUNT, MODEL_AT = STATE


def blind(p: NNOnlineParams) -> bool:
    """Whether the velocity it reads is too coarse to learn from: then it learns nothing and adds nothing."""
    return p.velocity_code_m_s > p.input_scale_m_s


def pack(p: NNOnlineParams) -> list[float]:
    eta = 0.0 if blind(p) else p.learning_rate
    return WORDS.pack(
        eta=eta,
        decay=1.0 - eta * p.leakage,
        bound=p.weight_bound,
        inv_in=1.0 / p.input_scale_m_s,
        out_scale=p.output_scale_n,
        max_out=0.0 if blind(p) else p.max_output_n,
        loop=p.loop.words(),
    )


def initial_weights(p: NNOnlineParams) -> list[float]:
    """The starting weights in the state's order (W1 in input units scaled by input_scale)."""
    if p.initial is not None:
        (w1, b1), (w2, b2) = p.initial.layers
        scale = p.initial.output_scale_n / p.output_scale_n
        in_ratio = p.input_scale_m_s / p.initial.input_scale_m_s  # the same function of v with our input scale
        return [*(w1 * in_ratio).ravel(), *b1, *(w2 * scale).ravel(), *(b2 * scale)]
    rng = np.random.default_rng(p.seed)
    w1 = rng.normal(0.0, 1.0 / math.sqrt(N_IN), (N_HID, N_IN))
    return [*w1.ravel(), *np.zeros(N_HID), *np.zeros(N_HID), 0.0]


def initial_state(p: NNOnlineParams) -> list[float]:
    return STATE.pack(
        net=HEADER,
        weights=initial_weights(p),
        window=[0.0] * N_IN,
        scratch=[0.0] * (2 * N_HID),
        count=0.0,
        model=[0.0] * len(loop_model.STATE),
    )


def _clip(w: float, bound: float) -> float:
    return bound if w > bound else -bound if w < -bound else w


def learn(ctx: Words, p: int, s: int, e: float) -> None:
    """Kernel: one feedback-error step on the weights at ``ctx[s:]`` with the error ``e`` (scaled)."""
    eta, decay, bound = ctx[p + ETA], ctx[p + DECAY], ctx[p + BOUND]
    g = eta * e
    w = s + WEIGHTS
    for j in range(N_HID):
        h = ctx[s + HIDDEN + j]
        back = g * ctx[w + W2 + j] * (1.0 - h * h)
        for i in range(N_IN):
            k = w + W1 + j * N_IN + i
            ctx[k] = _clip(decay * ctx[k] + back * ctx[s + WINDOW + i], bound)
        ctx[w + B1 + j] = _clip(decay * ctx[w + B1 + j] + back, bound)
        ctx[w + W2 + j] = _clip(decay * ctx[w + W2 + j] + g * h, bound)
    ctx[w + B2] = _clip(decay * ctx[w + B2] + g, bound)


def online_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: learn from the last sample's u_r, log the weights when due, shift the window, evaluate (N)."""
    count = ctx[s + COUNT]
    if count > 0.0:  # the teacher: last sample's u_r less the inertial force the loop model commanded then
        e = (ctx[sig + U_R_PREV] - inertial_force(ctx, p + LOOP_AT, s + MODEL_AT)) / ctx[p + OUT_SCALE]
        # clipped to the friction's own size: a start-up transient must not teach the network its forces
        learn(ctx, p, s, TEACH_MAX if e > TEACH_MAX else -TEACH_MAX if e < -TEACH_MAX else e)
    advance_loop(ctx, p + LOOP_AT, s + MODEL_AT, ctx[sig + X_REF], ctx[sig + V_REF])
    ctx[s + COUNT] = count + 1.0
    for i in range(N_IN - 1, 0, -1):
        ctx[s + WINDOW + i] = ctx[s + WINDOW + i - 1]
    ctx[s + WINDOW] = ctx[sig + V_MEAS] * ctx[p + INV_IN]
    # the one MLP kernel, the offline network's; its first scratch row is the hidden row learn() reads next
    return _clip(ctx[p + OUT_SCALE] * mlp_forward(ctx, s + NET, s + WINDOW, s + HIDDEN), ctx[p + MAX_OUT])


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the axis' nominal mass and its servo, for the teacher's inertia; the bound on what it adds from
    the run's nominal friction (Table 1's unless identified)."""
    return law.with_params(
        loop=LoopModel.of_run(run),
        max_output_n=learner_bound_n(run),  # type: ignore[return-value]
        velocity_code_m_s=run.servo.velocity_code_m_s(run.params.table.screw_lead_m),
    )


def with_weights(law: CompensatorLaw, weights: Any) -> CompensatorLaw:
    """The law starting from ``weights`` (an offline network) instead of from scratch."""
    return law.with_params(initial=weights)  # type: ignore[return-value]


def learned(p: NNOnlineParams, state: Any) -> dict[str, float]:
    """What the network has learned: how far its weights moved from their start, |w - w0| / |w0|."""
    w0 = np.asarray(initial_weights(p))
    w = np.asarray(state[WEIGHTS : WEIGHTS + N_W], dtype=float)
    start = float(np.linalg.norm(w0)) or 1.0  # a start of all zeros (a user's): the change itself
    return {"weight_change_rel": float(np.linalg.norm(w - w0)) / start}


NN_ONLINE = CompensatorLaw(
    name="nn-online",
    kernel=online_compensation,
    params=NNOnlineParams(),
    doc="the 5-5-1 network learning in the loop by feedback-error learning (teacher: u_r), from scratch",
    pack=pack,
    state_size=Fixed(len(STATE)),
    initial_state=initial_state,
    reads=("v_meas", "u_r_prev", "x_ref", "v_ref"),
    for_run=for_run,
    with_weights=with_weights,
    uses_network=True,
    learns=True,
    reports=learned,
)
