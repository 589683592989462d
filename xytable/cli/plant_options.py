"""The plant's and the servo's options, for the commands that take part of a run (compare, circular-test,
identify, loop): the Scenario's keys of those tables (:mod:`xytable.sim.scenario_keys`), read back as a Scenario
or, for a command that takes any gains, as the servo alone."""

from __future__ import annotations

import argparse
from typing import Any

from xytable.cli.common import UsageError
from xytable.cli.scenario_options import (
    DRIVE_KEYS,
    PLANT_SECTIONS,
    SERVO_SECTIONS,
    add_scenario_options,
    given,
    scenario_from,
)
from xytable.control.compensators import COMPENSATORS
from xytable.physics.params import FrictionParams, Params
from xytable.sim.laws import takes_nominal
from xytable.sim.scenario import Scenario, ScenarioError
from xytable.sim.scenario_keys import KEYS

BELIEFS = ("compensator.model_params", "compensator.nominal")  # what the model-based compensators believe


def add_plant_options(p: argparse.ArgumentParser, *, beliefs: bool = True, drive: bool = True) -> None:
    """The plant's friction, its variation, the servo, (with ``drive``) the compliant table's drive, and (with
    ``beliefs``) what the model-based compensators believe."""
    add_scenario_options(p, PLANT_SECTIONS, skip=("plant.model", *(() if drive else DRIVE_KEYS)))
    if beliefs:
        add_scenario_options(
            p, ("compensator",), skip=[k for k in KEYS if k.startswith("compensator.") and k not in BELIEFS]
        )


def add_servo_options(p: argparse.ArgumentParser) -> None:
    add_scenario_options(p, SERVO_SECTIONS)


def plant_from(args: argparse.Namespace, base: Scenario | None = None) -> Scenario:
    """The Scenario of the plant and servo options (what the model believes is applied per compensator)."""
    return scenario_from(args, base=base, drop=BELIEFS)


def gains_from(args: argparse.Namespace) -> Params:
    """The servo the options describe, each value checked but the loop not (``xytable loop`` shows any)."""
    servo = {k: v for k, v in given(args).items() if KEYS[k].section in SERVO_SECTIONS}
    try:
        return Scenario().draft(**servo)["params"]
    except ScenarioError as exc:
        option = KEYS[exc.key].option
        raise UsageError(f"--{option} {exc.reason}" if option else str(exc)) from None


def _options(args: argparse.Namespace, sections: tuple[str, ...], extra: tuple[str, ...] = ()) -> list[str]:
    return [f"--{KEYS[k].option}" for k in given(args) if KEYS[k].section in sections or k in extra]


def given_plant_options(args: argparse.Namespace) -> list[str]:
    """The plant and servo options given, as --option names."""
    return _options(args, PLANT_SECTIONS, BELIEFS)


def given_servo_options(args: argparse.Namespace) -> list[str]:
    return _options(args, SERVO_SECTIONS)


def nominal_from(
    args: argparse.Namespace, names: list[str], *, any_of: bool = False
) -> tuple[FrictionParams, FrictionParams] | None:
    """--nominal's identified law per axis, refused up front for a compensator that has no nominal friction
    (with ``any_of``, as compare lists several, only if none of them has)."""
    values = given(args)
    if "compensator.nominal" not in values:
        return None
    wrong = [n for n in names if not takes_nominal(n)]
    if wrong if not any_of else len(wrong) == len(names):
        takers = ", ".join(c.name for c in COMPENSATORS if c.takes_nominal)
        raise UsageError(f"--nominal applies to {takers} (alone or in a sum), not {wrong[0]}")
    if values.get("compensator.model_params", "plant") != "plant":
        raise UsageError("--model-params nominal and --nominal both set the model's parameters: give one")
    try:
        draft = Scenario().draft(**{"compensator.nominal": values["compensator.nominal"]})
    except ScenarioError as exc:
        raise UsageError(f"--nominal {exc.reason}") from None
    return draft["nominal_friction"]


def model_params(args: argparse.Namespace) -> Any:
    return given(args).get("compensator.model_params", "plant")
