"""The two plants that run a :class:`~xytable.engine.context.Setup`.

``MujocoPlant`` steps the MJCF with the step in ``mjcb_control``;
``AnalyticPlant`` integrates the same two axes, M dv/dt = f - F(v), without
MuJoCo.  Both run the same step function on the same context, so a
difference between them is a difference in the plant.
"""

from __future__ import annotations

import contextlib
import threading
import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from xytable.core.validate import InputError, InputTypeError
from xytable.engine import layout as L
from xytable.engine.context import Setup
from xytable.engine.engines import check_engine, pick
from xytable.engine.errors import DivergenceError, MujocoWarningError, status_error
from xytable.engine.python_engine import Between
from xytable.physics.model import axis_masses, load_model, substeps_per_sample
from xytable.physics.params import Params

CHECK_STEPS = 4000  # a callback's error or a divergence stops the run within 1 s of simulated time


_log_lock = threading.Lock()


@dataclass
class _LogUsers:
    count: int = 0  # runs inside quiet_mujoco_log
    found: tuple[int, int] = (1, 1)  # the log config they found: (logto_file, logto_console)


_log_users = _LogUsers()


@contextlib.contextmanager
def quiet_mujoco_log() -> Iterator[None]:
    """MuJoCo's default log handler off while runs step: no MUJOCO_LOG.TXT, nothing on the console.

    Every warning a run meets is raised by :func:`raise_on_warnings` with MuJoCo's own text
    instead.  Counted, so that runs on threads overlap safely; the config is restored after the last.
    """
    with _log_lock:
        if _log_users.count == 0:
            config = mujoco.MjLogConfig.get()
            _log_users.found = (config.logto_file, config.logto_console)
            config.logto_file, config.logto_console = 0, 0
            config.set()
        _log_users.count += 1
    try:
        yield
    finally:
        with _log_lock:
            _log_users.count -= 1
            if _log_users.count == 0:
                config = mujoco.MjLogConfig.get()
                config.logto_file, config.logto_console = _log_users.found
                config.set()


def raise_on_warnings(data: mujoco.MjData) -> None:
    """Turn any MuJoCo warning counted in ``data`` into an error carrying MuJoCo's own text."""
    if not data.warning.number.any():  # one array read: a step-wise run checks after every call
        return
    hits = [
        f"{name} (x{stat.number}): {mujoco.mju_warningText(int(w), stat.lastinfo)}"
        for name, w in mujoco.mjtWarning.__members__.items()
        if name != "mjNWARNING" and (stat := data.warning[int(w)]).number > 0
    ]
    if hits:
        raise MujocoWarningError(
            "MuJoCo warned during the run: " + "; ".join(hits) + " (the plant's forces or state became huge or "
            "non-finite: check the friction parameters, the masses and the gains)"
        )


def finished(setup: Setup, runner: Any, *args: Any, **kwargs: Any) -> None:
    """Run an engine; whatever happens, mark the rows it did not reach; raise what its status says."""
    try:
        runner(*args, **kwargs)
    finally:
        setup.finish()
    error = status_error(setup.ctx, setup)
    if error is not None:
        raise error


class OneData:
    """A plant with one MjData, whose state an open step-wise run holds: :meth:`claim` refuses a second."""

    _stepper: weakref.ref | None = None  # the open step-wise run on this plant's data, if any

    def claim(self, stepper: object) -> None:
        """``stepper`` (an open step-wise run) now owns this plant's data: refused while another one does."""
        owner = self._stepper() if self._stepper is not None else None
        if owner is not None and owner is not stepper and not getattr(owner, "_closed", True):
            raise InputError(
                f"this {type(self).__name__} is stepped by another open Simulation, whose state is its data: "
                "close() that one first, or give each Simulation a plant of its own"
            )
        if stepper is not None:
            self._stepper = weakref.ref(stepper)

    def release(self, stepper: object) -> None:
        if self._stepper is not None and self._stepper() is stepper:
            self._stepper = None


class MujocoPlant(OneData):
    """The MJCF table stepped by MuJoCo with the step in ``mjcb_control``.

    ``engine`` picks the callback: ``"python"``, the reference, a ctypes
    callback running :func:`~xytable.engine.step.step` in CPython;
    ``"fast"``, the same step compiled (:mod:`.compiled`); ``"auto"``
    (default), the compiled one where it runs, else Python.  ``engine_used``
    says which ran last.
    """

    name = "mujoco"

    def __init__(self, params: Params, model: mujoco.MjModel | None = None, *, engine: str = "auto") -> None:
        self.engine = check_engine(engine)
        self.engine_used: str | None = None
        self.params = params
        self.model = model if model is not None else load_model(params, nuserdata=L.USERDATA_WORDS)
        self.data = mujoco.MjData(self.model)
        self.timestep_s = float(self.model.opt.timestep)
        self.substeps = substeps_per_sample(self.model, params.controller.sample_s)
        self.mass_kg = axis_masses(self.model)
        self._models: dict[Any, tuple[mujoco.MjModel, mujoco.MjData]] = {(): (self.model, self.data)}
        self._own_model = model is None

    def select_model(self, setup: Setup) -> None:
        """The model for the setup's friction: the table's own, or one with MuJoCo-computed laws added."""
        native = tuple((i, a.friction.name, a.friction.params) for i, a in enumerate(setup.axes) if a.friction.native)
        if native and not self._own_model:
            raise InputError("a MujocoPlant given its own model cannot add MuJoCo-computed friction laws to it")
        if native not in self._models:
            laws = [a.friction if a.friction.native else None for a in setup.axes]
            model = load_model(self.params, nuserdata=L.USERDATA_WORDS, native=laws)
            self._models[native] = (model, mujoco.MjData(model))
        self.model, self.data = self._models[native]

    def run(
        self,
        setup: Setup,
        start_m: tuple[float, float],
        *,
        chunk_steps: int | None = None,
        between: Between | None = None,
    ) -> None:
        """Run ``setup`` from rest at ``start_m``.

        In ``mj_step(model, data, n)`` calls of ``chunk_steps`` steps (default
        :data:`CHECK_STEPS`), with ``between(model, data)`` called after
        each; the callback stays installed, so ``between`` may call
        ``mj_forward`` without advancing the controller.
        """
        chunk = CHECK_STEPS if chunk_steps is None else chunk_steps
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise InputError(f"chunk_steps must be a positive number of steps, got {chunk_steps!r}")
        self.claim(None)  # a whole run resets the data an open step-wise run holds: refused while one does
        m, d = self.at_rest(setup, start_m)
        engine = pick(self.engine, setup)
        self.engine_used = engine.name
        with quiet_mujoco_log():
            try:
                finished(setup, engine.run_mujoco, m, d, setup, chunk_steps=chunk, between=between)
            except DivergenceError:
                raise_on_warnings(d)  # MuJoCo's warning is the cause: it reset the state the loop then lost
                raise
        raise_on_warnings(d)
        recover_native_friction(setup, self.substeps)

    def at_rest(self, setup: Setup, start_m: tuple[float, float]) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The model for ``setup`` (:meth:`select_model`) and its data at rest at ``start_m``."""
        self.select_model(setup)
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)  # home: both axes at rest
        self.data.qpos[:] = start_m
        return self.model, self.data


def recover_native_friction(setup: Setup, substeps: int) -> None:
    """The friction column of axes whose friction MuJoCo computed, from the motion.

    MuJoCo's Euler step gives v_{k+1} = v_k + dt (f_k - F_k) / M on each
    uncoupled axis, so F_k = f_k - M (v_{k+1} - v_k) / dt is the friction that
    acted over step k, exactly but for rounding.  With several physics steps
    per sample, or for the last sample, it is not known: NaN.
    """
    rec = setup.rec
    for i, axis in enumerate(setup.axes):
        if not axis.friction.native:
            continue
        col_f, col_v, col = L.R_F_X + i, L.R_VEL_X + i, L.R_FR_X + i
        rec[:, col] = np.nan
        if substeps == 1 and len(rec) > 1:
            dv = rec[1:, col_v] - rec[:-1, col_v]
            rec[:-1, col] = rec[:-1, col_f] - axis.mass_kg * dv / setup.timestep_s


class AnalyticPlant:
    """Eq. 1 for each axis as an ODE, integrated without MuJoCo (:mod:`.twin`).

    ``fine_substeps = 1`` repeats MuJoCo's semi-implicit Euler step exactly
    (v += dt a, then x += dt v); a larger value splits every physics step into
    that many smaller ones, with the friction law re-evaluated on each, to
    show the discretization error of the 250 us step.  ``engine`` as for
    :class:`MujocoPlant`: the compiled twin makes no MuJoCo call and no
    Python call per step.
    """

    MAX_FINE_SUBSTEPS = 1000

    def __init__(self, params: Params, *, fine_substeps: int = 1, engine: str = "auto") -> None:
        if isinstance(fine_substeps, bool) or not isinstance(fine_substeps, int):
            raise InputTypeError(f"fine_substeps must be an integer, got {fine_substeps!r}")
        if not 1 <= fine_substeps <= self.MAX_FINE_SUBSTEPS:
            raise InputError(f"fine_substeps must be in 1..{self.MAX_FINE_SUBSTEPS}, got {fine_substeps}")
        self.params = params
        self.fine_substeps = fine_substeps
        self.timestep_s = params.controller.sample_s
        self.substeps = 1
        self.mass_kg = params.axis_mass_kg
        self.name = "analytic" if fine_substeps == 1 else f"analytic/{fine_substeps}"
        self.engine = check_engine(engine)
        self.engine_used: str | None = None

    @staticmethod
    def check_laws(laws: Any) -> None:
        """Refuse a friction law (of ``laws``, one per axis) that only MuJoCo computes."""
        native = [law.name for law in laws if law.native]
        if native:
            raise InputError(f"friction law {native[0]!r} is computed by MuJoCo: it runs on the mujoco plant only")

    def run(self, setup: Setup, start_m: tuple[float, float]) -> None:
        self.check_laws(a.friction for a in setup.axes)
        engine = pick(self.engine, setup)
        self.engine_used = engine.name
        finished(setup, engine.run_twin, setup, start_m, fine_substeps=self.fine_substeps)


Plant = MujocoPlant | AnalyticPlant


PLANTS: dict[str, type[MujocoPlant] | type[AnalyticPlant]] = {"mujoco": MujocoPlant, "analytic": AnalyticPlant}


def make_plant(name: str, params: Params, *, engine: str = "auto") -> Plant:
    if name not in PLANTS:
        raise InputError(f"unknown plant {name!r}: choose one of {', '.join(PLANTS)}")
    return PLANTS[name](params, engine=engine)
