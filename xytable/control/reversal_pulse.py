"""Quadrant-glitch compensation as CNC controls do it: a decaying pulse at each commanded reversal.

When an axis reverses, the friction jumps from one side to the other while
the axis is momentarily stuck; the integrator needs tens of ms to follow,
which is the quadrant glitch.  The axis reverses well after its reference
does, so the reversal is taken where the velocity of a model of the loop
run on the reference (:mod:`xytable.control.loop_model`) changes sign.
There this law adds, in the new direction, A exp(-t / T), with
A = amplitude + accel_gain |a_ref| (a harder reversal, a bigger pulse).

``reversal-pulse-learn`` adapts A from how far the axis fell behind: over
``window_s`` after each reversal it averages the lag of the measured
position behind the model's, in the direction of motion (the glitch itself,
since the model is the loop without friction), and adds ``learn_gain`` (N/m)
times it to A, within [0, 2 Fs] (:mod:`xytable.control.learning`).  It
first learnt from the feedback force u_r less its inertial part, as
feedback-error learning does; but after a reversal u_r holds the sliding
friction, which a decaying pulse cannot remove, and that drove A to its
bound on every circle, with friction or without (measured).  The lag it
learns from is 50-200 µm, so a position code coarser than
:data:`LEARNABLE_CODE_M` cannot show it: there (the paper's 0.25 mm) it
keeps its starting amplitude, since learning from the code made G 1.23
times none's on 0.02 m at 0.1 m/s (measured).  The axis' own lag is no
guide: the quantized loop leaves a glitch of its own that no pulse removes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from math import exp
from typing import Any

from xytable.control import loop_model
from xytable.control.learning import learner_bound_n
from xytable.control.loop_model import LoopModel, model_position
from xytable.control.loop_model import advance as advance_loop
from xytable.core.law import Block, CompensatorLaw, Fixed, Words
from xytable.core.signals import A_REF, V_REF, X_MEAS, X_REF
from xytable.core.validate import check_number


@dataclass(frozen=True)
class PulseParams:
    amplitude_n: float = 3.8  # Fs: the friction's jump is Fs + Fc, the integrator carries part of it
    tau_s: float = 0.03
    accel_gain_n_s2_per_m: float = 0.0
    learn_gain: float = 0.0  # N of amplitude per m of mean lag over the window; 0: fixed amplitude
    window_s: float = 0.1
    max_amplitude_n: float = 7.6  # 2 Fs of Table 1 (by name, of the run's nominal friction)
    position_code_m: float = 0.0  # the position step it reads (by name, the run's sensors'); coarser than
    # LEARNABLE_CODE_M, it does not learn
    loop: LoopModel = dataclasses.field(default_factory=LoopModel)  # by name, the run's servo and axis

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "loop":
                continue
            zero_ok = f.name in ("accel_gain_n_s2_per_m", "learn_gain", "amplitude_n", "position_code_m")
            check_number("PulseParams", f.name, getattr(self, f.name), positive=True, allow_zero=zero_ok)


LEARN_GAIN_N_PER_M = 2e4  # 2 N more amplitude per 100 um of mean lag over the window
LEARNABLE_CODE_M = 10e-6  # a tenth of the smallest glitch it learns from: a coarser position code hides it

WORDS = Block("amplitude", "decay", "accel_gain", "learn_gain", "window", "max_amplitude",
              ("loop", len(loop_model.WORDS)))  # fmt: skip
AMP, DECAY, ACCEL, LEARN, WINDOW, MAX_AMP, LOOP_AT = WORDS
STATE = Block("direction", "pulse", "since", "lag_sum", "learned", ("model", len(loop_model.STATE)))
DIRECTION, PULSE, SINCE, LAG_SUM, LEARNED, MODEL_AT = STATE


def pack(p: PulseParams) -> list[float]:
    t = p.loop.sample_s
    learn = p.learn_gain if p.position_code_m <= LEARNABLE_CODE_M else 0.0
    return WORDS.pack(
        amplitude=p.amplitude_n,
        decay=exp(-t / p.tau_s),
        accel_gain=p.accel_gain_n_s2_per_m,
        learn_gain=learn,
        window=round(p.window_s / t),
        max_amplitude=p.max_amplitude_n,
        loop=p.loop.words(),
    )


def pulse_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: start a pulse where the predicted velocity changes sign, decay it, learn its amplitude."""
    # how far the axis is behind the frictionless loop's model at this sample, before the model moves on
    behind = model_position(ctx, s + MODEL_AT) - ctx[sig + X_MEAS]
    vp = advance_loop(ctx, p + LOOP_AT, s + MODEL_AT, ctx[sig + X_REF], ctx[sig + V_REF])
    direction = 1.0 if vp > 0.0 else -1.0 if vp < 0.0 else 0.0
    last = ctx[s + DIRECTION]
    n = ctx[s + SINCE]
    if direction != 0.0:
        if last != 0.0 and direction != last:  # a reversal: learn from the one before, start a new pulse
            if ctx[p + LEARN] != 0.0 and n >= ctx[p + WINDOW]:
                a = ctx[s + LEARNED] + ctx[p + LEARN] * ctx[s + LAG_SUM] / ctx[p + WINDOW]
                ctx[s + LEARNED] = 0.0 if a < 0.0 else ctx[p + MAX_AMP] if a > ctx[p + MAX_AMP] else a
            a_ref = ctx[sig + A_REF]
            ctx[s + PULSE] = direction * (ctx[s + LEARNED] + ctx[p + ACCEL] * (a_ref if a_ref > 0.0 else -a_ref))
            n, ctx[s + LAG_SUM] = 0.0, 0.0
        ctx[s + DIRECTION] = direction
    if n < ctx[p + WINDOW]:  # the lag in the direction of motion
        ctx[s + LAG_SUM] += behind if ctx[s + DIRECTION] > 0.0 else -behind
    ctx[s + SINCE] = n + 1.0
    out = ctx[s + PULSE]
    ctx[s + PULSE] = out * ctx[p + DECAY]
    return out


def initial_state(p: PulseParams) -> list[float]:
    """ "since" far past: nothing to learn before a reversal; then the loop model at rest."""
    return STATE.pack(
        direction=0.0, pulse=0.0, since=1e12, lag_sum=0.0, learned=p.amplitude_n, model=[0.0] * len(loop_model.STATE)
    )


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the run's servo and axis for the prediction and the inertia, and the bound from its nominal
    friction."""
    return law.with_params(
        loop=LoopModel.of_run(run),
        max_amplitude_n=learner_bound_n(run),  # type: ignore[return-value]
        position_code_m=run.servo.position_code_m(run.params.table.screw_lead_m),
    )


def learned(_p: PulseParams, state: Any) -> dict[str, float]:
    """What reversal-pulse-learn has learned: the pulse's height A before its acceleration term (N)."""
    return {"pulse_height_n": float(state[LEARNED])}


REVERSAL_PULSE = CompensatorLaw(
    name="reversal-pulse",
    kernel=pulse_compensation,
    params=PulseParams(),
    doc="a pulse A exp(-t/T) in the new direction at each commanded reversal (quadrant-glitch compensation)",
    pack=pack,
    state_size=Fixed(len(STATE)),
    initial_state=initial_state,
    reads=("x_ref", "v_ref", "a_ref", "x_meas"),
    for_run=for_run,
)
REVERSAL_PULSE_LEARN = dataclasses.replace(
    REVERSAL_PULSE,
    name="reversal-pulse-learn",
    params=PulseParams(learn_gain=LEARN_GAIN_N_PER_M),
    doc="reversal-pulse whose amplitude adapts from the feedback's work after each reversal",
    learns=True,
    reports=learned,
)
