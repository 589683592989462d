"""Subcommands beyond run and compare-plants: train and reproduce."""

from __future__ import annotations

import argparse
import sys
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
