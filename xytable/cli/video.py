"""``xytable video PATH``: a run filmed offscreen, as H.264 MP4 or GIF."""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from xytable.cli.common import Formatter, compensator_names, finite_float, weights_for, workers_arg
from xytable.cli.scenario_options import (
    DRIVE_KEYS,
    PLANT_SECTIONS,
    add_option,
    add_scenario_options,
    add_weights_option,
    scenario_from,
)
from xytable.paths import PATHS
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_keys import KEYS
from xytable.video.video import VideoSpec, make_video, parse_compensators, parse_size


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "video", help="render a run to an H.264 MP4 or a GIF, offscreen (OSMesa or EGL)", formatter_class=Formatter
    )
    p.add_argument("path.name", metavar="PATH", help=f"the reference path: {', '.join(PATHS.names())}")
    p.add_argument("--compensator", default="none", help="compensator name")
    p.add_argument("--compare", help="runs side by side, e.g. none,nn (overrides --compensator)")
    add_weights_option(p)
    add_option(p, KEYS["run.duration_s"])
    # the run, as xytable run, on the rigid table the scene renders
    add_scenario_options(p, ("path", *PLANT_SECTIONS), skip=("path.name", "plant.model", *DRIVE_KEYS))
    p.add_argument("--fps", type=finite_float("fps"), default=30.0, help="frames per second")
    p.add_argument("--size", default="640x480", help="WIDTHxHEIGHT of each panel in pixels")
    p.add_argument(
        "--camera", choices=("overview", "top", "closeup"), help="default: the path's own (closeup for steps)"
    )
    p.add_argument("--gl", choices=("osmesa", "egl"), help="offscreen backend (default: $MUJOCO_GL, else osmesa)")
    p.add_argument("--workers", type=workers_arg, help="render processes (default: one per core)")
    p.add_argument("--out", type=Path, required=True, help="FILE.mp4 or FILE.gif")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=cmd_video)


def cmd_video(args: argparse.Namespace) -> int:
    given = args.compare or args.compensator
    option = "--compare" if args.compare else "--compensator"
    names = parse_compensators(given, compensator_names(given, option))  # each a name, a plugin's, or module:NAME
    width, height = parse_size(args.size)
    base = scenario_from(args, base=Scenario(metrics=False))  # checked whole, before anything renders
    path = base.path.name
    spec = VideoSpec(
        scenario=base,
        compensators=names,
        duration_s=None,
        fps=args.fps,
        width=width,
        height=height,
        camera=args.camera,
        backend=args.gl or os.environ.get("MUJOCO_GL", "osmesa"),
        workers=args.workers,
    )
    t0 = time.perf_counter()
    results = make_video(spec, args.out, weights=weights_for(args, list(names)), replace=args.force)
    print(
        f"{args.out}: {results[0].duration_s:g} s of {path} at {args.fps:g} fps, "
        f"{' | '.join(r.compensator for r in results)}, in {time.perf_counter() - t0:.1f} s"
    )
    print(f"wrote {args.out}")
    return 0
