"""What a :class:`~xytable.sim.scenario.Scenario` checks when it is built: its fields' types, then what spans
several of them, each refusal naming the dotted key at fault.  Nothing runs and nothing is allocated."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
from collections.abc import Iterator
from typing import Any, cast

from xytable.analysis.stability import UnstableLoopError, check_stable
from xytable.control.compensators import COMPENSATORS
from xytable.control.nn_weights import NNWeights
from xytable.core.law import CompensatorLaw, FrictionLaw
from xytable.core.validate import InputError
from xytable.engine.context import check_breakaway
from xytable.paths import Path
from xytable.physics.params import FrictionParams, Params
from xytable.physics.variation import Variation
from xytable.sim.bounds import MIN_SAMPLES, check_force, check_period, check_reach, n_samples
from xytable.sim.ensemble import check_repeats, check_seed
from xytable.sim.laws import compensator_laws, takes_nominal
from xytable.sim.reference import peak_acceleration, reach
from xytable.sim.run_in import check_settles, default_duration_s
from xytable.sim.scenario_key import COMPLIANT, ENGINES, FEEDBACKS, FORMATS, PLANTS

TRAVEL_CHECK_SAMPLES = 200_000  # the reference is checked against the travel over at most this much of it


class ScenarioError(InputError):
    """A value of a scenario that cannot be used; ``key`` is its dotted name (``path.radius_m``)."""

    def __init__(self, key: str, message: str) -> None:
        leaf = key.rsplit(".", 1)[-1]
        # "run.duration_s must ..." or the API's "Variation.spread_pct must ...": the key names it already
        message = re.sub(rf"^(?:{re.escape(key)}|(?:\w+\.)?{re.escape(leaf)}) (?=must )", "", message)
        text = f"{key} {message}" if message.startswith(("must ", "does ")) else f"{key}: {message}"
        Exception.__init__(self, text)  # not the refusal's own __init__, whose arguments may differ
        self.key, self.reason = key, message


class ScenarioTypeError(ScenarioError, TypeError):
    """A value of the wrong type: a TypeError, as Python's own checks raise."""


_kinds: dict[type[Exception], type[ScenarioError]] = {}  # one class per kind of refusal, made once


def _kind(original: type[Exception]) -> type[ScenarioError]:
    """A ScenarioError that is also the refusal's own kind (an UnstableLoopError stays one).  Memoized by
    hand: mypy takes a class for unhashable in a functools.cache call (python/mypy#11470)."""
    if original in _kinds:
        return _kinds[original]
    base = ScenarioTypeError if issubclass(original, TypeError) else ScenarioError
    if issubclass(original, ScenarioError):
        kind = original
    elif issubclass(base, original):
        kind = base
    else:  # made at run time: its bases are the check's
        kind = cast(
            type[ScenarioError], type(f"Scenario{original.__name__}", (base, original), {"__module__": __name__})
        )
    return _kinds.setdefault(original, kind)


def error_of(key: str, exc: Exception) -> ScenarioError:
    """``exc`` as a refusal of ``key``, of its own kind still."""
    return _kind(type(exc))(key, str(exc))


@contextlib.contextmanager
def blamed(key: str) -> Iterator[None]:
    """A refusal inside, as a ScenarioError of ``key``."""
    try:
        yield
    except ScenarioError:
        raise
    except InputError as exc:
        raise error_of(key, exc) from None


def check(s: Any) -> None:
    """Refuse a scenario that cannot run, before anything runs; the laws it resolves are kept on it."""
    _types(s)
    sample_s = s.params.controller.sample_s
    with blamed(_period_key(s.path)):
        check_period(s.path, sample_s)
    with blamed(_reach_key(s.path)):
        n = min(TRAVEL_CHECK_SAMPLES, max(2, math.ceil(min(s.path.period_s, 3600.0) / sample_s)))
        check_reach(s.path, reach(s.path, n, sample_s), s.params.table.travel_m)  # kept for the path's next check
    with blamed(_period_key(s.path)):  # the acceleration grows with the square of the path's rate
        check_force(s.path, peak_acceleration(s.path, n, sample_s), s.params.axis_mass_kg, s.params.force_limit_n)
    try:
        check_stable(s.params)
        if getattr(s.plant, "name", s.plant) in COMPLIANT:  # the screw's axial mode in the loop
            from xytable.analysis.loop_drive import check_drive_stable

            check_drive_stable(s.params, s.drive, s.feedback)
    except UnstableLoopError as exc:  # the axis' own table when it has one, or the element that is the cause
        table = "controller_y" if exc.axis == 1 and s.params.controller_y else "controller"
        # an element (the velocity filter) is both axes' servo's: its key is the controller table's
        raise error_of(f"controller.{exc.element}" if exc.element else table, exc) from None
    with blamed("run.max_samples"):
        n_samples(MIN_SAMPLES * sample_s, sample_s, s.max_samples)
    # a default duration is the path's (its settled periods): too long, it is the path's rate that is at fault
    with blamed("run.duration_s" if s.duration_s is not None else _period_key(s.path)):
        duration = default_duration_s(s.path, s.params) if s.duration_s is None else s.duration_s
        samples = n_samples(duration, sample_s, s.max_samples, default=s.duration_s is None)
    with blamed("plant.friction"):
        for i, law in enumerate(s.friction):
            law.check(s.params.axis_mass_kg[i], sample_s)
    with blamed("plant"):
        friction = s.friction if s.variation is None else s.variation.apply(s.friction)
        _check_breakaway(friction, s.variation, s.params.force_limit_n)
    with blamed("compensator.model_params"):
        _check_model_params(s)
    with blamed("compensator.name"):
        named = tuple(_believing(c, s.model_params) for c in s.compensator)
        laws = compensator_laws(named, friction, s.weights, s.params, s.path, nominal=s.nominal_friction)
    if s.metrics:
        with blamed("run.duration_s"):
            check_settles(s.path, s.params, samples * sample_s)
    object.__setattr__(s, "_resolved", (friction, laws, samples))


def _check_breakaway(laws: Any, variation: Variation | None, limit_n: float) -> None:
    """The engine's breakaway check, at the run's worst instant: drift and ripple at their largest."""
    worst = 1.0
    if variation is not None:
        worst = (1.0 + max(variation.drift_pct, 0.0) / 100.0) * (1.0 + abs(variation.ripple_pct) / 100.0)
    for axis, law in zip("XY", laws, strict=True):
        check_breakaway(law, limit_n, worst=worst, axis=axis)


def _period_key(path: Path) -> str:
    """The path's parameter that sets how fast it repeats, which a too-fast path is blamed on."""
    names = [f.name for f in dataclasses.fields(path)]
    return next((f"path.{n}" for n in ("frequency_hz", "period_s", "feed_m_s") if n in names), "path.name")


def _reach_key(path: Path) -> str:
    """The path's size parameter, which a reference outside the travel is blamed on."""
    sizes = [f.name for f in dataclasses.fields(path) if f.name.endswith("_m")]
    return f"path.{sizes[0]}" if sizes else "path.name"


def _types(s: Any) -> None:
    expect: dict[str, Any] = {
        "path": Path,
        "params": Params,
        "variation": Variation | None,
        "weights": NNWeights | None,
        "metrics": bool,
    }
    for name, kind in expect.items():
        if not isinstance(getattr(s, name), kind):
            shown = " or ".join(t.__name__ for t in getattr(kind, "__args__", (kind,))).replace("NoneType", "None")
            raise ScenarioTypeError(name, f"must be {shown}, got {type(getattr(s, name)).__name__}")
    for name in ("friction", "compensator"):
        value = getattr(s, name)
        if not isinstance(value, tuple) or len(value) != 2:
            raise ScenarioTypeError(
                name, f"must be an (X, Y) pair, got {value!r} (Scenario.from_names takes one for both axes)"
            )
    for name in ("weights_file", "nominal_file", "out_dir", "model_params", "engine"):
        if not isinstance(getattr(s, name), str):
            raise ScenarioTypeError(name, f"must be a string, got {getattr(s, name)!r}")
    if s.params.friction != FrictionParams():
        raise ScenarioError(
            "params",
            "params.friction is Karnopp's levels, which a Scenario holds in its friction "
            "law only: Scenario.from_names(params=...) moves them there, or give the law its "
            "parameters",
        )
    for i, law in enumerate(s.friction):
        if not isinstance(law, FrictionLaw):
            raise ScenarioTypeError("plant.friction", f"must be a FrictionLaw on {'XY'[i]}, got {type(law).__name__}")
    for c in s.compensator:
        if not isinstance(c, str | CompensatorLaw):
            raise ScenarioTypeError("compensator.name", f"must be a name or a CompensatorLaw, got {type(c).__name__}")
    if isinstance(s.plant, str) and s.plant not in PLANTS:
        raise ScenarioError("plant.model", f"must be one of {', '.join(PLANTS)} (or a plant object), got {s.plant!r}")
    check_drive(s)
    if not isinstance(s.plant, str):
        from xytable.engine.compliant_plants import CompliantPlant, CompliantTwin  # MuJoCo is loaded already
        from xytable.engine.plants import AnalyticPlant, MujocoPlant

        if not isinstance(s.plant, MujocoPlant | AnalyticPlant | CompliantPlant | CompliantTwin):
            raise ScenarioTypeError("plant.model", f"must be a plant's name or a plant object, got {s.plant!r}")
        if isinstance(s.plant, CompliantPlant | CompliantTwin):
            keys = ("plant.drive", "plant.feedback", "plant.motor_share", "plant.friction_motor")
            mine = (s.drive, s.feedback, s.motor_share, s.friction_motor)
            theirs = (s.plant.drive.name, s.plant.feedback, s.plant.motor_share, s.plant.friction_motor)
            for key, value, own in zip(keys, mine, theirs, strict=True):
                if value != own:
                    raise ScenarioError(key, f"is {value!r}, but the plant object was made with {own!r}")
    if not isinstance(s.plant, str) and s.plant.params != s.params:
        raise ScenarioError(
            "plant.model",
            "the plant object was made with other params than the scenario's: the "
            "servo would run on the plant's, the checks and records on the scenario's; make the "
            "plant with the scenario's params",
        )
    if s.engine not in ENGINES:
        raise ScenarioError("run.engine", f"must be one of {', '.join(ENGINES)}, got {s.engine!r}")
    if s.nominal_friction is not None and not all(isinstance(n, FrictionParams) for n in s.nominal_friction):
        raise ScenarioError("compensator.nominal", f"must be FrictionParams per axis, got {s.nominal_friction!r}")
    if not s.formats or not all(f in FORMATS for f in s.formats):
        raise ScenarioError("outputs.format", f"must be a list of {', '.join(FORMATS)}, got {list(s.formats)!r}")
    with blamed("run.repeats"):
        check_repeats(s.repeats)
        if s.repeats > 1 and s.path.start_phase:
            raise InputError(
                f"{s.repeats} repeats draw the start phase themselves, but path.start_phase is "
                f"{s.path.start_phase:g}: give one or the other"
            )
    with blamed("run.seed"):
        check_seed(s.seed)


def _believing(compensator: Any, model_params: str) -> Any:
    """With ``model_params`` nominal, an oracle by name as the registry holds it: an object keeps its own
    (Table 1's) parameters instead of taking the plant's."""
    if model_params == "nominal" and isinstance(compensator, str) and COMPENSATORS.get(compensator).oracle:
        return COMPENSATORS.get(compensator)
    return compensator


def _check_model_params(s: Any) -> None:
    if s.model_params not in ("plant", "nominal"):
        raise InputError(f"must be plant or nominal, got {s.model_params!r}")
    if s.model_params == "nominal":
        oracles = ", ".join(c.name for c in COMPENSATORS if c.oracle)
        if not any(isinstance(c, str) and c in COMPENSATORS and COMPENSATORS.get(c).oracle for c in s.compensator):
            raise InputError(f"nominal applies to an oracle compensator alone ({oracles}), not {s.compensator_name}")
        if s.nominal_friction is not None:
            raise InputError(
                "nominal and a nominal friction (compensator.nominal) both set the model's parameters: give one"
            )
    if s.nominal_friction is not None and not any(takes_nominal(c) for c in s.compensator):
        takers = ", ".join(c.name for c in COMPENSATORS if c.takes_nominal)
        raise ScenarioError("compensator.nominal", f"applies to {takers} (alone or in a sum), not {s.compensator_name}")


def uses_network(s: Any) -> bool:
    """Whether a compensator of the run runs the shipped (or given) network."""
    return any(law.uses_network for law in resolved(s)[1])


def resolved(s: Any) -> tuple[tuple[FrictionLaw, FrictionLaw], tuple[CompensatorLaw, CompensatorLaw], int]:
    """The plant's laws (varied), the compensator's laws, and the run's samples, as the check resolved them."""
    return s._resolved


def check_drive(s: Any) -> None:
    """The compliant plants' keys: a drive by name, a feedback, a share; on a rigid plant, their defaults."""
    from xytable.physics.drive import MOTOR_SHARE, drive  # light: no MuJoCo

    compliant = getattr(s.plant, "name", s.plant) in COMPLIANT
    if s.feedback not in FEEDBACKS:
        raise ScenarioError("plant.feedback", f"must be one of {', '.join(FEEDBACKS)}, got {s.feedback!r}")
    if isinstance(s.motor_share, bool) or not isinstance(s.motor_share, int | float) or not 0 <= s.motor_share <= 1:
        raise ScenarioError("plant.motor_share", f"must be a number in 0..1, got {s.motor_share!r}")
    try:
        drive(s.drive)
    except InputError as exc:
        raise ScenarioError("plant.drive", str(exc)) from None
    if not isinstance(s.friction_motor, str):
        raise ScenarioTypeError("plant.friction_motor", f"must be a law's name, got {s.friction_motor!r}")
    if s.friction_motor:
        with blamed("plant.friction_motor"):
            law = motor_law(s)
        if compliant and law.native:
            raise ScenarioError("plant.friction_motor", f"{law.name!r} is computed by MuJoCo on the rigid table only")
    native = [law.name for law in s.friction if getattr(law, "native", False)]
    if compliant and native:
        raise ScenarioError("plant.friction", f"{native[0]!r} is computed by MuJoCo on the rigid table only")
    if not compliant:
        for key, value, default in (
            ("plant.drive", s.drive, "preloaded"), ("plant.feedback", s.feedback, "semi-closed"),
            ("plant.motor_share", s.motor_share, MOTOR_SHARE), ("plant.friction_motor", s.friction_motor, ""),
        ):  # fmt: skip
            if value != default:
                raise ScenarioError(key, f"applies to the compliant plants ({', '.join(COMPLIANT)}), not {s.plant!r}")


def motor_law(s: Any) -> Any:
    """The compliant plants' motor-side law of ``s``: its own by name, or None (the plant's law, split)."""
    from xytable.core.law import FrictionLaw, resolve
    from xytable.physics.friction import FRICTION_LAWS

    return resolve(FRICTION_LAWS, s.friction_motor, FrictionLaw) if s.friction_motor else None
