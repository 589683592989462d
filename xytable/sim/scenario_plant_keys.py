"""The plant's and the servo's keys of a scenario: the friction law per axis and its parameters, the
variation, the gains per axis, the sensors."""

from __future__ import annotations

import dataclasses
import functools
import operator
from collections.abc import Callable
from typing import Any

from xytable.core.validate import InputError
from xytable.physics.estimators import ESTIMATORS
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.params import DEFAULT_FORCE_NOISE_N, SERVO_GAINS, ControllerParams, Params
from xytable.physics.sensors import SENSORS
from xytable.physics.variation import DRIFT_SHAPES, Variation
from xytable.sim.scenario_key import COMPLIANT, FEEDBACKS, MISSING, PLANTS, Draft, Key

# -- plant ---------------------------------------------------------------------------------------------------------


def _set_law(axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, name: Any) -> None:
        for i in axes:
            old = d["friction"][i]
            d["friction"][i] = (
                old if getattr(old, "name", None) == name and name not in FRICTION_LAWS else FRICTION_LAWS.get(name)
            )

    return set_


def _set_law_params(axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, table: dict[str, float]) -> None:
        for i in axes:
            law = d["friction"][i]
            known = {f.name for f in dataclasses.fields(law.params)}
            wrong = sorted(set(table) - known)
            if wrong:
                raise InputError(f"{wrong[0]}: the {law.name} law takes {', '.join(sorted(known))}")
            d["friction"][i] = law.with_params(**{k: float(v) for k, v in table.items()})

    return set_


def _law_params(s: Any, axis: int | None) -> Any:
    """The friction parameters that differ from the law's registered ones: common to both axes, or one axis'."""
    diffs = []
    for law in s.friction:
        base = FRICTION_LAWS.get(law.name).params if law.name in FRICTION_LAWS else law.params
        diffs.append(
            {
                f.name: getattr(law.params, f.name)
                for f in dataclasses.fields(law.params)
                if getattr(law.params, f.name) != getattr(base, f.name)
            }
        )
    same = s.friction[0].name == s.friction[1].name
    common = {k: v for k, v in diffs[0].items() if same and diffs[1].get(k) == v}
    out = common if axis is None else {k: v for k, v in diffs[axis].items() if k not in common}
    return {k: float(v) for k, v in out.items()} or MISSING


def _variation_key(f: dataclasses.Field, option: str, text: str) -> Key:
    def get(s: Any) -> Any:
        return MISSING if s.variation is None else getattr(s.variation, f.name)

    def set_(d: Draft, value: Any) -> None:
        d["variation"] = dataclasses.replace(d["variation"] or Variation(), **{f.name: value})

    kind = "str" if f.name == "drift_shape" else "int" if f.name == "seed" else "float"
    return Key(
        f"plant.{f.name}",
        kind,
        text,
        get,
        set_,
        option=option,
        positive=False,
        choices=DRIFT_SHAPES if f.name == "drift_shape" else (),
    )


VARIATION_OPTIONS = {  # Variation's fields as options: (option, help)
    "scale": ("friction-scale", "factor on every friction level of the plant (1.2: 20% more)"),
    "spread_pct": (
        "friction-spread-pct",
        "1-sigma random change of the levels per axis, %, drawn from --friction-seed",
    ),
    "seed": ("friction-seed", "seed of --friction-spread-pct: the same seed gives the same run"),
    "drift_pct": ("drift-pct", "change of the levels once warm, % (-20: 20% less friction)"),
    "drift_tau_s": ("drift-tau-s", "warm-up time constant (exp) or duration (ramp), s"),
    "drift_shape": ("drift-shape", f"warm-up shape: {', '.join(DRIFT_SHAPES)}"),
    "drift_t0_s": ("drift-t0-s", "time since warm-up began at the run's start, s"),
    "ripple_pct": ("ripple-pct", "amplitude of the levels' ripple along the travel, %"),
    "ripple_wavelength_m": ("ripple-wavelength-m", "ripple wavelength, m (default: the 20 mm screw lead)"),
}
assert set(VARIATION_OPTIONS) == {f.name for f in dataclasses.fields(Variation)}


def _compliant(s: Any) -> bool:
    """Whether the scenario's plant has the compliant drive: a rigid one's scenario does not write its keys."""
    return getattr(s.plant, "name", s.plant) in COMPLIANT


def plant_keys() -> list[Key]:
    names = ", ".join(FRICTION_LAWS.names())
    keys = [
        Key(
            "plant.model",
            "str",
            "the rigid MJCF table (mujoco), its analytic twin, or the table with a compliant feed drive (compliant) "
            "and its twin",
            lambda s: getattr(s.plant, "name", s.plant),
            lambda d, v: d.__setitem__("plant", v),
            option="plant",
            choices=PLANTS,
            alias="plant",
        ),
        Key(
            "plant.drive",
            "str",
            "the compliant plants' feed drive: preloaded, backlash-5um, or backlash-<n>um (n um of the nut's play)",
            lambda s: s.drive if _compliant(s) else MISSING,
            lambda d, v: d.__setitem__("drive", v),
            option="drive",
            alias="drive",
        ),
        Key(
            "plant.feedback",
            "str",
            "the compliant plants' position loop: semi-closed (the motor's encoder) or closed (a scale on the "
            "carriage); the velocity loop reads the motor",
            lambda s: s.feedback if _compliant(s) else MISSING,
            lambda d, v: d.__setitem__("feedback", v),
            option="feedback",
            choices=FEEDBACKS,
            alias="feedback",
        ),
        Key(
            "plant.motor_share",
            "float",
            "the compliant plants' part of each friction level on the motor side, 0..1 (the rest on the guideways)",
            lambda s: s.motor_share if _compliant(s) else MISSING,
            lambda d, v: d.__setitem__("motor_share", v),
            option="motor-share",
            positive=False,
            alias="motor_share",
        ),
        Key(
            "plant.friction_motor",
            "str",
            f"the compliant plants' motor-side friction law: {names}, or your own (module:NAME, file.py:NAME); its "
            "levels times plant.motor_share (default: the plant's own law, split)",
            lambda s: s.friction_motor if _compliant(s) and s.friction_motor else MISSING,
            lambda d, v: d.__setitem__("friction_motor", v),
            option="friction-motor",
            alias="friction_motor",
        ),
        Key(
            "plant.friction",
            "str",
            f"plant friction law of both axes: {names}, or your own (module:NAME, file.py:NAME)",
            lambda s: s.friction[0].name,
            _set_law((0, 1)),
            option="friction",
            alias="friction",
        ),
        Key(
            "plant.friction_x",
            "str",
            "the X axis' law (default: --friction)",
            lambda s: MISSING,
            _set_law((0,)),
            option="friction-x",
        ),
        Key(
            "plant.friction_y",
            "str",
            "the Y axis' law (default: --friction)",
            lambda s: s.friction[1].name if s.friction[1].name != s.friction[0].name else MISSING,
            _set_law((1,)),
            option="friction-y",
        ),
    ]
    for suffix, axes, axis in (("", (0, 1), None), ("_x", (0,), 0), ("_y", (1,), 1)):
        which = f" of {suffix[1:].upper()}" if suffix else "s"
        keys.append(
            Key(
                f"plant.friction_params{suffix}",
                "params",
                f"a parameter of the friction law{which}, repeatable: e.g. static_neg_n=3.2 (asymmetric "
                "levels), stiffness_n_per_m=3e5",
                functools.partial(_law_params, axis=axis),
                _set_law_params(axes),
                option=f"friction-param{suffix.replace('_', '-')}",
            )
        )
    for f in dataclasses.fields(Variation):
        keys.append(_variation_key(f, *VARIATION_OPTIONS[f.name]))
    return keys


# -- controller ----------------------------------------------------------------------------------------------------

GAIN_HELP = {
    "kp_per_s": ("kp", "position-loop gain in 1/s (paper: 6)"),
    "kv_rad_s": ("kv", "velocity-loop gain in rad/s (paper: 40; 251 reads it as Hz)"),
    "ti_s": ("ti", "velocity-loop integral time in s (paper: 0.04)"),
}
assert tuple(GAIN_HELP) == SERVO_GAINS
SERVO_OPTIONS = {  # both axes' servo: (option, kind, help)
    "sensors": (
        "sensors",
        "str",
        f"what the servo reads: {', '.join(s.name for s in SENSORS.builtin())}, or your own sensor model "
        "(module:NAME, file.py:NAME)",
    ),
    "encoder_counts_per_rev": (
        "encoder-counts",
        "int",
        f"encoder counts per screw turn (default {ControllerParams().encoder_counts_per_rev}: 19 nm on the 20 mm lead)",
    ),
    "velocity_filter_s": (
        "velocity-filter-s",
        "float",
        "time constant of the encoder velocity's first-order filter, s (default 0: none)",
    ),
    "velocity_ff": ("velocity-ff", "float", "velocity feedforward gain 0..1 (the CNC standard; the paper: 0)"),
    "velocity_estimator": (
        "velocity-estimator",
        "str",
        "the velocity the loop reads: "
        f"{', '.join(e.name for e in ESTIMATORS.builtin())} (an observer or a Kalman filter on the position code "
        "and the force; default measured, the converter's), or your own (module:NAME, file.py:NAME)",
    ),
    "estimator_bandwidth_hz": (
        "estimator-bandwidth-hz",
        "float",
        "the observer's bandwidth in Hz (default: "
        + ", ".join(f"{s.observer_bandwidth_hz:g} for {s.name}" for s in SENSORS.builtin())
        + " sensors)",
    ),
    "estimator_disturbance": (
        "estimator-disturbance",
        "bool",
        "the estimator also estimates a constant disturbance (the friction) as a state",
    ),
    "estimator_friction": (
        "estimator-friction",
        "bool",
        "the estimator's model includes Table 1's Karnopp friction, stick included",
    ),
    "estimator_force_noise_n": (
        "estimator-force-noise-n",
        "float",
        "the Kalman filter's process noise, a white "
        f"force in N a sample (default {DEFAULT_FORCE_NOISE_N:g}; less trusts the model "
        "more)",
    ),
}


def _servo_value(name: str) -> Callable[[Any], Any]:
    """A servo field's value; the estimator's bandwidth and process noise at 0 (their defaults) are not written."""

    def get(s: Any) -> Any:
        value = getattr(s.params.controller, name)
        return MISSING if name in ("estimator_bandwidth_hz", "estimator_force_noise_n") and value == 0.0 else value

    return get


def _set_servo(name: str, axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, value: Any) -> None:
        p: Params = d["params"]
        x, y = p.axis_controllers
        x = dataclasses.replace(x, **{name: value}) if 0 in axes else x
        y = dataclasses.replace(y, **{name: value}) if 1 in axes else y
        d["params"] = dataclasses.replace(p, controller=x, controller_y=None if y == x else y)

    return set_


def _y_gain(name: str) -> Callable[[Any], Any]:
    def get(s: Any) -> Any:
        x, y = s.params.axis_controllers
        return getattr(y, name) if getattr(y, name) != getattr(x, name) else MISSING

    return get


def controller_keys() -> list[Key]:
    keys = []
    for name, (short, text) in GAIN_HELP.items():
        keys.append(
            Key(
                f"controller.{name}",
                "float",
                text,
                operator.attrgetter(f"params.controller.{name}"),
                _set_servo(name, (0, 1)),
                option=short,
            )
        )
    for name, (option, kind, text) in SERVO_OPTIONS.items():
        keys.append(
            Key(
                f"controller.{name}",
                kind,
                text,
                _servo_value(name),
                _set_servo(name, (0, 1)),
                option=option,
                positive=name in ("encoder_counts_per_rev", "estimator_bandwidth_hz", "estimator_force_noise_n"),
            )
        )
    for axis, i in (("x", 0), ("y", 1)):
        for name, (short, _) in GAIN_HELP.items():
            keys.append(
                Key(
                    f"controller_{axis}.{name}",
                    "float",
                    f"{short} of {axis.upper()}",
                    (lambda s: MISSING) if i == 0 else _y_gain(name),
                    _set_servo(name, (i,)),
                    option=f"{short}-{axis}",
                )
            )
        keys.append(
            Key(
                f"controller_{axis}.velocity_ff",
                "float",
                f"velocity feedforward of {axis.upper()}",
                (lambda s: MISSING) if i == 0 else _y_gain("velocity_ff"),
                _set_servo("velocity_ff", (i,)),
                positive=False,
            )
        )
        keys.append(
            Key(
                f"controller_{axis}.grid_offset",
                "float",
                f"where {axis.upper()}'s zero sits on the position "
                "converter's grid, a fraction of a code (what an ensemble's repeats vary)",
                _grid(i),
                _set_servo("grid_offset", (i,)),
                positive=False,
            )
        )
    return keys


def _grid(axis: int) -> Callable[[Any], Any]:
    def get(s: Any) -> Any:
        offset = s.params.axis_controllers[axis].grid_offset
        return offset if offset != 0.0 else MISSING

    return get
