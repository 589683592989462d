"""The ``xytable`` command line.  Bad input exits with status 2 and writes nothing; a bug exits 1.

This module is light on purpose: it imports only ``os``, ``signal`` and ``sys``, and
notes SIGINT and SIGTERM before the commands are imported, so a Ctrl-C in the
first second exits 130 quietly rather than with an import's traceback.  The
command modules are light too: each imports its work (the engines, MuJoCo,
numba, matplotlib) inside its command function, after its options have been
read and checked, so that ``--help`` and every refusal of bad input answer at
once (tests/test_cli_imports.py counts what they import).
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Sequence

STATUS = {signal.SIGINT: (130, "interrupted"), signal.SIGTERM: (143, "terminated")}


def main(argv: Sequence[str] | None = None) -> int:
    if list(sys.argv[1:] if argv is None else argv) == ["--version"]:  # at once: no command module is needed
        from xytable.core.version import __version__

        print(f"xytable {__version__}")
        return 0
    pending: list[int] = []
    old = {}
    for s in STATUS:  # a signal the process ignores (a shell's background job) stays ignored
        if signal.getsignal(s) is not signal.SIG_IGN:
            try:
                old[s] = signal.signal(s, lambda signum, _frame: pending.append(signum))
            except ValueError:  # not the main thread: the caller's handlers stay
                break
    try:
        from xytable.cli.app import dispatch
        from xytable.core import interrupts
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if pending:
        status, what = STATUS[signal.Signals(pending[0])]
        print(f"xytable: {what}; nothing was written", file=sys.stderr)
        return status
    interrupts.install_sigterm()  # SIGTERM unwinds like Ctrl-C: staged outputs vanish, workers stop
    status = dispatch(argv)
    if argv is None:  # the program itself, about to exit: a signal now would only print a shutdown traceback
        for s in STATUS:
            signal.signal(s, signal.SIG_IGN)
        from xytable.cli.app import EXIT_AT_ONCE

        if EXIT_AT_ONCE:  # a Ctrl-C inside a C extension's init, which ran code under it: CPython would end the
            sys.stdout.flush()  # process by SIGINT after this clean exit (its "unhandled KeyboardInterrupt" mark)
            sys.stderr.flush()
            os._exit(EXIT_AT_ONCE[0])
    return status


def __getattr__(name: str) -> object:
    if name in ("build_parser", "COMMANDS"):
        from xytable.cli import app

        return getattr(app, name)
    raise AttributeError(f"module 'xytable.cli' has no attribute {name!r}")


if __name__ == "__main__":
    sys.exit(main())
