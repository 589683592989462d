"""The one list of a run's options: each a dotted key of the scenario file, its CLI option, its type, help,
how it reads off a :class:`~xytable.sim.scenario.Scenario` and how it sets one.

Everything else is generated from :data:`KEYS`: the ``run`` command's options
(:mod:`xytable.cli.scenario_options`), the scenario file's tables and their
checks, a sweep's axes, :meth:`Scenario.replace`'s dotted names.  Adding a run
option is one :class:`~xytable.sim.scenario_key.Key` here, or for the plant and
the servo in :mod:`xytable.sim.scenario_plant_keys` (and, for a new kind of
value, one field of the Scenario with its check).

A setter works on the draft of the Scenario's fields (a dict); the objects it
builds check their own values (a path, a law's parameters, the servo), and
the Scenario checks what spans several (stability, travel, duration).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from xytable.control.compensators import COMPENSATORS
from xytable.control.nn_weights import load_weights
from xytable.core.validate import InputError
from xytable.paths import PATHS, make_path
from xytable.paths.base import option_name
from xytable.sim.ensemble import MAX_REPEATS, check_repeats, check_seed
from xytable.sim.scenario_key import ENGINES, FORMATS, MISSING, Draft, Key
from xytable.sim.scenario_plant_keys import controller_keys, plant_keys

# -- path ----------------------------------------------------------------------------------------------------------


def _set_path_name(d: Draft, name: Any) -> None:
    d["path"] = make_path(name)


def _path_field(name: str) -> tuple[Callable, Callable]:
    def get(s: Any) -> Any:
        return getattr(s.path, name) if name in _fields(s.path) else MISSING

    def set_(d: Draft, value: Any) -> None:
        if name not in _fields(d["path"]):
            owners = [cls.name for cls in PATHS if name in _fields(cls)]
            raise InputError(f"does not apply to the {d['path'].name} path (it is for {', '.join(owners)})")
        d["path"] = dataclasses.replace(d["path"], **{name: value})

    return get, set_


def _fields(path: Any) -> set[str]:
    return {f.name for f in dataclasses.fields(path)}


def _set_feed(d: Draft, feed_m_s: float) -> None:
    """The ballbar's way to give a circle's speed: its frequency is feed / (2 pi radius)."""
    path = d["path"]
    if not feed_sets_frequency(path):
        raise InputError(f"does not apply to the {path.name} path (a feed is the circle's speed, or a polygon's own)")
    d["path"] = dataclasses.replace(path, frequency_hz=feed_m_s / (2.0 * math.pi * path.radius_m))


def _path_keys() -> list[Key]:
    keys = [
        Key(
            "path.name",
            "str",
            f"the reference path: {', '.join(PATHS.names())}",
            lambda s: s.path.name,
            _set_path_name,
            option="path",
            choices=PATHS.names(),
        )
    ]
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
        keys.append(
            Key(
                f"path.{name}",
                kind,
                text,
                get,
                set_,
                option=option_name(name),
                positive=f0.metadata.get("positive", True),
                alias=name,
            )
        )
    if "feed_m_s" not in seen:
        keys.append(
            Key(
                "path.feed_m_s",
                "float",
                "circle: the feed in m/s, instead of its frequency",
                lambda s: MISSING,
                _set_feed,
                option="feed",
                alias="feed_m_s",
            )
        )
    else:  # the polygons' own feed; the circle's is its frequency by another name
        keys = [k if k.dotted != "path.feed_m_s" else dataclasses.replace(k, set=_feed_or_own(k.set)) for k in keys]
    return keys


def _feed_or_own(own: Any) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, value: Any) -> None:
        (own if "feed_m_s" in _fields(d["path"]) else _set_feed)(d, value)

    return set_


def feed_sets_frequency(path: Any) -> bool:
    """Whether a path takes a feed as its frequency (the circle: feed / (2 pi radius)), not as its own field."""
    names = {f.name for f in dataclasses.fields(path)}
    return {"frequency_hz", "radius_m"} <= names and "feed_m_s" not in names


# -- compensator, run, outputs ----------------------------------------------------------------------------------------


def _set_compensator(axes: tuple[int, ...]) -> Callable[[Draft, Any], None]:
    def set_(d: Draft, name: Any) -> None:
        if "," in name:
            raise InputError(f"one compensator per run, got {name!r} (compare and circular-test take a comma list)")
        if not name.strip():
            raise InputError(f"must be a compensator's name, got {name!r}")
        for i in axes:  # as the names are read (a sum's parts are stripped), so the record says what ran
            d["compensator"][i] = name.strip()

    return set_


def _name(c: Any) -> str:
    return c if isinstance(c, str) else c.name


def _set_weights(d: Draft, file: Any) -> None:
    from xytable.sim.laws import parts

    if file and not any(
        COMPENSATORS.get(p).with_weights
        for c in d["compensator"]
        if isinstance(c, str)
        for p in parts(c)
        if p in COMPENSATORS
    ):
        takers = " and ".join(c.name for c in COMPENSATORS if c.with_weights is not None)
        raise InputError(f"weights are only used with {takers}, which start from them")
    d["weights"] = load_weights(file) if file else None
    d["weights_file"] = file


def _set_nominal(d: Draft, file: Any) -> None:
    from xytable.analysis.identify import load_identified
    from xytable.physics.params import FrictionParams

    d["nominal_friction"] = tuple(FrictionParams(**load_identified(file, a)) for a in "xy") if file else None
    d["nominal_file"] = file


def _field(name: str) -> tuple[Callable, Callable]:
    return (lambda s: getattr(s, name)), (lambda d, v: d.__setitem__(name, v))


def _other_keys() -> list[Key]:
    from xytable.sim.bounds import MAX_SAMPLES

    return [
        Key(
            "compensator.name",
            "str",
            "compensator name (see xytable.COMPENSATORS), or your own (module:NAME, file.py:NAME); a+b for a sum",
            lambda s: _name(s.compensator[0]),
            _set_compensator((0, 1)),
            option="compensator",
            alias="compensator",
        ),
        Key(
            "compensator.name_y",
            "str",
            "the Y axis' compensator (default: --compensator)",
            lambda s: _name(s.compensator[1]) if _name(s.compensator[1]) != _name(s.compensator[0]) else MISSING,
            _set_compensator((1,)),
            option="compensator-y",
        ),
        Key(
            "compensator.weights",
            "str",
            "network weights file for nn (default: the shipped 5-5-1 network)",
            lambda s: s.weights_file,
            _set_weights,
            option="weights",
        ),
        Key("compensator.weights_digest", "str", "the network's digest, recorded", lambda s: s.weights_digest, None),
        Key(
            "compensator.model_params",
            "str",
            "the model compensator's friction: the plant's own Karnopp "
            "parameters (an oracle) or the nominal Table 1 ones, whatever the plant has",
            *_field("model_params"),
            option="model-params",
            choices=("plant", "nominal"),
        ),
        Key(
            "compensator.nominal",
            "str",
            "the friction that the compensators that take a nominal law believe: an "
            "identified.json of xytable identify, each axis its own (default: Table 1's; the plant's own for model)",
            lambda s: s.nominal_file,
            _set_nominal,
            option="nominal",
        ),
        Key(
            "compensator.nominal_digest",
            "str",
            "the nominal file's SHA-256, recorded",
            lambda s: s.nominal_digest,
            None,
        ),
        Key(
            "run.duration_s",
            "float",
            "simulated time in s (default: the path's own)",
            lambda s: s.duration,
            *_field("duration_s")[1:],
            option="duration",
            show_default=False,
            alias="duration_s",
        ),
        Key(
            "run.engine",
            "str",
            "fast (compiled), python (reference), auto (fast where it runs)",
            *_field("engine"),
            option="engine",
            choices=ENGINES,
            alias="engine",
        ),
        Key(
            "run.max_samples",
            "int",
            f"refuse runs longer than this many 250 µs samples (default {MAX_SAMPLES}: "
            "10 min; the CLI's is 24 h, the disk bound): raise it knowingly",
            *_field("max_samples"),
            option="max-samples",
            alias="max_samples",
        ),
        Key(
            "run.repeats",
            "int",
            f"seeded repeats that differ only in the start phase and the converters' grid offsets, 1 to {MAX_REPEATS}",
            lambda s: s.repeats,
            lambda d, v: d.__setitem__("repeats", check_repeats(v)),
            option="repeats",
            alias="repeats",
        ),
        Key(
            "run.seed",
            "int",
            "the repeats' draws",
            lambda s: s.seed,
            lambda d, v: d.__setitem__("seed", check_seed(v)),
            option="seed",
            positive=False,
            alias="seed",
        ),
        Key("outputs.dir", "str", "output directory", *_field("out_dir")),
        Key(
            "outputs.format",
            "list",
            f"trace formats, a comma list of {', '.join(FORMATS)}",
            lambda s: list(s.formats),
            lambda d, v: d.__setitem__("formats", tuple(v)),
            option="format",
        ),
    ]


KEYS: dict[str, Key] = {k.dotted: k for k in [*_path_keys(), *plant_keys(), *controller_keys(), *_other_keys()]}
ALIASES = {k.alias: name for name, k in KEYS.items() if k.alias}  # Scenario.from_names' short names
assert len(ALIASES) == len([k for k in KEYS.values() if k.alias]), "two keys share an alias"
ORDER = {name: i for i, name in enumerate(KEYS)}  # the order setters run in: a path's name before its fields
TABLES = sorted({k.section for k in KEYS.values()})
DIGEST_FREE = ("outputs.", "run.max_samples")  # where a run writes, and its bound, are not what it is
