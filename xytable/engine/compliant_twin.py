"""The compliant table's twin: each axis' rotor and carriage on the screw's spring, without MuJoCo.

It repeats what MuJoCo does with ``models/compliant.xml`` under the Euler
integrator (no joint damping, so semi-implicit: v += h a, then q += h v),
in MuJoCo's order: the tendon's length, its dead-band spring
(:func:`xytable.physics.screw.spring`), the passive forces the step adds
(the screw's damper and the friction on each side), the motor's torque,
the inverse of the diagonal inertia.  ``tests/test_compliant.py`` holds an
open-loop peer of MuJoCo's tendon step, written apart from this one.
:func:`advance_compliant_batch` runs a batch of tables of one layout: the
batched Gymnasium environment.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.core.law import Words
from xytable.engine.layout import ROWS, SCREW_HI, SCREW_K, SCREW_LO, STATUS
from xytable.physics.screw import spring

step_compliant: Any = None  # bound by each engine to xytable.engine.step_compliant.step_compliant


def advance_compliant(
    ctx: Words,
    inp: Words,
    rec: Words,
    drec: Words,
    lay: Any,
    state: Any,
    first: int,
    n_steps: int,
    inv: Any,
    gear: float,
    h: float,
) -> None:
    """Physics steps ``first`` .. ``first + n_steps - 1`` of a closed or open loop on the compliant table, from
    ``state`` (rotor, carriage, rotor rate, carriage rate of X then Y: m, m/s), left at the end; ``inv`` the
    inverse inertias of the four bodies (MuJoCo's), in the same order.  Stops once STATUS is set."""
    qm0, qc0, vm0, vc0 = float(state[0]), float(state[1]), float(state[2]), float(state[3])
    qm1, qc1, vm1, vc1 = float(state[4]), float(state[5]), float(state[6]), float(state[7])
    ax, ay = lay.x.block, lay.y.block
    k0, lo0, hi0 = ctx[ax + SCREW_K], ctx[ax + SCREW_LO], ctx[ax + SCREW_HI]
    k1, lo1, hi1 = ctx[ay + SCREW_K], ctx[ay + SCREW_LO], ctx[ay + SCREW_HI]
    for i in range(first, first + n_steps):
        s = (qm0, qc0, vm0, vc0, qm1, qc1, vm1, vc1)
        pr0, pc0, pr1, pc1, c0, c1 = step_compliant(ctx, inp, rec, drec, lay, i, 0, s, h)
        if ctx[STATUS] != 0.0:
            break
        # MuJoCo's order: the tendon's spring (J^T f: +f on the rotor, -f on the carriage), the callback's
        # forces added to it, then the actuator's gear * ctrl; a diagonal inertia, inverted once.
        s0 = spring(qm0 + -1.0 * qc0, k0, lo0, hi0)
        s1 = spring(qm1 + -1.0 * qc1, k1, lo1, hi1)
        vm0 += h * (((s0 + pr0) + gear * c0) * inv[0])
        vc0 += h * ((-s0 + pc0) * inv[1])
        vm1 += h * (((s1 + pr1) + gear * c1) * inv[2])
        vc1 += h * ((-s1 + pc1) * inv[3])
        qm0 += h * vm0
        qc0 += h * vc0
        qm1 += h * vm1
        qc1 += h * vc1
    state[0], state[1], state[2], state[3] = qm0, qc0, vm0, vc0
    state[4], state[5], state[6], state[7] = qm1, qc1, vm1, vc1


def integrate_compliant(
    ctx: Words, inp: Words, rec: Words, drec: Words, lay: Any, n_steps: int, q0: float, q1: float, inv: Any,
    gear: float, h: float,
) -> None:  # fmt: skip
    """Run ``n_steps`` physics steps from rest with both bodies of each axis at (q0, q1), the nut centred."""
    state = np.zeros(8)
    state[0], state[1], state[4], state[5] = q0, q0, q1, q1
    advance_compliant(ctx, inp, rec, drec, lay, state, 0, n_steps, inv, gear, h)


def advance_compliant_batch(
    ctxs: Any, inp: Words, recs: Any, drecs: Any, lay: Any, states: Any, counts: Any, lo: int, hi: int,
    substeps: int, inv: Any, gear: float, h: float,
) -> None:  # fmt: skip
    """Tables ``lo`` .. ``hi - 1`` of a batch of one layout and one input: table ``j`` (its context ``ctxs[j]``,
    records ``recs[j]`` and ``drecs[j]``, state ``states[j]`` as :func:`advance_compliant` keeps it) runs
    ``counts[j]`` samples of ``substeps`` physics steps on from the sample its record has reached."""
    for j in range(lo, hi):
        if counts[j] > 0:
            ctx = ctxs[j]
            first = int(ctx[ROWS]) * substeps
            advance_compliant(ctx, inp, recs[j], drecs[j], lay, states[j], first, counts[j] * substeps, inv, gear, h)
