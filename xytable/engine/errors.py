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
            f"{ctx[L.STATUS_Q_Y]:.4g}) m left the +-{ctx[L.TRAVEL]} m travel; {hint}"
        )
    if status == L.STATUS_SATURATED:
        return DivergenceError(
            f"the loop diverged: the amplifier has been saturated for {int(ctx[L.SATURATED])} samples in a row "
            f"(sample {int(ctx[L.STATUS_AT])}); the gains kp/kv/ti make the cascade unstable"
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
