"""The ``xytable`` command line.  Bad input exits with status 2 and writes nothing."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from xytable.cli import (
    bench,
    circular_test,
    compare,
    compare_plants,
    identify,
    loop,
    reproduce,
    robustness,
    run,
    sweep,
    train,
    video,
)
from xytable.cli.common import USER_ERRORS
from xytable.core import interrupts, progress
from xytable.core.version import __version__

COMMANDS = (run, sweep, compare, compare_plants, reproduce, circular_test, identify, robustness, loop, video, bench,
            train)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="xytable", description=__doc__)
    parser.add_argument("--version", action="version", version=f"xytable {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    for name, command_parser in sub.choices.items():
        if name != "train":  # train/train.py parses its own options, --quiet among them
            command_parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["train"]:  # everything after it belongs to train/train.py's own parser
        args = argparse.Namespace(func=train.cmd_train, rest=argv[1:])
    else:
        args = build_parser().parse_args(argv)
        args.argv = argv[1:]  # the command's own words: a scenario file re-parses them over its defaults
    if getattr(args, "quiet", False):
        progress.set_quiet(True)
    interrupts.install_sigterm()  # SIGTERM unwinds like Ctrl-C: staged outputs vanish, workers stop
    try:
        return int(args.func(args))
    except USER_ERRORS as exc:
        print(f"xytable: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the machine's, not the input's: a full disk, a file removed underneath
        where = f": {exc.filename}" if exc.filename else ""
        print(f"xytable: error: {exc.strerror or exc}{where}; nothing was written", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("xytable: interrupted; nothing was written", file=sys.stderr)
        return 130
    except interrupts.Terminated:
        print("xytable: terminated; nothing was written", file=sys.stderr)
        return 143


if __name__ == "__main__":
    sys.exit(main())
