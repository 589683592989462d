"""An environment's task: the :class:`~xytable.sim.scenario.Scenario` it steps and what it draws per episode,
from ``scenario=`` and ``randomize=``, or from the keywords the environments took before (deprecated).

A path name as ``scenario`` is ``Scenario.from_names(name, duration_s=1.0,
metrics=False, plant=...)``: the environment's defaults (a 1 s episode; no
metrics, which a step-wise run of any length reports from ``result()``).

The deprecated keywords still work for one release, with a DeprecationWarning
naming what replaces each: they build the Scenario the environment built from
them before, and the draws it made (``friction_scale_range`` as
``plant.scale``, and a spread seed each episode as ``plant.seed``), so a
seeded environment gives the same episodes either way.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

from xytable.core.validate import InputError, InputTypeError, check_number
from xytable.engine.plants import PLANTS
from xytable.envs.randomize import SEED_KEY, Randomization
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_key import COMPLIANT

DURATION_S = 1.0  # a path name's episode, s
SEEDS = (0, 2**31 - 1)  # the spread seed's range each episode drew under the deprecated keywords
# the deprecated keywords: their defaults, and what replaces each
DEPRECATED: dict[str, tuple[Any, str]] = {
    "path": ("circle", "scenario='<path name>' or scenario=Scenario.from_names(path, ...)"),
    "path_params": (None, "Scenario.from_names(path, **path_params)"),
    "duration_s": (DURATION_S, "Scenario.from_names(duration_s=..., metrics=False) (run.duration_s)"),
    "friction": ("karnopp", "Scenario.from_names(friction=...) (plant.friction)"),
    "sensors": ("paper", "the Scenario's controller.sensors (s.replace(**{'controller.sensors': ...}))"),
    "compensator": ("none", "Scenario.from_names(compensator=...) (compensator.name)"),
    "params": (None, "Scenario.from_names(params=...)"),
    "plant": ("mujoco", "Scenario.from_names(plant=...) (plant.model)"),
    "engine": ("auto", "Scenario.from_names(engine=...) (run.engine)"),
    "friction_scale_range": ((1.0, 1.0), f"randomize={{'plant.scale': (lo, hi), '{SEED_KEY}': {SEEDS}}}"),
    "friction_spread_pct": (0.0, f"the Scenario's plant.spread_pct, with randomize={{'{SEED_KEY}': {SEEDS}}}"),
}
# the scenario's own arguments, which path_params (the path's fields) may not set behind the env's back
RESERVED = {"path", "duration_s", "friction", "compensator", "plant", "engine", "params", "variation", "metrics"}


def task(
    owner: str, scenario: Any, randomize: Any, old: dict[str, Any], *, plant: str
) -> tuple[Scenario, Randomization]:
    """The Scenario and the randomisation of an environment's arguments (``old``: the deprecated keywords
    given), warning of the deprecated ones; ``plant`` is a path name's (the batched env's twin)."""
    if not old:
        return scenario_of(scenario, plant=plant), Randomization(randomize)
    given = list(old)
    warnings.warn(
        f"{owner}: the run's keywords {', '.join(given)} are deprecated (gone in the next release): give the run "
        "as scenario= (a path name or an xytable.Scenario) and the per-episode draws as randomize=; "
        + "; ".join(f"{k} -> {DEPRECATED[k][1]}" for k in given),
        DeprecationWarning,
        stacklevel=3,
    )
    if scenario is not None and not isinstance(scenario, str):
        raise InputError(f"{owner}: {given[0]} is a setting of the run: give it in the Scenario, not beside it")
    if randomize is not None:
        raise InputError(f"{owner}: randomize= and the deprecated {given[0]} do not mix: give the run as a Scenario")
    if scenario is not None and "path" in old:
        raise InputError(f"{owner}: the path is given twice ({scenario!r} and path={old['path']!r}): give it once")
    words = {k: v[0] for k, v in DEPRECATED.items()} | {"plant": plant} | old
    if scenario is not None:
        words["path"] = scenario
    return legacy_scenario(words), legacy_randomization(words)


def scenario_of(scenario: Any, *, plant: str) -> Scenario:
    """``scenario`` as a Scenario: a path name with the environment's defaults, or the Scenario itself."""
    if scenario is None:
        scenario = "circle"
    if isinstance(scenario, str):
        return Scenario.from_names(scenario, duration_s=DURATION_S, metrics=False, plant=plant)
    if not isinstance(scenario, Scenario):
        raise InputTypeError(f"scenario must be a path name or an xytable.Scenario, got {type(scenario).__name__}")
    return scenario


def legacy_randomization(words: dict[str, Any]) -> Randomization:
    """The draws of ``friction_scale_range`` and ``friction_spread_pct``, checked as they were."""
    scale_range, spread_pct = words["friction_scale_range"], words["friction_spread_pct"]
    if not isinstance(scale_range, tuple | list) or len(scale_range) != 2:
        raise InputTypeError(f"friction_scale_range must be (lo, hi), got {scale_range!r}")
    for name, value in zip(("lo", "hi"), scale_range, strict=True):
        check_number("friction_scale_range", name, value, positive=True, allow_zero=False)
    if not float(scale_range[0]) <= float(scale_range[1]):
        raise InputError(f"friction_scale_range must be (lo, hi) with 0 < lo <= hi, got {scale_range!r}")
    check_number("XYTableEnv", "friction_spread_pct", spread_pct, positive=True)
    try:
        Variation(spread_pct=spread_pct)
    except InputError as exc:
        raise InputError(f"friction_spread_pct {spread_pct:g}: {exc}") from None
    ranges = {"plant.scale": (float(scale_range[0]), float(scale_range[1])), SEED_KEY: SEEDS}
    return Randomization(ranges, said={"plant.scale": "friction_scale_range", SEED_KEY: "friction_seed"})


def legacy_scenario(words: dict[str, Any]) -> Scenario:
    """The Scenario the deprecated keywords made: ``sensors`` on both axes' servo, the spread in the variation."""
    legacy_randomization(words)  # the randomisation's refusals first, as they were
    params, path_params, plant = words["params"], words["path_params"], words["plant"]
    if params is not None and not isinstance(params, Params):
        raise InputTypeError(f"params must be an xytable.Params, got {params!r}")
    if path_params is not None and not isinstance(path_params, dict):
        raise InputTypeError(f"path_params must be a dict of the path's fields, got {path_params!r}")
    taken = sorted(set(path_params or {}) & RESERVED)
    if taken:
        raise InputError(f"path_params {taken[0]!r} is not a field of the path: give it as the env's own argument")
    if not isinstance(plant, str):
        raise InputTypeError(f"plant must be a name (mujoco or analytic), got {plant!r}")
    if plant in COMPLIANT:  # its drive's keys have no deprecated keyword: it was never stepped by them
        raise InputError(
            f"plant {plant!r}: the deprecated keywords build the rigid table; give the compliant one as "
            f"scenario=Scenario.from_names(path, plant={plant!r}, ...)"
        )
    if plant not in PLANTS:
        raise InputError(f"unknown plant {plant!r}: choose one of {', '.join(PLANTS)}")
    base = params or Params()
    both = {"controller": {"sensors": words["sensors"]}, "controller_y": {"sensors": words["sensors"]}}
    params = base.with_changes(**(both if base.controller_y is not None else {"controller": both["controller"]}))
    return Scenario.from_names(
        words["path"],
        duration_s=words["duration_s"],
        friction=words["friction"],
        compensator=words["compensator"],
        plant=plant,
        engine=words["engine"],
        params=params,
        metrics=False,
        variation=Variation(spread_pct=words["friction_spread_pct"]),
        **(path_params or {}),
    )


def split(owner: str, kwargs: Mapping[str, Any], settings: tuple[str, ...]) -> tuple[dict, dict]:
    """``kwargs`` as the env's settings and the deprecated keywords; any other is refused by name."""
    unknown = [k for k in kwargs if k not in settings and k not in DEPRECATED]
    if unknown:
        takes = ", ".join(["scenario", "randomize", *settings])
        raise InputTypeError(
            f"unknown argument {unknown[0]!r} of {owner}: it takes {takes} (and, deprecated, {', '.join(DEPRECATED)})"
        )
    return {k: v for k, v in kwargs.items() if k in settings}, {k: v for k, v in kwargs.items() if k in DEPRECATED}
