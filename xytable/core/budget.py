"""The bounds of a command's work, checked before it allocates anything or starts a process.

Each command counts what it will do (runs, samples, frames, workers, rounds)
and refuses, naming the number and its bound, what is past a limit.  The
limits come from this machine (its cores and memory) or are documented
numbers that a user who means more can raise (``--max-runs``).
"""

from __future__ import annotations

import math
import os

from xytable.core.validate import InputError

WORKERS_PER_CORE = 4  # parallel workers beyond this many per core only contend for the cores (and each holds memory)
MAX_RUNS = 10_000  # runs of one command: beyond this a set of runs is a typo, or meant (--max-runs)
MEMORY_FRACTION = 0.5  # what one command may plan to hold, of the machine's memory
MAX_ROUNDS = 100  # xytable bench: the median of more rounds than this tells nothing new


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def max_workers() -> int:
    return WORKERS_PER_CORE * cores()


def check_workers(workers: int, *, option: str = "--workers") -> int:
    """Refuse more parallel workers (processes or threads) than :data:`WORKERS_PER_CORE` per core."""
    if workers > max_workers():
        raise InputError(
            f"{option} {workers} is more than {max_workers()} ({WORKERS_PER_CORE} per core of this machine's "
            f"{cores()}): more only contend for the cores, and each holds its own memory"
        )
    return workers


def memory_bytes() -> int:
    """The machine's physical memory."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not a POSIX system: assume 8 GiB
        return 8 * 2**30


def check_runs(runs: int, *, what: str, max_runs: int | None = None, option: str = "--max-runs") -> int:
    """Refuse a set of more than ``max_runs`` runs (default :data:`MAX_RUNS`), saying what it is and how to
    ask for it."""
    limit = MAX_RUNS if max_runs is None else max_runs
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        raise InputError(f"{option} must be a positive whole number of runs, got {max_runs!r}")
    if runs > limit:
        raise InputError(
            f"{what} is {runs:,} runs, more than the limit of {limit:,}; give {option} {runs} if it is meant"
        )
    return runs


def check_memory(planned_bytes: float, *, what: str, advice: str) -> None:
    """Refuse a plan to hold more than :data:`MEMORY_FRACTION` of the machine's memory at once."""
    limit = MEMORY_FRACTION * memory_bytes()
    if planned_bytes > limit:
        gib = planned_bytes / 2**30 if planned_bytes < 1e300 else math.inf  # an integer past a float's range
        raise InputError(
            f"{what} would hold about {gib:.3g} GiB at once, more than {limit / 2**30:.3g} GiB "
            f"({MEMORY_FRACTION:.0%} of this machine's {memory_bytes() / 2**30:.3g} GiB): {advice}"
        )
