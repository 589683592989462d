"""The engines as objects: the Python reference and the compiled step, by name.

Each runs a setup on MuJoCo, runs the twin, and opens a step-wise session on
an MjData or on the twin; :func:`pick` resolves ``auto`` to the compiled engine where it
runs.  Callers ask an engine what it can do (``releases_gil``) instead of
matching its name.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from xytable.core.validate import InputError
from xytable.engine import compiled, python_engine, twin_sessions
from xytable.engine.context import EngineUnavailable

AUTO = "auto"


@dataclass(frozen=True)
class Engine:
    """An engine: its name (what ``RunResult.engine`` says), whether its runs leave the GIL free (so a batch
    runs them on threads, not processes), and its three ways to run."""

    name: str
    releases_gil: bool
    run_mujoco: Callable[..., None]
    run_twin: Callable[..., None]
    session: Callable[..., Any]  # (model, data, setup) -> a session with ctx, advance(n), detach()
    twin_session: Callable[..., Any]  # (setup, start_m, fine_substeps) -> the same on the twin

    def available(self) -> bool:
        """Whether it runs here (the compiled one needs numba, and its build)."""
        if not self.releases_gil:
            return True
        try:
            compiled.compiled()
        except EngineUnavailable:
            return False
        return True


PYTHON = Engine(
    "python",
    False,
    python_engine.run_mujoco,
    python_engine.run_twin,
    python_engine.Session,
    twin_sessions.python_twin_session,
)
FAST = Engine("fast", True, compiled.run_mujoco, compiled.run_twin, compiled.Session, twin_sessions.fast_twin_session)
ENGINES = {e.name: e for e in (PYTHON, FAST)}
NAMES = (AUTO, *ENGINES)  # what a run's engine may be


def check_engine(name: str) -> str:
    if name not in NAMES:
        raise InputError(f"unknown engine {name!r}: choose one of {', '.join(NAMES)}")
    return name


def pick(name: str, setup: Any = None) -> Engine:
    """The engine ``name`` means here: ``auto`` is the compiled one where it runs (its step, and with ``setup``
    each of the run's laws: a law numba cannot compile runs on Python), else Python with a warning; the
    compiled one asked for by name and not available raises."""
    if name != AUTO:
        engine = ENGINES[check_engine(name)]
        if engine.releases_gil:
            _compile(setup)  # EngineUnavailable, with the reason
        return engine
    try:
        _compile(setup)
    except EngineUnavailable as exc:
        warnings.warn(f"xytable: {exc}; running the Python engine", RuntimeWarning, stacklevel=3)
        return PYTHON
    return FAST


def _compile(setup: Any) -> None:
    if setup is None:
        compiled.compiled()
    else:
        compiled.served(setup)


def runs_on_threads(names: list[str]) -> bool:
    """Whether runs on these engines can share this process on threads (each releases the GIL)."""
    return FAST.available() and all(n == AUTO or ENGINES[check_engine(n)].releases_gil for n in names)
