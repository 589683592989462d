"""The compliant feed drive: the ball screw's axial stiffness, its damping and the nut's backlash.

Each axis of the rigid table (:mod:`.params`) is one slide whose armature
holds the rotor, the screw and the coupling.  The compliant table
(``models/compliant.xml``, :mod:`.compliant_model`) splits each axis into
two bodies joined by the screw's axial spring:

* the motor side, a hinge holding Jm + Jl (Table 1: the rotor, the screw and
  its coupling), 13.92 kg in screw units, the rigid table's armature;
* the carriage side, the carriage's slide, 3.0 kg on X (both carriages), 1.0 kg
  on Y.

So the two sides add up to the rigid axis, and a stiff, preloaded drive
tends to the rigid table.  The spring is the screw shaft, the nut and the
fixed-end support bearings in series; MuJoCo applies it as a fixed tendon
(``stiffness``) whose two-valued ``springlength`` is the nut's backlash.
Its damper is the engine's, applied while the nut is in contact only
(MuJoCo's tendon damper would act inside the gap, where nothing touches).

The paper gives none of this; the numbers below are marked ``ASSUMPTION``
and ``models/README.md`` says where each comes from.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace

from xytable.core.validate import InputError, PositiveFields, check_number
from xytable.physics.params import Params

# ASSUMPTION: 30% of each friction level on the motor side (its own bearings, the screw's support bearings,
# seals) and 70% on the guideways.  Table 1 gives the friction at the carriage only and does not split it;
# the rigid table's law is the sum of the two sides, so the split changes where friction acts, not how much.
MOTOR_SHARE = 0.3
MAX_BACKLASH_UM = 1000.0  # a millimetre of play: a worn-out nut, far past any a servo can hold
STEEL_E_PA = 206e9  # Young's modulus of the screw's steel, as ball-screw catalogues take it (206 kN/mm^2)


@dataclass(frozen=True)
class DriveParams(PositiveFields):
    """One axis' ball-screw drive (both axes use the same screw); lengths in m, rigidities in N/m."""

    # ASSUMPTION: a 20 mm screw (the paper's 20 mm lead, so a 20 x 20 high-lead screw); its root (thread
    # bottom) diameter, which carries the axial load, about one ball diameter below the nominal one.
    screw_diameter_m: float = 0.020
    screw_root_diameter_m: float = 0.0170
    # ASSUMPTION: fixed-supported mounting, the nut 0.25 m from the fixed end at mid-travel (300 mm of travel
    # on a screw about 0.5 m long).  The shaft's rigidity A E / L is held at this length over the travel.
    screw_load_length_m: float = 0.25
    # ASSUMPTION: of the order catalogues list for a preloaded 20 mm nut and for a duplex angular-contact pair
    # at the fixed end: 250 N/um and 500 N/um.
    nut_rigidity_n_per_m: float = 250e6
    bearing_rigidity_n_per_m: float = 500e6
    # ASSUMPTION: structural damping of the axial mode, 2% of critical (steel, rolling contacts).
    damping_ratio: float = 0.02

    @property
    def shaft_rigidity_n_per_m(self) -> float:
        """The shaft between the fixed end and the nut: A E / L = pi d_r^2 E / (4 L), 186.9 N/um."""
        return math.pi * self.screw_root_diameter_m**2 * STEEL_E_PA / (4.0 * self.screw_load_length_m)

    @property
    def stiffness_n_per_m(self) -> float:
        """Shaft, nut and bearings in series: 1/k = 1/k_s + 1/k_n + 1/k_b, 88.1 N/um."""
        return 1.0 / (
            1.0 / self.shaft_rigidity_n_per_m + 1.0 / self.nut_rigidity_n_per_m + 1.0 / self.bearing_rigidity_n_per_m
        )


@dataclass(frozen=True)
class Drive:
    """A named variant of the drive: its screw and the nut's backlash (the dead band's whole width, m)."""

    name: str
    backlash_m: float
    summary: str
    screw: DriveParams = DriveParams()

    def __post_init__(self) -> None:
        check_number(f"drive {self.name!r}", "backlash_m", self.backlash_m, positive=True)

    def with_backlash(self, backlash_m: float) -> Drive:
        return replace(self, name=f"backlash-{backlash_m * 1e6:g}um", backlash_m=backlash_m)


DRIVES: dict[str, Drive] = {
    d.name: d
    for d in (
        Drive("preloaded", 0.0, "a preloaded double nut: no backlash"),
        Drive("backlash-5um", 5e-6, "a single nut with 5 um of axial play"),
    )
}


def drive(name: str | Drive) -> Drive:
    """The variant named ``name`` (a :class:`Drive` passes through), or ``backlash-<n>um``: the single nut with
    n um of play; an unknown name is refused with the known."""
    if isinstance(name, Drive):
        return name
    if not isinstance(name, str):
        raise InputError(f"a drive is a name or an xytable Drive, got {type(name).__name__}")
    if name in DRIVES:
        return DRIVES[name]
    match = re.fullmatch(r"backlash-((?:0|[1-9]\d*)(?:\.\d+)?)um", name)  # plain decimals: the name reads as its play
    um = float(match.group(1)) if match else math.nan
    if not 0.0 < um <= MAX_BACKLASH_UM:
        raise InputError(
            f"unknown drive {name!r}: choose one of {', '.join(DRIVES)}, or backlash-<n>um with n in "
            f"(0, {MAX_BACKLASH_UM:g}] um"
        )
    return replace(
        DRIVES["backlash-5um"], name=name, backlash_m=um / 1e6, summary=f"a single nut with {um:g} um of play"
    )


@dataclass(frozen=True)
class AxisDrive:
    """One axis of the compliant table, derived from the rigid table's params and the drive."""

    motor_inertia_kg_m2: float  # Jm + Jl about the hinge
    motor_mass_kg: float  # the same in screw units, J (2 pi / lead)^2
    carriage_mass_kg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    backlash_m: float

    @property
    def mode_hz(self) -> float:
        """The axial mode of the two masses on the spring: sqrt(k (1/m1 + 1/m2)) / 2 pi (no damping)."""
        return math.sqrt(self.stiffness_n_per_m * (1.0 / self.motor_mass_kg + 1.0 / self.carriage_mass_kg)) / (
            2.0 * math.pi
        )

    @property
    def reduced_mass_kg(self) -> float:
        return self.motor_mass_kg * self.carriage_mass_kg / (self.motor_mass_kg + self.carriage_mass_kg)


def axis_drives(params: Params, drive_: Drive) -> tuple[AxisDrive, AxisDrive]:
    """X and Y: the motor side is the rigid armature, the carriage side the carriages each axis moves."""
    t, k = params.table, drive_.screw.stiffness_n_per_m
    carriages = (t.carriage_x_kg + t.carriage_y_kg, t.carriage_y_kg)
    out = []
    for m2 in carriages:
        m1 = params.armature_kg
        reduced = m1 * m2 / (m1 + m2)
        c = 2.0 * drive_.screw.damping_ratio * math.sqrt(k * reduced)  # zeta = c / (2 sqrt(k m_r))
        out.append(AxisDrive(params.motor.total_inertia_kg_m2, m1, m2, k, c, drive_.backlash_m))
    return out[0], out[1]
