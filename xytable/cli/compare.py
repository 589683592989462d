"""``xytable compare``: compensators on one path and plant, against the floor of the same sensors."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from xytable.cli.common import (
    Formatter,
    UsageError,
    add_path_options,
    add_weights_option,
    check_path,
    finite_float,
    out_dir,
    path_kwargs,
    positive_int,
)
from xytable.cli.plant_options import add_plant_options, plant_from
from xytable.control.compensators import COMPENSATORS
from xytable.core.law import split_names
from xytable.engine.plants import ENGINES
from xytable.paths import PATHS
from xytable.report import compare_figures as figures
from xytable.report.compare import Setting, compare, markdown, public, target_lines
from xytable.report.output import staged_output


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "compare", help="compensators side by side, with the floor and gap closures", formatter_class=Formatter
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
    p.add_argument("--workers", type=positive_int("workers"), help="parallel runs (default: one per core)")
    p.add_argument("--out", type=out_dir, default=Path("out/compare"), help="output directory")
    p.set_defaults(func=cmd_compare)


def compensator_list(text: str) -> list[str]:
    names = split_names(text)
    if not names:
        raise UsageError("--compensator needs at least one name")
    for name in names:
        for part in name.split("+"):
            if part not in COMPENSATORS:
                raise UsageError(f"unknown compensator {part!r}: choose one of {', '.join(COMPENSATORS.names())}")
    return names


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
    names = compensator_list(args.compensator)
    if args.weights is not None:
        raise UsageError("--weights is not used by compare: it compares the registered compensators")
    sweep = feeds(args.feed_sweep)
    if sweep and path != "circle":
        raise UsageError("--feed-sweep applies to the circle path")
    plant = plant_from(args)
    setting = Setting(path=path, path_params=path_kwargs(args, path), sensors=plant.params.controller.sensors,
                      friction=plant.friction,
                      variation=plant.variation, params=plant.params, duration_s=args.duration,
                      engine=args.engine)  # fmt: skip
    doc = compare(names, setting, workers=args.workers)
    swept = [sweep_point(names, setting, f, args.workers) for f in sweep]
    with staged_output(args.out) as tmp:
        (tmp / "compare.json").write_text(json.dumps(public(doc), indent=2) + "\n")
        (tmp / "compare.md").write_text(markdown(doc) + "\n" + "\n".join(target_lines(doc)) + "\n")
        figures.bars(doc, tmp / "bars.png")
        if "circle" in doc["_results"]["none"].path.metrics:
            figures.polar_overlay(doc, tmp / "polar.png")
            figures.learning_curves(doc, tmp / "learning.png")
        if swept:
            (tmp / "feed_sweep.json").write_text(json.dumps(swept, indent=2) + "\n")
            figures.feed_sweep(swept, tmp / "feed_sweep.png")
    print(markdown(doc), end="")
    for line in target_lines(doc):
        print(line)
    print(f"wrote {args.out}")
    return 0


def sweep_point(names: list[str], setting: Setting, feed_m_s: float, workers: int | None) -> dict:
    """The comparison on a circle of the setting's radius at this feed."""
    radius = setting.path_params.get("radius_m", 0.1)
    hz = feed_m_s / (2 * math.pi * radius)
    point = Setting(**{**setting.__dict__, "path_params": {**setting.path_params, "frequency_hz": hz}})
    doc = public(compare(names, point, workers=workers))
    return {"feed_m_s": feed_m_s, "radius_m": radius, "frequency_hz": hz, "sensors": setting.sensors,
            "rows": doc["rows"], "targets": doc["targets"]}  # fmt: skip
