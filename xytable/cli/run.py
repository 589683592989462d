"""``xytable run PATH``: one run, written as trace.npz, metrics.json and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from xytable.cli.common import Formatter, UsageError, add_out_option, claim_out
from xytable.cli.scenario_options import add_scenario_options, given, read_file, scenario_from
from xytable.paths import PATHS
from xytable.report.output import staged_output
from xytable.sim.bounds import MAX_SAMPLES
from xytable.sim.result import RunResult
from xytable.sim.scenario import Scenario
from xytable.sim.stream import MAX_STREAM_SAMPLES


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "run",
        help="run one path and write trace.npz, metrics.json and figures",
        formatter_class=Formatter,
        description="A run's options may come from a scenario file (--config s.toml; see xytable.sim.scenario); "
        "any option given here overrides the file, and --dump-config prints the complete file of the run.",
    )
    p.add_argument("path.name", metavar="PATH", nargs="?", help=f"the reference path: {', '.join(PATHS.names())}")
    p.add_argument("--config", type=Path, help="a scenario file (TOML) whose keys set the options' defaults")
    p.add_argument("--dump-config", action="store_true", help="print the run's complete scenario file and stop")
    add_scenario_options(p, skip=("outputs.dir", "path.name"))  # the path is the positional
    p.add_argument(
        "--stream",
        action="store_true",
        help=f"write the trace to OUT/trace/*.npy as the run goes, so memory stays bounded; runs over "
        f"{MAX_SAMPLES} samples ({MAX_SAMPLES / 4000:g} s) always stream",
    )
    add_out_option(p, "out/run")
    p.set_defaults(func=cmd_run, parser=p)


def scenario_of(args: argparse.Namespace) -> Scenario:
    """The run the command line describes, its scenario file under it; checked whole, nothing run or written."""
    file = None
    if args.config is not None:
        values, text = read_file(args.config)
        file = (args.config, values, text)
    if "path.name" not in given(args) and (file is None or "path.name" not in file[1]):
        raise UsageError("give a PATH, or a scenario file with path.name (--config)")
    out = {"outputs.dir": str(args.out)} if args.out != Path("out/run") or file is None else {}
    base = Scenario(max_samples=MAX_STREAM_SAMPLES)  # the CLI's bound is the disk's (24 h)
    s = scenario_from(args, file=file, base=base)
    return s.replace(**out) if out else s


def cmd_run(args: argparse.Namespace) -> int:
    s = scenario_of(args)
    if args.dump_config:
        print(s.to_toml(), end="")
        return 0
    args.out = Path(s.out_dir)
    streamed = args.stream or s.duration / s.params.controller.sample_s > MAX_SAMPLES
    if streamed and s.formats != ("npz",):
        raise UsageError(
            f"--format {','.join(s.formats)}: a streamed run writes its trace as trace/record.npy and "
            "trace/reference.npy (trace/columns.json names their columns)"
        )
    if streamed and s.repeats > 1:
        raise UsageError(f"--repeats {s.repeats}: a streamed run is one run; run the repeats unstreamed, or as a sweep")
    plant = getattr(s.plant, "name", s.plant)
    if streamed and plant != "mujoco":
        why = "--stream" if args.stream else f"--duration {s.duration:g} (past {MAX_SAMPLES / 4000:g} s, streamed)"
        raise UsageError(f"{why}: a streamed run runs on the mujoco plant, not --plant {plant}")
    claim_out(args)
    from xytable.batch import run_ensemble  # the engines: once the command line has been read and checked
    from xytable.report.save import save_run, write_run
    from xytable.sim.run import run

    if streamed:  # the record is written into the staging directory as the run goes
        with staged_output(args.out, replace=args.force) as tmp:
            result = run(s, record_to=tmp / "trace")
            write_run(result, tmp, formats=(), scenario_toml=s.to_toml(), scenario_file=args.config)
    elif s.repeats > 1:
        ensemble = run_ensemble(s)
        result = ensemble.results[0]
        result.metrics["ensemble"] = {
            "repeats": s.repeats,
            "seed": s.seed,
            "varied": ensemble.varied,
            "metrics": ensemble.summary(),
            "runs": ensemble.describe(),
        }
        result.scenario_digest = s.digest()  # the outputs are the ensemble's, not only its first repeat's
        save_run(
            result,
            args.out,
            formats=list(s.formats),
            scenario_toml=s.to_toml(),
            replace=args.force,
            scenario_file=args.config,
        )
    else:
        result = run(s)
        save_run(
            result,
            args.out,
            formats=list(s.formats),
            scenario_toml=s.to_toml(),
            replace=args.force,
            scenario_file=args.config,
        )
    report(result, args.out)
    return 0


def report(result: RunResult, out: Path) -> None:
    """The run's numbers on the terminal; a streamed run's path metrics are over its window."""
    m = result.metrics
    print(
        f"{result.scenario} / {result.compensator} on {result.plant} ({result.engine} engine): {result.duration_s:g} s"
    )
    if "ensemble" in m:
        e = m["ensemble"]
        print(
            f"  {e['repeats']} seeded repeats (seed {e['seed']}; varied: {e['varied']}): mean ± 95% half-interval; "
            "the trace and figures are the first repeat's"
        )
        for key in ("circular_deviation_m", "max_reversal_spike_m", "max_contour_error_m", "step_settling_error_m"):
            if key in e["metrics"]:
                s = e["metrics"][key]
                print(
                    f"  {key.removesuffix('_m').replace('_', ' ')} {s['mean'] * 1e6:.1f} ± "
                    f"{(s['hi'] - s['mean']) * 1e6:.1f} µm (sd {s['std'] * 1e6:.1f})"
                )
        print(f"wrote {out}")
        return
    print(
        f"  rms tracking error {m['rms_tracking_error_m'] * 1e3:.3f} mm, max {m['max_tracking_error_m'] * 1e3:.3f} mm"
    )
    if "max_contour_error_m" in m:  # mm, as the tracking error: both are mostly the P loop's lag
        print(
            f"  rms contour error {m['rms_contour_error_m'] * 1e3:.3f} mm, max {m['max_contour_error_m'] * 1e3:.3f} mm"
        )
    if m.get("circular_deviation_m") is not None:
        print(
            f"  circular deviation {m['circular_deviation_m'] * 1e6:.1f} µm, "
            f"max reversal spike {m['max_reversal_spike_m'] * 1e6:.1f} µm"
        )
    elif "circle_metrics_note" in m:
        print(f"  no circle metrics: {m['circle_metrics_note']}", file=sys.stderr)
    if m.get("step_settling_error_m") is not None:
        print(f"  mean step settling error {m['step_settling_error_m'] * 1e6:.1f} µm")
    if result.window is not None:
        whole = m["whole_run"]["rms_tracking_error_m"]
        print(f"  {m['window']['note']}: rms tracking error over the whole run {whole * 1e3:.3f} mm")
    print(f"wrote {out}")
