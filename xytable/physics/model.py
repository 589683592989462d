"""Finding, loading and checking the MJCF of the table."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from xytable.core.validate import InputError
from xytable.physics.params import Params

JOINTS = ("x", "y")
ACTUATORS = ("x_motor", "y_motor")
TOOL_SITE = "tool"


def models_dir() -> Path:
    """``models/`` of a checkout, or its copy inside an installed wheel."""
    package = Path(__file__).resolve().parent.parent
    for candidate in (package / "models", package.parent / "models"):
        if (candidate / "xytable.xml").is_file():
            return candidate
    raise FileNotFoundError(f"cannot find models/xytable.xml in or next to {package}")


def model_path(scene: bool = False) -> Path:
    return models_dir() / ("scene.xml" if scene else "xytable.xml")


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def check_model(model: mujoco.MjModel, params: Params, *, native: Sequence[str] = ()) -> None:
    """Refuse a model whose compiled mechanics differ from ``params`` (the single source).

    ``native`` names the joints whose friction a MuJoCo-computed law has set.
    """
    problems = []
    for name in JOINTS:
        j = model.joint(name)
        dof = int(j.dofadr[0])
        if not _close(float(model.dof_armature[dof]), params.armature_kg):
            problems.append(f"joint {name}: armature {model.dof_armature[dof]} != {params.armature_kg} kg")
        if name not in native and (model.dof_damping[dof] != 0 or model.dof_frictionloss[dof] != 0):
            problems.append(f"joint {name}: MuJoCo damping/frictionloss must be 0, friction is injected")
        lo, hi = model.jnt_range[j.id]
        if not (_close(-lo, params.table.travel_m) and _close(hi, params.table.travel_m)):
            problems.append(f"joint {name}: range ({lo}, {hi}) != +-{params.table.travel_m} m")
    problems += actuator_problems(model, params)
    if not _close(
        model.opt.timestep, params.controller.sample_s / round(params.controller.sample_s / model.opt.timestep)
    ):
        problems.append(f"timestep {model.opt.timestep} s does not divide the {params.controller.sample_s} s sample")
    mass = axis_masses(model)
    for name, got, want in zip(JOINTS, mass, params.axis_mass_kg, strict=True):
        if not _close(got, want):
            problems.append(f"axis {name}: inertia {got} kg != {want} kg (carriage masses)")
    if model.nkey < 1 or model.key(0).name != "home" or np.any(model.key_qpos[0] != 0.0):
        problems.append("the first keyframe must be 'home', with both axes at 0")
    if problems:
        raise InputError("the MJCF disagrees with xytable.physics.params:\n  " + "\n  ".join(problems))


def actuator_problems(model: mujoco.MjModel, params: Params) -> list[str]:
    """What the motors of a table's MJCF (rigid or compliant) get wrong against ``params``: gear, torque limit."""
    problems = []
    for name in ACTUATORS:
        a = model.actuator(name)
        if not _close(float(a.gear[0]), params.table.gear_rad_per_m):
            problems.append(f"actuator {name}: gear {a.gear[0]} != {params.table.gear_rad_per_m} rad/m")
        if not _close(float(a.ctrlrange[1]), params.motor.torque_limit_n_m):
            problems.append(f"actuator {name}: ctrlrange {a.ctrlrange} != +-{params.motor.torque_limit_n_m} N.m")
    return problems


def axis_masses(model: mujoco.MjModel) -> tuple[float, float]:
    """Diagonal of the joint-space inertia at the home pose, kg (armature included)."""
    data = mujoco.MjData(model)
    mujoco.mj_fwdPosition(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)  # MuJoCo 4 signature: (m, d, dst)
    if np.abs(full - np.diag(np.diag(full))).max() > 1e-12:
        raise InputError("the X and Y axes are coupled in the mass matrix; the slides must be orthogonal")
    return float(full[0, 0]), float(full[1, 1])


def apply_params(model: mujoco.MjModel, params: Params) -> None:
    """Set the compiled model's mechanics from ``params``, for studies that vary them (lead, masses, ...)."""
    t = params.table
    for name in JOINTS:
        j = model.joint(name)
        model.dof_armature[j.dofadr[0]] = params.armature_kg
        model.jnt_range[j.id] = (-t.travel_m, t.travel_m)
    for name in ACTUATORS:
        a = model.actuator(name)
        model.actuator_gear[a.id, 0] = t.gear_rad_per_m
        model.actuator_ctrlrange[a.id] = (-params.motor.torque_limit_n_m, params.motor.torque_limit_n_m)
    model.body_mass[model.body("x_carriage").id] = t.carriage_x_kg
    model.body_mass[model.body("y_carriage").id] = t.carriage_y_kg


def load_model(
    params: Params | None = None, *, scene: bool = False, nuserdata: int = 0, native: Sequence[Any] = ()
) -> mujoco.MjModel:
    """Load ``models/xytable.xml`` (or ``scene.xml``), check it against the defaults, then apply ``params``.

    The file must equal :class:`~xytable.physics.params.Params` () exactly;
    other ``params`` are written into the compiled model and checked again.
    ``nuserdata`` words of ``mjData.userdata`` are reserved through
    ``MjSpec``: they are the engine's business, not the physics file's.
    ``native`` holds a friction law per axis (X, Y) or None: each law MuJoCo
    computes adds itself to that axis' joint (``FrictionLaw.mujoco_edit``).
    """
    spec = mujoco.MjSpec.from_file(str(model_path(scene)))
    spec.nuserdata = nuserdata
    file_step = spec.option.timestep
    if params is not None:
        spec.option.timestep = timestep_for(params.controller.sample_s, file_step)
    edited = []
    for joint, law in zip(JOINTS, native, strict=False):
        if law is not None and law.mujoco_edit is not None:
            law.mujoco_edit(spec, joint, law.params)
            edited.append(joint)
    model = spec.compile()
    sampled = Params() if params is None else Params().with_changes(controller={"sample_s": params.controller.sample_s})
    check_model(model, sampled, native=edited)
    if params is not None and params != Params():
        apply_params(model, params)
        check_model(model, params, native=edited)
    return model


def timestep_for(sample_s: float, file_step_s: float) -> float:
    """The physics timestep for a control sample: the file's where it divides the sample, else the longest step
    no longer than the file's that does (a log's own sample, 0.3 ms, is stepped at 0.15 ms), set through
    MjSpec so that the model says what it runs."""
    n = sample_s / file_step_s
    if abs(n - round(n)) <= 1e-9 * max(round(n), 1) and round(n) >= 1:
        return file_step_s
    return sample_s / math.ceil(n)


def substeps_per_sample(model: mujoco.MjModel, sample_s: float) -> int:
    """Physics steps per control sample; a sample that is not a whole number of steps is refused."""
    ratio = sample_s / model.opt.timestep
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * n:
        raise InputError(
            f"control period {sample_s} s is not a whole multiple of the physics timestep {model.opt.timestep} s"
        )
    return n


def scene_model() -> mujoco.MjModel:
    """``models/scene.xml`` set up for quick software rendering: no multisampling, a plain floor.

    Each saves time in OSMesa's software rasterizer; the texture is the scene's for
    renderers with a GPU.
    """
    model = mujoco.MjModel.from_xml_path(str(model_path(scene=True)))
    model.vis.quality.offsamples = 0
    floor = model.geom("floor").id
    model.geom_matid[floor] = -1
    model.geom_rgba[floor] = (0.22, 0.24, 0.27, 1.0)
    return model


_gl_contexts = [0]  # GL contexts this process has made (a renderer's): a fork of it must not render


def renderer(model: mujoco.MjModel, height: int, width: int, **kw: Any) -> mujoco.Renderer:
    """MuJoCo's offscreen renderer, counted: OSMesa's state does not survive a fork, so a process that has
    rendered makes its render workers by spawning (a forked one hangs in its first GL call)."""
    headless_default()
    _gl_contexts[0] += 1
    return mujoco.Renderer(model, height, width, **kw)


def headless_default() -> None:
    """Where rendering starts, and only if ``MUJOCO_GL`` is unset: OSMesa when there is no display (software,
    from Debian's libosmesa6, on every machine).  MuJoCo chose its GL context class from ``MUJOCO_GL`` when it
    was imported, so the choice is handed to it too; a user's ``MUJOCO_GL`` (egl, glfw, ...) is left alone."""
    if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    os.environ["MUJOCO_GL"] = "osmesa"
    from mujoco.osmesa import GLContext  # sets PyOpenGL's platform to OSMesa, as MuJoCo's own import would
    from mujoco.rendering.classic import gl_context

    gl_context.GLContext = GLContext  # what mujoco.Renderer reads when it makes its context


def has_rendered() -> bool:
    """Whether this process has made a GL context."""
    return _gl_contexts[0] > 0
