"""``xytable bench``: the engines' cost as ratios to bare ``mj_step`` in one run."""

from __future__ import annotations

import argparse
import json
import sys

from xytable.cli.common import Formatter, UsageError, finite_float, out_file, whole_number, write_json
from xytable.core.budget import MAX_ROUNDS
from xytable.core.provenance import stamped
from xytable.core.validate import InputError
from xytable.physics.params import ControllerParams
from xytable.sim.bounds import MAX_SAMPLES, n_samples


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "bench", help="the loop's cost against bare mj_step and hand-written peers", formatter_class=Formatter
    )
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--duration", type=finite_float("duration"), help="simulated s per run (default: 10)")
    p.add_argument(
        "--rounds",
        type=whole_number("--rounds", least=1, most=MAX_ROUNDS),
        help="interleaved rounds; the median is reported (default: 5)",
    )
    p.add_argument("--quick", action="store_true", help="a short smoke run: 1 s, 2 rounds")
    p.add_argument("--video", action="store_true", help="also time xytable video on a 10 s clip at 30 fps")
    p.add_argument("--sweep", action="store_true", help="also time 64 sweep runs: serial, local backend, Ray")
    p.add_argument(
        "--memory",
        action="store_true",
        help="also measure memory: bytes a sample in memory, and a streamed 1-hour run's peak (about 3 min)",
    )
    p.add_argument("--out", type=out_file, help="also write the report as JSON to this file (default: stdout only)")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    given = [f"--{k}" for k in ("duration", "rounds") if getattr(args, k) is not None]
    if args.quick and given:
        raise UsageError(f"--quick sets the duration and the rounds itself: do not give {given[0]} with it")
    args.duration = 10.0 if args.duration is None else args.duration
    args.rounds = 5 if args.rounds is None else args.rounds
    try:  # a run the bench can hold, before any is timed
        n_samples(args.duration, ControllerParams().sample_s)
    except InputError as exc:
        limit = MAX_SAMPLES * ControllerParams().sample_s
        why = f"a bench run is held in memory: at most {limit:g} s ({MAX_SAMPLES:,} samples)"
        raise UsageError(f"--duration {args.duration:g}: {why if args.duration > limit else exc}") from None
    from xytable.bench.bench import bench, format_report  # the engines: once the options are read
    from xytable.bench.compile_bench import compile_cost
    from xytable.bench.csv_bench import csv_bench
    from xytable.bench.memory_bench import memory_bench
    from xytable.bench.sweep_bench import sweep_bench
    from xytable.bench.video_bench import video_bench

    if args.quick:
        report = bench(duration_s=1.0, rounds=2, peer_s=0.1, ivp_s=0.02, batch_runs=4)
    else:
        report = bench(duration_s=args.duration, rounds=args.rounds)
    if not args.quick:  # three fresh processes, one of them compiling the step from nothing
        report["compile"] = compile_cost()
    report["csv_read"] = csv_bench(rows=200_000 if args.quick else 1_000_000, rounds=2 if args.quick else 3)
    if args.video:
        report["video"] = video_bench(duration_s=1.0, rounds=1) if args.quick else video_bench(rounds=3)
    if args.sweep:
        report["sweep"] = sweep_bench(runs=8, duration_s=0.5, rounds=1) if args.quick else sweep_bench()
    if args.memory:
        report["memory"] = memory_bench(duration_s=8.0, hour_s=30.0, cli_s=16.0) if args.quick else memory_bench()
    report = stamped(report)  # its times are this machine's: the one output that differs run to run
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    if args.out is not None:
        write_json(args.out, report)
        print(f"wrote {args.out}", file=sys.stderr)  # stdout is the report alone, JSON with --json
    else:
        print("the report is on stdout (--out FILE also writes it as JSON)", file=sys.stderr)
    return 0
