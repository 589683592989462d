"""``xytable reproduce``: the paper's Section IV, Figs. 6-13, with its claims checked."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from xytable.cli.common import Formatter, UsageError, add_out_option, claim_out, finite_float
from xytable.cli.scenario_options import add_weights_option
from xytable.control.nn_weights import load_weights


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "reproduce", help="the paper's Section IV: both cases, none/model/nn, Figs. 6-13", formatter_class=Formatter
    )
    add_out_option(p, "out/reproduce")
    add_weights_option(p)
    p.add_argument("--circle-duration", type=finite_float("circle-duration"), help="s (default: 3 periods, 6 s)")
    p.add_argument("--steps-duration", type=finite_float("steps-duration"), help="s (default: 2 periods, 4 s)")
    p.set_defaults(func=cmd_reproduce)


def cmd_reproduce(args: argparse.Namespace) -> int:
    durations = {k: v for k, v in (("circle", args.circle_duration), ("steps", args.steps_duration)) if v is not None}
    weights = load_weights(args.weights)
    from xytable.sim.scenario import Scenario, ScenarioError

    for case, duration in durations.items():  # each case's bounds, by its option, before any run
        try:
            Scenario.from_names(case, duration_s=duration)
        except ScenarioError as exc:
            raise UsageError(f"--{case}-duration {duration:g}: {exc.reason}") from None
    claim_out(args)
    from xytable.report.reproduce import reproduce  # the engines and matplotlib: once the options are read

    summary = reproduce(args.out, weights=weights, durations_s=durations, replace=args.force)
    print((Path(args.out) / "summary.md").read_text())
    failed = [k for k, ok in summary["claims"].items() if not ok]
    print(f"wrote {args.out}")
    if failed:
        print(f"claims that do not hold: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
