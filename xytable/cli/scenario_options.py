"""The run's options on the command line, generated from the Scenario's keys (:mod:`xytable.sim.scenario_keys`),
and the Scenario that a command line (and a scenario file under it) describes.

Each option's value is stored under its dotted key, so the file's values and the options' meet in one dict,
the options on top, and :meth:`Scenario.replace` checks them once, before ``--out`` is claimed.  A refusal names
the option as typed when it came from the command line, and ``file:line: key`` when it came from the file.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from xytable.cli.common import UsageError, finite_float, positive_int, repeats_arg, seed_arg, shown_default
from xytable.core.budget import MAX_RUNS
from xytable.core.files import SCENARIO_MAX_BYTES, read_text
from xytable.sim.scenario import Scenario, ScenarioError
from xytable.sim.scenario_file import check_recorded, line_of, overlay, values_of_toml
from xytable.sim.scenario_key import Key
from xytable.sim.scenario_keys import KEYS

PLANT_SECTIONS = ("plant", "controller", "controller_x", "controller_y")
# the compliant plants' keys: a command that runs only the rigid table (video, identify) does not offer them
DRIVE_KEYS = ("plant.drive", "plant.feedback", "plant.motor_share", "plant.friction_motor")
SERVO_SECTIONS = ("controller", "controller_x", "controller_y")


def _params(option: str) -> Any:
    def parse(text: str) -> dict[str, float]:
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise argparse.ArgumentTypeError(f"--{option} {text!r}: write NAME=VALUE, e.g. static_neg_n=3.2")
        return {name.strip(): finite_float(f"--{option} {name.strip()}", positive=False)(value)}

    return parse


def _list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _int(flag: str) -> Any:
    """A whole number; its range is the Scenario's to check, which names the bound."""

    def parse(text: str) -> int:
        try:
            return int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} must be a whole number, got {text!r}") from None

    return parse


@functools.cache
def _defaults() -> dict[str, Any]:
    return Scenario().values()


def add_option(p: Any, key: Key) -> None:
    """``key``'s option on ``p``; its value lands under the dotted key, None when not given.  The help shows
    the default Scenario's value."""
    option = key.option
    if option is None:
        raise ValueError(f"{key.dotted} is a key of the scenario file that no command-line option sets")
    flag, dest = f"--{option}", key.dotted
    default = _defaults().get(key.dotted)
    shown = (
        default not in (None, "")
        and key.kind not in ("bool", "params")
        and key.show_default
        and key.section != "path"  # a path's own help gives its defaults per path
        and "default" not in key.help  # a help that says its default in its own words
    )
    text = f"{key.help} (default: {shown_default(default)})" if shown else key.help
    text = text.replace("%", "%%")  # argparse formats help with %
    if key.kind == "bool":
        p.add_argument(flag, dest=dest, action="store_true", default=None, help=text)
    elif key.kind == "params":
        p.add_argument(flag, dest=dest, action="append", type=_params(option), metavar="NAME=VALUE", help=text)
    else:
        kind: Any = {"float": finite_float(flag, positive=key.positive), "int": _int(flag), "str": str, "list": _list}[
            key.kind
        ]
        metavar = "{" + ",".join(key.choices) + "}" if key.choices else option.upper().replace("-", "_")
        p.add_argument(flag, dest=dest, type=kind, default=None, help=text, metavar=metavar)


def add_scenario_options(
    p: argparse.ArgumentParser, sections: Iterable[str] | None = None, *, skip: Iterable[str] = ()
) -> None:
    """The keys' options (those of ``sections``, default all), grouped by table, but those in ``skip``."""
    wanted = None if sections is None else set(sections)
    groups: dict[str, Any] = {}
    for key in KEYS.values():
        if key.option is None or key.dotted in skip or (wanted is not None and key.section not in wanted):
            continue
        section = key.section.split("_")[0]
        group = groups.get(section) or groups.setdefault(section, p.add_argument_group(f"{section} ([{section}])"))
        add_option(group, key)


def given(args: argparse.Namespace) -> dict[str, Any]:
    """The dotted keys the command line set."""
    out: dict[str, Any] = {}
    for dotted, value in vars(args).items():
        if dotted in KEYS and value is not None:
            out[dotted] = {k: v for item in value for k, v in item.items()} if KEYS[dotted].kind == "params" else value
    return out


def read_file(file: Path, *, extra: tuple[str, ...] = ()) -> tuple[dict[str, Any], str]:
    """A scenario file's checked keys and its text; an unreadable or invalid one is refused by name."""
    text = read_text(file, what="the scenario file", max_bytes=SCENARIO_MAX_BYTES)
    return values_of_toml(text, file=str(file), extra=extra), text


def scenario_from(
    args: argparse.Namespace,
    *,
    file: tuple[Path, dict[str, Any], str] | None = None,
    base: Scenario | None = None,
    drop: Iterable[str] = (),
) -> Scenario:
    """The Scenario of ``base`` (default: the defaults), ``file``'s values, then the options given on top.

    ``drop`` leaves keys out (a command that sets them itself).
    """
    from_file = {} if file is None else dict(file[1])
    cli = given(args)
    values = {k: v for k, v in overlay(from_file, cli).items() if k not in set(drop)}
    try:
        s = (base or Scenario()).replace(**values)
        check_recorded(s, values)
    except ScenarioError as exc:
        raise _blame(exc, cli, from_file, file) from None
    _check_idle(s, cli)
    return s


def _varies(field: str) -> Callable[[Scenario], bool]:
    return lambda s: s.variation is not None and getattr(s.variation, field) != 0.0


def _encoder(s: Scenario) -> bool:
    return any(c.sensor.counts for c in s.params.axis_controllers)  # an encoder's counts


# An option that changes nothing unless another key is set: given on the command line, it is refused rather
# than ignored.  A scenario file or a sweep may hold it (a sweep of drift_pct through 0 keeps its tau).
IDLE_UNLESS: dict[str, tuple[str, Callable[[Scenario], bool]]] = {
    "plant.drift_tau_s": ("plant.drift_pct", _varies("drift_pct")),
    "plant.drift_shape": ("plant.drift_pct", _varies("drift_pct")),
    "plant.drift_t0_s": ("plant.drift_pct", _varies("drift_pct")),
    "plant.ripple_wavelength_m": ("plant.ripple_pct", _varies("ripple_pct")),
    "plant.seed": ("plant.spread_pct", _varies("spread_pct")),
    "controller.encoder_counts_per_rev": ("controller.sensors", _encoder),
    "controller.velocity_filter_s": ("controller.sensors", _encoder),
}


def _check_idle(s: Scenario, cli: dict[str, Any]) -> None:
    for key, (needs, active) in IDLE_UNLESS.items():
        if key in cli and not active(s):
            what = "--sensors encoder" if needs == "controller.sensors" else f"a non-zero --{KEYS[needs].option}"
            raise UsageError(f"--{KEYS[key].option} {_shown(cli[key])} does nothing without {what}")


def _blame(exc: ScenarioError, cli: dict[str, Any], from_file: dict[str, Any], file: Any) -> UsageError:
    key = KEYS.get(exc.key)
    if exc.key == "path.name" and exc.key in cli:  # the run command's positional
        return UsageError(f"PATH {cli[exc.key]}: {exc.reason}")
    if exc.key in cli and key is not None and key.option is not None:
        if exc.reason.startswith(("does ", "applies ")):  # of the option, whatever its value
            return UsageError(f"--{key.option} {exc.reason}")
        return UsageError(f"--{key.option} {_shown(cli[exc.key])}: {exc.reason}")
    tables = (f"{exc.key}.", "controller_x.") if exc.key == "controller" else (f"{exc.key}.",)  # X's own is its
    section = [k for k in cli if k.startswith(tables) and KEYS[k].option]  # a table's check, "controller"
    if section and not any(k.startswith(f"{exc.key}.") for k in from_file):
        return UsageError(", ".join(f"--{KEYS[k].option} {_shown(cli[k])}" for k in section) + f": {exc.reason}")
    if file is not None and (exc.key in from_file or exc.key.split(".")[0] in {k.split(".")[0] for k in from_file}):
        line = line_of(file[2], exc.key)
        return UsageError(f"{file[0]}:{line}: {exc}" if line else f"{file[0]}: {exc}")
    return UsageError(str(exc))


def _shown(value: Any) -> str:
    if isinstance(value, dict):
        return ",".join(f"{k}={v:g}" for k, v in value.items())
    return str(value)


def add_weights_option(p: argparse.ArgumentParser) -> None:
    """``--weights``, as the run's key has it, for a command that runs compensators of its own (``args.weights``)."""
    key = KEYS["compensator.weights"]
    p.add_argument(f"--{key.option}", dest="weights", type=Path, help=key.help)


def add_ensemble_options(p: argparse.ArgumentParser, auto: str | None = None, *, file: bool = False) -> None:
    """``--repeats`` and ``--seed``, as the run's keys have them, for a command that runs ensembles of its own
    (``args.repeats``, ``args.seed``): ``auto`` says what its default of "auto" means; with ``file``, the
    defaults are a scenario file's (None here)."""
    repeats, seed = KEYS["run.repeats"], KEYS["run.seed"]
    extra = f" ({auto})" if auto else " (default: the file's, else 1)" if file else ""
    p.add_argument(
        f"--{repeats.option}",
        dest="repeats",
        type=repeats_arg(auto=auto is not None),
        default=None if file else "auto" if auto else "1",
        help=repeats.help + extra,
    )
    p.add_argument(
        f"--{seed.option}",
        dest="seed",
        type=seed_arg,
        default=None if file else 0,
        help=seed.help + (" (default: the file's, else 0)" if file else ""),
    )
    p.add_argument(
        "--max-runs",
        type=positive_int("--max-runs"),
        default=MAX_RUNS,
        help="refuse, before any run, a command of more runs than this",
    )
