"""Ctrl-C and SIGTERM stop a run cleanly: between chunks of steps, never inside a MuJoCo callback.

A KeyboardInterrupt raised inside the Python engine's ctypes callback is
swallowed by ctypes ("Exception ignored"), and the run goes on a sample
short, every later row shifted.  So while the engines step, SIGINT and
SIGTERM only note themselves (:func:`deferred`); the engine calls the
returned check between its ``mj_step`` chunks, which raises
KeyboardInterrupt or :class:`Terminated` there, and the run unwinds like any
error: its outputs staged in a temporary directory vanish, worker pools
shut down.  The command line turns them into exit status 130 and 143.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator


class Terminated(BaseException):
    """SIGTERM, raised as an exception (like KeyboardInterrupt for SIGINT) so that cleanup code runs."""


def raise_for(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(f"terminated by signal {signum}")


def _raise_terminated(signum: int, _frame: object) -> None:
    raise_for(signum)


def install_sigterm() -> None:
    """SIGTERM raises :class:`Terminated` in the main thread (the default would kill without cleanup)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)


@contextlib.contextmanager
def deferred() -> Iterator[Callable[[], None]]:
    """While the block runs, SIGINT and SIGTERM are noted, not raised; the yielded check raises the first
    noted one, and leaving the block raises it too.  Outside the main thread it changes nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield lambda: None
        return
    pending: list[int] = []

    def note(signum: int, _frame: object) -> None:
        pending.append(signum)

    def check() -> None:
        if pending:
            raise_for(pending[0])

    # a signal the process ignores (SIGINT in a shell's background job) stays ignored while stepping, too
    watched = [s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not signal.SIG_IGN]
    old = {s: signal.signal(s, note) for s in watched}
    try:
        yield check
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    check()
