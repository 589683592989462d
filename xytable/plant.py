"""The two plants that a :class:`~xytable.loop.StepLoop` can drive.

``MujocoPlant`` steps the MJCF with the friction in ``mjcb_passive`` and the
controller in ``mjcb_control``; ``AnalyticPlant`` integrates the same two
axes, M dv/dt = f - F(v), without MuJoCo.  Both call the same loop, friction
and controller code, so a difference between them is a difference in the
plant.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import mujoco

from xytable.loop import StepLoop
from xytable.model import axis_masses, load_model, substeps_per_sample
from xytable.params import Params

Callback = Callable[[mujoco.MjModel, mujoco.MjData], None]


class MujocoWarningError(RuntimeError):
    """MuJoCo raised a warning (bad qacc, bad ctrl, ...) during a run."""


@contextlib.contextmanager
def installed_callbacks(*, passive: Callback, control: Callback) -> Iterator[None]:
    """Install MuJoCo's process-global callbacks for one run, and always remove them."""
    if mujoco.get_mjcb_passive() is not None or mujoco.get_mjcb_control() is not None:
        raise RuntimeError("MuJoCo callbacks are already installed: only one run at a time per process")
    try:
        mujoco.set_mjcb_passive(passive)
        mujoco.set_mjcb_control(control)
        yield
    finally:
        mujoco.set_mjcb_passive(None)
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


class MujocoPlant:
    """The MJCF table stepped by MuJoCo; one ``mj_step(model, data, n)`` call per run."""

    name = "mujoco"

    def __init__(self, params: Params, model: mujoco.MjModel | None = None) -> None:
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

        By default in one ``mj_step(model, data, n)`` call.  With
        ``chunk_steps``, in chunks of that many steps with ``between(model,
        data)`` called after each (e.g. to render a frame); the callbacks stay
        installed, so ``between`` may call ``mj_forward`` without advancing
        the controller.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = start_m
        qpos, qvel, ctrl, qfrc = d.qpos, d.qvel, d.ctrl, d.qfrc_passive
        dt = self.timestep_s
        inv_dt = 1.0 / dt
        address = d._address

        def passive(_m: mujoco.MjModel, d_: mujoco.MjData) -> None:
            if d_._address != address:  # callbacks are process-global: leave other MjData alone
                return
            step = int(d_.time * inv_dt + 0.5)
            v0, v1 = qvel.tolist()
            _, _, fr0, fr1 = loop.friction(step, v0, v1, dt)
            qfrc[0] -= fr0
            qfrc[1] -= fr1

        def control(_m: mujoco.MjModel, d_: mujoco.MjData) -> None:
            if d_._address != address:
                return
            step = int(d_.time * inv_dt + 0.5)
            loop.command(step)
            ctrl[0], ctrl[1] = loop.ctrl
            q0, q1 = qpos.tolist()
            v0, v1 = qvel.tolist()
            loop.observe(step, d_.time, q0, q1, v0, v1)

        with installed_callbacks(passive=passive, control=control):
            if chunk_steps is None:
                mujoco.mj_step(m, d, loop.n_steps)
            else:
                done = 0
                while done < loop.n_steps:
                    n = min(chunk_steps, loop.n_steps - done)
                    mujoco.mj_step(m, d, n)
                    done += n
                    if between is not None:
                        between(m, d)
        raise_on_warnings(d)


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
        for step in range(loop.n_steps):
            for sub in range(n_fine):
                f0, f1, fr0, fr1 = loop.friction(step, v0, v1, h, record=sub == 0)
                if sub == 0:
                    loop.observe(step, step * dt, q0, q1, v0, v1)
                v0 += h * ((f0 - fr0) / m0)
                v1 += h * ((f1 - fr1) / m1)
                q0 += h * v0
                q1 += h * v1
        self.final_state = (q0, q1, v0, v1)


Plant = MujocoPlant | AnalyticPlant


def make_plant(name: str, params: Params) -> Plant:
    if name == "mujoco":
        return MujocoPlant(params)
    if name == "analytic":
        return AnalyticPlant(params)
    raise ValueError(f"unknown plant {name!r}: choose mujoco or analytic")
