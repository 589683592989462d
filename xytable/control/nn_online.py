"""The paper's "adaptive" network: the 5-5-1 tanh network learning in the loop, without the friction law.

Feedback-error learning (Kawato; Gomi and Kawato): the feedback controller's
output u_r is what the feedforward network failed to supply, so it is the
network's error signal.  Less, here, the force the nominal mass needs for
the acceleration the axis is predicted to have: on a 0.5 Hz circle that is
17 N against Fs = 3.8 N, and the network would otherwise spend itself on
inertia.  Every sample, with e = (u_r - M a_pred) / output_scale of the
previous sample, clipped to +-1.5 (a start-up transient must not teach it),
and the network's gradient at the inputs it had then,

    w <- (1 - eta lambda) w + eta e dy/dw,   each weight clipped to +-w_max

(a leakage and a projection keep the weights bounded), then the network is
evaluated on the new window of measured velocities.  It starts from the
offline weights (``initial``) or from scratch: output layer at zero, so
u_c = 0 at first, and the hidden layer at a small seeded draw that breaks
the symmetry between its units.  Every ``log_every_samples`` the weights
are copied into a log in the law's state (:func:`weight_log`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.control.nn_weights import NNWeights
from xytable.core.law import Block, CompensatorLaw, Words, check_number
from xytable.core.signals import A_REF, U_R_PREV, V_MEAS

N_IN, N_HID = 5, 5
TEACH_MAX = 1.5  # the teacher's bound, in output scales (5.7 N)
N_W = N_HID * N_IN + N_HID + N_HID + 1  # W1, b1, W2, b2
W1, B1, W2, B2 = 0, N_HID * N_IN, N_HID * N_IN + N_HID, N_HID * N_IN + 2 * N_HID


@dataclass(frozen=True)
class NNOnlineParams:
    """Learning rate per sample, leakage, bound, scales, start, and the weight log."""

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
    log_every_samples: int = 4000  # 1 s at 250 us
    log_capacity: int = 120
    # The teacher is u_r less the force the axis' nominal mass needs for the acceleration it will have
    # (the reference's, through the position loop Kp / (s + Kp)): friction is what the network should learn,
    # not inertia.  By name these are the run's axis mass and servo; mass 0 teaches with u_r alone.
    mass_kg: float = 0.0
    kp_per_s: float = 6.0
    sample_s: float = 250e-6

    def __post_init__(self) -> None:
        for name in ("learning_rate", "weight_bound", "input_scale_m_s", "output_scale_n"):
            check_number("NNOnlineParams", name, getattr(self, name), positive=True, allow_zero=False)
        check_number("NNOnlineParams", "leakage", self.leakage, positive=True)
        check_number("NNOnlineParams", "mass_kg", self.mass_kg, positive=True)
        for name in ("kp_per_s", "sample_s"):
            check_number("NNOnlineParams", name, getattr(self, name), positive=True, allow_zero=False)
        if self.learning_rate > 0.1:
            raise ValueError(f"NNOnlineParams.learning_rate must be at most 0.1 per sample, got {self.learning_rate}")
        for name in ("seed", "log_every_samples", "log_capacity"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name == "seed" else 1):
                raise ValueError(f"NNOnlineParams.{name} must be a whole number >= 1, got {value!r}")
        if self.initial is not None and self.initial.sizes != [N_IN, N_HID, 1]:
            raise ValueError(f"nn-online is the 5-5-1 network; the initial weights are {self.initial.sizes}")


WORDS = Block("eta", "decay", "bound", "inv_in", "out_scale", "log_every", "log_capacity", "mass", "lag")
ETA, DECAY, BOUND, INV_IN, OUT_SCALE, LOG_EVERY, LOG_CAPACITY, MASS, LAG = WORDS
# State: the weights, the window and hidden row of the last evaluation, then the weight log.
STATE = Block("weights", "window", "hidden", "count", "logged", "a_pred", "log")
WEIGHTS, WINDOW, HIDDEN = 0, N_W, N_W + N_IN
COUNT, LOGGED, A_PRED, LOG = (N_W + N_IN + N_HID + i for i in range(4))


def pack(p: NNOnlineParams) -> list[float]:
    eta = p.learning_rate
    return [eta, 1.0 - eta * p.leakage, p.weight_bound, 1.0 / p.input_scale_m_s, p.output_scale_n,
            float(p.log_every_samples), float(p.log_capacity), p.mass_kg,
            1.0 - math.exp(-p.kp_per_s * p.sample_s)]  # fmt: skip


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


def state_size(p: NNOnlineParams) -> int:
    return LOG + N_W * p.log_capacity


def initial_state(p: NNOnlineParams) -> list[float]:
    words = [0.0] * state_size(p)
    words[WEIGHTS : WEIGHTS + N_W] = [float(w) for w in initial_weights(p)]
    return words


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


def forward(ctx: Words, s: int) -> float:
    """Kernel: the network on the window at ``ctx[s + WINDOW:]``; keeps the hidden row for the next step."""
    w = s + WEIGHTS
    out = ctx[w + B2]
    for j in range(N_HID):
        acc = ctx[w + B1 + j]
        for i in range(N_IN):
            acc += ctx[w + W1 + j * N_IN + i] * ctx[s + WINDOW + i]
        h = math.tanh(acc)
        ctx[s + HIDDEN + j] = h
        out += ctx[w + W2 + j] * h
    return out


def online_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: learn from the last sample's u_r, log the weights when due, shift the window, evaluate (N)."""
    count = ctx[s + COUNT]
    if count > 0.0:  # the teacher: last sample's u_r less the inertia of last sample's predicted acceleration
        e = (ctx[sig + U_R_PREV] - ctx[p + MASS] * ctx[s + A_PRED]) / ctx[p + OUT_SCALE]
        # clipped to the friction's own size: a start-up transient must not teach the network its forces
        learn(ctx, p, s, TEACH_MAX if e > TEACH_MAX else -TEACH_MAX if e < -TEACH_MAX else e)
    ctx[s + A_PRED] += ctx[p + LAG] * (ctx[sig + A_REF] - ctx[s + A_PRED])
    every = ctx[p + LOG_EVERY]
    if count - every * ((count / every) // 1.0) == 0.0 and ctx[s + LOGGED] < ctx[p + LOG_CAPACITY]:
        at = s + LOG + int(ctx[s + LOGGED]) * N_W
        for i in range(N_W):
            ctx[at + i] = ctx[s + WEIGHTS + i]
        ctx[s + LOGGED] += 1.0
    ctx[s + COUNT] = count + 1.0
    for i in range(N_IN - 1, 0, -1):
        ctx[s + WINDOW + i] = ctx[s + WINDOW + i - 1]
    ctx[s + WINDOW] = ctx[sig + V_MEAS] * ctx[p + INV_IN]
    return ctx[p + OUT_SCALE] * forward(ctx, s)


def weight_log(state: Any, params: NNOnlineParams) -> np.ndarray:
    """The logged weights (n_logged, 36) from the law's final state words; row k is at sample k * log_every."""
    state = np.asarray(state, dtype=float)
    n = int(state[LOGGED])
    return state[LOG : LOG + n * N_W].reshape(n, N_W)


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the axis' nominal mass and its servo, for the teacher's inertia."""
    return law.with_params(mass_kg=run.mass_kg, kp_per_s=run.servo.kp_per_s, sample_s=run.servo.sample_s)  # type: ignore[return-value]


NN_ONLINE = CompensatorLaw(
    name="nn-online",
    kernel=online_compensation,
    params=NNOnlineParams(),
    doc="the 5-5-1 network learning in the loop by feedback-error learning (teacher: u_r), from scratch",
    pack=pack,
    state_size=state_size,
    initial_state=initial_state,
    reads=("v_meas", "u_r_prev", "a_ref"),
    for_run=for_run,
)
