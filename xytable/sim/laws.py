"""Which laws a run gets: the plant's friction per axis, and the compensator per axis, by name or as objects."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from xytable.control.compensators import COMPENSATORS
from xytable.control.compose import compose
from xytable.control.nn import network_law
from xytable.control.nn_weights import NNWeights
from xytable.core.law import CompensatorLaw, FrictionLaw, resolve
from xytable.paths import Path
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import FrictionParams, Params
from xytable.physics.variation import Variation

PerAxis = Any  # a law, its name, or a pair of them (X, Y)
NOMINAL_USERS = ("feedforward", "feedforward-adaptive", "model")  # the laws by name that take a nominal friction


def _pair(value: PerAxis) -> tuple[Any, Any]:
    if isinstance(value, tuple | list):
        if len(value) != 2:
            raise ValueError(f"a per-axis law is one law or a pair (X, Y), got {len(value)} items")
        return value[0], value[1]
    return value, value


def plant_friction(
    friction: PerAxis, params: Params, variation: Variation | None = None
) -> tuple[FrictionLaw, FrictionLaw]:
    """The plant's friction law per axis; ``"karnopp"`` by name takes ``params.friction``.

    ``variation``'s fixed factors (scale, seeded spread) are applied to the laws here; its drift and
    ripple go to the step with the axes.
    """
    out = []
    for value in _pair(friction):
        law = resolve(FRICTION_LAWS, value, FrictionLaw)
        if isinstance(value, str) and law is KARNOPP:
            law = KARNOPP.with_params(params.friction)
        out.append(law)
    laws = (out[0], out[1])
    if variation is None:
        return laws
    if not isinstance(variation, Variation):
        raise TypeError(f"variation must be an xytable Variation, got {type(variation).__name__}")
    return variation.apply(laws)


@dataclass(frozen=True)
class LawRun:
    """What a law chosen by name may adapt to (``CompensatorLaw.for_run``)."""

    params: Params
    axis: int
    plant_friction: FrictionLaw
    path: Path | None
    nominal_friction: FrictionParams | None = None  # what model-based laws believe, where the user gave it

    @property
    def servo(self) -> Any:
        """This axis' ControllerParams."""
        return self.params.axis_controllers[self.axis]

    @property
    def mass_kg(self) -> float:
        """This axis' inertia as a mass, the servo's nominal one."""
        return self.params.axis_mass_kg[self.axis]


def compensator_laws(
    compensator: PerAxis,
    friction: tuple[FrictionLaw, FrictionLaw],
    weights: NNWeights | None,
    params: Params | None = None,
    path: Path | None = None,
    *,
    nominal: Any = None,
) -> tuple[CompensatorLaw, CompensatorLaw]:
    """The compensator per axis: names (``a+b`` for a sum), law objects, or an (X, Y) pair of them.

    A law given by name adapts itself to the run (its ``for_run``): ``model``
    takes the plant's own Karnopp parameters (the oracle; on a plant whose law
    has none, the paper's slip law, a model no longer an oracle), the laws that
    predict through the servo take its gains, ``repetitive`` the path's period.  ``nominal`` (FrictionParams
    or a pair) is the friction the model-based laws by name believe; a compensator that has none is refused it.
    """
    params = params or Params()
    nominals = _nominal(nominal, compensator)
    out = []
    for axis, (value, plant_law) in enumerate(zip(_pair(compensator), friction, strict=True)):
        run = LawRun(params=params, axis=axis, plant_friction=plant_law, path=path, nominal_friction=nominals[axis])
        if isinstance(value, str):
            parts = [_by_name(name, run, weights) for name in value.split("+")]
            law = parts[0]
            for part in parts[1:]:
                law = compose(law, part)
        else:
            law = resolve(COMPENSATORS, value, CompensatorLaw)
        out.append(law)
    names = [n for c in out for n in c.name.split("+")]
    if weights is not None and "nn" not in names and "nn-online" not in names:
        raise ValueError("weights apply to the nn and nn-online compensators only")
    return out[0], out[1]


def uses_nominal(name: str) -> bool:
    """Whether the compensator ``name`` (a sum ``a+b`` too) has a part that takes a nominal friction."""
    return bool({part.strip() for part in name.split("+")} & set(NOMINAL_USERS))


def nominal_for(name: str, nominal: Any) -> Any:
    """The nominal friction for the compensator ``name`` of a comparison: ``nominal`` if it takes one, else None."""
    return nominal if uses_nominal(name) else None


def _nominal(nominal: Any, compensator: PerAxis) -> tuple[Any, Any]:
    if nominal is None:
        return None, None
    pair = _pair(nominal)
    for value in pair:
        if not isinstance(value, FrictionParams):
            raise TypeError(f"nominal_friction must be FrictionParams or an (X, Y) pair of them, got {value!r}")
    if not any(isinstance(c, str) and uses_nominal(c) for c in _pair(compensator)):
        raise ValueError(f"a nominal friction applies to {', '.join(NOMINAL_USERS)}, not {compensator!r}")
    return pair


def _by_name(name: str, run: LawRun, weights: NNWeights | None) -> CompensatorLaw:
    law = COMPENSATORS.get(name.strip())
    if weights is not None and law.name == "nn":
        law = network_law(weights)
    if weights is not None and law.name == "nn-online":
        law = law.with_params(initial=weights)
    if law.for_run is not None:
        law = law.for_run(law, run)
    return law


def law_name(laws: tuple[Any, Any]) -> str:
    return laws[0].name if laws[0].name == laws[1].name else f"{laws[0].name}/{laws[1].name}"
