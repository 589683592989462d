"""Loading and checking ``models/compliant.xml``, the table with a compliant feed drive (:mod:`.drive`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from xytable.core.validate import InputError
from xytable.physics.drive import AxisDrive, Drive, axis_drives, drive
from xytable.physics.model import ACTUATORS, JOINTS, actuator_problems, models_dir
from xytable.physics.params import Params

ROTORS = ("x_rotor", "y_rotor")
SCREWS = ("x_screw", "y_screw")  # the tendons
ROTOR_BODY_KG = 1.0  # the Y rotor's share of the X carriage's mass (the file's; models/README.md)
FILE_SUBSTEPS = 8  # physics steps per 250 us sample in the file


def compliant_path() -> str:
    return str(models_dir() / "compliant.xml")


@dataclass(frozen=True)
class CompliantAxis:
    """Where one axis lives in the compiled model, and its derived mechanics."""

    rotor_dof: int
    carriage_dof: int
    tendon: int
    mech: AxisDrive


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-15)


def compliant_axes(model: mujoco.MjModel, params: Params, drive_: Drive) -> tuple[CompliantAxis, CompliantAxis]:
    mechs = axis_drives(params, drive_)
    return tuple(  # type: ignore[return-value]
        CompliantAxis(int(model.joint(r).dofadr[0]), int(model.joint(j).dofadr[0]), model.tendon(s).id, mech)
        for r, j, s, mech in zip(ROTORS, JOINTS, SCREWS, mechs, strict=True)
    )


def check_compliant_model(model: mujoco.MjModel, params: Params, drive_: Drive) -> None:
    """Refuse a compiled model whose drive differs from ``params`` and ``drive_`` (the single sources)."""
    problems = []
    full = np.zeros((model.nv, model.nv))
    data = mujoco.MjData(model)
    mujoco.mj_fwdPosition(model, data)
    mujoco.mj_fullM(model, data, full)
    if np.abs(full - np.diag(np.diag(full))).max() > 1e-12:
        problems.append("the rotors and carriages are coupled in the mass matrix")
    for axis, name in zip(compliant_axes(model, params, drive_), JOINTS, strict=True):
        m = axis.mech
        if not _close(full[axis.rotor_dof, axis.rotor_dof], m.motor_mass_kg):
            problems.append(f"{name} rotor: inertia {full[axis.rotor_dof, axis.rotor_dof]} != {m.motor_mass_kg} kg")
        if not _close(full[axis.carriage_dof, axis.carriage_dof], m.carriage_mass_kg):
            problems.append(
                f"{name} carriage: mass {full[axis.carriage_dof, axis.carriage_dof]} != {m.carriage_mass_kg}"
            )
        t = axis.tendon
        if not _close(float(model.tendon_stiffness[t]), m.stiffness_n_per_m) or model.tendon_damping[t] != 0:
            problems.append(
                f"{name} screw: stiffness {model.tendon_stiffness[t]} != {m.stiffness_n_per_m} N/m, "
                f"damping {model.tendon_damping[t]} (must be 0: the engine's)"
            )
        lo, hi = model.tendon_lengthspring[t]
        if not (_close(-lo, m.backlash_m / 2) and _close(hi, m.backlash_m / 2)):
            problems.append(f"{name} screw: dead band ({lo}, {hi}) != +-{m.backlash_m / 2} m (the backlash)")
        adr = model.tendon_adr[t]
        coef = sorted(float(c) for c in model.wrap_prm[adr : adr + 2])
        if coef != [-1.0, 1.0]:
            problems.append(f"{name} screw: coefficients {coef} != (-1, 1): carriage and rotor, both in metres")
    problems += actuator_problems(model, params)
    if problems:
        raise InputError("the compliant MJCF disagrees with xytable.physics:\n  " + "\n  ".join(problems))


def load_compliant_model(
    params: Params | None = None,
    drive_name: str | Drive = "preloaded",
    *,
    substeps: int = FILE_SUBSTEPS,
    nuserdata: int = 0,
    integrator: str = "Euler",
) -> mujoco.MjModel:
    """``models/compliant.xml`` with the drive ``drive_name`` (its backlash is the tendons' dead band),
    ``substeps`` physics steps per control sample and MuJoCo's ``integrator``, checked against the sources."""
    params = Params() if params is None else params
    drive_ = drive(drive_name)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 1000:
        raise InputError(f"substeps must be a whole number of physics steps per sample in 1..1000, got {substeps!r}")
    names = [n.removeprefix("mjINT_") for n in mujoco.mjtIntegrator.__members__]
    if integrator.upper() not in names:
        raise InputError(f"unknown integrator {integrator!r}: MuJoCo has {', '.join(n.lower() for n in names)}")
    raw = mujoco.MjSpec.from_file(compliant_path())
    file_model = raw.compile()
    check_compliant_model(file_model, Params(), drive("preloaded"))  # the file itself, against the sources
    if not _close(file_model.opt.timestep * FILE_SUBSTEPS, Params().controller.sample_s):
        raise InputError(f"the compliant MJCF's timestep {file_model.opt.timestep} s is not 1/{FILE_SUBSTEPS} sample")
    spec = mujoco.MjSpec.from_file(compliant_path())
    spec.nuserdata = nuserdata
    spec.option.timestep = params.controller.sample_s / substeps
    spec.option.integrator = int(mujoco.mjtIntegrator.__members__["mjINT_" + integrator.upper()])
    t = params.table
    if t.carriage_x_kg <= ROTOR_BODY_KG:
        raise InputError(f"carriage_x_kg {t.carriage_x_kg} kg must exceed the Y rotor's {ROTOR_BODY_KG} kg it carries")
    spec.body("x_carriage").mass = t.carriage_x_kg - ROTOR_BODY_KG
    spec.body("y_carriage").mass = t.carriage_y_kg
    for rotor, screw, mech in zip(ROTORS, SCREWS, axis_drives(params, drive_), strict=True):
        spec.joint(rotor).armature = mech.motor_mass_kg - ROTOR_BODY_KG  # with the body's mass, J (2 pi / l)^2
        tendon = spec.tendon(screw)
        tendon.stiffness = [mech.stiffness_n_per_m, 0.0, 0.0]
        tendon.springlength = [-mech.backlash_m / 2, mech.backlash_m / 2]
    for name in ACTUATORS:
        spec.actuator(name).gear = [t.gear_rad_per_m, 0, 0, 0, 0, 0]
        spec.actuator(name).ctrlrange = [-params.motor.torque_limit_n_m, params.motor.torque_limit_n_m]
    for name in JOINTS:
        spec.joint(name).range = [-t.travel_m, t.travel_m]
    model = spec.compile()
    check_compliant_model(model, params, drive_)
    return model
