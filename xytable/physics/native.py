"""Friction laws that MuJoCo computes itself: its ``dcmotor`` LuGre, and its joint ``frictionloss``.

Each adds itself to the model through :class:`mujoco.MjSpec`; the step's
kernel for them contributes nothing, so the MJCF's own solver makes the
friction.  They run on the MuJoCo plant only.

``mujoco-lugre`` is a passive ``dcmotor`` (``input="none"``, no electrical
branch: ``motorconst="0 0"``) on the slide joint with gear 1, so its
``lugre`` attribute is in N/m, N.s/m, N, N, m/s.  As MuJoCo 4.0.1 computes it
(measured in ``tests/test_native.py``): g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2),
the bristle advanced exactly over the step for the step's velocity, and
the force sigma0 z + sigma1 dz/dt taken at the step's start; sigma2 is the
actuator's ``damping``.  The defaults are those of the ``lugre`` law.

``frictionloss`` is MuJoCo's dry friction constraint on each joint: a
Coulomb level (default Fs = 3.8 N, so it holds what Karnopp holds), solved
as a soft constraint (``solreffriction`` default), plus joint damping for
the viscous part.  Being soft, it creeps under a constant force below the
level; ``tests/test_native.py`` measures how fast.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from xytable.core.law import FrictionLaw, Words
from xytable.core.validate import InputError, PositiveFields
from xytable.physics.lugre import LuGreParams

if TYPE_CHECKING:  # mujoco is imported where a model is built, so the CLI's parser stays light
    import mujoco


@dataclass(frozen=True)
class MujocoLuGreParams(PositiveFields):
    """The ``dcmotor`` ``lugre`` attribute at the carriage (gear 1) and the actuator damping for sigma2."""

    static_n: float = LuGreParams.static_n
    coulomb_n: float = LuGreParams.coulomb_n
    stribeck_m_s: float = LuGreParams.stribeck_m_s
    stiffness_n_per_m: float = LuGreParams.stiffness_n_per_m
    damping_n_s_per_m: float = LuGreParams.damping_n_s_per_m
    viscous_n_s_per_m: float = LuGreParams.viscous_n_s_per_m

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.coulomb_n > self.static_n:
            raise InputError(
                f"MujocoLuGreParams.coulomb_n ({self.coulomb_n} N) must not exceed static_n ({self.static_n} N)"
            )


@dataclass(frozen=True)
class FrictionlossParams(PositiveFields):
    """MuJoCo's joint ``frictionloss`` (N) and ``damping`` (N.s/m) on the slide."""

    frictionloss_n: float = LuGreParams.static_n
    viscous_n_s_per_m: float = LuGreParams.viscous_n_s_per_m


def computed_by_mujoco(
    ctx: Words, p: int, s: int, v: float, f_applied: float, x: float, mass_kg: float, dt_s: float
) -> float:
    """Kernel: nothing; MuJoCo's own model makes this friction."""
    return 0.0


def add_dcmotor_lugre(spec: mujoco.MjSpec, joint: str, p: MujocoLuGreParams) -> None:
    import mujoco

    act = spec.add_actuator(name=f"{joint}_lugre", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    lugre = [p.stiffness_n_per_m, p.damping_n_s_per_m, p.coulomb_n, p.static_n, p.stribeck_m_s]
    act.set_to_dcmotor(
        motorconst=[0.0, 0.0], resistance=1.0, lugre=lugre, ctrlspec=int(mujoco.mjtCtrlInput.mjINPUT_NONE)
    )
    act.damping = np.array([p.viscous_n_s_per_m, 0.0, 0.0])


def set_frictionloss(spec: mujoco.MjSpec, joint: str, p: FrictionlossParams) -> None:
    j = spec.joint(joint)
    j.frictionloss = p.frictionloss_n
    j.damping = np.array([p.viscous_n_s_per_m, 0.0, 0.0])


def mujoco_lugre_steady_state(v: Any, p: MujocoLuGreParams) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    g = p.coulomb_n + (p.static_n - p.coulomb_n) * np.exp(-((v / p.stribeck_m_s) ** 2))
    return np.sign(v) * g + p.viscous_n_s_per_m * v


def frictionloss_steady_state(v: Any, p: FrictionlossParams) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return np.sign(v) * p.frictionloss_n + p.viscous_n_s_per_m * v


MUJOCO_LUGRE = FrictionLaw(
    name="mujoco-lugre",
    kernel=computed_by_mujoco,
    params=MujocoLuGreParams(),
    doc="MuJoCo's own LuGre: a passive dcmotor actuator per axis (Gaussian Stribeck curve)",
    levels=("static_n", "coulomb_n"),
    steady_state=mujoco_lugre_steady_state,
    mujoco_edit=add_dcmotor_lugre,
)

FRICTIONLOSS = FrictionLaw(
    name="frictionloss",
    kernel=computed_by_mujoco,
    params=FrictionlossParams(),
    doc="MuJoCo's joint frictionloss (a soft dry-friction constraint) plus joint damping",
    levels=("frictionloss_n",),
    steady_state=frictionloss_steady_state,
    mujoco_edit=set_frictionloss,
)
