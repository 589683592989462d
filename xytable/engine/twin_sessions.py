"""Step-wise runs of the twins: the rigid twin's sessions of each engine, and the compliant twin's.

An engine opens a session on the twin through :func:`python_twin_session`
or :func:`fast_twin_session`, which pick the rigid twin's session
(:class:`xytable.engine.python_engine.TwinSession`,
:class:`xytable.engine.compiled.TwinSession`) or, on the compliant table,
:func:`xytable.engine.compliant_twin.advance_compliant` from the state it
keeps: rotor, carriage, rotor rate, carriage rate of X then Y.  A session's
``advance(n)`` runs ``n`` physics steps (a step-wise run's caller asks for
whole samples, ``substeps`` steps each), so stepping a run sample by sample
gives the whole run's records bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.core import interrupts
from xytable.engine import compiled, compliant_twin, python_engine
from xytable.engine import layout as L
from xytable.engine.context import EngineUnavailable, Setup
from xytable.engine.kernels import rebind


def python_twin_session(setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> Any:
    """The Python engine's session on the twin of ``setup``'s table."""
    if setup.compliant:
        return PythonCompliantSession(setup, start_m, fine_substeps)
    return python_engine.TwinSession(setup, start_m, fine_substeps)


def fast_twin_session(setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> Any:
    """The compiled engine's session on the twin of ``setup``'s table."""
    if setup.compliant:
        return FastCompliantSession(setup, start_m, fine_substeps)
    return compiled.TwinSession(setup, start_m, fine_substeps)


def _at_rest(start_m: tuple[float, float], fine_substeps: int) -> list[float]:
    """The compliant twin's state at rest at ``start_m``, both bodies of each axis there (the nut centred)."""
    if fine_substeps != 1:
        raise EngineUnavailable("the compliant twin repeats MuJoCo's own steps: fine_substeps must be 1")
    q0, q1 = float(start_m[0]), float(start_m[1])
    return [q0, q0, 0.0, 0.0, q1, q1, 0.0, 0.0]


class FastCompliantSession:
    """A step-wise run of the compiled compliant twin: its state kept between advances in an array."""

    def __init__(self, setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> None:
        self.state = np.array(_at_rest(start_m, fine_substeps))
        self._advance = compiled.served(setup).twin_compliant_advance
        self.ctx, self._substeps = setup.ctx, setup.substeps
        assert setup.drive_rec is not None  # a compliant setup has its drive record
        self._arrays = (
            setup.inp.reshape(-1),
            setup.rec.reshape(-1),
            setup.drive_rec.reshape(-1),
            L.run_offsets(setup.ctx),
        )
        self._constants = python_engine.compliant_constants(setup)

    def advance(self, n: int) -> None:
        first = int(self.ctx[L.ROWS]) * self._substeps
        self._advance(self.ctx, *self._arrays, self.state, first, n, *self._constants)

    def detach(self) -> None:
        """Nothing outside this session holds the context."""


class PythonCompliantSession:
    """A step-wise run of the compliant twin in CPython: its context a list copied back into ``setup.ctx``
    after each :meth:`advance`, as the rigid twin's Python session does."""

    def __init__(self, setup: Setup, start_m: tuple[float, float], fine_substeps: int) -> None:
        self.state = _at_rest(start_m, fine_substeps)
        self.setup = setup
        self.ctx, inp, rec, drec, lay, step_fn = python_engine.compliant_views(setup)
        self._advance = rebind(compliant_twin.advance_compliant, {"step_compliant": step_fn})
        self._arrays = (inp, rec, drec, lay)
        self._constants = python_engine.compliant_constants(setup)

    def advance(self, n: int) -> None:
        ctx = self.ctx
        first = int(ctx[L.ROWS]) * self.setup.substeps
        with interrupts.deferred():
            python_engine.on_copy(self.setup, ctx, self._advance, ctx, *self._arrays, self.state, first, n,
                                  *self._constants)  # fmt: skip

    def detach(self) -> None:
        """Nothing outside this session holds the context."""
