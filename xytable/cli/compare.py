"""``xytable compare``: compensators on one path and plant, as ensembles, against none and the frictionless
reference; ``--require`` gates on the user's own bounds (exit 1 when one fails)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys

from xytable.analysis.stability import check_stable
from xytable.batch import repeat_specs
from xytable.cli.common import (
    Formatter,
    UsageError,
    add_ensemble_options,
    add_out_option,
    add_path_options,
    add_weights_option,
    check_path,
    claim_out,
    compensator_names,
    finite_float,
    path_kwargs,
    positive_int,
)
from xytable.cli.plant_options import add_plant_options, nominal_from, plant_from
from xytable.control.compensators import COMPENSATORS
from xytable.core.law import split_names
from xytable.engine.plants import ENGINES
from xytable.paths import PATHS, Circle
from xytable.report import compare_figures as figures
from xytable.report import require
from xytable.report.compare import DEFAULT_REPEATS, Setting, compare, learning_lines, markdown, public, specs
from xytable.report.output import staged_output
from xytable.sim.run_in import check_settles, default_duration_s


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "compare",
        help="compensators side by side as ensembles: ratios to none, the frictionless reference, "
        "gap closures where a gap exists",
        formatter_class=Formatter,
    )
    p.add_argument("--compensator", default="none,nn,feedforward,feedforward-adaptive,dob,feedforward+dob",
                   help=f"a comma list; a+b adds two: {', '.join(COMPENSATORS.names())}")  # fmt: skip
    p.add_argument("--path", default="circle", help=f"the reference path: {', '.join(PATHS.names())}")
    p.add_argument("--duration", type=finite_float("duration"), help="simulated time in s (default: the path's own)")
    p.add_argument("--feed-sweep", help="circle feeds in m/s, comma list: also writes feed_sweep.png/json")
    add_path_options(p)
    add_plant_options(p)
    add_weights_option(p)
    p.add_argument("--engine", default="auto", choices=ENGINES, help="fast (compiled), python, auto")
    p.add_argument("--plant", default="mujoco", choices=("mujoco", "analytic"), help="MuJoCo or the analytic twin")
    add_ensemble_options(p, "auto: " + ", ".join(f"{n} with {s} sensors" for s, n in DEFAULT_REPEATS.items()))
    p.add_argument("--require", action="append", default=[], metavar="EXPR",
                   help="a bound on the measurements, [COMPENSATOR:]KEY OP NUMBER, e.g. 'G_ratio_hi<=1.05'; "
                   "exit 1 if it fails (repeatable; keys: see xytable.report.require)")  # fmt: skip
    p.add_argument("--workers", type=positive_int("workers"), help="parallel runs (default: one per core)")
    add_out_option(p, "out/compare")
    p.set_defaults(func=cmd_compare)


def feeds(text: str | None) -> list[float]:
    if text is None:
        return []
    try:
        values = [finite_float("--feed-sweep")(t) for t in split_names(text)]
    except argparse.ArgumentTypeError as exc:
        raise UsageError(str(exc)) from None
    if not values:
        raise UsageError("--feed-sweep needs at least one feed")
    return values


def cmd_compare(args: argparse.Namespace) -> int:
    path = check_path(args.path)
    names = compensator_names(args.compensator)
    if args.weights is not None:
        raise UsageError("--weights is not used by compare: it compares the registered compensators")
    sweep = feeds(args.feed_sweep)
    if sweep and path != "circle":
        raise UsageError("--feed-sweep applies to the circle path")
    plant = plant_from(args)
    try:
        requirements = [require.parse(text, names) for text in args.require]
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    setting = Setting(path=path, path_params=path_kwargs(args, path), sensors=plant.params.controller.sensors,
                      friction=plant.friction,
                      variation=plant.variation, params=plant.params, duration_s=args.duration,
                      engine=args.engine, nominal_friction=nominal_from(args, names, any_of=True),
                      repeats=args.repeats, seed=args.seed, plant=args.plant)  # fmt: skip
    points = [sweep_setting(setting, f) for f in sweep]
    reach = plant.params.force_limit_n / max(plant.params.axis_mass_kg)  # the amplifier's acceleration, m/s^2
    for f, point in zip(sweep, points, strict=True):
        radius = point.path_object().radius_m
        if f * f / radius > reach:
            raise UsageError(f"--feed-sweep {f:g} m/s on a {radius:g} m circle needs {f * f / radius:.3g} m/s^2, "
                             f"more than the amplifier's {reach:.3g} m/s^2")  # fmt: skip
    for s in (setting, *points):  # every path and duration is checked before any run
        check_setting(s)
    claim_out(args)
    doc = compare(names, setting, workers=args.workers)
    swept = [sweep_point(names, s, f, args.workers) for s, f in zip(points, sweep, strict=True)]
    failed = [line for req in requirements for line in req.failures(doc["rows"])]
    doc["required"] = [{"require": req.text, "failures": req.failures(doc["rows"])} for req in requirements]
    with staged_output(args.out, replace=args.force) as tmp:
        (tmp / "compare.json").write_text(json.dumps(public(doc), indent=2) + "\n")
        (tmp / "compare.md").write_text(markdown(doc) + "\n" + "\n".join(learning_lines(doc)) + "\n")
        figures.bars(doc, tmp / "bars.png")
        if "circle" in doc["_results"]["none"].path.metrics:
            figures.polar_overlay(doc, tmp / "polar.png")
            figures.learning_curves(doc, tmp / "learning.png")
        if swept:
            (tmp / "feed_sweep.json").write_text(json.dumps(swept, indent=2) + "\n")
            figures.feed_sweep(swept, tmp / "feed_sweep.png")
    print(markdown(doc), end="")
    for line in learning_lines(doc):
        print(line)
    for req in requirements:
        print(f"require {req.text}: {'failed' if req.failures(doc['rows']) else 'met'}")
    for line in failed:
        print(f"  {line}", file=sys.stderr)
    print(f"wrote {args.out}")
    return 1 if failed else 0


def check_setting(s: Setting) -> None:
    """A comparison's path, ensemble and duration, refused before any run (the runs' own checks, made once)."""
    traj = s.path_object()
    params = s.run_params()
    check_stable(params)
    duration = default_duration_s(traj, params) if s.duration_s is None else s.duration_s
    check_settles(traj, params, duration)
    repeat_specs(specs(["none"], s)[0], s.ensemble_size, s.seed)  # the ensemble itself: size, seed, start phase


def sweep_setting(setting: Setting, feed_m_s: float) -> Setting:
    """The setting's circle, of its radius, at this feed."""
    hz = feed_m_s / (2 * math.pi * setting.path_params.get("radius_m", Circle().radius_m))
    return dataclasses.replace(setting, path_params={**setting.path_params, "frequency_hz": hz})


def sweep_point(names: list[str], point: Setting, feed_m_s: float, workers: int | None) -> dict:
    """The comparison at one feed of the sweep."""
    doc = public(compare(names, point, workers=workers))
    return {"feed_m_s": feed_m_s, "radius_m": point.path_object().radius_m, "sensors": point.sensors,
            "frequency_hz": point.path_params["frequency_hz"],
            "rows": doc["rows"], "gaps": doc["gaps"]}  # fmt: skip
