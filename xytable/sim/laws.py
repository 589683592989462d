"""Which laws a run gets: the plant's friction per axis, and the compensator per axis, by name or as objects."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from xytable.control.compensators import COMPENSATORS
from xytable.control.compose import compose_all, split_sum
from xytable.control.nn_weights import NNWeights
from xytable.core.law import CompensatorLaw, FrictionLaw, Law, resolve
from xytable.core.validate import InputError, InputTypeError
from xytable.paths import Path
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import FrictionParams, Params
from xytable.physics.variation import Variation

PerAxis = Any  # a law, its name, or a pair of them (X, Y)


def pair(value: PerAxis) -> tuple[Any, Any]:
    if isinstance(value, tuple | list):
        if len(value) != 2:
            raise InputError(f"a per-axis law is one law or a pair (X, Y), got {len(value)} items")
        return value[0], value[1]
    return value, value


def plant_laws(friction: PerAxis, params: Params) -> tuple[FrictionLaw, FrictionLaw]:
    """The plant's laws per axis.  ``params.friction``, where it is not Table 1's, is Karnopp's (by name), and
    refused with another law rather than ignored."""
    out = []
    for value in pair(friction):
        law = resolve(FRICTION_LAWS, value, FrictionLaw)
        if params.friction != FrictionParams():
            if not (isinstance(value, str) and law is KARNOPP):
                raise InputError(
                    f"params.friction sets Karnopp's levels, but the plant's friction is {law.name!r}: "
                    "give the law its parameters (law.with_params(...)) instead"
                )
            law = KARNOPP.with_params(params.friction)
        out.append(law)
    return out[0], out[1]


def plant_friction(
    friction: PerAxis, params: Params, variation: Variation | None = None
) -> tuple[FrictionLaw, FrictionLaw]:
    """:func:`plant_laws`, with ``variation``'s fixed factors (scale, seeded spread) applied; its drift and
    ripple go to the step with the axes."""
    laws = plant_laws(friction, params)
    if variation is None:
        return laws
    if not isinstance(variation, Variation):
        raise InputTypeError(f"variation must be an xytable Variation, got {type(variation).__name__}")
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
    or a pair) is the friction the laws by name that take one believe; a compensator that has none is refused it.
    """
    params = params or Params()
    nominals = _nominal(nominal, compensator)
    out = []
    for axis, (value, plant_law) in enumerate(zip(pair(compensator), friction, strict=True)):
        run = LawRun(params=params, axis=axis, plant_friction=plant_law, path=path, nominal_friction=nominals[axis])
        if isinstance(value, str):
            law = compose_all([_by_name(name, run, weights) for name in split_sum(value)])
        else:
            law = resolve(COMPENSATORS, value, CompensatorLaw)
        out.append(law)
    if weights is not None and not any(c.with_weights is not None for c in out):
        names = [c.name for c in COMPENSATORS if c.with_weights is not None]
        raise InputError(f"weights apply to {' and '.join(names)} only, not {law_name((out[0], out[1]))}")
    return out[0], out[1]


def parts(compensator: Any) -> tuple[str, ...]:
    """The names a compensator adds up: a name's (``a+b``), or a law's parts."""
    return tuple(split_sum(compensator)) if isinstance(compensator, str) else compensator.part_names


def takes_nominal(compensator: Any) -> bool:
    """Whether a compensator by name (a sum too) has a part that believes a nominal friction."""
    return any(law.takes_nominal for law in _registered(compensator))


def weights_for(compensator: Any, weights: Any) -> Any:
    """The network weights for a compensator of a comparison: ``weights`` if a part runs a network, else None."""
    return weights if any(law.with_weights is not None for law in _registered(compensator)) else None


def _registered(compensator: Any) -> list[CompensatorLaw]:
    """The registered laws a compensator by name adds up (none for a law object, or a row that is no law)."""
    if not isinstance(compensator, str):
        return []
    return [COMPENSATORS.get(p) for p in split_sum(compensator) if p in COMPENSATORS]


def nominal_for(compensator: Any, nominal: Any) -> Any:
    """The nominal friction for a compensator of a comparison: ``nominal`` if it takes one, else None."""
    return nominal if takes_nominal(compensator) else None


def _nominal(nominal: Any, compensator: PerAxis) -> tuple[Any, Any]:
    if nominal is None:
        return None, None
    both = pair(nominal)
    for value in both:
        if not isinstance(value, FrictionParams):
            raise InputTypeError(f"nominal_friction must be FrictionParams or an (X, Y) pair of them, got {value!r}")
    if not any(takes_nominal(c) for c in pair(compensator)):
        takers = ", ".join(c.name for c in COMPENSATORS if c.takes_nominal)
        raise InputError(f"a nominal friction applies to {takers}, not {compensator!r}")
    return both


def _by_name(name: str, run: LawRun, weights: NNWeights | None) -> CompensatorLaw:
    law = COMPENSATORS.get(name.strip())
    if weights is not None and law.with_weights is not None:
        law = law.with_weights(law, weights)
    if law.for_run is not None:
        law = law.for_run(law, run)
    return law


def law_name(laws: tuple[Law, Law]) -> str:
    return laws[0].name if laws[0].name == laws[1].name else f"{laws[0].name}/{laws[1].name}"
