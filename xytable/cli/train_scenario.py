"""What ``xytable train`` reads of a run's description: the plant's friction and the servo's sensors and velocity
estimator, from a scenario file (``--scenario``) and the run's own options for those keys; and train's old
spellings, read with a warning for one release.

Training has no path, compensator nor run: a key of those (or of the servo's gains, the friction's drift and
ripple) that a scenario file sets to other than its default does nothing for training, and is refused.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from xytable.cli.common import UsageError
from xytable.cli.scenario_options import add_scenario_options, given, read_file, scenario_from
from xytable.core.files import WEIGHTS_MAX_BYTES, read_bytes
from xytable.core.law import FrictionLaw
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import ControllerParams
from xytable.physics.variation import Variation
from xytable.sim.scenario import Scenario, ScenarioError
from xytable.sim.scenario_file import line_of
from xytable.sim.scenario_keys import DIGEST_FREE, KEYS

LAW_KEYS = (
    "plant.friction",
    "plant.friction_x",
    "plant.friction_y",
    "plant.friction_params",
    "plant.friction_params_x",
    "plant.friction_params_y",
)
NOMINAL = ("compensator.nominal", "compensator.nominal_digest")  # the law learnt, when not the plant's
READS = (  # the keys whose values the training data depend on
    *LAW_KEYS,
    "plant.scale",
    "controller.sensors",
    "controller.encoder_counts_per_rev",
    "controller.velocity_estimator",
    "controller.estimator_bandwidth_hz",
    "controller.estimator_disturbance",
    "controller.estimator_friction",
    "controller.estimator_force_noise_n",
    *NOMINAL,
)
SAYS = "training reads the plant's friction and the servo's sensors and velocity estimator"


@dataclass(frozen=True)
class Target:
    """What the network is trained for: the law whose steady curve it learns (and the data's force), the servo
    whose velocity it reads, the axis' mass (which an estimator's model uses), and what the weights file records."""

    law: FrictionLaw
    controller: ControllerParams
    mass_kg: float
    record: dict[str, Any]


@dataclass(frozen=True)
class Described:
    """The command line's scenario, checked whole, and its nominal file (read later, with the other files)."""

    scenario: Scenario
    nominal: str
    nominal_digest: str
    file: str  # the scenario file's name, "" for none
    cli: tuple[str, ...]  # the dotted keys the command line set


def add_options(p: argparse.ArgumentParser) -> None:
    """``--scenario FILE`` and the run's options of the keys training reads (``--friction``, ``--sensors``, ...)."""
    p.add_argument(
        "--scenario",
        type=Path,
        metavar="FILE",
        help=f"a scenario file (TOML; xytable run --dump-config writes one): {SAYS} from it, and the options "
        "below override it",
    )
    add_scenario_options(p, ("plant", "controller"), skip=[k for k in KEYS if k not in READS])
    group = next(g for g in p._action_groups if g.title == "plant ([plant])")
    group.add_argument(
        "--nominal",
        dest="compensator.nominal",
        metavar="IDENTIFIED_JSON",
        help="learn the law of an identified.json of xytable identify (its --friction-axis's) instead of the "
        "plant's: [compensator] nominal in a scenario file",
    )


def dashed(argv: list[str], p: argparse.ArgumentParser) -> list[str]:
    """The options as the other commands spell them: ``--n_profiles`` and ``--velocity_estimator`` still read,
    and ``--friction FILE.json`` as ``--nominal``, each with a warning."""
    out: list[str] = []
    for arg in argv:
        name, sep, value = arg.partition("=")
        new = name.replace("_", "-")
        if name.startswith("--") and "_" in name and new in p._option_string_actions:
            _warn(name, new)
            arg = new + sep + value
        elif name == "--friction" and sep and value.endswith(".json"):
            _warn("--friction FILE.json", "--nominal FILE.json")
            arg = f"--nominal={value}"
        elif out[-1:] == ["--friction"] and arg.endswith(".json"):
            _warn("--friction FILE.json", "--nominal FILE.json")
            out[-1] = "--nominal"
        out.append(arg)
    return out


def _warn(old: str, new: str) -> None:
    print(f"xytable train: {old} is spelt {new} now; the old spelling goes in the next release", file=sys.stderr)


def described(args: argparse.Namespace) -> Described:
    """The scenario of ``--scenario`` and the options on top, checked whole; a key that does nothing for
    training is refused by name."""
    cli = given(args)
    file = None
    if args.scenario is not None:
        values, text = read_file(args.scenario)
        file = (args.scenario, values, text)
    s = scenario_from(args, file=file, drop=NOMINAL)
    from_file = {} if file is None else file[1]
    if file is not None:
        _refuse_unread(s, args, file)
    nominal = cli.get("compensator.nominal", from_file.get("compensator.nominal", ""))
    if nominal and s.friction != Scenario().friction:
        raise UsageError("the plant's friction and --nominal (compensator.nominal) both give the law learnt: give one")
    recorded = from_file.get("compensator.nominal_digest", "") if "compensator.nominal" not in cli else ""
    name = "" if file is None else Path(file[0]).name
    return Described(s, nominal, recorded, name, tuple(cli))


def _refuse_unread(s: Scenario, args: argparse.Namespace, file: tuple[Path, dict[str, Any], str]) -> None:
    """Refuse a file's key that training does not read, where it changes the scenario from the default."""
    path, values, text = file
    read = {k: v for k, v in values.items() if k in READS and k not in NOMINAL}
    bare = scenario_from(args, file=(path, read, text), drop=NOMINAL)
    default = Scenario(variation=Variation()).values()  # a key of an unvaried plant reads as a fresh Variation's
    have, want = ({k: v.get(k, default.get(k)) for k in KEYS} for v in (s.values(), bare.values()))
    for key in KEYS:  # where a run writes and its bound are not what it is (a dumped file holds both)
        if key not in READS and not key.startswith(DIGEST_FREE) and have[key] != want[key]:
            line = line_of(text, key)
            where = f"{path}:{line}" if line else str(path)
            raise UsageError(f"{where}: {key} = {have.get(key)!r} does nothing for training ({SAYS}): remove it")


def target(d: Described, axis: str) -> Target:
    """What the network trains for on ``axis`` (x or y); the nominal file read and checked here."""
    i = "xy".index(axis)
    laws = d.scenario.friction
    if d.nominal:
        laws = tuple(KARNOPP.with_params(n) for n in _nominal(d))  # type: ignore[assignment]
    if d.scenario.variation is not None:
        laws = d.scenario.variation.apply(laws)
    controller, other = d.scenario.params.axis_controllers[i], f"_{'yx'[i]}"
    idle = [k for k in d.cli if k.endswith(other)]
    if idle:
        raise UsageError(f"--{KEYS[idle[0]].option} does nothing when training {axis.upper()} (--friction-axis {axis})")
    if axis == "y" and laws[0] == laws[1] and not controller.estimator.models:
        raise UsageError(
            "--friction-axis y gives the data of x: the axes' laws are the same, and the measured velocity does "
            "not depend on the axis' mass"
        )
    if not controller.sensor.converters and not controller.estimator.models:
        raise UsageError(
            f"--sensors {controller.sensors} with the measured velocity: the training data are a velocity "
            "converter's codes, and these sensors have none; train on --sensors paper (or another sensor model "
            "with converters), or for --velocity-estimator observer or kalman"
        )
    return Target(laws[i], controller, d.scenario.params.axis_mass_kg[i], _record(d, axis))


def _nominal(d: Described) -> tuple[Any, Any]:
    try:
        nominal = Scenario().draft(**{"compensator.nominal": d.nominal})["nominal_friction"]
    except ScenarioError as exc:
        raise UsageError(f"--nominal {d.nominal}: {exc.reason}") from None
    now = hashlib.sha256(read_bytes(d.nominal, what="file", max_bytes=WEIGHTS_MAX_BYTES)).hexdigest()
    if d.nominal_digest and d.nominal_digest != now:
        raise UsageError(
            f"{d.file}: compensator.nominal_digest: recorded {d.nominal_digest}, but {d.nominal} now gives {now}: "
            "the file changed since; remove the line to train on it as it is now"
        )
    return nominal


def _record(d: Described, axis: str) -> dict[str, Any]:
    """The scenario as the weights file says it: the keys training read (a scenario file's tables, without a
    machine path), the axis, and the file's name."""
    skip = (*NOMINAL, *LAW_KEYS) if d.nominal else NOMINAL  # the law learnt is the nominal file's then
    keys = {k: v for k, v in d.scenario.values().items() if k in READS and k not in skip}
    if d.nominal:
        digest = hashlib.sha256(read_bytes(d.nominal, what="file", max_bytes=WEIGHTS_MAX_BYTES)).hexdigest()
        keys.update({"compensator.nominal": Path(d.nominal).name, "compensator.nominal_digest": digest})
    return {"file": d.file, "axis": axis, "keys": keys}
