"""The ``xytable`` command line.  Bad input exits with status 2 and writes nothing."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from xytable import cli_more
from xytable.compensator import COMPENSATORS, WeightsError
from xytable.fast import FastUnavailable
from xytable.loop import DivergenceError
from xytable.plant import ENGINES, MujocoWarningError
from xytable.video import VideoError


class UsageError(ValueError):
    """Bad input from the command line."""


# Errors that are the input's or the machine's, not xytable's: a message and status 2, no traceback.
USER_ERRORS = (UsageError, WeightsError, DivergenceError, MujocoWarningError, FastUnavailable, VideoError, ValueError)


def finite_float(name: str, *, positive: bool = True) -> Callable[[str], float]:
    """An argparse type that names the option in its message."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value) or (positive and value <= 0):
            raise argparse.ArgumentTypeError(
                f"{name} must be a {'positive ' if positive else ''}finite number, got {text}"
            )
        return value

    return parse


def _params(args: argparse.Namespace):
    from xytable.params import Params

    changes: dict[str, dict[str, float]] = {}
    for option, group, key in (
        ("kp", "controller", "kp_per_s"),
        ("kv", "controller", "kv_rad_s"),
        ("ti", "controller", "ti_s"),
    ):
        value = getattr(args, option, None)
        if value is not None:
            changes.setdefault(group, {})[key] = value
    return Params().with_changes(**changes)


def add_run_options(p: argparse.ArgumentParser, *, compensators: Sequence[str] = COMPENSATORS) -> None:
    p.add_argument("scenario", help="circle (case a) or steps (case b)")
    p.add_argument("--compensator", default="none", choices=compensators)
    p.add_argument("--weights", type=Path, help="NN weights file (default: the shipped one)")
    p.add_argument("--duration", type=finite_float("duration"), help="simulated time in s")
    p.add_argument("--radius", type=finite_float("radius"), help="circle radius in m (default 0.1)")
    p.add_argument("--frequency", type=finite_float("frequency"), help="circle frequency in Hz (default 0.5)")
    p.add_argument("--amplitude", type=finite_float("amplitude"), help="step amplitude in m (default 0.01)")
    p.add_argument("--period", type=finite_float("period"), help="step period in s (default 2)")
    p.add_argument("--kp", type=finite_float("kp"), help="position-loop gain in 1/s (default 6)")
    p.add_argument("--kv", type=finite_float("kv"), help="velocity-loop gain in rad/s (default 40)")
    p.add_argument("--ti", type=finite_float("ti"), help="velocity-loop integral time in s (default 0.04)")


def trajectory_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    if args.scenario not in ("circle", "steps"):
        raise UsageError(f"unknown scenario {args.scenario!r}: choose circle or steps")
    if args.scenario == "circle":
        extra = [o for o in ("amplitude", "period") if getattr(args, o) is not None]
        kw = {"radius_m": args.radius, "frequency_hz": args.frequency}
    else:
        extra = [o for o in ("radius", "frequency") if getattr(args, o) is not None]
        kw = {"amplitude_m": args.amplitude, "period_s": args.period}
    if extra:
        raise UsageError(f"--{extra[0]} does not apply to the {args.scenario} scenario")
    return kw


def load_cli_weights(args: argparse.Namespace):
    from xytable.compensator import load_weights

    uses_nn = "nn" in str(getattr(args, "compensator", ""))
    if args.weights is not None and not uses_nn:
        raise UsageError("--weights is only used with the nn compensator")
    return load_weights(args.weights) if uses_nn else None


def cmd_run(args: argparse.Namespace) -> int:
    from xytable.sim import run

    kw = trajectory_kwargs(args)
    result = run(
        args.scenario,
        compensator=args.compensator,
        plant=args.plant,
        duration_s=args.duration,
        params=_params(args),
        weights=load_cli_weights(args),
        engine=args.engine,
        **kw,
    )
    out = result.save(args.out)
    m = result.metrics
    engine = f" ({result.engine} engine)" if result.engine else ""
    print(f"{result.scenario} / {result.compensator} on {result.plant}{engine}: {result.duration_s:g} s -> {out}")
    print(
        f"  rms tracking error {m['rms_tracking_error_m'] * 1e3:.3f} mm, max {m['max_tracking_error_m'] * 1e3:.3f} mm"
    )
    if m.get("circular_deviation_m") is not None:
        print(
            f"  circular deviation {m['circular_deviation_m'] * 1e6:.1f} um, "
            f"max reversal spike {m['max_reversal_spike_m'] * 1e6:.1f} um"
        )
    elif "circle_metrics_note" in m:
        print(f"  no circle metrics: {m['circle_metrics_note']}", file=sys.stderr)
    return 0


def cmd_compare_plants(args: argparse.Namespace) -> int:
    from xytable.twin import compare_plants

    report = compare_plants(duration_s=args.duration, fine_substeps=args.fine_substeps)
    print(json.dumps(report, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in report.items()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="xytable", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run one scenario and write trace.npz, metrics.json and figures")
    add_run_options(p)
    p.add_argument("--plant", default="mujoco", choices=("mujoco", "analytic"))
    p.add_argument(
        "--engine",
        default="auto",
        choices=ENGINES,
        help="MuJoCo callback: fast (compiled), python (reference), auto (fast where it runs)",
    )
    p.add_argument("--out", type=Path, default=Path("out/run"), help="output directory")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare-plants", help="MuJoCo plant against the analytic twin, unquantized circle")
    p.add_argument("--duration", type=finite_float("duration"), default=2.0)
    p.add_argument("--fine-substeps", type=int, default=25, help="substeps per 250 us of the fine twin")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_compare_plants)

    cli_more.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["train"]:  # everything after it belongs to train/train.py's own parser
        args = argparse.Namespace(func=cli_more.cmd_train, rest=argv[1:])
    else:
        args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except USER_ERRORS as exc:
        print(f"xytable: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
