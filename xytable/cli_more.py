"""Subcommands beyond run and compare-plants: train, reproduce, circular-test, bench and video."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path


def cmd_train(args: argparse.Namespace) -> int:
    from train.train import main as train_main

    train_main(args.rest)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from xytable.compensator import load_weights
    from xytable.reproduce import reproduce

    durations = {k: v for k, v in (("circle", args.circle_duration), ("steps", args.steps_duration)) if v is not None}
    summary = reproduce(args.out, weights=load_weights(args.weights), durations_s=durations)
    print((Path(args.out) / "summary.md").read_text())
    failed = [k for k, ok in summary["claims"].items() if not ok]
    if failed:
        print(f"claims that do not hold: {', '.join(failed)}", file=sys.stderr)
    print(f"wrote {args.out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the remaining subcommands to the ``xytable`` parser."""
    from xytable.cli import finite_float

    p = sub.add_parser("train", help="train the 5-5-1 friction network (train/train.py); --help for its options")
    p.add_argument("rest", nargs=argparse.REMAINDER, help="options of train/train.py, e.g. --quick --out FILE")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("reproduce", help="the paper's Section IV: both cases, none/model/nn, Figs. 6-13")
    p.add_argument("--out", type=Path, default=Path("out/reproduce"))
    p.add_argument("--weights", type=Path, help="NN weights file (default: the shipped one)")
    p.add_argument("--circle-duration", type=finite_float("circle-duration"), help="s (default 6)")
    p.add_argument("--steps-duration", type=finite_float("steps-duration"), help="s (default 4)")
    p.set_defaults(func=cmd_reproduce)

    register_circular(sub)

    p = sub.add_parser("bench", help="the loop's cost against bare mj_step and hand-written peers")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--duration", type=finite_float("duration"), default=10.0, help="simulated s per run (10)")
    p.add_argument("--rounds", type=int, default=5, help="interleaved rounds; the median is reported (5)")
    p.add_argument("--quick", action="store_true", help="a short smoke run: 1 s, 2 rounds")
    p.add_argument("--video", action="store_true", help="also time xytable video on a 10 s clip at 30 fps")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("video", help="render a run to an H.264 MP4 or a GIF, offscreen (OSMesa or EGL)")
    p.add_argument("scenario", choices=("circle", "steps"))
    p.add_argument("--compensator", default="none", help="none, model or nn")
    p.add_argument("--compare", help="runs side by side, e.g. none,nn (overrides --compensator)")
    p.add_argument("--weights", type=Path, help="NN weights file (default: the shipped one)")
    p.add_argument("--duration", type=finite_float("duration"), help="simulated s (default: as xytable run)")
    p.add_argument("--fps", type=finite_float("fps"), default=30.0)
    p.add_argument("--size", default="640x480", help="WIDTHxHEIGHT of each panel in pixels (640x480)")
    p.add_argument("--camera", choices=("overview", "top", "closeup"), help="default: overview, closeup for steps")
    p.add_argument("--gl", choices=("osmesa", "egl"), help="offscreen backend (default: $MUJOCO_GL, else osmesa)")
    p.add_argument("--workers", type=int, help="render processes (default: one per core)")
    p.add_argument("--out", type=Path, required=True, help="FILE.mp4 or FILE.gif")
    p.set_defaults(func=cmd_video)


def cmd_bench(args: argparse.Namespace) -> int:
    import json

    from xytable.bench import bench, format_report
    from xytable.cli import UsageError

    if args.rounds < 1:
        raise UsageError(f"--rounds must be at least 1, got {args.rounds}")
    if args.quick:
        report = bench(duration_s=1.0, rounds=2, peer_s=0.1, ivp_s=0.02, batch_runs=4)
    else:
        report = bench(duration_s=args.duration, rounds=args.rounds)
    if args.video:
        from xytable.bench import video_bench

        report["video"] = video_bench(duration_s=1.0, rounds=1) if args.quick else video_bench(rounds=3)
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 0


def cmd_circular_test(args: argparse.Namespace) -> int:
    import json

    from xytable import circular
    from xytable.cli import UsageError, load_cli_weights
    from xytable.output import staged_output
    from xytable.plots import fig_polar
    from xytable.trajectories import Circle

    reports: dict[str, dict] = {}
    if args.from_csv is not None:
        if args.radius is None:
            raise UsageError("--from-csv needs --radius, the nominal radius in m")
        centre = None
        if args.centre is not None:
            try:
                cx, cy = (float(v) for v in args.centre.split(","))
            except ValueError:
                raise UsageError(f"--centre must be X,Y in m, got {args.centre!r}") from None
            centre = (cx, cy)
        t, xy = circular.read_path_csv(args.from_csv)
        rep = circular.evaluate_paths(circular.split_directions(t, xy), nominal_radius_m=args.radius, centre=centre)
        rep["conditions"].update({"source": str(args.from_csv), "compensator": None})
        reports["measured"] = rep
    else:
        names = args.compensator.split(",")
        weights = load_cli_weights(args) if "nn" in names else None
        for name in names:
            if name not in ("none", "model", "nn"):
                raise UsageError(f"unknown compensator {name!r}: choose from none, model, nn")
            reports[name] = circular.simulate(
                compensator=name,
                radius_m=args.radius or Circle().radius_m,
                feed_m_s=args.feed or 2 * math.pi * Circle().radius_m * Circle().frequency_hz,
                weights=weights,
            )
    main_report = circular.strip_private(next(iter(reports.values())))
    if len(reports) > 1:
        main_report["compared"] = {k: circular.strip_private(v) for k, v in reports.items()}
    out = Path(args.out)
    with staged_output(out) as tmp_dir:
        (tmp_dir / "report.json").write_text(json.dumps(main_report, indent=2) + "\n")
        (tmp_dir / "report.md").write_text(circular.markdown(reports))
        fig_polar(reports, tmp_dir / "polar.png")
    print((out / "report.md").read_text())
    return 0


def register_circular(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from xytable.cli import finite_float

    p = sub.add_parser("circular-test", help="ISO 230-4 circular test: simulated cw+ccw, or a measured CSV")
    p.add_argument("--compensator", default="none", help="none, model, nn, or a comma list to overlay")
    p.add_argument("--weights", type=Path, help="NN weights file (default: the shipped one)")
    p.add_argument("--radius", type=finite_float("radius"), help="nominal radius in m (default 0.1)")
    p.add_argument("--feed", type=finite_float("feed"), help="m/s (default: the default circle's, 0.314 m/s)")
    p.add_argument("--from-csv", type=Path, help="measured path: header t,x,y in s and m")
    p.add_argument("--centre", help="X,Y of the centre in m (default: least squares)")
    p.add_argument("--out", type=Path, default=Path("out/circular-test"))
    p.set_defaults(func=cmd_circular_test)


def cmd_video(args: argparse.Namespace) -> int:
    import os

    from xytable.cli import load_cli_weights
    from xytable.compensator import COMPENSATORS
    from xytable.video import VideoSpec, make_video, parse_compensators, parse_size

    names = parse_compensators(args.compare or args.compensator, COMPENSATORS)
    args.compensator = ",".join(names)  # so --weights is checked against what runs
    width, height = parse_size(args.size)
    spec = VideoSpec(
        scenario=args.scenario,
        compensators=names,
        duration_s=args.duration,
        fps=args.fps,
        width=width,
        height=height,
        camera=args.camera,
        backend=args.gl or os.environ.get("MUJOCO_GL", "osmesa"),
        workers=args.workers,
    )
    t0 = time.perf_counter()
    results = make_video(spec, args.out, weights=load_cli_weights(args))
    print(
        f"{args.out}: {results[0].duration_s:g} s of {args.scenario} at {args.fps:g} fps, "
        f"{' | '.join(r.compensator for r in results)}, in {time.perf_counter() - t0:.1f} s"
    )
    return 0
