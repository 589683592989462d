"""How a run fails: the loop diverged, or MuJoCo warned."""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.core.validate import InputError
from xytable.engine import faults
from xytable.engine import layout as L


class DivergenceError(InputError, RuntimeError):
    """The closed loop left the table's travel or produced a non-finite state."""


class MujocoWarningError(InputError, RuntimeError):
    """MuJoCo raised a warning (bad qacc, bad ctrl, ...) during a run."""


def status_error(ctx: np.ndarray, setup: Any = None) -> DivergenceError | faults.LawError | None:
    """The error a run's status word stands for, worded the same whichever engine set it (``setup``, the run's,
    names a failed law)."""
    status = ctx[L.STATUS]
    if status == L.STATUS_LAW:
        return faults.from_context(ctx, setup)
    if status == L.STATUS_TRAVEL:
        what, hint = ("the loop diverged", "check the gains") if ctx[L.SERVO] else ("the axis ran off", "less force")
        return DivergenceError(
            f"{what} at t = {ctx[L.STATUS_AT]:.4f} s: position ({ctx[L.STATUS_Q_X]:.4g}, "
            f"{ctx[L.STATUS_Q_Y]:.4g}) m left the +-{ctx[L.TRAVEL]} m travel; {cause(ctx, setup, travel=True) or hint}"
        )
    if status == L.STATUS_SATURATED:
        return DivergenceError(
            f"the loop diverged: the amplifier has been saturated for {int(ctx[L.SATURATED])} samples in a row "
            f"(sample {int(ctx[L.STATUS_AT])}); "
            + (cause(ctx, setup, travel=False) or "the gains kp/kv/ti make the cascade unstable")
        )
    if status == L.STATUS_LIMIT_CYCLE:
        sample_s = ctx[L.T_STEP] * ctx[L.SUBSTEPS]
        rate = ctx[L.FLIP_AVG] / sample_s
        return DivergenceError(
            f"the loop is in a limit cycle of saturation at t = {ctx[L.STATUS_AT] * sample_s:.4f} s:"
            f" the amplifier was saturated on {100 * ctx[L.SAT_AVG]:.0f}% of the last "
            f"{L.WATCH_SAMPLES * sample_s:g} s, jumping between its limits {rate:.0f} times a "
            "second; the gains kp/kv/ti (kv above all: one velocity code times M Kv may exceed the limit) make the "
            "sampled loop chatter; xytable loop shows its margins"
        )
    if status == L.STATUS_COMPENSATOR:
        return DivergenceError(
            f"the compensator's output became non-finite at sample {int(ctx[L.STATUS_AT])} "
            f"(t = {ctx[L.STATUS_AT] * ctx[L.T_STEP] * ctx[L.SUBSTEPS]:.4f} s): a learning compensator's weights "
            "diverged; lower its learning rate"
        )
    return None


BLAME_WINDOW = 400  # samples (0.1 s) before a divergence that say what drove it
NEAR_END = 0.05  # of the travel: a reference this close to its end leaves no room for an overshoot


def cause(ctx: np.ndarray, setup: Any, *, travel: bool) -> str | None:
    """What the last rows before a servo's divergence blame, where it is not the gains: a compensator whose
    output went past the amplifier's limit, or (``travel``) a reference so close to the travel's end that an
    overshoot left it.  None: the rows blame nothing else (or there are none: a batched env's)."""
    if setup is None or not ctx[L.SERVO]:
        return None
    end = int(min(ctx[L.ROWS], len(setup.rec)))
    rows, ref = setup.rec[max(0, end - BLAME_WINDOW) : end], setup.inp[max(0, end - BLAME_WINDOW) : end, :2]
    if not len(rows):
        return None
    limit = ctx[L.T_LIM] * ctx[L.GEAR]
    with np.errstate(invalid="ignore"):
        u_c = np.abs(rows[:, [L.R_UC_X, L.R_UC_Y]])
    if not np.all(u_c <= limit):  # past it, or not finite
        peak = float(np.nanmax(np.where(np.isfinite(u_c), u_c, np.inf)))
        return (
            f"the compensator's output reached {peak:.4g} N, past the amplifier's {limit:.4g} N: the compensator (its "
            "weights, scale, gains or learning) drove the loop there, not the servo's gains"
        )
    margin = ctx[L.TRAVEL] - float(np.max(np.abs(ref)))
    if travel and margin < NEAR_END * ctx[L.TRAVEL]:
        return (
            f"the reference comes within {margin * 1e3:.3g} mm of the travel's end, so the table's overshoot left "
            "it: give the path room (a smaller size), or a less overshooting loop"
        )
    return None
