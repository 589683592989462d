"""``xytable run PATH``: one run, written as trace.npz, metrics.json and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from xytable.cli.common import (
    Formatter,
    UsageError,
    add_path_options,
    add_weights_option,
    check_path,
    compensator_names,
    finite_float,
    out_dir,
    path_kwargs,
    weights_for,
)  # fmt: skip
from xytable.cli.plant_options import add_plant_options, compensator_for, plant_from
from xytable.engine.plants import ENGINES
from xytable.paths import PATHS
from xytable.report.save import save_run
from xytable.sim.run import run


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "run", help="run one path and write trace.npz, metrics.json and figures", formatter_class=Formatter
    )
    p.add_argument("path", metavar="PATH", help=f"the reference path: {', '.join(PATHS.names())}")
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
    p.add_argument("--out", type=out_dir, default=Path("out/run"), help="output directory")
    p.set_defaults(func=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    path = check_path(args.path)
    names = compensator_names(args.compensator)
    if len(names) != 1:
        raise UsageError(f"run takes one compensator, got {args.compensator!r} (circular-test compares several)")
    plant = plant_from(args)
    result = run(
        path,
        compensator=compensator_for(names[0], args),
        friction=plant.friction,
        plant=args.plant,
        duration_s=args.duration,
        params=plant.params,
        weights=weights_for(args, names),
        engine=args.engine,
        variation=plant.variation,
        **path_kwargs(args, path),
    )
    out = save_run(result, args.out)
    m = result.metrics
    print(
        f"{result.scenario} / {result.compensator} on {result.plant} ({result.engine} engine): {result.duration_s:g} s"
    )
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
    if "step_settling_error_m" in m:
        print(f"  mean step settling error {m['step_settling_error_m'] * 1e6:.1f} µm")
    print(f"wrote {out}")
    return 0
