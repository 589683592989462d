"""The one list of a run's options: each a dotted key of the scenario file, its CLI option, its type, help,
how it reads off a :class:`~xytable.sim.scenario.Scenario` and how it sets one.

Everything else is generated from :data:`KEYS`: the ``run`` command's options
(:mod:`xytable.cli.scenario_options`), the scenario file's tables and their
checks, a sweep's axes, :meth:`Scenario.replace`'s dotted names.  Adding a run
option is one :class:`Key` here (and, for a new kind of value, one field of
the Scenario with its check).

A setter works on the draft of the Scenario's fields (a dict); the objects it
builds check their own values (a path, a law's parameters, the servo), and
the Scenario checks what spans several (stability, travel, duration).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from xytable.control.compensators import COMPENSATORS
from xytable.control.nn_weights import load_weights
from xytable.paths import PATHS, make_path
from xytable.paths.base import option_name
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.params import SENSORS, SERVO_GAINS, ControllerParams, Params
from xytable.physics.variation import DRIFT_SHAPES, Variation
from xytable.sim.ensemble import MAX_REPEATS, check_repeats, check_seed

KINDS = ("float", "int", "str", "bool", "list", "params")
FORMATS = ("npz", "csv", "parquet")
ENGINES = ("auto", "fast", "python")
PLANTS = ("mujoco", "analytic")
MISSING = object()  # a key the scenario does not write (a field of another path, a variation it has none of)

Draft = dict[str, Any]


@dataclass(frozen=True)
class Key:
    """One run option.  ``option`` is the CLI's (``--kp``), None for a key the file records but no option sets."""

    dotted: str
    kind: str
    help: str
    get: Callable[[Any], Any]
    set: Callable[[Draft, Any], None] | None  # None: recorded (a digest), read back and not used
    option: str | None = None
    positive: bool = True  # a number's CLI check: > 0 (else any finite number)
    choices: tuple[str, ...] = ()
    show_default: bool = True  # the help shows the default Scenario's value (not where it depends on the path)

    @property
    def section(self) -> str:
        return self.dotted.split(".")[0]


def _axes(value: Any) -> list[Any]:
    return [value, value]


# -- path ----------------------------------------------------------------------------------------------------------


def _set_path_name(d: Draft, name: Any) -> None:
    d["path"] = make_path(name)


def _path_field(name: str) -> tuple[Callable, Callable]:
    def get(s: Any) -> Any:
        return getattr(s.path, name) if name in _fields(s.path) else MISSING

    def set_(d: Draft, value: Any) -> None:
        if name not in _fields(d["path"]):
            owners = [cls.name for cls in PATHS if name in _fields(cls)]
            raise ValueError(f"does not apply to the {d['path'].name} path (it is for {', '.join(owners)})")
        d["path"] = dataclasses.replace(d["path"], **{name: value})

    return get, set_


def _fields(path: Any) -> set[str]:
    return {f.name for f in dataclasses.fields(path)}


def _set_feed(d: Draft, feed_m_s: float) -> None:
    """The ballbar's way to give a circle's speed: its frequency is feed / (2 pi radius)."""
    path = d["path"]
    if not feed_sets_frequency(path):
        raise ValueError(f"does not apply to the {path.name} path (a feed is the circle's speed, or a polygon's own)")
    d["path"] = dataclasses.replace(path, frequency_hz=feed_m_s / (2.0 * math.pi * path.radius_m))


def _path_keys() -> list[Key]:
    keys = [Key("path.name", "str", f"the reference path: {', '.join(PATHS.names())}",
                lambda s: s.path.name, _set_path_name, option="path", choices=PATHS.names())]  # fmt: skip
    seen: dict[str, list[tuple[str, Any]]] = {}
    for cls in PATHS:
        for f in dataclasses.fields(cls):
            seen.setdefault(f.name, []).append((cls.name, f))
    for name, owners in seen.items():
        f0 = owners[0][1]
        said: dict[tuple[str, Any], list[str]] = {}  # the paths that share a help and a default say it once
        for path, f in owners:
            said.setdefault((f.metadata["help"], f.default), []).append(path)
        text = "; ".join(f"{', '.join(paths)}: {h}, default {d}" for (h, d), paths in said.items())
        get, set_ = _path_field(name)
        kind = "bool" if f0.type in ("bool", bool) else "float"
        keys.append(Key(f"path.{name}", kind, text, get, set_, option=option_name(name),
                        positive=f0.metadata.get("positive", True)))  # fmt: skip
    if "feed_m_s" not in seen:
        keys.append(Key("path.feed_m_s", "float", "circle: the feed in m/s, instead of its frequency",
                        lambda s: MISSING, _set_feed, option="feed"))  # fmt: skip
    else:  # the polygons' own feed; the circle's is its frequency by another name
        keys = [k if k.dotted != "path.feed_m_s" else dataclasses.replace(k, set=_feed_or_own(k.set)) for k in keys]
    return keys


def _feed_or_own(own: Any) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, value: Any) -> None:
        (own if "feed_m_s" in _fields(d["path"]) else _set_feed)(d, value)

    return set_


# -- plant ---------------------------------------------------------------------------------------------------------


def _set_law(axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, name: Any) -> None:
        for i in axes:
            old = d["friction"][i]
            d["friction"][i] = old if getattr(old, "name", None) == name and name not in FRICTION_LAWS else \
                FRICTION_LAWS.get(name)  # fmt: skip

    return set_


def _set_law_params(axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, table: dict[str, float]) -> None:
        for i in axes:
            law = d["friction"][i]
            known = {f.name for f in dataclasses.fields(law.params)}
            wrong = sorted(set(table) - known)
            if wrong:
                raise ValueError(f"{wrong[0]}: the {law.name} law takes {', '.join(sorted(known))}")
            d["friction"][i] = law.with_params(**{k: float(v) for k, v in table.items()})

    return set_


def _law_params(s: Any, axis: int | None) -> Any:
    """The friction parameters that differ from the law's registered ones: common to both axes, or one axis'."""
    diffs = []
    for law in s.friction:
        base = FRICTION_LAWS.get(law.name).params if law.name in FRICTION_LAWS else law.params
        diffs.append({f.name: getattr(law.params, f.name) for f in dataclasses.fields(law.params)
                      if getattr(law.params, f.name) != getattr(base, f.name)})  # fmt: skip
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
    return Key(f"plant.{f.name}", kind, text, get, set_, option=option, positive=False,
               choices=DRIFT_SHAPES if f.name == "drift_shape" else ())  # fmt: skip


VARIATION_OPTIONS = {  # Variation's fields as options: (option, help)
    "scale": ("friction-scale", "factor on every friction level of the plant (1.2: 20% more)"),
    "spread_pct": ("friction-spread-pct", "1-sigma random change of the levels per axis, %, drawn from "
                   "--friction-seed"),
    "seed": ("friction-seed", "seed of --friction-spread-pct: the same seed gives the same run"),
    "drift_pct": ("drift-pct", "change of the levels once warm, % (-20: 20% less friction)"),
    "drift_tau_s": ("drift-tau-s", "warm-up time constant (exp) or duration (ramp), s"),
    "drift_shape": ("drift-shape", f"warm-up shape: {', '.join(DRIFT_SHAPES)}"),
    "drift_t0_s": ("drift-t0-s", "time since warm-up began at the run's start, s"),
    "ripple_pct": ("ripple-pct", "amplitude of the levels' ripple along the travel, %"),
    "ripple_wavelength_m": ("ripple-wavelength-m", "ripple wavelength, m (default: the 20 mm screw lead)"),
}  # fmt: skip
assert set(VARIATION_OPTIONS) == {f.name for f in dataclasses.fields(Variation)}


def _plant_keys() -> list[Key]:
    names = ", ".join(FRICTION_LAWS.names())
    keys = [
        Key("plant.model", "str", "MuJoCo or the analytic twin", lambda s: getattr(s.plant, "name", s.plant),
            lambda d, v: d.__setitem__("plant", v), option="plant", choices=PLANTS),
        Key("plant.friction", "str", f"plant friction law of both axes: {names}", lambda s: s.friction[0].name,
            _set_law((0, 1)), option="friction"),
        Key("plant.friction_x", "str", "the X axis' law (default: --friction)", lambda s: MISSING,
            _set_law((0,)), option="friction-x"),
        Key("plant.friction_y", "str", "the Y axis' law (default: --friction)",
            lambda s: s.friction[1].name if s.friction[1].name != s.friction[0].name else MISSING,
            _set_law((1,)), option="friction-y"),
    ]  # fmt: skip
    for suffix, axes, axis in (("", (0, 1), None), ("_x", (0,), 0), ("_y", (1,), 1)):
        which = f" of {suffix[1:].upper()}" if suffix else "s"
        keys.append(Key(f"plant.friction_params{suffix}", "params",
                        f"a parameter of the friction law{which}, repeatable: e.g. static_neg_n=3.2 (asymmetric "
                        "levels), stiffness_n_per_m=3e5", lambda s, a=axis: _law_params(s, a),
                        _set_law_params(axes), option=f"friction-param{suffix.replace('_', '-')}"))  # fmt: skip
    for f in dataclasses.fields(Variation):
        keys.append(_variation_key(f, *VARIATION_OPTIONS[f.name]))
    return keys


# -- controller ----------------------------------------------------------------------------------------------------

GAIN_HELP = {"kp_per_s": ("kp", "position-loop gain in 1/s (paper: 6)"),
             "kv_rad_s": ("kv", "velocity-loop gain in rad/s (paper: 40; 251 reads it as Hz)"),
             "ti_s": ("ti", "velocity-loop integral time in s (paper: 0.04)")}  # fmt: skip
assert tuple(GAIN_HELP) == SERVO_GAINS
SERVO_OPTIONS = {  # both axes' servo: (option, kind, help)
    "sensors": ("sensors", "str", f"what the servo reads: {', '.join(SENSORS)}"),
    "encoder_counts_per_rev": ("encoder-counts", "int", "encoder counts per screw turn "
                               f"(default {ControllerParams().encoder_counts_per_rev}: 19 nm on the 20 mm lead)"),
    "velocity_filter_s": ("velocity-filter-s", "float", "time constant of the encoder velocity's first-order "
                          "filter, s (default 0: none)"),
    "velocity_ff": ("velocity-ff", "float", "velocity feedforward gain 0..1 (the CNC standard; the paper: 0)"),
}  # fmt: skip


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


def _controller_keys() -> list[Key]:
    keys = []
    for name, (short, text) in GAIN_HELP.items():
        keys.append(Key(f"controller.{name}", "float", text, lambda s, n=name: getattr(s.params.controller, n),
                        _set_servo(name, (0, 1)), option=short))  # fmt: skip
    for name, (option, kind, text) in SERVO_OPTIONS.items():
        keys.append(Key(f"controller.{name}", kind, text, lambda s, n=name: getattr(s.params.controller, n),
                        _set_servo(name, (0, 1)), option=option, positive=name == "encoder_counts_per_rev",
                        choices=SENSORS if name == "sensors" else ()))  # fmt: skip
    for axis, i in (("x", 0), ("y", 1)):
        for name, (short, _) in GAIN_HELP.items():
            keys.append(Key(f"controller_{axis}.{name}", "float", f"{short} of {axis.upper()}",
                            (lambda s: MISSING) if i == 0 else _y_gain(name), _set_servo(name, (i,)),
                            option=f"{short}-{axis}"))  # fmt: skip
        keys.append(Key(f"controller_{axis}.velocity_ff", "float", f"velocity feedforward of {axis.upper()}",
                        (lambda s: MISSING) if i == 0 else _y_gain("velocity_ff"), _set_servo("velocity_ff", (i,)),
                        positive=False))  # fmt: skip
        keys.append(Key(f"controller_{axis}.grid_offset", "float", f"where {axis.upper()}'s zero sits on the position "
                        "converter's grid, a fraction of a code (what an ensemble's repeats vary)", _grid(i),
                        _set_servo("grid_offset", (i,)), positive=False))  # fmt: skip
    return keys


def _grid(axis: int) -> Callable[[Any], Any]:
    def get(s: Any) -> Any:
        offset = s.params.axis_controllers[axis].grid_offset
        return offset if offset != 0.0 else MISSING

    return get


def feed_sets_frequency(path: Any) -> bool:
    """Whether a path takes a feed as its frequency (the circle: feed / (2 pi radius)), not as its own field."""
    names = {f.name for f in dataclasses.fields(path)}
    return {"frequency_hz", "radius_m"} <= names and "feed_m_s" not in names


# -- compensator, run, outputs ----------------------------------------------------------------------------------------


def _set_compensator(axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, name: Any) -> None:
        if "," in name:
            raise ValueError(f"one compensator per run, got {name!r} (compare and circular-test take a comma list)")
        for i in axes:
            d["compensator"][i] = name

    return set_


def _name(c: Any) -> str:
    return c if isinstance(c, str) else c.name


def _set_weights(d: Draft, file: Any) -> None:
    from xytable.sim.laws import parts

    if file and not any(COMPENSATORS.get(p).with_weights for c in d["compensator"] if isinstance(c, str)
                        for p in parts(c) if p in COMPENSATORS):  # fmt: skip
        takers = " and ".join(c.name for c in COMPENSATORS if c.with_weights is not None)
        raise ValueError(f"weights are only used with {takers}, which start from them")
    d["weights"] = load_weights(file) if file else None
    d["weights_file"] = file


def _set_nominal(d: Draft, file: Any) -> None:
    from xytable.analysis.identify import load_identified
    from xytable.physics.params import FrictionParams

    d["nominal_friction"] = (tuple(FrictionParams(**load_identified(file, a)) for a in "xy") if file
                             else None)  # fmt: skip
    d["nominal_file"] = file


def _field(name: str) -> tuple[Callable, Callable]:
    return (lambda s: getattr(s, name)), (lambda d, v: d.__setitem__(name, v))


def _other_keys() -> list[Key]:
    from xytable.sim.bounds import MAX_SAMPLES

    return [
        Key("compensator.name", "str", "compensator name (see xytable.COMPENSATORS); a+b for a sum",
            lambda s: _name(s.compensator[0]), _set_compensator((0, 1)), option="compensator"),
        Key("compensator.name_y", "str", "the Y axis' compensator (default: --compensator)",
            lambda s: _name(s.compensator[1]) if _name(s.compensator[1]) != _name(s.compensator[0]) else MISSING,
            _set_compensator((1,)), option="compensator-y"),
        Key("compensator.weights", "str", "network weights file for nn (default: the shipped 5-5-1 network)",
            lambda s: s.weights_file, _set_weights, option="weights"),
        Key("compensator.weights_digest", "str", "the network's digest, recorded", lambda s: s.weights_digest, None),
        Key("compensator.model_params", "str", "the model compensator's friction: the plant's own Karnopp "
            "parameters (an oracle) or the nominal Table 1 ones, whatever the plant has", *_field("model_params"),
            option="model-params", choices=("plant", "nominal")),
        Key("compensator.nominal", "str", "the friction that the compensators that take a nominal law believe: an "
            "identified.json of xytable identify, each axis its own (default: Table 1's; the plant's own for model)",
            lambda s: s.nominal_file, _set_nominal, option="nominal"),
        Key("compensator.nominal_digest", "str", "the nominal file's SHA-256, recorded", lambda s: s.nominal_digest,
            None),
        Key("run.duration_s", "float", "simulated time in s (default: the path's own)",
            lambda s: s.duration, *_field("duration_s")[1:], option="duration", show_default=False),
        Key("run.engine", "str", "fast (compiled), python (reference), auto (fast where it runs)",
            *_field("engine"), option="engine", choices=ENGINES),
        Key("run.max_samples", "int", f"refuse runs longer than this many 250 µs samples (default {MAX_SAMPLES}: "
            "10 min; the CLI's is 24 h, the disk bound): raise it knowingly", *_field("max_samples"),
            option="max-samples"),
        Key("run.repeats", "int", f"seeded repeats that differ only in the start phase and the converters' grid "
            f"offsets, 1 to {MAX_REPEATS}", lambda s: s.repeats, lambda d, v: d.__setitem__("repeats",
            check_repeats(v)), option="repeats"),
        Key("run.seed", "int", "the repeats' draws", lambda s: s.seed,
            lambda d, v: d.__setitem__("seed", check_seed(v)), option="seed", positive=False),
        Key("outputs.dir", "str", "output directory", *_field("out_dir")),
        Key("outputs.format", "list", f"trace formats, a comma list of {', '.join(FORMATS)}",
            lambda s: list(s.formats), lambda d, v: d.__setitem__("formats", tuple(v)), option="format"),
    ]  # fmt: skip


KEYS: dict[str, Key] = {k.dotted: k for k in [*_path_keys(), *_plant_keys(), *_controller_keys(), *_other_keys()]}
ORDER = {name: i for i, name in enumerate(KEYS)}  # the order setters run in: a path's name before its fields
TABLES = sorted({k.section for k in KEYS.values()})
DIGEST_FREE = ("outputs.", "run.max_samples")  # where a run writes, and its bound, are not what it is


def convert(key: Key, value: Any) -> Any:
    """A file's (or a sweep's) value of ``key`` as the key takes it, or a TypeError saying what was expected."""
    kind = key.kind
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise TypeError(f"must be a finite number, got {value!r}")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"must be an integer, got {value!r}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise TypeError(f"must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise TypeError(f"must be a string, got {value!r}")
        if key.choices and value not in key.choices:
            what = key.section if key.dotted.endswith(".name") else key.dotted.split(".")[-1]
            raise TypeError(f"unknown {what} {value!r}: choose one of {', '.join(key.choices)}")
        return value
    if kind == "list":
        if not isinstance(value, list | tuple) or not value:
            raise TypeError(f"must be a list of {', '.join(FORMATS)}, got {value!r}")
        wrong = [v for v in value if v not in FORMATS]
        if wrong:
            raise TypeError(f"must be a list of {', '.join(FORMATS)}: unknown format {wrong[0]!r}")
        return list(value)
    if not isinstance(value, dict):  # params: NAME = VALUE of the friction law
        raise TypeError(f"must be a table of NAME = number, got {value!r}")
    bad = [k for k, v in value.items() if isinstance(v, bool) or not isinstance(v, int | float) or
           not math.isfinite(v)]  # fmt: skip
    if bad:
        raise TypeError(f"{bad[0]} must be a finite number, got {value[bad[0]]!r}")
    return dict(value)
