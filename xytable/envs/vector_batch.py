"""What the batched environment's one compiled call takes on each twin: the tables' states, their records'
arrays, the kernel and its constants.

The rigid twin (``analytic``) keeps (q, v) of each axis and runs
:func:`xytable.engine.twin.advance_batch`, one physics step a sample; the
compliant one (``compliant-analytic``) keeps the rotor and the carriage of
each axis, fills a second record of the motor side, and runs
:func:`xytable.engine.compliant_twin.advance_compliant_batch`, ``substeps``
physics steps a sample.  Either is the kernel a serial step-wise run of the
same twin advances by, so the tables repeat the serial environment bit for bit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.engine import words as W
from xytable.engine.compiled import Compiled
from xytable.engine.context import Setup
from xytable.engine.python_engine import compliant_constants
from xytable.engine.twin import constants


class RigidBatch:
    """The rigid twin's tables: (x, y, vx, vy) each (m, m/s), ``twin_batch``."""

    drecs: np.ndarray | None = None  # no motor side

    def __init__(self, first: Setup, n: int, fine_substeps: int) -> None:
        self.states = np.zeros((n, 4))
        self.constants = constants(first, fine_substeps)

    @staticmethod
    def kernel(built: Compiled) -> Any:
        return built.twin_batch

    def arrays(self, ctxs: np.ndarray, inp: np.ndarray, recs: np.ndarray, lay: Any) -> tuple[Any, ...]:
        """The call's arrays before the counts: each table's context, the input, records, layout and state."""
        return ctxs, inp, recs, lay, self.states

    def at_rest(self, j: int, start_m: tuple[float, float]) -> None:
        self.states[j] = (*start_m, 0.0, 0.0)

    def drive_record(self, j: int) -> np.ndarray | None:
        return None

    @staticmethod
    def bytes_per_sample() -> int:
        return W.RECORD_WIDTH * 8


class CompliantBatch:
    """The compliant twin's tables: rotor, carriage, rotor rate, carriage rate of X then Y (m, m/s), their
    drive records (``drecs``, the motor side), ``twin_compliant_batch``."""

    def __init__(self, first: Setup, n: int, n_samples: int) -> None:
        self.states = np.zeros((n, 8))
        self.drecs = np.full((n, n_samples, W.DRIVE_WIDTH), np.nan)
        self._flat = self.drecs.reshape(n, -1)
        self.constants = (first.substeps, *compliant_constants(first))

    @staticmethod
    def kernel(built: Compiled) -> Any:
        return built.twin_compliant_batch

    def arrays(self, ctxs: np.ndarray, inp: np.ndarray, recs: np.ndarray, lay: Any) -> tuple[Any, ...]:
        return ctxs, inp, recs, self._flat, lay, self.states

    def at_rest(self, j: int, start_m: tuple[float, float]) -> None:
        """Both bodies of each axis at the start, at rest, the nut centred: as a whole run starts."""
        q0, q1 = start_m
        self.states[j] = (q0, q0, 0.0, 0.0, q1, q1, 0.0, 0.0)

    def drive_record(self, j: int) -> np.ndarray | None:
        return self.drecs[j]

    @staticmethod
    def bytes_per_sample() -> int:
        return (W.RECORD_WIDTH + W.DRIVE_WIDTH) * 8
