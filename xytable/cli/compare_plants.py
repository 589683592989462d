"""``xytable compare-plants``: the MJCF plant against its analytic twin."""

from __future__ import annotations

import argparse
import json
import sys

from xytable.cli.common import Formatter, UsageError, finite_float, positive_int
from xytable.core.provenance import stamped
from xytable.core.validate import InputError
from xytable.physics.params import ControllerParams


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "compare-plants", help="MuJoCo plant against the analytic twin, unquantized circle", formatter_class=Formatter
    )
    p.add_argument("--duration", type=finite_float("duration"), default=2.0, help="simulated time in s")
    p.add_argument(
        "--fine-substeps", type=positive_int("fine-substeps"), default=25, help="substeps per 250 µs of the fine twin"
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=cmd_compare_plants)


def cmd_compare_plants(args: argparse.Namespace) -> int:
    from xytable.sim.bounds import n_samples

    try:  # the bound, by the option's name, before the engines are loaded
        n_samples(args.duration, ControllerParams().sample_s)
    except InputError as exc:
        raise UsageError(f"--duration {args.duration:g}: {exc}") from None
    from xytable.sim.twin import compare_plants  # the engines: once the options are read

    report = compare_plants(duration_s=args.duration, fine_substeps=args.fine_substeps)
    text = (
        json.dumps(stamped(report, sample_s=ControllerParams().sample_s), indent=2)
        if args.json
        else "\n".join(f"{k}: {v}" for k, v in report.items())
    )
    print(text)
    print("the report is on stdout (nothing written to disk)", file=sys.stderr)  # stdout: the report alone
    return 0
