"""What wrote an output: the layout's schema version and the versions its numbers depend on.

Every JSON file xytable writes has a top-level ``schema_version`` and a
``provenance`` object (:func:`stamped`); a Parquet file holds the same two keys
as JSON in its Arrow schema metadata under :data:`PARQUET_KEY`
(:func:`write_parquet`), an NPZ file as the 0-d unicode array :data:`NPZ_KEY`
(:func:`npz_entry`, readable without ``allow_pickle``).  An output of a run or a
scenario also names the scenario's digest, the file it was read from and the
sample time.  Nothing here is a date or a machine's name: the same inputs on the
same installation write the same bytes, so runs compare file to file.
"""

from __future__ import annotations

import functools
import json
import os
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from xytable.core.version import __version__

SCHEMA_VERSION = 1  # the outputs' layout: bumped when a reader of them must change
PARQUET_KEY = b"xytable"
NPZ_KEY = "provenance"
PACKAGES = ("mujoco", "numba", "numpy")  # what a run's numbers depend on besides xytable and Python


def _installed(name: str) -> str | None:
    try:
        return version(name)
    except PackageNotFoundError:  # numba is optional: runs fall back to the Python engine
        return None


@functools.cache
def versions() -> dict[str, str | None]:
    """The versions of xytable, MuJoCo, numba, numpy and Python, from the installed metadata (nothing imported)."""
    return {"xytable": __version__, **{p: _installed(p) for p in PACKAGES}, "python": platform.python_version()}


def provenance(
    *, scenario_digest: str | None = None, scenario_file: str | os.PathLike | None = None, sample_s: float | None = None
) -> dict[str, Any]:
    """The versions, and what is known of the run or scenario an output belongs to: its
    :meth:`~xytable.sim.scenario.Scenario.digest`, the scenario file as it was given, the sample time in s."""
    out: dict[str, Any] = dict(versions())
    known = {
        "scenario_digest": scenario_digest,
        "scenario_file": None if scenario_file is None else str(scenario_file),
        "sample_s": None if sample_s is None else float(sample_s),
    }
    out.update({k: v for k, v in known.items() if v not in (None, "")})
    return out


def stamp(**known: Any) -> dict[str, Any]:
    """``schema_version`` and ``provenance`` (of :func:`provenance`'s keywords): what a Parquet or NPZ file holds."""
    return {"schema_version": SCHEMA_VERSION, "provenance": provenance(**known)}


def stamped(doc: dict[str, Any], stamp_: dict[str, Any] | None = None, **known: Any) -> dict[str, Any]:
    """A JSON document with ``schema_version`` first and ``provenance`` last: ``stamp_``'s, or of ``known``."""
    s = stamp_ or stamp(**known)
    return {"schema_version": s["schema_version"], **doc, "provenance": s["provenance"]}


def stamp_text(stamp_: dict[str, Any]) -> str:
    return json.dumps(stamp_, sort_keys=True)


def npz_entry(stamp_: dict[str, Any]) -> np.ndarray:
    """The NPZ array of a stamp: 0-d unicode, so ``np.load`` reads it without ``allow_pickle``."""
    return np.array(stamp_text(stamp_))


def write_parquet(frame: Any, path: Path | str, stamp_: dict[str, Any]) -> None:
    """``frame`` as Parquet with the stamp in its schema metadata (pandas' ``to_parquet`` keeps only its own)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    meta = {**(table.schema.metadata or {}), PARQUET_KEY: stamp_text(stamp_).encode()}
    pq.write_table(table.replace_schema_metadata(meta), path)


def read_stamp(path: Path | str) -> dict[str, Any] | None:
    """The stamp of a file xytable wrote (JSON, Parquet or NPZ), None if it has none (written before there was one)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        raw = (pq.read_schema(path).metadata or {}).get(PARQUET_KEY)
        return None if raw is None else json.loads(raw)
    if path.suffix == ".npz":
        with np.load(path) as data:
            return json.loads(str(data[NPZ_KEY])) if NPZ_KEY in data.files else None
    doc = json.loads(path.read_text())
    if not isinstance(doc, dict) or "schema_version" not in doc:
        return None
    return {"schema_version": doc["schema_version"], "provenance": doc.get("provenance")}
