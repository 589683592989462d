"""Quadrant-glitch compensation as CNC controls do it: a decaying pulse at each commanded reversal.

When an axis reverses, the friction jumps from one side to the other while
the axis is momentarily stuck; the integrator needs tens of ms to follow,
which is the quadrant glitch.  The axis reverses 1/Kp (167 ms) after its
reference does, so the reversal is taken where the reference velocity,
passed through the position loop Kp / (s + Kp), changes sign.  There this
law adds, in the new direction, A exp(-t / T), with A = amplitude +
accel_gain |a_ref| (a harder reversal, a bigger pulse).

``reversal-pulse-learn`` adapts A from what the feedback still had to do:
over ``window_s`` after each reversal it averages u_r less the force the
nominal mass needs for the predicted acceleration, in the direction of
motion (the friction the pulse left to the integrator), and adds
``learn_gain`` times it to A, within [0, 3 Fs].  The axis' own lag is no
guide: the quantized loop leaves a glitch of its own that no pulse removes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from math import exp
from typing import Any

from xytable.core.law import Block, CompensatorLaw, Words, check_number
from xytable.core.signals import A_REF, U_R_PREV, V_REF


@dataclass(frozen=True)
class PulseParams:
    amplitude_n: float = 3.8  # Fs: the friction's jump is Fs + Fc, the integrator carries part of it
    tau_s: float = 0.03
    accel_gain_n_s2_per_m: float = 0.0
    learn_gain: float = 0.0  # 0: fixed amplitude
    window_s: float = 0.1
    max_amplitude_n: float = 11.4  # 3 Fs
    kp_per_s: float = 6.0
    sample_s: float = 250e-6
    mass_kg: float = 16.916142205535994  # by name, the axis' own

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            zero_ok = f.name in ("accel_gain_n_s2_per_m", "learn_gain", "amplitude_n")
            check_number("PulseParams", f.name, getattr(self, f.name), positive=True, allow_zero=zero_ok)


WORDS = Block("amplitude", "decay", "accel_gain", "learn_gain", "window", "max_amplitude", "mass", "lag")
AMP, DECAY, ACCEL, LEARN, WINDOW, MAX_AMP, MASS, LAG = WORDS
STATE = Block("direction", "pulse", "since", "residual_sum", "learned", "v_pred", "a_pred")
DIRECTION, PULSE, SINCE, RESIDUAL, LEARNED, V_PRED, A_PRED = STATE


def pack(p: PulseParams) -> list[float]:
    return [p.amplitude_n, exp(-p.sample_s / p.tau_s), p.accel_gain_n_s2_per_m, p.learn_gain,
            round(p.window_s / p.sample_s), p.max_amplitude_n, p.mass_kg,
            1.0 - exp(-p.kp_per_s * p.sample_s)]  # fmt: skip


def pulse_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: start a pulse where the predicted velocity changes sign, decay it, learn its amplitude."""
    v = ctx[sig + V_REF]
    # u_r of the last sample against the acceleration predicted for it, before the prediction moves on
    residual = ctx[sig + U_R_PREV] - ctx[p + MASS] * ctx[s + A_PRED]
    vp = ctx[s + V_PRED] + ctx[p + LAG] * (v - ctx[s + V_PRED])
    ctx[s + V_PRED] = vp
    ctx[s + A_PRED] += ctx[p + LAG] * (ctx[sig + A_REF] - ctx[s + A_PRED])
    direction = 1.0 if vp > 0.0 else -1.0 if vp < 0.0 else 0.0
    last = ctx[s + DIRECTION]
    n = ctx[s + SINCE]
    if direction != 0.0:
        if last != 0.0 and direction != last:  # a reversal: learn from the one before, start a new pulse
            if ctx[p + LEARN] != 0.0 and n >= ctx[p + WINDOW]:
                a = ctx[s + LEARNED] + ctx[p + LEARN] * ctx[s + RESIDUAL] / ctx[p + WINDOW]
                ctx[s + LEARNED] = 0.0 if a < 0.0 else ctx[p + MAX_AMP] if a > ctx[p + MAX_AMP] else a
            a_ref = ctx[sig + A_REF]
            ctx[s + PULSE] = direction * (ctx[s + LEARNED] + ctx[p + ACCEL] * (a_ref if a_ref > 0.0 else -a_ref))
            n, ctx[s + RESIDUAL] = 0.0, 0.0
        ctx[s + DIRECTION] = direction
    if n < ctx[p + WINDOW]:  # what the feedback did beyond inertia, in the direction of motion
        ctx[s + RESIDUAL] += residual if ctx[s + DIRECTION] > 0.0 else -residual
    ctx[s + SINCE] = n + 1.0
    out = ctx[s + PULSE]
    ctx[s + PULSE] = out * ctx[p + DECAY]
    return out


def initial_state(p: PulseParams) -> list[float]:
    return [0.0, 0.0, 1e12, 0.0, p.amplitude_n, 0.0, 0.0]  # "since" far past: nothing to learn before a reversal


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: the servo's Kp and sample for the prediction, the axis' mass for the inertia."""
    return law.with_params(kp_per_s=run.servo.kp_per_s, sample_s=run.servo.sample_s, mass_kg=run.mass_kg)  # type: ignore[return-value]


REVERSAL_PULSE = CompensatorLaw(
    name="reversal-pulse",
    kernel=pulse_compensation,
    params=PulseParams(),
    doc="a pulse A exp(-t/T) in the new direction at each commanded reversal (quadrant-glitch compensation)",
    pack=pack,
    state_size=lambda _p: len(STATE),
    initial_state=initial_state,
    reads=("v_ref", "a_ref", "u_r_prev"),
    for_run=for_run,
)
REVERSAL_PULSE_LEARN = dataclasses.replace(
    REVERSAL_PULSE,
    name="reversal-pulse-learn",
    params=PulseParams(learn_gain=0.5),
    doc="reversal-pulse whose amplitude adapts from the feedback's work after each reversal",
)
