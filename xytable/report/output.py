"""All-or-nothing output directories: nothing half-written on bad input or a failed run, and nothing merged.

A command's outputs are written into a staging directory beside ``--out`` and
put in place by renames once they are all written.  An ``--out`` that already
holds something is refused up front, unless it is to be replaced: then the old
directory is renamed aside, the new one renamed in, and only then the old one
removed, so at no moment is there a mix of the two runs' files.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from xytable.core import interrupts
from xytable.core.validate import InputError
from xytable.core.version import __version__

MARKER = ".xytable"  # in every output directory: what --force may replace


class OutputExistsError(InputError):
    """An output directory that holds an earlier run's files, and was not to be replaced."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# What staging adds to the output's own name: a directory is staged as ".NAME.xytable-XXXXXXXX" (18 bytes
# more), a file as ".STEM.PID-THREAD.tmp.SUFFIX" (at most 32 more: a 7-digit pid and a 20-digit thread id).
STAGED_DIR_EXTRA = 18
STAGED_FILE_EXTRA = 32


def _check_name_lengths(out: Path, option: str, *, extra: int) -> None:
    """Before any stat of ``out``, which would raise on a component too long for the filesystem; the last
    component must leave room for what staging adds (``extra`` bytes)."""
    most = os.pathconf("/", "PC_NAME_MAX")
    for part in out.parts:
        n = len(part.encode())
        if n > most:
            raise InputError(f"{option} {out}: the name {part[:20]}... is {n} bytes, more than the filesystem's {most}")
    n = len(out.name.encode())
    if n + extra > most:
        raise InputError(
            f"{option} {out}: the name {out.name[:20]}... is {n} bytes; xytable writes it under a staging name "
            f"{extra} bytes longer, past the filesystem's {most}: give a name of at most {most - extra} bytes"
        )


def _check_writable(parent: Path, out: Path, option: str) -> None:
    """Make and remove a directory in ``parent``: the one test that read-only mounts and /proc cannot fool."""
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{option} {out}: cannot create or write in {parent}")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".xytable-probe-", dir=parent))
    except OSError as exc:
        raise InputError(f"{option} {out}: cannot create or write in {parent} ({exc.strerror})") from None


def _nearest_existing(path: Path) -> Path:
    return next((p for p in path.absolute().parents if p.exists()), Path("/"))


def check_output_dir(out: Path | str, *, replace: bool = False, option: str = "--out", contents: bool = True) -> Path:
    """Refuse, before any work, an output directory that cannot be written, or (``contents``) holds files,
    unless ``replace`` and xytable wrote them."""
    out = Path(out)
    _check_name_lengths(out, option, extra=STAGED_DIR_EXTRA)
    if str(out).strip() in ("", "."):
        raise InputError(f"{option} {str(out)!r} would write into the current directory: give a directory")
    if out.is_symlink() and not out.exists():
        raise InputError(f"{option} {out} is a dangling symbolic link (its target does not exist, or it loops)")
    if out.exists() and not out.is_dir():
        raise InputError(f"{option} {out} exists and is not a directory")
    _check_writable(out if out.is_dir() else _nearest_existing(out), out, option)
    if contents and out.is_dir() and any(out.iterdir()):
        n = sum(1 for _ in out.iterdir())
        if not replace:
            raise OutputExistsError(
                f"{option} {out} already holds {n} entr{'y' if n == 1 else 'ies'} from an earlier run: give "
                "--force to replace it as a whole, or another directory"
            )
        _check_replaceable(out, option)
    return out


def _check_replaceable(out: Path, option: str) -> None:
    """--force replaces only what xytable wrote: never a directory of the user's, nor one holding the cwd."""
    here = Path.cwd().resolve()
    if out.resolve() in (here, *here.parents, Path.home().resolve()):
        raise OutputExistsError(f"{option} {out} holds the current or home directory: it is never replaced")
    if not (out / MARKER).is_file():
        raise OutputExistsError(
            f"{option} {out} was not written by xytable (it has no {MARKER} file), so --force does not replace it: "
            "remove it yourself, or give another directory"
        )


@contextlib.contextmanager
def staged_output(out_dir: Path | str, *, replace: bool = False) -> Iterator[Path]:
    """Yield an empty staging directory; if the block succeeds, it becomes ``out_dir``.

    ``out_dir`` must not exist, or be empty, unless ``replace``: then the old
    directory is replaced as a whole.  On an exception nothing reaches ``out_dir``.
    """
    out = check_output_dir(out_dir, replace=replace).absolute()
    if out.is_symlink():  # a link to a directory: the directory it names is the output, the link stays
        out = out.resolve()
    anchor = out.parent if out.parent.exists() else _nearest_existing(out)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.xytable-", dir=anchor))  # same filesystem: renames
    try:
        (staging / MARKER).write_text(f"written by xytable {__version__}\npid {os.getpid()}\n")
        yield staging
        os.chmod(staging, 0o777 & ~_umask())  # as mkdir would have made it
        out.parent.mkdir(parents=True, exist_ok=True)
        with interrupts.committing(out):  # once in place, a signal no longer undoes the command
            _swap_in(staging, out, replace=replace)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def remove_stale_staging(out: Path) -> list[Path]:
    """Remove the staging directories that a command killed outright (SIGKILL, a power cut) left beside
    ``out``: those whose writing process is gone.  Returns what was removed."""
    out = Path(out).absolute()
    removed = []
    for staging in out.parent.glob(f".{glob.escape(out.name)}.xytable-*"):
        try:
            pid = int((staging / MARKER).read_text().split("pid ")[1].split()[0])
        except (OSError, IndexError, ValueError):
            continue  # not one of ours, or one being made this moment
        if not _alive(pid):
            shutil.rmtree(staging, ignore_errors=True)
            removed.append(staging)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _swap_in(staging: Path, out: Path, *, replace: bool) -> None:
    if out.is_dir() and not any(out.iterdir()):
        out.rmdir()
    if not out.exists():
        if staging.parent != out.parent:  # staged in an ancestor: move beside out first, then rename
            staging = Path(shutil.move(staging, out.parent / staging.name))
        os.rename(staging, out)
        return
    if not replace:  # someone wrote there while we ran
        raise OutputExistsError(f"{out} was written by something else during the run: nothing replaced")
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
    os.rename(out, old / out.name)
    try:
        os.rename(staging, out)
    except OSError:
        os.rename(old / out.name, out)  # the earlier run stays as it was
        old.rmdir()
        raise
    shutil.rmtree(old, ignore_errors=True)


def check_output_file(out: Path | str, *, replace: bool = False, option: str = "--out") -> Path:
    """Refuse, before any work, an output file that cannot be written, or exists (unless ``replace``)."""
    out = Path(out)
    _check_name_lengths(out, option, extra=STAGED_FILE_EXTRA)
    if not out.name or out.is_dir():
        raise InputError(f"{option} {str(out)!r} must be a file name, not a directory")
    if out.is_symlink() and not out.exists():
        raise InputError(f"{option} {out} is a dangling symbolic link (its target does not exist, or it loops)")
    _check_writable(out.parent if out.parent.exists() else _nearest_existing(out), out, option)
    if out.exists() and not replace:
        raise OutputExistsError(f"{option} {out} already exists: give --force to replace it, or another name")
    return out
