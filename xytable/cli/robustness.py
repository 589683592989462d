"""``xytable robustness``: the paper's compensators on plants whose friction they were not built from."""

from __future__ import annotations

import argparse

from xytable.cli.common import (
    Formatter,
    UsageError,
    add_out_option,
    claim_out,
    split_names,
    workers_arg,
)
from xytable.cli.scenario_options import add_ensemble_options, add_option, scenario_from
from xytable.report.output import staged_output
from xytable.report.robustness import CASES, DEFAULT_REPEATS, Case, markdown, robustness, write
from xytable.sim.scenario_keys import KEYS


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "robustness",
        help="none, the network and the nominal model on LuGre, MuJoCo's LuGre, +-20%%, drift, ripple, mismatch",
        formatter_class=Formatter,
        description="Writes robustness.json, robustness.md and robustness.png: G, the largest reversal spike "
        "(circle) and the step settling error (steps) for each plant and compensator.",
    )
    add_out_option(p, "out/robustness")
    names = ", ".join(c.name for c in CASES).replace("%", "%%")  # argparse formats help with %
    p.add_argument("--cases", help=f"a comma list of plant cases (default: all): {names}")
    add_option(p, KEYS["run.engine"])
    p.add_argument("--workers", type=workers_arg, help="parallel runs (default: one per core)")
    add_ensemble_options(p, f"auto: {DEFAULT_REPEATS}, the paper's sensors")
    p.set_defaults(func=cmd_robustness)


def cmd_robustness(args: argparse.Namespace) -> int:
    cases: tuple[Case, ...] = CASES
    if args.cases is not None:
        names = split_names(args.cases, "--cases")
        known = {c.name: c for c in CASES}
        unknown = [n for n in names if n not in known]
        if unknown or not names:
            raise UsageError(
                f"unknown plant case {unknown[0] if unknown else args.cases!r}: choose from {', '.join(known)}"
            )
        cases = tuple(known[n] for n in names)
    claim_out(args)
    repeats = DEFAULT_REPEATS if args.repeats is None else args.repeats
    base = scenario_from(args)
    rows = robustness(cases, base=base, workers=args.workers, repeats=repeats, seed=args.seed, max_runs=args.max_runs)
    with staged_output(args.out, replace=args.force) as tmp:
        write(rows, tmp, cases)
    print(markdown(rows), end="")
    print(f"wrote {args.out}/robustness.json, robustness.md, robustness.png")
    return 0
