"""``xytable run PATH``: one run, written as trace.npz, metrics.json and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import xytable.cli.scenario as scenario
from xytable.batch import RunSpec, run_ensemble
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
    weights_for,
)  # fmt: skip
from xytable.cli.plant_options import add_plant_options, compensator_for, gains_from, nominal_from, plant_from
from xytable.core.law import split_names
from xytable.engine.plants import ENGINES
from xytable.paths import PATHS, make_path
from xytable.report.output import staged_output
from xytable.report.save import save_run, write_run
from xytable.sim.bounds import MAX_SAMPLES
from xytable.sim.ensemble import check_repeats, check_seed
from xytable.sim.result import RunResult
from xytable.sim.run import run
from xytable.sim.run_in import default_duration_s
from xytable.sim.stream import MAX_STREAM_SAMPLES


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "run", help="run one path and write trace.npz, metrics.json and figures", formatter_class=Formatter,
        description="A run's options may come from a scenario file (--config s.toml; see xytable.cli.scenario); "
        "any option given here overrides the file, and --dump-config prints the complete file of the run.",
    )  # fmt: skip
    p.add_argument("path", metavar="PATH", nargs="?", help=f"the reference path: {', '.join(PATHS.names())}")
    p.add_argument("--config", type=Path, help="a scenario file (TOML) whose keys set the options' defaults")
    p.add_argument("--dump-config", action="store_true", help="print the run's complete scenario file and stop")
    add_run_options(p)
    p.set_defaults(func=cmd_run, parser=p)


def standalone_parser() -> argparse.ArgumentParser:
    """The run command's options on a parser of their own: how a sweep turns each point into a run."""
    p = argparse.ArgumentParser(prog="xytable run", add_help=False)
    p.add_argument("path", nargs="?")
    add_run_options(p)
    return p


def add_run_options(p: argparse.ArgumentParser) -> None:
    """Everything a scenario file sets (:data:`xytable.cli.scenario.KEYS`)."""
    p.add_argument("--compensator", default="none", help="compensator name (see xytable.COMPENSATORS)")
    add_weights_option(p)
    p.add_argument("--duration", type=finite_float("duration"), help="simulated time in s (default: the path's own)")
    add_path_options(p)
    add_plant_options(p)
    p.add_argument("--plant", default="mujoco", choices=("mujoco", "analytic"), help="MuJoCo or the analytic twin")
    p.add_argument(
        "--engine",
        default="auto",
        choices=ENGINES,
        help="fast (compiled), python (reference), auto (fast where it runs)",
    )
    p.add_argument(
        "--max-samples",
        type=positive_int("max-samples"),
        default=MAX_STREAM_SAMPLES,
        help="refuse runs longer than this many 250 µs samples (24 h): the disk bound, raise it knowingly",
    )
    p.add_argument(
        "--stream",
        action="store_true",
        help=f"write the trace to OUT/trace/*.npy as the run goes, so memory stays bounded; runs over "
        f"{MAX_SAMPLES} samples ({MAX_SAMPLES / 4000:g} s) always stream",
    )
    p.add_argument("--format", type=formats, default="npz", help="trace formats, a comma list of npz, csv, parquet")
    add_ensemble_options(p)
    add_out_option(p, "out/run")


def formats(text: str) -> str:
    names = split_names(text)
    bad = [n for n in names if n not in scenario.FORMATS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"--format {text!r}: choose from {', '.join(scenario.FORMATS)}")
    return ",".join(names)


def with_config(args: argparse.Namespace, argv: list[str]) -> tuple[argparse.Namespace, dict]:
    """The options again, with the scenario file's values as their defaults; a bad file or value is refused
    with its line."""
    values, text = scenario.read(args.config)
    parser = args.parser
    parser.set_defaults(**scenario.defaults_for(values))
    new = parser.parse_args(argv)
    new.config_values, new.config_text = values, text
    return new, values


def cmd_run(args: argparse.Namespace) -> int:
    values: dict = {}
    if args.config is not None:
        args, values = with_config(args, args.argv)
        # a refusal is pinned on the file's line only for the values the command line left as the file set them
        values = {k: v for k, v in values.items() if getattr(args, scenario.KEYS[k][0] or "config", None) == v}
    if args.path is None:
        raise UsageError("give a PATH, or a scenario file with path.name (--config)")
    try:
        return _run(args)
    except (ValueError, TypeError) as exc:
        pinned = scenario.blame(exc, values, args.config, args.config_text) if values else None
        raise (pinned or exc) from None


def _run(args: argparse.Namespace) -> int:
    path = check_path(args.path)
    names = compensator_names(args.compensator)
    if len(names) != 1:
        raise UsageError(f"run takes one compensator, got {args.compensator!r} (circular-test compares several)")
    plant = plant_from(args)
    weights = weights_for(args, names)
    nominal = nominal_from(args, names)
    doc = scenario.complete(args)
    doc["compensator"]["weights_digest"] = scenario.weights_digest(names[0], weights)
    if args.dump_config:
        print(scenario.dump(doc), end="")
        return 0
    repeats, seed = check_repeats(args.repeats), check_seed(args.seed)
    streamed = args.stream or _samples(args, path, plant.params.controller.sample_s) > MAX_SAMPLES
    if streamed and args.format != "npz":
        raise UsageError(f"--format {args.format}: a streamed run writes its trace as trace/record.npy and "
                         "trace/reference.npy (trace/columns.json names their columns)")  # fmt: skip
    if streamed and repeats > 1:
        raise UsageError(f"--repeats {repeats}: a streamed run is one run; run the repeats unstreamed, or as a sweep")
    claim_out(args)
    kw = {
        "compensator": compensator_for(names[0], args), "friction": plant.friction, "plant": args.plant,
        "duration_s": args.duration, "params": plant.params, "weights": weights, "engine": args.engine,
        "variation": plant.variation, "max_samples": args.max_samples, **path_kwargs(args, path),
        "nominal_friction": nominal,
    }  # fmt: skip
    if streamed:  # the record is written into the staging directory as the run goes
        with staged_output(args.out, replace=args.force) as tmp:
            result = run(path, **kw, record_to=tmp / "trace")
            write_run(result, tmp, formats=(), scenario_toml=scenario.dump(doc))
    elif repeats > 1:
        path_params = {k: kw.pop(k) for k in path_kwargs(args, path)}
        ensemble = run_ensemble(RunSpec(path, path_params=path_params, **kw), repeats, seed=seed)
        result = ensemble.results[0]
        result.metrics["ensemble"] = {"repeats": repeats, "seed": seed, "varied": ensemble.varied,
                                      "metrics": ensemble.summary(), "runs": ensemble.describe()}  # fmt: skip
        save_run(result, args.out, formats=args.format.split(","), scenario_toml=scenario.dump(doc), replace=args.force)
    else:
        result = run(path, **kw)
        save_run(result, args.out, formats=args.format.split(","), scenario_toml=scenario.dump(doc), replace=args.force)
    report(result, args.out)
    return 0


def _samples(args: argparse.Namespace, path: str, sample_s: float) -> float:
    """The run's samples, as the run will count them: whether it streams is chosen before it starts."""
    duration = args.duration
    if duration is None:
        duration = default_duration_s(make_path(path, **path_kwargs(args, path)), gains_from(args))
    return duration / sample_s


def report(result: RunResult, out: Path) -> None:
    """The run's numbers on the terminal; a streamed run's path metrics are over its window."""
    m = result.metrics
    print(
        f"{result.scenario} / {result.compensator} on {result.plant} ({result.engine} engine): {result.duration_s:g} s"
    )
    if "ensemble" in m:
        e = m["ensemble"]
        print(f"  {e['repeats']} seeded repeats (seed {e['seed']}; varied: {e['varied']}): mean ± 95% half-interval; "
              "the trace and figures are the first repeat's")  # fmt: skip
        for key in ("circular_deviation_m", "max_reversal_spike_m", "max_contour_error_m", "step_settling_error_m"):
            if key in e["metrics"]:
                s = e["metrics"][key]
                print(f"  {key.removesuffix('_m').replace('_', ' ')} {s['mean'] * 1e6:.1f} ± "
                      f"{(s['hi'] - s['mean']) * 1e6:.1f} µm (sd {s['std'] * 1e6:.1f})")  # fmt: skip
        print(f"wrote {out}")
        return
    print(
        f"  rms tracking error {m['rms_tracking_error_m'] * 1e3:.3f} mm, max {m['max_tracking_error_m'] * 1e3:.3f} mm"
    )
    if "max_contour_error_m" in m:
        print(
            f"  contour error rms {m['rms_contour_error_m'] * 1e6:.1f} µm, max {m['max_contour_error_m'] * 1e6:.1f} µm"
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
