"""Repetitive control (Tomizuka's prototype form), learnt in the force domain, for periodic paths.

On a periodic path the friction's error repeats every period of N samples.
A buffer of one period holds u_c by phase; each sample the slot ``lead``
samples back is corrected through a Q-filter by the error now:

    u[k - lead] <- q (u[k - lead] + gain e_f[k]),   u_c[k] = u[k mod N]

with e_f the feedback force u_r less its inertial part (the force a model of
the loop commands on the reference, :mod:`xytable.control.loop_model`),
low-passed at ``cutoff_hz``: the position error as the servo has already
turned it into force, less what the mass needs, so that what the buffer
learns is friction.  Learning from the
position error itself was tried first and diverges here (G 309 -> 1159 um
over 15 revolutions at k_r = 400 N/m): the PI velocity loop rejects a
steady force, so from force to position error the loop turns the phase by
up to 90 degrees and no single lead fits the whole period.  In the force
domain the loop passes u_c to -u_r with little phase at the period's
harmonics, so the update converges.  q < 1 forgets what the quantized
sensors' noise would otherwise pile up in the buffer.  Each slot is kept
within +-``max_n``, twice the nominal static friction
(:mod:`xytable.control.learning`): with q = 0.98 an unbounded slot can
reach gain / (1 - q) = 10 times u_r.  A path without a period is refused;
by name, the period is the run's path's.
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
from xytable.core.law import Block, CompensatorLaw, Words
from xytable.core.signals import U_R_PREV, V_REF, X_REF, K
from xytable.core.validate import InputError, check_number

MAX_PERIOD_SAMPLES = 1 << 20  # 262 s at 250 us: the buffer's bound


@dataclass(frozen=True)
class RepetitiveParams:
    period_s: float = 2.0  # by name: the path's
    gain: float = 0.2  # of u_r, per period
    lead_s: float = 0.0
    q: float = 0.98
    cutoff_hz: float = 20.0
    sample_s: float = 250e-6
    max_n: float = 7.6  # each slot's bound: 2 Fs of Table 1 (by name, of the run's nominal friction)
    loop: LoopModel = dataclasses.field(default_factory=LoopModel)  # whose command is the inertia (by name, the run's)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "loop":
                continue
            check_number(
                "RepetitiveParams", f.name, getattr(self, f.name), positive=True, allow_zero=f.name == "lead_s"
            )
        if not self.q <= 1.0:
            raise InputError(f"RepetitiveParams.q must be at most 1, got {self.q}")
        n = round(self.period_s / self.sample_s)
        if not 2 <= n <= MAX_PERIOD_SAMPLES:
            raise InputError(f"RepetitiveParams.period_s = {self.period_s:g} s: the buffer needs 2..2^20 samples")
        if self.lead_s >= self.period_s:
            raise InputError(f"RepetitiveParams.lead_s ({self.lead_s}) must be shorter than the period")


WORDS = Block("n", "gain", "lead", "q", "alpha", "max", ("loop", len(loop_model.WORDS)))
N, GAIN, LEAD, Q, ALPHA, MAX, LOOP_AT = WORDS
# State: the filtered error, the loop model's, then the period's buffer (its length is the period's).
STATE = Block("e_filt", ("model", len(loop_model.STATE)))
E_FILT, MODEL_AT = STATE
BUFFER = len(STATE)


def pack(p: RepetitiveParams) -> list[float]:
    return WORDS.pack(
        n=round(p.period_s / p.sample_s),
        gain=p.gain,
        lead=round(p.lead_s / p.sample_s),
        q=p.q,
        alpha=1.0 - math.exp(-2.0 * math.pi * p.cutoff_hz * p.sample_s),
        max=p.max_n,
        loop=p.loop.words(),
    )


def repetitive_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: correct the slot ``lead`` back by the filtered error, then return this phase's u_c (N)."""
    n = ctx[p + N]
    k = ctx[sig + K]
    friction = ctx[sig + U_R_PREV] - inertial_force(ctx, p + LOOP_AT, s + MODEL_AT)
    advance_loop(ctx, p + LOOP_AT, s + MODEL_AT, ctx[sig + X_REF], ctx[sig + V_REF])
    e = ctx[s + E_FILT] + ctx[p + ALPHA] * (friction - ctx[s + E_FILT])
    ctx[s + E_FILT] = e
    back = k - ctx[p + LEAD]
    if back >= 0.0:
        j = s + BUFFER + int(back - n * ((back / n) // 1.0))
        u = ctx[p + Q] * (ctx[j] + ctx[p + GAIN] * e)
        bound = ctx[p + MAX]
        ctx[j] = bound if u > bound else -bound if u < -bound else u
    return ctx[s + BUFFER + int(k - n * ((k / n) // 1.0))]


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    """By name: one period of the run's path, at the servo's sample; a path without one is refused."""
    try:
        period = float(run.path.period_s)
    except (AttributeError, NotImplementedError, TypeError):
        period = math.nan
    if not math.isfinite(period) or period <= 0:
        raise InputError(f"repetitive control needs a periodic path; {getattr(run.path, 'name', run.path)!r} has none")
    return law.with_params(
        period_s=period,
        sample_s=run.servo.sample_s,
        max_n=learner_bound_n(run),  # type: ignore[return-value]
        loop=LoopModel.of_run(run),
    )


def state_size(p: RepetitiveParams) -> int:
    return BUFFER + round(p.period_s / p.sample_s)


def learned(_p: RepetitiveParams, state: Any) -> dict[str, float]:
    """What the buffer holds: the rms over the period of the u_c it has learned (N)."""
    buffer = np.asarray(state[BUFFER:], dtype=float)
    return {"buffer_rms_n": float(np.sqrt(np.mean(buffer * buffer)))}


REPETITIVE = CompensatorLaw(
    name="repetitive",
    kernel=repetitive_compensation,
    params=RepetitiveParams(),
    doc="repetitive control: u_c by phase, learnt from the last period's error (periodic paths only)",
    pack=pack,
    state_size=state_size,
    reads=("u_r_prev", "k", "x_ref", "v_ref"),
    for_run=for_run,
    learns=True,
    reports=learned,
)
