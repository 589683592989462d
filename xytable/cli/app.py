"""The ``xytable`` command line: the parser, its commands, and what each kind of error ends as."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

import xytable.cli.bench as bench
import xytable.cli.circular_test as circular_test
import xytable.cli.compare as compare
import xytable.cli.compare_plants as compare_plants
import xytable.cli.identify as identify
import xytable.cli.loop as loop
import xytable.cli.reproduce as reproduce
import xytable.cli.robustness as robustness
import xytable.cli.run as run
import xytable.cli.sweep as sweep
import xytable.cli.train as train
import xytable.cli.video as video
from xytable.cli.common import Formatter, Parser
from xytable.core import interrupts, progress
from xytable.core.validate import InputError, MachineError, brief
from xytable.core.version import __version__
from xytable.engine.faults import LawError

EXIT_AT_ONCE: list[int] = []  # a status the program must end with now, not through the interpreter's own exit
DESCRIPTION = "The xytable command line.  Bad input exits with status 2 and writes nothing; a bug exits 1."

COMMANDS = (
    run,
    sweep,
    compare,
    compare_plants,
    reproduce,
    circular_test,
    identify,
    robustness,
    loop,
    video,
    bench,
    train,
)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="xytable", description=DESCRIPTION, formatter_class=Formatter)
    parser.add_argument("--version", action="version", version=f"xytable {__version__}")
    import shtab  # completion from this parser itself, so it never falls behind an option (README: why shtab)

    shtab.add_argument_to(
        parser, ["--print-completion"], help="print the completion script of the shell named (bash, zsh, ...)"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    for name, command_parser in sub.choices.items():
        if name != "train":  # train/train.py parses its own options, --quiet among them
            command_parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


def dispatch(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the command; an error ends as one line on stderr and its status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    with interrupts.command():
        try:
            return _run(argv)
        except InputError as exc:
            print(f"xytable: error: {brief(_in_cli_words(str(exc), argv))}{_kept('')}", file=sys.stderr)
            return 2
        except LawError as exc:  # a law's kernel (a user's own, most likely) raised: named, with its line
            print(f"xytable: error: {brief(str(exc))}{_kept()}", file=sys.stderr)
            return 1
        except MachineError as exc:  # a tool's (ffmpeg, a render process): neither the input's nor a bug
            print(f"xytable: error: {brief(str(exc))}{_kept()}", file=sys.stderr)
            return 1
        except BrokenPipeError:  # the reader went away (xytable ... | head): nothing to report to it
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that the exit's flush is quiet
            return 141  # 128 + SIGPIPE, as a shell's own tools end
        except OSError as exc:  # the machine's, not the input's: a full disk, a file removed underneath
            target = exc.filename or getattr(exc, "out", None)
            where = f": {target}" if target else ""
            print(f"xytable: error: {exc.strerror or exc}{where}{_kept()}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f"xytable: interrupted{_kept()}", file=sys.stderr)
            return 130
        except interrupts.Terminated:
            print(f"xytable: terminated{_kept()}", file=sys.stderr)
            return 143
        except Exception as exc:
            signalled = _signal_under(exc)
            if signalled is not None:  # a C extension's import (MuJoCo's) turns a Ctrl-C into an ImportError
                what, status = (
                    ("terminated", 143) if isinstance(signalled, interrupts.Terminated) else ("interrupted", 130)
                )
                print(f"xytable: {what}{_kept()}", file=sys.stderr)
                EXIT_AT_ONCE.append(status)  # CPython may have marked the Ctrl-C unhandled inside that import
                return status
            return internal_error(exc)


def _run(argv: list[str]) -> int:
    if argv[:1] == ["train"]:  # everything after it belongs to train/train.py's own parser
        args = argparse.Namespace(func=train.cmd_train, rest=argv[1:])
    else:
        args = build_parser().parse_args(argv)
        args.argv = argv[1:]  # the command's own words: a scenario file re-parses them over its defaults
    if getattr(args, "quiet", False):
        progress.set_quiet(True)
    try:
        status = int(args.func(args))
    except OSError as exc:
        if not exc.filename:  # a full disk's write names no file: the output then
            exc.out = f"writing {getattr(args, 'out', '')}" if getattr(args, "out", None) else None  # type: ignore[attr-defined]
        raise
    written, signals = interrupts.late()
    if signals:  # the command had succeeded: its outputs are whole
        name = signal.Signals(signals[0]).name
        print(f"xytable: {name} arrived after {', '.join(written)} was in place; it is complete", file=sys.stderr)
    return status


def _in_cli_words(message: str, argv: list[str]) -> str:
    """An API refusal's advice in the words of the command that met it: its own options, never another's."""
    from xytable.sim.bounds import LONG_RUN_ADVICE

    command = next((a for a in argv if not a.startswith("-")), "")
    advice = {
        "run": "stream it to disk (--stream, which run does by itself beyond 600 s), or raise --max-samples knowingly",
        "compare": "shorten --duration",
        "compare-plants": "shorten --duration",
        "video": "shorten --duration",
    }.get(command, "shorten the run")
    return message.replace(LONG_RUN_ADVICE, advice)


def _signal_under(exc: BaseException) -> BaseException | None:
    """The Ctrl-C or SIGTERM an exception was raised from (its cause or context), if any."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt | interrupts.Terminated):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None


def _kept(nothing: str = "; nothing was written") -> str:
    """What an error's message ends with: ``nothing``, or which outputs are in place and whole."""
    written = interrupts.late()[0]
    return f"; {', '.join(written)} was written and is complete, nothing else" if written else nothing


def internal_error(exc: BaseException) -> int:
    """A bug: one line naming it, the full traceback with XYTABLE_DEBUG=1, status 1.  By the time this
    runs the exception has unwound every staged output, so nothing is left half-written."""
    if os.environ.get("XYTABLE_DEBUG", "") not in ("", "0"):
        traceback.print_exception(exc)
    first = (str(exc).strip().splitlines() or [""])[0][:300]
    where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    at = f" at {Path(where.filename).name}:{where.lineno}" if where else ""
    print(f"xytable: internal error{at}: {type(exc).__name__}: {first}", file=sys.stderr)
    if os.environ.get("XYTABLE_DEBUG", "") in ("", "0"):
        print(
            f"xytable: this is a bug in xytable, not in the input; XYTABLE_DEBUG=1 shows the traceback{_kept()}",
            file=sys.stderr,
        )
    return 1
