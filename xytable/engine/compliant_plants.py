"""The compliant table's two plants: ``models/compliant.xml`` stepped by MuJoCo, and its twin.

Both run :mod:`.step_compliant` on the same context, so a difference between
them is a difference in the plant.  Each axis' friction law is split between
the motor side (the motor's and the screw's support bearings, the seals) and
the guideways: ``motor_share`` of every level on the rotor, the rest on the
carriage (:data:`MOTOR_SHARE`), so that the rigid limit keeps Table 1's
friction.  The position loop reads the motor (``semi-closed``) or a linear
scale on the carriage (``closed``); the velocity loop reads the motor.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from xytable.core.law import FrictionLaw
from xytable.core.validate import InputError, check_number
from xytable.engine import layout as L
from xytable.engine.context import DriveSetup, Setup
from xytable.engine.engines import check_engine, pick
from xytable.engine.errors import DivergenceError
from xytable.engine.plants import OneData, finished, quiet_mujoco_log, raise_on_warnings
from xytable.physics.compliant_model import compliant_axes, load_compliant_model
from xytable.physics.drive import MOTOR_SHARE, Drive, drive
from xytable.physics.frictionless import FRICTIONLESS
from xytable.physics.model import substeps_per_sample
from xytable.physics.params import Params

FEEDBACKS = {"semi-closed": L.FEEDBACK_MOTOR, "closed": L.FEEDBACK_SCALE}


def check_feedback(name: str) -> float:
    if name not in FEEDBACKS:
        raise InputError(f"unknown feedback {name!r}: choose one of {', '.join(FEEDBACKS)}")
    return FEEDBACKS[name]


def check_share(share: float) -> float:
    check_number("plant", "motor_share", share)
    if not 0.0 <= share <= 1.0:
        raise InputError(f"plant.motor_share must be in 0..1 (the motor side's part of each level), got {share!r}")
    return float(share)


def split(law: FrictionLaw, share: float, motor: FrictionLaw | None = None) -> tuple[FrictionLaw, FrictionLaw]:
    """(guideway, motor side): ``law``'s levels times 1 - ``share``, and ``motor``'s (default ``law``'s) times
    ``share``."""
    return _part(law, 1.0 - share), _part(law if motor is None else motor, share)


def _part(law: FrictionLaw, factor: float) -> FrictionLaw:
    if law.native:
        raise InputError(f"friction law {law.name!r} is computed by MuJoCo on the rigid table's joints only")
    if not law.levels:  # a law without levels (frictionless) has nothing to scale
        return law
    return law.scaled(factor) if factor > 0.0 else FRICTIONLESS  # all on the other side: none on this one


class _Compliant:
    """What both compliant plants share: the model, its bodies' inertias and the drive."""

    name = "compliant"

    def __init__(
        self,
        params: Params,
        *,
        drive_name: str | Drive = "preloaded",
        feedback: str = "semi-closed",
        motor_share: float = MOTOR_SHARE,
        motor_friction: FrictionLaw | None = None,
        engine: str = "auto",
    ) -> None:
        self.params = params
        self.drive = drive(drive_name)
        self.feedback = feedback
        self.feedback_word = check_feedback(feedback)
        self.motor_share = check_share(motor_share)
        self.motor_friction = motor_friction  # None: the plant's law, split
        self.friction_motor = "" if motor_friction is None else motor_friction.name
        self.engine = check_engine(engine)
        self.engine_used: str | None = None
        self.model = load_compliant_model(params, self.drive, nuserdata=L.USERDATA_WORDS)
        self.timestep_s = float(self.model.opt.timestep)
        self.substeps = substeps_per_sample(self.model, params.controller.sample_s)
        self.axes = compliant_axes(self.model, params, self.drive)
        data = mujoco.MjData(self.model)
        mujoco.mj_fwdPosition(self.model, data)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, full)  # MuJoCo's own inertias: the twin inverts the same numbers
        self.motor_kg = tuple(float(full[a.rotor_dof, a.rotor_dof]) for a in self.axes)
        self.mass_kg = tuple(float(full[a.carriage_dof, a.carriage_dof]) for a in self.axes)

    def axis_laws(self, friction: FrictionLaw, axis: int) -> tuple[FrictionLaw, DriveSetup]:
        """The guideway's law and the drive of ``axis`` for a run whose plant law is ``friction``."""
        guide, motor = split(friction, self.motor_share, self.motor_friction)
        lo, hi = (float(v) for v in self.model.tendon_lengthspring[self.axes[axis].tendon])
        mech = self.axes[axis].mech
        return guide, DriveSetup(self.motor_kg[axis], motor, mech.stiffness_n_per_m, mech.damping_n_s_per_m, lo, hi)

    def describe(self) -> dict[str, Any]:
        """What metrics.json says of the drive: its variant, the loop's feedback, the friction's split, and
        per axis the screw's stiffness, the dead band's width and the axial mode (undamped, closed form)."""
        return {
            "drive": self.drive.name,
            "feedback": self.feedback,
            "motor_share": self.motor_share,
            "friction_motor": self.friction_motor or None,
            "backlash_m": self.drive.backlash_m,
            "stiffness_n_per_m": [a.mech.stiffness_n_per_m for a in self.axes],
            "damping_n_s_per_m": [a.mech.damping_n_s_per_m for a in self.axes],
            "motor_mass_kg": list(self.motor_kg),
            "carriage_mass_kg": list(self.mass_kg),
            "mode_hz": [a.mech.mode_hz for a in self.axes],
            "physics_step_s": self.timestep_s,
        }


class CompliantPlant(_Compliant, OneData):
    """``models/compliant.xml`` stepped by MuJoCo with :mod:`.step_compliant` in ``mjcb_control``."""

    name = "compliant"

    def __init__(self, params: Params, **kw: Any) -> None:
        super().__init__(params, **kw)
        self.data = mujoco.MjData(self.model)

    def at_rest(self, setup: Setup, start_m: tuple[float, float]) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """The model and its data at rest at ``start_m``: both bodies of each axis there, the nut centred."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, 0)
        for axis, q in zip(self.axes, start_m, strict=True):
            d.qpos[axis.rotor_dof] = d.qpos[axis.carriage_dof] = q
        return m, d

    def run(self, setup: Setup, start_m: tuple[float, float], *, chunk_steps: int = 4000, between: Any = None) -> None:
        self.claim(None)  # a whole run resets the data an open step-wise run holds: refused while one does
        engine = pick(self.engine, setup)
        self.engine_used = engine.name
        m, d = self.at_rest(setup, start_m)
        with quiet_mujoco_log():
            try:
                finished(setup, engine.run_mujoco, m, d, setup, chunk_steps=chunk_steps, between=between)
            except DivergenceError:
                raise_on_warnings(d)
                raise
        raise_on_warnings(d)


class CompliantTwin(_Compliant):
    """The same two-mass dynamics without MuJoCo (:func:`xytable.engine.compliant_twin.advance_compliant`)."""

    name = "compliant-analytic"

    def run(self, setup: Setup, start_m: tuple[float, float]) -> None:
        engine = pick(self.engine, setup)
        self.engine_used = engine.name
        finished(setup, engine.run_twin, setup, start_m, fine_substeps=1)


COMPLIANT_PLANTS = {"compliant": CompliantPlant, "compliant-analytic": CompliantTwin}
