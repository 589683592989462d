"""Every physical number of the simulation, in SI units, in one place.

Table 1 of Chung, Kyura and Gotanda gives the motor, controller and friction
values; the paper leaves the mechanics of the X-Y table open, so the
assumptions made here are marked ``ASSUMPTION`` with their reasoning.  The
MJCF in ``models/`` repeats the mechanical numbers (MuJoCo must be able to
load it on its own); :func:`xytable.physics.model.load_model` refuses a model whose
compiled values disagree with this module.

Inconsistencies in Table 1 and how they are resolved:

* ``Kt = 7.54 kg.cm/A`` would be 0.739 N.m/A, ten times the torque constant
  implied by ``Ke = 7.9 mV/rpm = 0.0754 V.s/rad``.  For a DC motor in SI units
  Kt = Ke, so the unit must be N.cm/A: Kt = 0.0754 N.m/A.
* ``La = 1.27 MH`` is read as 1.27 mH (electrical time constant 0.8 ms).
* ``Kp, Kv`` carry no units.  Kp is read as the position-loop gain in 1/s,
  and Kv as the velocity loop's bandwidth in rad/s: the velocity loop's
  proportional force is ``M * Kv * (v_ref - v)`` with M the axis' total
  inertia as a mass (676.65 N.s/m on X), so it crosses over near 40 rad/s
  (45.7 rad/s with the integral term and the sample delay: :mod:`xytable.analysis.loop`).
  Industrial amplifiers often give Kv in Hz instead; that reading is
  ``kv_rad_s = 2*pi*40 = 251`` (``--kv 251``), a velocity loop 2*pi times
  stiffer.
* Eq. 12 writes the integral gain as 1/Ti, without Kv.  With Ti given as a
  time constant the standard PI form ``Kv * (1 + 1/(Ti s))`` is used, which
  puts the integral corner at 1/Ti = 25 rad/s, a decade below crossover.
  :mod:`xytable.analysis.loop` gives its margins (60.4 degrees on the velocity loop).
* ``dx_cr`` and ``dF`` for the negative direction are given as magnitudes;
  Eq. 6b needs them negative (see :mod:`xytable.physics.karnopp`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from xytable.core.validate import InputError, InputTypeError, PositiveFields, check_number
from xytable.physics.estimators import ESTIMATORS, OPTIONAL_FIELDS, Estimator
from xytable.physics.sensors import SENSORS, Sensor


@dataclass(frozen=True)
class MotorParams(PositiveFields):
    """DC servo motor and its amplifier (Table 1)."""

    armature_resistance_ohm: float = 1.59
    armature_inductance_h: float = 1.27e-3
    rotor_inertia_kg_m2: float = 0.235e-4  # Jm = 0.235 kg.cm^2
    load_inertia_kg_m2: float = 1.175e-4  # Jl = 1.175 kg.cm^2: ball screw and coupling
    torque_constant_n_m_per_a: float = 0.0754  # Kt, see the module docstring
    back_emf_v_per_rpm: float = 7.9e-3  # Ke
    rated_power_w: float = 49.3
    # ASSUMPTION: a 49.3 W motor rated at 3000 rpm gives 0.157 N.m, i.e. 2.08 A;
    # amplifiers allow about three times rated current for acceleration.
    current_limit_a: float = 6.0

    @property
    def torque_limit_n_m(self) -> float:
        return self.torque_constant_n_m_per_a * self.current_limit_a

    @property
    def total_inertia_kg_m2(self) -> float:
        return self.rotor_inertia_kg_m2 + self.load_inertia_kg_m2


@dataclass(frozen=True)
class FrictionParams(PositiveFields):
    """Karnopp stick-slip friction with the Stribeck slip law (Eqs. 2-6).

    All values are magnitudes; the negative-direction law uses them with the
    signs of Eq. 6b.  Forces in N, velocities in m/s.
    """

    static_pos_n: float = 3.8  # Fs+
    static_neg_n: float = 3.8  # |Fs-|
    drop_pos_n: float = 2.1  # dF+: static minus Coulomb level
    drop_neg_n: float = 2.1  # |dF-|
    stribeck_pos_m_s: float = 0.2  # x_cr+
    stribeck_neg_m_s: float = 0.2  # |x_cr-|
    viscous_pos_n_s_per_m: float = 0.4  # B+
    viscous_neg_n_s_per_m: float = 0.4  # B-
    alpha_m_s: float = 0.001  # Karnopp's zero-velocity band, Eq. 2b

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.drop_pos_n > self.static_pos_n or self.drop_neg_n > self.static_neg_n:
            side = "pos" if self.drop_pos_n > self.static_pos_n else "neg"
            raise InputError(
                f"drop_{side}_n {getattr(self, f'drop_{side}_n'):g} N is above static_{side}_n "
                f"{getattr(self, f'static_{side}_n'):g} N: the drop dF must not exceed the static level Fs (the "
                "Coulomb level Fs - dF would change sign)"
            )


# The Kalman filter's process noise where none is given: a white force of this much a sample, the force its
# model does not know.  From a scan (0.3-15 N, feedforward on the Karnopp plant, three circles, with the
# disturbance state): 1 N gave the lowest G, against Table 1's 3.8 N static level first tried.  A model that
# knows more (frictionless, or Table 1's friction on its own plant) wants less: 0.1 N halves the floor on the
# fast 0.12 m circle where 1 N does not (README, "Seeing below the converters' step").
DEFAULT_FORCE_NOISE_N = 1.0
GAIN_SAMPLE_LIMIT = 1e6  # a gain times the sample past this: a million times the ~2 any sampled loop is stable below
MIN_TI_S, MAX_TI_S = 1e-9, 1e6  # integral times: far below any stable one, and 11.6 days (one that never acts)
MIN_FORCE_NOISE_N, MAX_FORCE_NOISE_N = 1e-6, 1e6  # the Kalman filter's process noise, N a sample
ESTIMATOR_FIELDS = ("velocity_estimator", *OPTIONAL_FIELDS)  # ControllerParams' fields of the velocity estimator


@dataclass(frozen=True)
class ControllerParams:
    """P position / PI velocity cascade (Eqs. 10-12) and its sampled sensors."""

    kp_per_s: float = 6.0  # position-loop gain
    kv_rad_s: float = 40.0  # velocity-loop gain (bandwidth), see the module docstring
    ti_s: float = 0.04  # velocity-loop integral time
    sample_s: float = 250e-6
    position_resolution_m: float = 0.25e-3
    velocity_resolution_m_s: float = 0.01
    adc_bits: int = 12
    # What the servo reads, a sensor model by name (xytable.physics.sensors; xytable.control.servo.measure):
    #   paper:   the 12-bit converters above, position and velocity each quantized;
    #   encoder: a rotary encoder on the screw, position quantized to lead / counts (19 nm at 2^20 counts on
    #            20 mm), velocity the position difference over a sample through a first-order filter;
    #   ideal:   the true state.
    sensors: str = "paper"
    encoder_counts_per_rev: int = 1 << 20
    velocity_filter_s: float = 0.0  # encoder velocity filter time constant; 0: the raw difference
    # Velocity feedforward (the CNC standard, 0 to 1): v_ref = Kp (x_d - x_m) + kff dx_d/dt.  0 in the paper.
    velocity_ff: float = 0.0
    # Where the table's zero sits on the position converter's grid (the ADC's or the encoder's), in codes,
    # 0 <= f < 1: what no real test controls, so an ensemble draws it per repeat and axis.  0 in the paper.
    grid_offset: float = 0.0
    # What the PI law (and every compensator) reads as the velocity, an estimator by name: the converter's
    # (the paper), or an observer's or a Kalman filter's estimate from the position code and the force
    # (xytable.physics.estimators; xytable.control.estimator).
    velocity_estimator: str = "measured"
    estimator_bandwidth_hz: float = 0.0  # the observer's poles; 0: the sensor model's observer_bandwidth_hz
    estimator_disturbance: bool = False  # estimate a constant disturbance (the friction) as a state too
    estimator_friction: bool = False  # the estimator's model includes Table 1's Karnopp friction, stick and all
    estimator_force_noise_n: float = 0.0  # the Kalman filter's process noise, N a sample; 0: DEFAULT_FORCE_NOISE_N

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name not in ("sensors", "velocity_filter_s", "velocity_ff", "grid_offset", *ESTIMATOR_FIELDS):
                check_number(type(self).__name__, f.name, getattr(self, f.name), positive=True, allow_zero=False)
        check_number("ControllerParams", "velocity_filter_s", self.velocity_filter_s, positive=True)
        check_number("ControllerParams", "velocity_ff", self.velocity_ff)
        if isinstance(self.adc_bits, bool) or not isinstance(self.adc_bits, int) or not 2 <= self.adc_bits <= 32:
            raise InputError(f"ControllerParams.adc_bits must be an integer in 2..32, got {self.adc_bits!r}")
        counts = self.encoder_counts_per_rev
        if isinstance(counts, bool) or not isinstance(counts, int) or not 1 <= counts <= 1 << 40:
            raise InputError(f"ControllerParams.encoder_counts_per_rev must be an integer in 1..2^40, got {counts!r}")
        for name, kind in (("sensors", "sensor model"), ("velocity_estimator", "velocity estimator")):
            if not isinstance(getattr(self, name), str):
                raise InputTypeError(
                    f"ControllerParams.{name} takes a {kind}'s name (built in, module:NAME or file.py:NAME), not "
                    f"{type(getattr(self, name)).__name__}"
                )
        SENSORS.get(self.sensors)
        if not 0.0 <= self.velocity_ff <= 1.0:
            raise InputError(f"ControllerParams.velocity_ff must be in 0..1, got {self.velocity_ff}")
        check_number("ControllerParams", "grid_offset", self.grid_offset)
        if not 0.0 <= self.grid_offset < 1.0:
            raise InputError(f"ControllerParams.grid_offset must be in [0, 1) of a code, got {self.grid_offset}")
        self._check_gain_range()
        self._check_estimator()

    def _check_gain_range(self) -> None:
        """Gains within what a loop sampled at ``sample_s`` can be: a sampled loop is stable only for a gain times
        the sample below about 2, so past GAIN_SAMPLE_LIMIT / sample_s none is, and near the float limits the
        loop's matrices would overflow before the stability check could say why."""
        limit = GAIN_SAMPLE_LIMIT / self.sample_s
        for name, unit in (("kp_per_s", "/s"), ("kv_rad_s", "rad/s")):
            value = getattr(self, name)
            if value > limit:
                raise InputError(
                    f"ControllerParams.{name} {value:g} {unit} is past {limit:g} {unit} ({GAIN_SAMPLE_LIMIT:g} / the "
                    f"{self.sample_s * 1e6:g} us sample): no loop sampled at that rate is stable there"
                )
        if not MIN_TI_S <= self.ti_s <= MAX_TI_S:
            raise InputError(f"ControllerParams.ti_s {self.ti_s:g} s is outside {MIN_TI_S:g} to {MAX_TI_S:g} s")
        noise = self.estimator_force_noise_n
        if noise and not MIN_FORCE_NOISE_N <= noise <= MAX_FORCE_NOISE_N:
            raise InputError(
                f"ControllerParams.estimator_force_noise_n {noise:g} N is outside {MIN_FORCE_NOISE_N:g} to "
                f"{MAX_FORCE_NOISE_N:g} N a sample: its gains are not computable far past them"
            )

    def _check_estimator(self) -> None:
        est = ESTIMATORS.get(self.velocity_estimator)
        check_number("ControllerParams", "estimator_bandwidth_hz", self.estimator_bandwidth_hz, positive=True)
        nyquist = 0.5 / self.sample_s
        if not self.estimator_bandwidth_hz < nyquist:
            raise InputError(
                f"ControllerParams.estimator_bandwidth_hz {self.estimator_bandwidth_hz:g} Hz is not "
                f"below the {nyquist:g} Hz Nyquist rate of the {self.sample_s * 1e6:g} us "
                "sample"
            )
        check_number("ControllerParams", "estimator_force_noise_n", self.estimator_force_noise_n, positive=True)
        for flag in ("estimator_disturbance", "estimator_friction"):
            if not isinstance(getattr(self, flag), bool):
                raise InputError(f"ControllerParams.{flag} must be true or false, got {getattr(self, flag)!r}")
        for name, what in OPTIONAL_FIELDS.items():
            value = getattr(self, name)
            if value and name not in est.fields:
                takers = " or ".join(e.name for e in ESTIMATORS if name in e.fields)
                shown = f" {value:g} {'Hz' if name.endswith('_hz') else 'N'}" if not isinstance(value, bool) else ""
                raise InputError(
                    f"ControllerParams.{name}{shown} {what}; the {est.name} velocity has none: give "
                    f"velocity_estimator {takers}, or leave it out"
                )

    @property
    def sensor(self) -> Sensor:
        """The sensor model :attr:`sensors` names."""
        return SENSORS.get(self.sensors)

    @property
    def estimator(self) -> Estimator:
        """The velocity estimator :attr:`velocity_estimator` names."""
        return ESTIMATORS.get(self.velocity_estimator)

    @property
    def observer_bandwidth_hz(self) -> float:
        """The observer's bandwidth: the one given, else the sensor model's default."""
        return self.estimator_bandwidth_hz or self.sensor.observer_bandwidth_hz

    def without_estimator(self) -> ControllerParams:
        """This servo reading the converter's velocity: every estimator field at its default."""
        default = ControllerParams()
        return replace(self, **{name: getattr(default, name) for name in ESTIMATOR_FIELDS})

    @property
    def kalman_force_noise_n(self) -> float:
        """The Kalman filter's process noise: the one given, else :data:`DEFAULT_FORCE_NOISE_N`."""
        return self.estimator_force_noise_n or DEFAULT_FORCE_NOISE_N

    def position_code_m(self, screw_lead_m: float) -> float:
        """The step of the position the servo reads: the converter's code, the encoder's count on the screw
        (19 nm on the 20 mm lead), or 0 for the ideal sensors."""
        return self.sensor.position_code_m(self, screw_lead_m)

    @property
    def velocity_filter_alpha(self) -> float:
        """The encoder velocity filter's gain a sample, 1 - exp(-T / tau); 1 (no filter) at tau = 0."""
        return 1.0 - math.exp(-self.sample_s / self.velocity_filter_s) if self.velocity_filter_s > 0 else 1.0

    def velocity_code_m_s(self, screw_lead_m: float) -> float:
        """The step of the velocity the servo reads: the converter's code, one encoder count over a sample
        (0.076 mm/s on the 20 mm lead), or 0 for the ideal sensors."""
        return self.sensor.velocity_code_m_s(self, screw_lead_m)

    @property
    def position_range_m(self) -> tuple[float, float]:
        """Lowest and highest position the converter reports (4096 levels of 0.25 mm: -0.512 .. 0.51175 m)."""
        (lo, hi), code = self.sensor.code_range(self), self.sensor.converter_codes(self)[0]
        return lo * code, hi * code


@dataclass(frozen=True)
class TableParams(PositiveFields):
    """Mechanics of the X-Y table, which the paper does not give."""

    # ASSUMPTION: a 20 mm lead ball screw, common on light, fast X-Y tables;
    # it makes the motor's peak 0.452 N.m a 142 N thrust.
    screw_lead_m: float = 0.020
    # ASSUMPTION: a light Y carriage with its work plate, and an X carriage
    # that also carries the Y motor and screw.
    carriage_x_kg: float = 2.0
    carriage_y_kg: float = 1.0
    # ASSUMPTION: +-150 mm of travel, inside the +-512 mm the position ADC reads.
    travel_m: float = 0.15

    @property
    def gear_rad_per_m(self) -> float:
        """Ball-screw transmission: motor angle per carriage travel, 2*pi/lead."""
        return 2.0 * math.pi / self.screw_lead_m


SERVO_GAINS = ("kp_per_s", "kv_rad_s", "ti_s")
# what may differ between the axes; the clock and the kind of sensor may not
PER_AXIS = (*SERVO_GAINS, "velocity_ff", "grid_offset")


@dataclass(frozen=True)
class Params:
    """The whole plant and controller.

    ``controller`` is both axes' servo unless ``controller_y`` gives Y its own
    gains: the classic servo mismatch that turns a circle into an ellipse.
    """

    motor: MotorParams = field(default_factory=MotorParams)
    friction: FrictionParams = field(default_factory=FrictionParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    table: TableParams = field(default_factory=TableParams)
    controller_y: ControllerParams | None = None

    def __post_init__(self) -> None:
        y = self.controller_y
        if y is None:
            return
        for f in fields(ControllerParams):
            if f.name not in PER_AXIS and getattr(y, f.name) != getattr(self.controller, f.name):
                raise InputError(
                    f"controller_y.{f.name} = {getattr(y, f.name)!r} differs from the X axis' "
                    f"{getattr(self.controller, f.name)!r}: the axes share one sample clock and one kind of "
                    f"converter; only {', '.join(PER_AXIS)} may differ"
                )

    @property
    def axis_controllers(self) -> tuple[ControllerParams, ControllerParams]:
        """The servo of X and of Y."""
        return self.controller, self.controller_y if self.controller_y is not None else self.controller

    @property
    def armature_kg(self) -> float:
        """(Jm + Jl) reflected through the screw: J * (2*pi/lead)^2, the same on both axes."""
        return self.motor.total_inertia_kg_m2 * self.table.gear_rad_per_m**2

    @property
    def axis_mass_kg(self) -> tuple[float, float]:
        """Total inertia of each axis as a mass: X moves both carriages, Y only its own."""
        t = self.table
        return (t.carriage_x_kg + t.carriage_y_kg + self.armature_kg, t.carriage_y_kg + self.armature_kg)

    @property
    def force_limit_n(self) -> float:
        """Peak carriage force: the amplifier's torque limit through the screw."""
        return self.motor.torque_limit_n_m * self.table.gear_rad_per_m

    def with_changes(self, **groups: dict[str, Any]) -> Params:  # a field's value: its group checks it
        """Copy with some fields changed, e.g. ``with_changes(controller={"kp_per_s": 20})``; an unknown group or
        field is refused by name, with the ones there are."""
        new: dict[str, Any] = {}
        groups_known = [f.name for f in fields(self)]
        for name, changes in groups.items():
            if name not in groups_known:
                raise InputTypeError(f"Params has no group {name!r}: choose from {', '.join(groups_known)}")
            if not isinstance(changes, dict):
                raise InputTypeError(f"Params.with_changes({name}=...) takes a dict of fields, got {changes!r}")
            base = getattr(self, name)
            if name == "controller_y" and base is None:
                base = new.get("controller", self.controller)
            known = [f.name for f in fields(base)]
            wrong = [k for k in changes if k not in known]
            if wrong:
                raise InputTypeError(f"Params.{name} has no field {wrong[0]!r}: choose from {', '.join(known)}")
            new[name] = replace(base, **changes)
        return replace(self, **new)  # checked once, with every group changed: X and Y may change together
