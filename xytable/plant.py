"""The two plants that a :class:`~xytable.loop.StepLoop` can drive.

``MujocoPlant`` steps the MJCF with the friction and the controller in
``mjcb_control``; ``AnalyticPlant`` integrates the same two axes,
M dv/dt = f - F(v), without MuJoCo.  Both call the same loop, friction and
controller code, so a difference between them is a difference in the plant.
"""

from __future__ import annotations

import contextlib
import ctypes
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import mujoco

from xytable.loop import StepLoop
from xytable.mjlayout import struct_layout
from xytable.model import axis_masses, load_model, substeps_per_sample
from xytable.params import Params

# mjfGeneric: void (*)(const mjModel*, mjData*)
CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
CHECK_STEPS = 4000  # a callback's error or a divergence stops the run within 1 s of simulated time


class MujocoWarningError(RuntimeError):
    """MuJoCo raised a warning (bad qacc, bad ctrl, ...) during a run."""


@contextlib.contextmanager
def installed_callbacks(*, control: Any) -> Iterator[None]:
    """Install MuJoCo's process-global control callback for one run, and always remove it."""
    if mujoco.get_mjcb_passive() is not None or mujoco.get_mjcb_control() is not None:
        raise RuntimeError(
            "MuJoCo callbacks are already installed: one Python-engine run at a time per process "
            "(xytable.batch runs many in worker processes)"
        )
    try:
        mujoco.set_mjcb_control(control)
        yield
    finally:
        mujoco.set_mjcb_control(None)


def raise_on_warnings(data: mujoco.MjData) -> None:
    """Turn any MuJoCo warning counted in ``data`` into an error."""
    hits = [
        f"{name} (x{data.warning[int(w)].number})"
        for name, w in mujoco.mjtWarning.__members__.items()
        if name != "mjNWARNING" and data.warning[int(w)].number > 0
    ]
    if hits:
        raise MujocoWarningError("MuJoCo warned during the run: " + ", ".join(hits))


ENGINES = ("auto", "fast", "python")


class MujocoPlant:
    """The MJCF table stepped by MuJoCo with the loop in ``mjcb_control``.

    ``engine`` picks the callback: ``"python"``, the reference, a ctypes
    callback into :meth:`~xytable.loop.StepLoop.stepper`; ``"fast"``, the
    compiled one of :mod:`xytable.fast`; ``"auto"`` (default), the compiled one
    where it runs (numba present, built-in compensators), else Python.
    ``engine_used`` says which ran last.
    """

    name = "mujoco"

    def __init__(self, params: Params, model: mujoco.MjModel | None = None, *, engine: str = "auto") -> None:
        if engine not in ENGINES:
            raise ValueError(f"unknown engine {engine!r}: choose one of {', '.join(ENGINES)}")
        self.engine = engine
        self.engine_used: str | None = None
        self.params = params
        self.model = model if model is not None else load_model(params)
        self.data = mujoco.MjData(self.model)
        self.timestep_s = float(self.model.opt.timestep)
        self.substeps = substeps_per_sample(self.model, params.controller.sample_s)
        self.mass_kg = axis_masses(self.model)

    # Named accessors for the state after a run.
    @property
    def x_position(self) -> float:
        return float(self.data.qpos[0])

    @property
    def y_position(self) -> float:
        return float(self.data.qpos[1])

    @property
    def tool_position(self) -> tuple[float, float, float]:
        """World position of the tool site (m) for the current state."""
        mujoco.mj_kinematics(self.model, self.data)
        return tuple(float(c) for c in self.data.site("tool").xpos)  # type: ignore[return-value]

    def run(
        self,
        loop: StepLoop,
        start_m: tuple[float, float],
        *,
        chunk_steps: int | None = None,
        between: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    ) -> None:
        """Run ``loop`` from rest at ``start_m``.

        In ``mj_step(model, data, n)`` calls of ``chunk_steps`` steps (default
        :data:`CHECK_STEPS`), with ``between(model, data)`` called after
        each; the callback stays installed, so ``between`` may call
        ``mj_forward`` without advancing the controller.
        """
        chunk = CHECK_STEPS if chunk_steps is None else chunk_steps
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise ValueError(f"chunk_steps must be a positive number of steps, got {chunk_steps!r}")
        if self.engine != "python":
            from xytable import fast

            try:
                fast.run(self.model, self.data, loop, start_m, chunk_steps=chunk, between=between)
                self.engine_used = "fast"
                return
            except fast.FastUnavailable as exc:
                if self.engine == "fast":
                    raise
                warnings.warn(f"xytable: {exc}; running the Python engine", RuntimeWarning, stacklevel=2)
        self._run_python(loop, start_m, chunk_steps=chunk, between=between)
        self.engine_used = "python"

    def _run_python(
        self,
        loop: StepLoop,
        start_m: tuple[float, float],
        *,
        chunk_steps: int,
        between: Callable[[mujoco.MjModel, mujoco.MjData], None] | None,
    ) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = start_m
        # memoryviews: element access costs a tenth of numpy's in the per-step callback
        qpos, qvel, ctrl, qfrc = (memoryview(a) for a in (d.qpos, d.qvel, d.ctrl, d.qfrc_passive))
        clock = memoryview((ctypes.c_double * 1).from_address(d._address + struct_layout().time)).cast("B").cast("d")
        dt = self.timestep_s
        inv_dt = 1.0 / dt
        step_fn = loop.stepper()
        address = d._address
        failure: list[BaseException] = []

        # One callback does both jobs: mjcb_control runs after mj_passive has
        # filled qfrc_passive and before mj_fwdAcceleration sums it, so the
        # friction added here acts on this step exactly as from mjcb_passive.
        # It is a ctypes callback, cheaper than a bound Python one (no MjData wrapper lookup);
        # ctypes cannot raise through MuJoCo, so an error is kept, the
        # callback goes quiet, and the run stops at the end of the chunk.
        def control(_m: int, d_: int) -> None:
            if d_ != address or failure:  # callbacks are process-global: leave other MjData alone
                return
            try:
                step = int(clock[0] * inv_dt + 0.5)
                q0, q1 = qpos
                v0, v1 = qvel
                fr0, fr1, ctrl[0], ctrl[1] = step_fn(step, q0, q1, v0, v1, dt)
                qfrc[0] -= fr0
                qfrc[1] -= fr1
            except BaseException as exc:
                failure.append(exc)

        with installed_callbacks(control=CALLBACK(control)):
            step_in_chunks(m, d, loop.n_steps, chunk_steps, between, stop=lambda: bool(failure))
        if failure:
            raise failure[0]
        raise_on_warnings(d)


def step_in_chunks(
    m: mujoco.MjModel,
    d: mujoco.MjData,
    n_steps: int,
    chunk_steps: int,
    between: Callable[[mujoco.MjModel, mujoco.MjData], None] | None,
    *,
    stop: Callable[[], bool],
) -> None:
    """``mj_step(m, d, n)`` for ``n_steps`` in chunks, with ``between`` after each, until ``stop()``."""
    done = 0
    while done < n_steps:
        n = min(chunk_steps, n_steps - done)
        mujoco.mj_step(m, d, n)
        done += n
        if stop():
            return
        if between is not None:
            between(m, d)


class AnalyticPlant:
    """Eq. 1 for each axis as an ODE, integrated without MuJoCo.

    ``fine_substeps = 1`` repeats MuJoCo's semi-implicit Euler step exactly
    (v += dt a, then x += dt v); a larger value splits every physics step into
    that many smaller ones, with the friction law re-evaluated on each, to
    show the discretization error of the 250 us step.
    """

    def __init__(self, params: Params, *, fine_substeps: int = 1) -> None:
        if fine_substeps < 1:
            raise ValueError(f"fine_substeps must be >= 1, got {fine_substeps}")
        self.params = params
        self.fine_substeps = fine_substeps
        self.timestep_s = params.controller.sample_s
        self.substeps = 1
        self.mass_kg = params.axis_mass_kg
        self.name = "analytic" if fine_substeps == 1 else f"analytic/{fine_substeps}"
        self.final_state: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def run(self, loop: StepLoop, start_m: tuple[float, float]) -> None:
        q0, q1 = (float(c) for c in start_m)
        v0 = v1 = 0.0
        m0, m1 = self.mass_kg
        dt = self.timestep_s
        n_fine = self.fine_substeps
        h = dt / n_fine
        gear = loop.gear
        step_fn = loop.stepper()
        for step in range(loop.n_steps):
            for _ in range(n_fine):
                fr0, fr1, c0, c1 = step_fn(step, q0, q1, v0, v1, h)
                f0, f1 = gear * c0, gear * c1
                v0 += h * ((f0 - fr0) / m0)
                v1 += h * ((f1 - fr1) / m1)
                q0 += h * v0
                q1 += h * v1
        self.final_state = (q0, q1, v0, v1)


Plant = MujocoPlant | AnalyticPlant


def make_plant(name: str, params: Params, *, engine: str = "auto") -> Plant:
    if name == "mujoco":
        return MujocoPlant(params, engine=engine)
    if name == "analytic":
        return AnalyticPlant(params)
    raise ValueError(f"unknown plant {name!r}: choose mujoco or analytic")
