"""A disturbance observer: the friction estimated from the motion, whatever law makes it.

The axis' nominal model is a mass, M dv/dt = u - F.  Over the sample that
ended at k the force applied was the command of sample k-2 (the servo's
one-sample hold), so

    F_est[k] = u[k-2] - M (v_m[k] - v_m[k-1]) / T

and the observer's output is F_est through a Q-filter: ``order`` first-order
stages of bandwidth ``bandwidth_hz`` (order 2: critically damped).  ``u``
here is the feedback u_r plus the observer's own output, not the whole
command, so that in a sum (``feedforward+dob``) the observer estimates what
the other compensator left, instead of compensating the friction twice.

With the paper's 1 cm/s velocity converter one quantum is M dv/T = 677 N on
X, so the observer must average over many samples: by name its bandwidth is
3 Hz with ``paper`` sensors (the velocity quantum then adds about 1 N of
noise) and 100 Hz with an encoder or ideal sensors.  That is why, on the
paper's sensors, it cannot follow the friction's sign flip at a reversal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from xytable.core.law import Block, CompensatorLaw, Fixed, Words
from xytable.core.signals import U_R_PREV, V_MEAS
from xytable.core.validate import InputError, check_number

MAX_BANDWIDTH_SAMPLES = 0.05  # bandwidth x sample time: 200 Hz at 250 us; above, two samples of delay destabilise it


@dataclass(frozen=True)
class DobParams:
    """The observer's nominal axis and its Q-filter."""

    mass_kg: float = 16.916142205535994  # X's; by name each axis gets its own
    bandwidth_hz: float | None = None  # None: the run's sensor model's dob_bandwidth_hz, 100 Hz otherwise
    order: int = 2
    sample_s: float = 250e-6

    def __post_init__(self) -> None:
        check_number("DobParams", "mass_kg", self.mass_kg, positive=True, allow_zero=False)
        check_number("DobParams", "sample_s", self.sample_s, positive=True, allow_zero=False)
        if self.bandwidth_hz is not None:
            check_number("DobParams", "bandwidth_hz", self.bandwidth_hz, positive=True, allow_zero=False)
            if self.bandwidth_hz * self.sample_s > MAX_BANDWIDTH_SAMPLES:
                raise InputError(
                    f"DobParams.bandwidth_hz = {self.bandwidth_hz:g} Hz is too fast for a {self.sample_s * 1e6:g} us "
                    f"sample: with two samples of delay the observer loop is unstable above "
                    f"{MAX_BANDWIDTH_SAMPLES / self.sample_s:g} Hz"
                )
        if self.order not in (1, 2) or isinstance(self.order, bool):
            raise InputError(f"DobParams.order must be 1 or 2, got {self.order!r}")


WORDS = Block("mass_kg", "inv_sample", "alpha", "order")
MASS, INV_T, ALPHA, ORDER = WORDS
STATE = Block("pending_n", "v_last_m_s", "stage1_n", "stage2_n", "out_n")
PENDING, V_LAST, STAGE1, STAGE2, OUT = STATE


def pack(p: DobParams) -> list[float]:
    hz = 100.0 if p.bandwidth_hz is None else p.bandwidth_hz
    return WORDS.pack(
        mass_kg=p.mass_kg,
        inv_sample=1.0 / p.sample_s,
        alpha=1.0 - math.exp(-2.0 * math.pi * hz * p.sample_s),
        order=p.order,
    )


def dob_compensation(ctx: Words, p: int, s: int, sig: int) -> float:
    """Kernel: one sample of the observer; returns its friction estimate (N)."""
    v = ctx[sig + V_MEAS]
    commanded = ctx[sig + U_R_PREV] + ctx[s + OUT]  # u_r + this law's output, of sample k-1
    estimate = ctx[s + PENDING] - ctx[p + MASS] * (v - ctx[s + V_LAST]) * ctx[p + INV_T]  # PENDING: of k-2
    a = ctx[p + ALPHA]
    out = ctx[s + STAGE1] + a * (estimate - ctx[s + STAGE1])
    ctx[s + STAGE1] = out
    if ctx[p + ORDER] == 2.0:
        out = ctx[s + STAGE2] + a * (out - ctx[s + STAGE2])
        ctx[s + STAGE2] = out
    ctx[s + PENDING], ctx[s + V_LAST], ctx[s + OUT] = commanded, v, out
    return out


def for_run(law: CompensatorLaw, run: Any) -> CompensatorLaw:
    hz = run.servo.sensor.dob_bandwidth_hz if law.params.bandwidth_hz is None else law.params.bandwidth_hz
    return law.with_params(mass_kg=run.mass_kg, bandwidth_hz=hz, sample_s=run.servo.sample_s)  # type: ignore[return-value]


DOB = CompensatorLaw(
    name="dob",
    kernel=dob_compensation,
    params=DobParams(),
    doc="a disturbance observer on the nominal mass, with a Q-filter (3 Hz on paper sensors, 100 Hz on an encoder)",
    pack=pack,
    state_size=Fixed(len(STATE)),
    reads=("v_meas", "u_r_prev"),
    for_run=for_run,
)
