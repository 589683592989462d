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
import os
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType

Handler = Callable[[int, FrameType | None], object] | int | None  # what signal.signal() takes and returns


class Terminated(BaseException):
    """SIGTERM, raised as an exception (like KeyboardInterrupt for SIGINT) so that cleanup code runs."""


def raise_for(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(f"terminated by signal {signum}")


def _raise_terminated(signum: int, _frame: object) -> None:
    raise_for(signum)


_written: list[str] = []  # the command's outputs in place: from the first, the command has succeeded
_late: list[int] = []  # signals that arrived after it
_before: dict[signal.Signals, Handler] = {}  # the handlers before the first output was in place
_command: list[bool] = []  # set while the command line runs a command: it alone ends at the output


def _note_late(signum: int, _frame: object) -> None:
    _late.append(signum)


@contextlib.contextmanager
def committing(path: object) -> Iterator[None]:
    """Around the rename that puts a command's output (``path``) in place.  A signal during the rename waits
    for it; once it is done the command has succeeded, so later SIGINT and SIGTERM are only noted
    (:func:`late`), and the command ends as it would have.  If the rename fails, a noted signal is raised."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    watched = [s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not signal.SIG_IGN]
    old = {s: signal.signal(s, _note_late) for s in watched}
    try:
        yield
    except BaseException:
        for s, handler in old.items():
            signal.signal(s, handler)
        if _late and not _written:
            raise_for(_late[0])
        raise
    if not _command:  # a library caller: its handlers back, and a signal in the rename raised now
        for s, handler in old.items():
            signal.signal(s, handler)
        if _late:
            raise_for(_late.pop(0))
        return
    if not _written:
        _before.update(old)
    _written.append(str(path))  # the handlers stay as they are: what is left is to say so and exit


def late() -> tuple[list[str], list[int]]:
    """The outputs in place, and the signals that arrived once they were."""
    return list(_written), list(_late)


@contextlib.contextmanager
def command() -> Iterator[None]:
    """While the command line runs one command: once its output is in place the command has succeeded, and a
    later signal is only noted (:func:`committing`); at the end, the handlers of before it (:func:`finish`)."""
    _command.append(True)
    try:
        yield
    finally:
        _command.clear()
        finish()


def finish() -> None:
    """The command has ended: the handlers of before its first output, and nothing noted."""
    for s, handler in _before.items():
        signal.signal(s, handler)
    _before.clear()
    _written.clear()
    _late.clear()


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _prctl() -> Callable[..., int] | None:
    try:
        import ctypes

        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not Linux
        return None


PRCTL = _prctl()  # looked up here, in the parent: a child between fork and exec only calls it


def die_with_parent(parent_pid: int) -> None:
    """In a child process (a render worker, ffmpeg before its exec): be killed when the parent dies, even by
    SIGKILL, as the OOM killer sends, which no handler of the parent's can pass on.  Linux only; elsewhere
    the child ends when its pipe from the parent closes."""
    if PRCTL is None:
        return
    PRCTL(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before the request was made
        os._exit(1)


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
