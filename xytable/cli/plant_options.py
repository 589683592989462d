"""The plant on the command line: friction laws per axis, their parameters, variation, servo gains per axis."""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from xytable.analysis.identify import load_identified
from xytable.cli.common import UsageError, finite_float, positive_int
from xytable.control.model import MODEL
from xytable.core.law import FrictionLaw
from xytable.physics.friction import FRICTION_LAWS
from xytable.physics.karnopp import KARNOPP
from xytable.physics.params import SENSORS, SERVO_GAINS, ControllerParams, FrictionParams, Params
from xytable.physics.variation import DRIFT_SHAPES, Variation
from xytable.sim.laws import NOMINAL_USERS, uses_nominal

GAINS = (("kp", "kp_per_s", "position-loop gain in 1/s (paper: 6)"),
         ("kv", "kv_rad_s", "velocity-loop gain in rad/s (paper: 40; 251 reads it as Hz)"),
         ("ti", "ti_s", "velocity-loop integral time in s (paper: 0.04)"))  # fmt: skip
assert tuple(g[1] for g in GAINS) == SERVO_GAINS

# Variation's fields as options: (option, field, help); every field of Variation is here.
VARIATION = (
    ("friction-scale", "scale", "factor on every friction level of the plant (1.2: 20%% more)"),
    (
        "friction-spread-pct",
        "spread_pct",
        "1-sigma random change of the levels per axis, %%, drawn from --friction-seed",
    ),
    ("friction-seed", "seed", "seed of --friction-spread-pct: the same seed gives the same run"),
    ("drift-pct", "drift_pct", "change of the levels once warm, %% (-20: 20%% less friction)"),
    ("drift-tau-s", "drift_tau_s", "warm-up time constant (exp) or duration (ramp), s"),
    ("drift-shape", "drift_shape", f"warm-up shape: {', '.join(DRIFT_SHAPES)}"),
    ("drift-t0-s", "drift_t0_s", "time since warm-up began at the run's start, s"),
    ("ripple-pct", "ripple_pct", "amplitude of the levels' ripple along the travel, %%"),
    ("ripple-wavelength-m", "ripple_wavelength_m", "ripple wavelength, m (default: the 20 mm screw lead)"),
)
assert {v[1] for v in VARIATION} == {f.name for f in dataclasses.fields(Variation)}


@dataclass(frozen=True)
class Plant:
    """What the plant options say: the parameters (gains per axis), the friction law per axis, its variation."""

    params: Params
    friction: tuple[FrictionLaw, FrictionLaw]
    variation: Variation | None


def add_plant_options(p: argparse.ArgumentParser) -> None:
    names = ", ".join(FRICTION_LAWS.names())
    g = p.add_argument_group("plant friction")
    g.add_argument("--friction", default="karnopp", help=f"plant friction law of both axes: {names}")
    g.add_argument("--friction-x", help="the X axis' law (default: --friction)")
    g.add_argument("--friction-y", help="the Y axis' law (default: --friction)")
    for axis in ("", "-x", "-y"):
        g.add_argument(
            f"--friction-param{axis}", action="append", default=[], metavar="NAME=VALUE",
            help=f"a parameter of the friction law{' of ' + axis[1:].upper() if axis else 's'}, repeatable: "
            "e.g. static_neg_n=3.2 (asymmetric levels), stiffness_n_per_m=3e5",
        )  # fmt: skip
    for option, name, text in VARIATION:
        kind: Any = str if name == "drift_shape" else int if name == "seed" else finite_float(option, positive=False)
        g.add_argument(f"--{option}", type=kind, default=None, help=text)
    add_servo_options(p)
    p.add_argument("--model-params", choices=("plant", "nominal"), default="plant",
                   help="the model compensator's friction: the plant's own Karnopp parameters (an oracle) or "
                   "the nominal Table 1 ones, whatever the plant has")  # fmt: skip
    p.add_argument("--nominal", type=Path, metavar="IDENTIFIED_JSON",
                   help="the friction that feedforward, feedforward-adaptive and model believe: an "
                   "identified.json of xytable identify, each axis its own (default: Table 1's; the plant's own "
                   "for model)")  # fmt: skip


def add_servo_options(p: argparse.ArgumentParser) -> None:
    """The servo's gains per axis, its sensors and feedforward: what :func:`gains_from` reads."""
    s = p.add_argument_group("servo gains (both axes, or per axis: the mismatch that makes a circle an ellipse)")
    for short, _, text in GAINS:
        s.add_argument(f"--{short}", type=finite_float(short), help=text)
        for axis in "xy":
            s.add_argument(f"--{short}-{axis}", type=finite_float(f"{short}-{axis}"), help=f"{short} of {axis.upper()}")
    c = p.add_argument_group("sensors and feedforward (both axes)")
    c.add_argument("--sensors", default="paper", help=f"what the servo reads: {', '.join(SENSORS)}")
    c.add_argument("--encoder-counts", type=positive_int("encoder-counts"), help="encoder counts per screw turn "
                   f"(default {ControllerParams().encoder_counts_per_rev}: 19 nm on the 20 mm lead)")  # fmt: skip
    c.add_argument("--velocity-filter-s", type=finite_float("velocity-filter-s", positive=False),
                   help="time constant of the encoder velocity's first-order filter, s (default 0: none)")  # fmt: skip
    c.add_argument("--velocity-ff", type=finite_float("velocity-ff", positive=False),
                   help="velocity feedforward gain 0..1 (the CNC standard; the paper: 0)")  # fmt: skip


def _law(name: str, params: Params) -> FrictionLaw:
    law = FRICTION_LAWS.get(name)  # an unknown name is refused with the choices (and a close match)
    return KARNOPP.with_params(params.friction) if law is KARNOPP else law


def _with_params(law: FrictionLaw, items: list[str], option: str) -> FrictionLaw:
    fields = {f.name for f in dataclasses.fields(law.params)}
    changes: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in fields:
            raise UsageError(
                f"--{option} {item!r}: the {law.name} law takes NAME=VALUE with NAME one of {', '.join(sorted(fields))}"
            )
        try:
            changes[name] = finite_float(f"--{option} {name}", positive=False)(text)
        except argparse.ArgumentTypeError as exc:
            raise UsageError(str(exc)) from None
    return law.with_params(**changes) if changes else law  # type: ignore[return-value]


def gains_from(args: argparse.Namespace) -> Params:
    """Both axes' gains from --kp/--kv/--ti, each overridden per axis by --kp-x, --kp-y, ..."""
    base = Params().controller

    def given(suffix: str) -> dict[str, float]:
        return {f: getattr(args, s + suffix) for s, f, _ in GAINS if getattr(args, s + suffix) is not None}

    both = given("")
    if args.sensors not in SENSORS:
        raise UsageError(f"unknown sensors {args.sensors!r}: choose one of {', '.join(SENSORS)}")
    both["sensors"] = args.sensors
    for option, name in (("encoder_counts", "encoder_counts_per_rev"), ("velocity_filter_s", "velocity_filter_s"),
                         ("velocity_ff", "velocity_ff")):  # fmt: skip
        if getattr(args, option) is not None:
            both[name] = getattr(args, option)
    x = dataclasses.replace(base, **{**both, **given("_x")})
    y = dataclasses.replace(base, **{**both, **given("_y")})
    return Params(controller=x, controller_y=None if y == x else y)


def _given(args: argparse.Namespace, add: Any) -> list[str]:
    """The options ``add`` registers that ``args`` sets to something other than their defaults, as --names."""
    p = argparse.ArgumentParser(add_help=False)
    add(p)
    defaults = vars(p.parse_args([]))
    return [f"--{k.replace('_', '-')}" for k, v in defaults.items() if getattr(args, k, v) != v]


def given_plant_options(args: argparse.Namespace) -> list[str]:
    """The plant and servo options set to something other than their defaults, as --option names."""
    return _given(args, add_plant_options)


def given_servo_options(args: argparse.Namespace) -> list[str]:
    """The servo options (gains, sensors, feedforward) set to something other than their defaults."""
    return _given(args, add_servo_options)


def plant_from(args: argparse.Namespace) -> Plant:
    """The plant the options describe; a name, parameter or value that does not fit is a UsageError."""
    params = gains_from(args)
    laws = []
    for axis in ("x", "y"):
        law = _law(getattr(args, f"friction_{axis}") or args.friction, params)
        law = _with_params(law, args.friction_param, "friction-param")
        laws.append(_with_params(law, getattr(args, f"friction_param_{axis}"), f"friction-param-{axis}"))
    given = {name: getattr(args, option.replace("-", "_")) for option, name, _ in VARIATION}
    given = {k: v for k, v in given.items() if v is not None}
    variation = Variation(**given) if given else None
    if variation is not None:
        variation.apply((laws[0], laws[1]))  # refuse a law that cannot vary now, before any work
    for i, law in enumerate(laws):
        law.check(params.axis_mass_kg[i], params.controller.sample_s)
    return Plant(params=params, friction=(laws[0], laws[1]), variation=variation)


def nominal_from(args: argparse.Namespace, names: list[str], *,
                 any_of: bool = False) -> tuple[FrictionParams, FrictionParams] | None:  # fmt: skip
    """--nominal's identified law per axis, refused up front for a compensator that has no nominal friction
    (with ``any_of``, as compare lists several, only if none of them has)."""
    if args.nominal is None:
        return None
    wrong = [n for n in names if not uses_nominal(n)]
    if wrong if not any_of else len(wrong) == len(names):
        raise UsageError(f"--nominal applies to {', '.join(NOMINAL_USERS)} (alone or in a sum), not {wrong[0]}")
    if args.model_params != "plant":
        raise UsageError("--model-params nominal and --nominal both set the model's parameters: give one")
    try:
        return (FrictionParams(**load_identified(str(args.nominal), "x")),
                FrictionParams(**load_identified(str(args.nominal), "y")))  # fmt: skip
    except (TypeError, ValueError) as exc:
        raise UsageError(f"--nominal {args.nominal}: {exc}") from None


def compensator_for(name: str, args: argparse.Namespace) -> Any:
    """The compensator by name (checked by ``compensator_names``), or with --model-params nominal the model
    law with Table 1's parameters."""
    if args.model_params != "plant" and name != "model":
        raise UsageError(f"--model-params applies to the model compensator, not {name}")
    return MODEL if name == "model" and args.model_params == "nominal" else name
