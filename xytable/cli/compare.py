"""``xytable compare``: compensators on one path and plant, as ensembles, against none and the frictionless
reference; ``--require`` gates on the user's own bounds (exit 1 when one fails)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from xytable.batch import check_kept, repeat_specs
from xytable.cli.common import (
    Formatter,
    UsageError,
    add_out_option,
    claim_out,
    compensator_names,
    finite_float,
    split_names,
    workers_arg,
)
from xytable.cli.plant_options import add_plant_options, nominal_from, plant_from
from xytable.cli.scenario_options import add_ensemble_options, add_option, add_scenario_options
from xytable.control.compensators import COMPENSATORS
from xytable.core.budget import check_runs
from xytable.core.provenance import stamp, stamped
from xytable.core.validate import InputError
from xytable.paths.families import CircleFamily
from xytable.physics.sensors import SENSORS
from xytable.report import learners, require
from xytable.report.compare import compare, learning_lines, learns, markdown, public, specs
from xytable.report.learners import horizon as learner_horizon
from xytable.report.output import staged_output
from xytable.sim.scenario import Scenario, ScenarioError
from xytable.sim.scenario_checks import resolved
from xytable.sim.scenario_keys import KEYS


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "compare",
        help="compensators side by side as ensembles: ratios to none, the frictionless reference, "
        "gap closures where a gap exists",
        formatter_class=Formatter,
    )
    p.add_argument(
        "--compensator",
        default="none,nn,feedforward,feedforward-adaptive,dob,feedforward+dob",
        help=f"a comma list; a+b adds two: {', '.join(COMPENSATORS.names())}",
    )
    p.add_argument("--feed-sweep", help="circle feeds in m/s, comma list: also writes feed_sweep.png/json")
    add_scenario_options(p, ("path",))
    for key in ("run.duration_s", "run.engine", "plant.model"):
        add_option(p, KEYS[key])
    add_plant_options(p)
    add_ensemble_options(p, "auto: " + ", ".join(f"{s.repeats} with {s.name} sensors" for s in SENSORS.builtin()))
    p.add_argument(
        "--require",
        action="append",
        default=[],
        metavar="EXPR",
        help="a bound on the measurements, [COMPENSATOR:]KEY OP NUMBER, e.g. 'G_ratio_hi<=1.05'; "
        "exit 1 if it fails (repeatable; keys: see xytable.report.require)",
    )
    p.add_argument("--workers", type=workers_arg, help="parallel runs (default: one per core)")
    add_out_option(p, "out/compare")
    p.set_defaults(func=cmd_compare)


def feeds(text: str | None) -> list[float]:
    if text is None:
        return []
    try:
        values = [finite_float("--feed-sweep")(t) for t in split_names(text, "--feed-sweep")]
    except argparse.ArgumentTypeError as exc:
        raise UsageError(str(exc)) from None
    if not values:
        raise UsageError("--feed-sweep needs at least one feed")
    return values


def cmd_compare(args: argparse.Namespace) -> int:
    names = compensator_names(args.compensator)
    sweep = feeds(args.feed_sweep)
    base = plant_from(args)
    if sweep and base.path.family(CircleFamily) is None:
        raise UsageError("--feed-sweep applies to the circle path")
    try:
        requirements = [require.parse(text, names) for text in args.require]
    except InputError as exc:
        raise UsageError(str(exc)) from None
    nominal = nominal_from(args, names, any_of=True)
    repeats = base.params.controller.sensor.repeats if args.repeats is None else args.repeats
    setting = longer(base.replace(**{"run.repeats": repeats, "run.seed": args.seed}), names)
    reach = setting.params.force_limit_n / max(setting.params.axis_mass_kg)  # the amplifier's acceleration, m/s^2
    radius = setting.path.family(CircleFamily).nominal_radius_m if sweep else 0.0  # type: ignore[union-attr]
    for f in sweep:
        if f * f / radius > reach:
            raise UsageError(
                f"--feed-sweep {f:g} m/s on a {radius:g} m circle needs {f * f / radius:.3g} m/s^2, "
                f"more than the amplifier's {reach:.3g} m/s^2"
            )
    try:  # every path and duration is checked before any run
        points = [
            longer(base.replace(**{"run.repeats": repeats, "run.seed": args.seed, "path.feed_m_s": f}), names)
            for f in sweep
        ]
    except ScenarioError as exc:
        raise UsageError(f"--feed-sweep: {exc}") from None
    repeat_specs(specs(["none"], setting)[0])  # the ensemble itself: its start phase
    rows = len({"none", *names}) + 1  # and the frictionless reference
    runs = (1 + len(points)) * rows * repeats
    what = f"the comparison ({1 + len(points)} circle(s) x {rows} rows x {repeats} repeats)"
    check_runs(runs, what=what, max_runs=args.max_runs)
    kept = rows * repeats  # one circle's runs are kept until its table is made, then the next circle's
    check_kept(kept, kept * max(resolved(s)[2] for s in [setting, *points]), what)
    claim_out(args)
    doc = compare(names, setting, nominal_friction=nominal, workers=args.workers, max_runs=args.max_runs)
    swept = [sweep_point(names, s, f, args.workers, nominal, args.max_runs) for s, f in zip(points, sweep, strict=True)]
    failed = [line for req in requirements for line in req.failures(doc["rows"])]
    doc["required"] = [{"require": req.text, "failures": req.failures(doc["rows"])} for req in requirements]
    made = stamp(scenario_digest=setting.digest(), sample_s=setting.params.controller.sample_s)  # the rows' base
    with staged_output(args.out, replace=args.force) as tmp:
        (tmp / "compare.json").write_text(json.dumps(stamped(public(doc), made), indent=2) + "\n")
        (tmp / "compare.md").write_text(markdown(doc) + "\n" + "\n".join(learning_lines(doc)) + "\n")
        from xytable.report import compare_figures as figures  # matplotlib: once there is something to draw

        figures.bars(doc, tmp / "bars.png")
        if doc["_results"]["none"].path.family(CircleFamily) is not None:
            figures.polar_overlay(doc, tmp / "polar.png")
            figures.learning_curves(doc, tmp / "learning.png")
        if swept:
            (tmp / "feed_sweep.json").write_text(json.dumps(stamped({"feeds": swept}, made), indent=2) + "\n")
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


def longer(setting: Scenario, names: list[str]) -> Scenario:
    """Without --duration, a comparison with a learner runs its settled revolutions (:mod:`.learners`)."""
    if not any(learns(n) for n in names):
        return setting
    try:
        return learner_horizon(setting)
    except ScenarioError as exc:
        raise UsageError(
            f"without --duration the learners get {learners.REVOLUTIONS} settled revolutions, which do not fit "
            f"here: {exc} (give a --duration of your own)"
        ) from None


def sweep_point(
    names: list[str], point: Scenario, feed_m_s: float, workers: int | None, nominal: Any, max_runs: int
) -> dict:
    """The comparison at one feed of the sweep."""
    doc = public(compare(names, point, nominal_friction=nominal, workers=workers, max_runs=max_runs))
    circle = point.path.family(CircleFamily)
    return {
        "feed_m_s": feed_m_s,
        "radius_m": circle.nominal_radius_m,  # type: ignore[union-attr]
        "sensors": point.params.controller.sensors,
        "frequency_hz": 1.0 / circle.period_s,  # type: ignore[union-attr]
        "rows": doc["rows"],
        "gaps": doc["gaps"],
    }
