"""A reference that was logged, not generated: a machine's commanded positions, one row per servo sample.

Not registered by name: it is made from a log's columns (``xytable identify
--fit loop``), so that the simulated loop follows the very reference the
machine's loop followed.  Velocity and acceleration are the log's central
differences (``numpy.gradient``) unless the log gives the velocity.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from xytable.core.validate import InputError
from xytable.paths.base import Path
from xytable.paths.families import Family, Tracking


@dataclass(frozen=True, eq=False)  # eq=False: hashed by identity, so the run's reference cache can hold it
class Logged(Path):
    """``x_m`` (n, 2) sampled every ``sample_s``; ``v_m_s`` (n, 2) if the log has it."""

    name: ClassVar[str] = "logged"
    doc: ClassVar[str] = "a logged reference, one row per servo sample"
    default_periods: ClassVar[float] = 1.0
    run_in_periods: ClassVar[float] = 0.0
    start_anywhere: ClassVar[bool] = False

    x_m: np.ndarray = field(repr=False)
    sample_s: float = 250e-6
    v_m_s: np.ndarray | None = field(default=None, repr=False)
    _a_m_s2: np.ndarray = field(init=False, repr=False, compare=False)  # set by __post_init__

    def families(self) -> tuple[Family, ...]:
        return (Tracking(),)

    def __post_init__(self) -> None:
        x = np.asarray(self.x_m, dtype=float)
        if x.ndim != 2 or x.shape[1] != 2 or len(x) < 2 or not np.all(np.isfinite(x)):
            raise InputError(f"a logged reference is (n >= 2, 2) finite positions, got shape {x.shape}")
        v = np.gradient(x, self.sample_s, axis=0) if self.v_m_s is None else np.asarray(self.v_m_s, dtype=float)
        if v.shape != x.shape or not np.all(np.isfinite(v)):
            raise InputError(f"a logged reference velocity is (n, 2) finite, like its positions {x.shape}")
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "v_m_s", v)
        object.__setattr__(self, "_a_m_s2", np.gradient(v, self.sample_s, axis=0))  # once: streams sample in chunks

    @property
    def period_s(self) -> float:
        return len(self.x_m) * self.sample_s

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The logged rows at the sample times ``t`` (the last row held after the log ends)."""
        k = np.clip(np.rint(np.asarray(t, dtype=float) / self.sample_s).astype(int), 0, len(self.x_m) - 1)
        v = self.v_m_s
        if v is None:  # __post_init__ always sets it: only a Logged made around its constructor lacks it
            raise RuntimeError("a Logged reference without its velocity: make it through Logged(...)")
        return self.x_m[k], v[k], self._a_m_s2[k]

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "samples": len(self.x_m), "sample_s": self.sample_s}
