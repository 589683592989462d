"""Run a sweep's points, each at most once: a cache entry per point, written atomically, under its content hash.

A point's key is the SHA-256 of its complete scenario (canonical JSON) and
of its network's digest, so a restarted sweep reruns exactly the points
without an entry, and a half-written entry is never read (each is written to
a temporary file and renamed).  A run that fails is a row with its error,
cached like any other: it never stops the sweep.

Backends: ``local`` runs the points on this machine's cores (threads for the
compiled engine, which releases the GIL; worker processes for the Python
engine), ``ray`` as Ray tasks, on a Ray started for the sweep or on a cluster
(``address``).  Each point is the same :func:`xytable.sim.run.run` call
either way, so the tables are equal value for value.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import multiprocessing
import socket
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from xytable.batch import (
    Ensemble,
    default_workers,
    repeat_specs,
    scalar_metrics,
    variants,
)
from xytable.core.atomic import write_text
from xytable.core.extras import require
from xytable.core.progress import bar
from xytable.core.provenance import stamped
from xytable.core.validate import InputError
from xytable.sim.scenario import Scenario

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class Point:
    """One run of a sweep: its place, its swept values, its content hash, and the run (None: it cannot be
    built, and ``error`` says why)."""

    index: int
    values: dict[str, Any]
    key: str
    spec: Scenario | None
    error: str | None = None
    scenario: dict[str, Any] | None = None  # the complete scenario, recorded with the run's cache entry


def content_key(scenario: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(scenario, sort_keys=True, default=str).encode()).hexdigest()[:24]


def row_of(spec: Scenario, repeats: int | None = None, seed: int | None = None) -> dict[str, Any]:
    """The run's scalar metrics (unit-suffixed names), or its error.  With ``repeats``, each metric is the
    mean over the seeded repeats, with ``<metric>_std``, ``_lo`` and ``_hi`` (its 95% interval) beside it."""
    from xytable.sim.run import run  # the engines: with the first point, not with the parser

    try:
        results = [run(s) for s in repeat_specs(spec, repeats, seed)]
    except Exception as exc:  # a failing run is a row, not the end of the sweep
        return {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
    result = results[0]
    notes = [str(v) for k, v in result.metrics.items() if k.endswith("_note")]
    row: dict[str, Any] = {"status": "ok", "error": "", "engine": result.engine, "notes": "; ".join(notes)}
    if len(results) == 1:
        return row | scalar_metrics(result.metrics)
    repeats, seed = len(results), spec.seed if seed is None else seed
    row["repeats"] = repeats
    for name, s in Ensemble(results, variants(repeats, seed), seed).summary().items():
        row |= {name: s["mean"], f"{name}_std": s["std"], f"{name}_lo": s["lo"], f"{name}_hi": s["hi"]}
    return row


def _write_entry(path: Path, entry: dict[str, Any]) -> None:
    write_text(path, json.dumps(entry, sort_keys=True))  # a reader sees the whole entry or none


def cached(cache_dir: Path, key: str) -> dict[str, Any] | None:
    path = cache_dir / f"{key}.json"
    try:
        return json.loads(path.read_text())["row"]
    except (OSError, ValueError, KeyError):
        return None  # missing (or unreadable): run it


def run_points(
    points: Sequence[Point],
    *,
    cache_dir: Path,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
) -> tuple[list[dict[str, Any]], dict[str, int]]:
    """Every point's row, in order, running only those without a cache entry; and counts of what ran."""
    if backend not in BACKENDS:
        raise InputError(f"unknown backend {backend!r}: choose one of {', '.join(BACKENDS)}")
    cache_dir.mkdir(parents=True, exist_ok=True)
    rows: dict[int, dict[str, Any]] = {}
    todo = []
    hits = 0
    for p in points:
        hit = cached(cache_dir, p.key) if p.spec is not None else None
        if p.spec is None:  # refused by the run's own checks: a row with the reason, nothing to cache
            rows[p.index] = {"status": "error", "error": p.error}
        elif hit is not None:
            rows[p.index], hits = hit, hits + 1
        else:
            todo.append(p)
    counts = {"points": len(points), "cached": hits, "ran": 0, "failed": 0}
    stream = _ray(todo, workers, address) if backend == "ray" else _local(todo, workers)
    with bar(total=len(todo), desc="sweep", unit="run") as progress:
        for point, row in stream:
            sample_s = None if point.spec is None else point.spec.params.controller.sample_s
            entry = {"row": row, "values": point.values, "scenario": point.scenario}
            _write_entry(cache_dir / f"{point.key}.json", stamped(entry, scenario_digest=point.key, sample_s=sample_s))
            rows[point.index] = row
            counts["ran"] += 1
            counts["failed"] += row["status"] != "ok"
            progress.set_postfix(failed=counts["failed"], refresh=False)
            progress.update(1)
    counts["failed_total"] = sum(r["status"] != "ok" for r in rows.values())
    return [rows[p.index] for p in points], counts


def _local(todo: Sequence[Point], workers: int | None) -> Iterator[tuple[Point, dict[str, Any]]]:
    n = min(workers or default_workers(), max(1, len(todo)))
    if n == 1:
        for p in todo:
            yield p, row_of(p.spec)  # type: ignore[arg-type]
        return
    import xytable.sim.run  # noqa: F401  (before a pool forks, so that workers inherit it)
    from xytable.engine.engines import runs_on_threads

    if runs_on_threads([p.spec.engine for p in todo]):  # type: ignore[union-attr]
        # The compiled engine releases the GIL: threads share this process's engine and reference cache.
        with ThreadPoolExecutor(max_workers=n, thread_name_prefix="xytable-sweep") as pool:
            yield from _completed(pool, todo)
        return
    yield from _completed(worker_pool(n), todo)  # the Python engine holds the GIL: worker processes


def _completed(pool: Executor, todo: Sequence[Point]) -> Iterator[tuple[Point, dict[str, Any]]]:
    futures = {pool.submit(row_of, p.spec): p for p in todo}  # type: ignore[arg-type]
    for f in as_completed(futures):
        yield futures[f], f.result()


_pools: dict[int, Executor] = {}


def worker_pool(n: int) -> Executor:
    """The process's pool of ``n`` worker processes, started once and kept (forked where the platform
    allows, so they start with this process's modules loaded)."""
    if n not in _pools:
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        _pools[n] = ProcessPoolExecutor(max_workers=n, mp_context=context)
        atexit.register(_pools[n].shutdown)
    return _pools[n]


RAY_CONNECT_TIMEOUT_S = 10.0  # Ray itself retries an unreachable address for minutes, saying nothing


def check_ray_address(address: str) -> None:
    """Refuse a cluster address that is malformed or that no server answers within
    :data:`RAY_CONNECT_TIMEOUT_S`, before Ray is asked to connect.  ``auto`` is left to Ray."""
    if address == "auto":
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InputError(f"--address {address!r}: give HOST:PORT (or ray://HOST:PORT, or auto)")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else exc.strerror or type(exc).__name__
        raise InputError(
            f"--address {address}: cannot reach {host}:{port} within {RAY_CONNECT_TIMEOUT_S:g} s ({why})"
        ) from None


def ray_start(workers: int | None, address: str | None) -> float:
    """Connect to Ray (a cluster at ``address``, else a local one for this process); returns the seconds."""
    ray = require("ray", "ray", "--backend ray")

    t0 = time.perf_counter()
    if not ray.is_initialized():
        if address:
            check_ray_address(address)
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=workers or default_workers(), include_dashboard=False, log_to_driver=False)
        except ConnectionError as exc:
            raise InputError(f"--address {address}: {exc}") from None
    return time.perf_counter() - t0


def _ray(todo: Sequence[Point], workers: int | None, address: str | None) -> Iterator[tuple[Point, dict[str, Any]]]:
    if not todo:
        return
    ray = require("ray", "ray", "--backend ray")
    ray_start(workers, address)
    task = ray.remote(num_cpus=1)(row_of)
    refs = {task.remote(p.spec): p for p in todo}
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        yield refs[done[0]], ray.get(done[0])
