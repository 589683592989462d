"""The analytic twin's integrator, written once: the Python engine runs it, the compiled engine compiles it.

Eq. 1 for each axis, M dv/dt = f - F(v), by MuJoCo's semi-implicit Euler
(v += h a, then x += h v), ``fine_substeps`` per physics step: with 1 it is
MuJoCo's own discretization of this rigid, uncoupled table, so it follows
the MJCF plant to rounding; more show the discretization error of the step.
``step`` is a placeholder for :func:`xytable.engine.step.step` as each engine
binds it, and ``advance`` for this module's own, so that a whole run, a
step-wise one and a batch of them run the same loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.core.law import Words
from xytable.engine.layout import GEAR, ROWS, STATUS

step: Any = None  # bound by each engine


def advance(
    ctx: Words,
    inp: Words,
    rec: Words,
    lay: Any,
    state: Any,
    first: int,
    n_steps: int,
    fine_substeps: int,
    m0: float,
    m1: float,
    gear: float,
    h: float,
) -> None:
    """Physics steps ``first`` .. ``first + n_steps - 1`` from ``state`` = (q0, q1, v0, v1) (m, m/s) at the
    start of step ``first``, substeps of ``h`` s; ``state`` is left at the end.  Stops once STATUS is set."""
    q0, q1, v0, v1 = float(state[0]), float(state[1]), float(state[2]), float(state[3])
    for i in range(first, first + n_steps):
        for sub in range(fine_substeps):
            fr0, fr1, c0, c1 = step(ctx, inp, rec, lay, i, sub, q0, q1, v0, v1, h)
            f0, f1 = gear * c0, gear * c1
            v0 += h * ((f0 - fr0) / m0)
            v1 += h * ((f1 - fr1) / m1)
            q0 += h * v0
            q1 += h * v1
        if ctx[STATUS] != 0.0:
            break
    state[0], state[1], state[2], state[3] = q0, q1, v0, v1


def integrate(
    ctx: Words,
    inp: Words,
    rec: Words,
    lay: Any,
    n_steps: int,
    fine_substeps: int,
    q0: float,
    q1: float,
    m0: float,
    m1: float,
    gear: float,
    h: float,
) -> None:
    """Run ``n_steps`` physics steps from rest at (q0, q1), substeps of ``h`` s; stops once STATUS is set."""
    state = np.zeros(4)
    state[0], state[1] = q0, q1
    advance(ctx, inp, rec, lay, state, 0, n_steps, fine_substeps, m0, m1, gear, h)


def constants(setup: Any, fine_substeps: int) -> tuple[int, float, float, float, float]:
    """The integrator's arguments after the state: substeps, the axes' masses (kg), gear, substep (s)."""
    m0, m1 = (a.mass_kg for a in setup.axes)
    return fine_substeps, m0, m1, float(setup.ctx[GEAR]), setup.timestep_s / fine_substeps


def advance_batch(
    ctxs: Any,
    inp: Words,
    recs: Any,
    lay: Any,
    states: Any,
    counts: Any,
    lo: int,
    hi: int,
    fine_substeps: int,
    m0: float,
    m1: float,
    gear: float,
    h: float,
) -> None:
    """Runs ``lo`` .. ``hi - 1`` of a batch of one layout and one input: run ``j`` (its context
    ``ctxs[j]``, record ``recs[j]`` and state ``states[j]``) takes ``counts[j]`` steps on from the sample its
    record has reached (one physics step per sample)."""
    for j in range(lo, hi):
        if counts[j] > 0:
            ctx = ctxs[j]
            advance(ctx, inp, recs[j], lay, states[j], int(ctx[ROWS]), counts[j], fine_substeps, m0, m1, gear, h)
