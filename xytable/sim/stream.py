"""Streamed records: a long run's reference and trace live in ``.npy`` files on disk, so memory stays bounded.

The engines write the record through a pointer (:mod:`xytable.engine.context`),
so a record that is a shared memory map of a file needs no engine of its own:
the step writes the same floats to the same rows, and the trace is the
in-memory run's bit for bit.  What bounds memory is that the pages behind the
rows already written are handed back (flushed, then ``MADV_DONTNEED``) every
:data:`RELEASE_SAMPLES`, and that the reference is sampled into its file a
chunk at a time.  Reading the files afterwards (``numpy.load(...,
mmap_mode="r")``) pages in only what is read.
"""

from __future__ import annotations

import json
import mmap
import os
import resource
import shutil
from collections.abc import Callable
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from xytable.core.provenance import stamped
from xytable.core.validate import InputError
from xytable.engine.layout import IN_WIDTH, ROW_FIELDS, ROW_WIDTH
from xytable.engine.trace import UNITS
from xytable.paths import Path

CHUNK_SAMPLES = 1 << 18  # the reference is sampled 262144 samples (65.5 s) at a time
RELEASE_SAMPLES = 1 << 16  # pages behind the written rows are released every 65536 samples (16 s)
MAX_STREAM_SAMPLES = 345_600_000  # 24 h at 250 us: about 69 GB of files
WINDOW_S = 60.0  # a streamed run's path metrics and figures cover its last whole periods within this
BYTES_PER_SAMPLE = 8 * (IN_WIDTH + ROW_WIDTH)  # on disk: the reference and the record, 216 bytes
FILES = ("reference.npy", "record.npy", "columns.json")  # what a streamed run writes into its directory


def columns() -> dict[str, list[str]]:
    """The unit-suffixed name of every column of the two files, as :meth:`Trace.columns` names them."""
    record = ["t_s", *(f"{axis}_{f}{UNITS[f]}" for f in ROW_FIELDS for axis in "xy")]
    reference = [f"{axis}_{f}{UNITS[f]}" for f in ("ref", "ref_vel", "ref_acc") for axis in "xy"]
    assert len(record) == ROW_WIDTH and len(reference) == IN_WIDTH
    return {"record.npy": record, "reference.npy": reference}


def check_address_space(n: int, need: int) -> None:
    """Refuse a streamed run whose maps would not fit in this process's address-space limit (``ulimit -v``):
    the files are mapped whole, so each sample costs its bytes of address space though few are resident."""
    limit, _ = resource.getrlimit(resource.RLIMIT_AS)
    if limit == resource.RLIM_INFINITY:
        return
    try:
        with open("/proc/self/statm") as f:  # the address space already in use, in pages
            used = int(f.read().split()[0]) * mmap.PAGESIZE
    except OSError:  # not Linux: the maps alone
        used = 0
    if used + need > limit:
        raise InputError(
            f"a streamed run of {n:,} samples maps {need / 1e9:.3g} GB of files, and this process's address "
            f"space is limited to {limit / 1e9:.3g} GB (ulimit -v), {used / 1e9:.3g} GB of it in use: "
            "shorten the run or raise the limit"
        )


class DiskArray:
    """A float64 (n, width) array that is a shared memory map of a ``.npy`` file; ``np.load`` reads it back."""

    def __init__(self, file: FsPath, shape: tuple[int, int]) -> None:
        with open(file, "wb") as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": shape})
            self.offset = f.tell()  # a multiple of 64: the rows are aligned
            f.truncate(self.offset + 8 * shape[0] * shape[1])  # sparse until written
        self.file = file
        self._fd = os.open(file, os.O_RDWR)
        self._map = mmap.mmap(self._fd, 0, mmap.MAP_SHARED, mmap.PROT_READ | mmap.PROT_WRITE)
        self.array = np.ndarray(shape, dtype="<f8", buffer=self._map, offset=self.offset)
        self._row_bytes = 8 * shape[1]
        self._released = 0  # bytes of the map handed back so far

    def release(self, rows: int) -> None:
        """Write back and drop from memory the pages wholly behind the first ``rows`` rows."""
        rows = min(rows, self.array.shape[0])
        whole = (self.offset + rows * self._row_bytes) // mmap.PAGESIZE * mmap.PAGESIZE
        end = len(self._map) if rows == self.array.shape[0] else whole
        if end > self._released:
            self._map.flush(self._released, end - self._released)
            self._map.madvise(mmap.MADV_DONTNEED, self._released, end - self._released)
            self._released = end

    def restart(self) -> None:
        self._released = 0

    def release_all(self) -> None:
        self._released = 0
        self.release(self.array.shape[0])

    def close(self) -> None:
        """Flush; the array stays readable through the map until it is garbage."""
        self._map.flush()
        os.close(self._fd)


class DiskRecord:
    """A run's ``reference.npy`` (n, IN_WIDTH) and ``record.npy`` (n, ROW_WIDTH) in ``directory``."""

    def __init__(self, directory: FsPath | str, n: int, *, stamp: dict[str, Any] | None = None) -> None:
        self.directory = FsPath(directory)
        need = n * BYTES_PER_SAMPLE
        taken = [f for f in FILES if (self.directory / f).exists()]
        if taken:
            raise InputError(f"record_to {self.directory} already holds {taken[0]}: give a new directory")
        check_address_space(n, need)
        self._made = not self.directory.exists()
        self.directory.mkdir(parents=True, exist_ok=True)
        free = shutil.disk_usage(self.directory).free
        if need > 0.9 * free:
            raise InputError(
                f"a streamed run of {n} samples needs {need / 1e9:.3g} GB in {self.directory}, which has "
                f"{free / 1e9:.3g} GB free"
            )
        self.reference = DiskArray(self.directory / "reference.npy", (n, IN_WIDTH))
        self.record = DiskArray(self.directory / "record.npy", (n, ROW_WIDTH))
        doc = stamped(columns(), stamp)  # the names, and what wrote them
        (self.directory / "columns.json").write_text(json.dumps(doc, indent=2) + "\n")

    def sample(self, path: Path, sample_s: float, check: Callable[[Path, np.ndarray], None]) -> np.ndarray:
        """Fill the reference a chunk at a time (each chunk ``check``-ed), releasing it as it goes."""
        out = self.reference.array
        for start in range(0, len(out), CHUNK_SAMPLES):
            stop = min(start + CHUNK_SAMPLES, len(out))
            # the same floats as sampling all at once: the samplers are elementwise in t = k dt
            chunk = np.concatenate(path.reference(np.arange(start, stop) * sample_s), axis=1)
            check(path, chunk)
            out[start:stop] = chunk
            self.reference.release(stop)
        self.reference.restart()  # the step reads it again from the first row
        return out

    def between(self, samples_per_step: float, user: Callable[[Any, Any], None] | None) -> Callable[[Any, Any], None]:
        """A ``between(model, data)`` hook that releases what the run has written, then calls ``user``."""
        last = [0]

        def hook(m: Any, d: Any) -> None:
            rows = int(d.time / m.opt.timestep * samples_per_step + 0.5)
            if rows - last[0] >= RELEASE_SAMPLES:
                self.release(rows - 1)  # the row being written stays
                last[0] = rows
            if user is not None:
                user(m, d)

        return hook

    def release(self, rows: int) -> None:
        for part in (self.reference, self.record):
            part.release(rows)

    def rewind(self) -> None:
        """Release again from the first row: for a pass that reads the files after the run."""
        for part in (self.reference, self.record):
            part.restart()

    def close(self) -> None:
        for part in (self.reference, self.record):
            part.release_all()
            part.close()

    def remove(self) -> None:
        """A failed run's files: nothing half-written is left."""
        for part in (self.reference, self.record):
            part.file.unlink(missing_ok=True)
        (self.directory / "columns.json").unlink(missing_ok=True)
        if self._made:
            self.directory.rmdir()


def chunked_tracking(t: np.ndarray, ref: np.ndarray, pos: np.ndarray, done: Callable[[int], None]) -> dict[str, Any]:
    """:func:`~xytable.analysis.metrics.tracking_metrics` over the whole run, a chunk at a time.

    The same figures to rounding (the mean is a sum of chunk sums); ``done(rows)`` is told each chunk's end.
    """
    sq, peak = np.zeros(3), np.zeros(3)
    for start in range(0, len(t), CHUNK_SAMPLES):
        stop = min(start + CHUNK_SAMPLES, len(t))
        err = ref[start:stop] - pos[start:stop]
        norm2 = err[:, 0] ** 2 + err[:, 1] ** 2
        sq += [np.sum(err[:, 0] ** 2), np.sum(err[:, 1] ** 2), np.sum(norm2)]
        peak = np.maximum(peak, [np.max(np.abs(err[:, 0])), np.max(np.abs(err[:, 1])), np.sqrt(np.max(norm2))])
        done(stop)
    rms = np.sqrt(sq / len(t))
    return {
        "rms_tracking_error_m": float(rms[2]),
        "max_tracking_error_m": float(peak[2]),
        "axes": {
            axis: {"rms_tracking_error_m": float(rms[i]), "max_tracking_error_m": float(peak[i])}
            for i, axis in enumerate("xy")
        },
    }


def window_start(n: int, sample_s: float, path: Path, run_in: float) -> int:
    """The first sample of the last whole periods after the ``run_in`` (s) that fit in :data:`WINDOW_S`."""
    period = path.period_s
    whole = max(1, int(WINDOW_S // period)) if period <= WINDOW_S else 0
    if whole == 0:  # a period longer than the window: the window is the run's last WINDOW_S
        return max(0, n - round(WINDOW_S / sample_s))
    done = int((n * sample_s - run_in) // period)  # whole periods in the run after the run-in
    start_s = run_in + max(0, done - whole) * period
    return max(0, min(n - 1, round(start_s / sample_s)))
