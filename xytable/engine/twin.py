"""The analytic twin's integrator, written once: the Python engine runs it, the compiled engine compiles it.

Eq. 1 for each axis, M dv/dt = f - F(v), by MuJoCo's semi-implicit Euler
(v += h a, then x += h v), ``fine_substeps`` per physics step: with 1 it is
MuJoCo's own discretization of this rigid, uncoupled table, so it follows
the MJCF plant to rounding; more show the discretization error of the step.
``step`` is a placeholder for :func:`xytable.engine.step.step` as each engine
binds it.
"""

from __future__ import annotations

from typing import Any

from xytable.core.law import Words
from xytable.engine.layout import STATUS

step: Any = None  # bound by each engine


def integrate(ctx: Words, inp: Words, rec: Words, lay: Any, n_steps: int, fine_substeps: int, q0: float,
              q1: float, m0: float, m1: float, gear: float, h: float) -> None:  # fmt: skip
    """Run ``n_steps`` physics steps from rest at (q0, q1), substeps of ``h`` s; stops once STATUS is set."""
    v0 = v1 = 0.0
    for i in range(n_steps):
        for sub in range(fine_substeps):
            fr0, fr1, c0, c1 = step(ctx, inp, rec, lay, i, sub, q0, q1, v0, v1, h)
            f0, f1 = gear * c0, gear * c1
            v0 += h * ((f0 - fr0) / m0)
            v1 += h * ((f1 - fr1) / m1)
            q0 += h * v0
            q1 += h * v1
        if ctx[STATUS] != 0.0:
            break
