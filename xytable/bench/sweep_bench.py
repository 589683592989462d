"""Sweeps in ``xytable bench``: 64 runs of 4 s serially, on the local backend, and on Ray after its start-up."""

from __future__ import annotations

import statistics
import time
from typing import Any

from xytable.batch import default_workers
from xytable.sim.scenario import Scenario
from xytable.sweep import runner

SWEEP_TARGET = 1.8  # local backend against serial, on 2 cores
RAY_TARGET = 0.7  # Ray's throughput after start-up against the local backend's


def _points(runs: int, duration_s: float) -> list[runner.Point]:
    feeds = [0.05 + 0.3 * i / (runs // 2) for i in range(runs // 2)]
    points = []
    for i in range(runs):
        spec = Scenario.from_names(
            "circle",
            compensator=("none", "nn")[i % 2],
            duration_s=duration_s,
            frequency_hz=feeds[i // 2] / (2 * 3.141592653589793 * 0.1),
        )
        points.append(runner.Point(i, {}, f"bench{i}", spec))
    return points


def _time(stream: Any) -> float:
    t0 = time.perf_counter()
    rows = [row for _, row in stream]
    elapsed = time.perf_counter() - t0
    if any(r["status"] != "ok" for r in rows):
        raise RuntimeError("a benchmark run failed")
    return elapsed


def sweep_bench(*, runs: int = 64, duration_s: float = 4.0, ray: bool = True, rounds: int = 3) -> dict[str, Any]:
    points = _points(runs, duration_s)
    workers = default_workers()
    t0 = time.perf_counter()
    _time(runner._local(points[:workers], workers))  # start-up: load the engine, fork the workers
    startup = time.perf_counter() - t0
    serials, locals_ = [], []
    for _ in range(rounds):  # interleaved, medians: the machine's noise moves both alike
        serials.append(_time(runner._local(points, 1)))
        locals_.append(_time(runner._local(points, workers)))
    serial, local = statistics.median(serials), statistics.median(locals_)
    out: dict[str, Any] = {
        "runs": runs,
        "duration_s": duration_s,
        "workers": workers,
        "rounds": rounds,
        "serial_s": serial,
        "local_s": local,
        "local_speedup": serial / local,
        "local_target": SWEEP_TARGET,
        "local_startup_s": startup,
    }
    if ray:
        try:
            import ray as ray_module
        except ImportError:
            return out
        t0 = time.perf_counter()
        runner.ray_start(workers, None)
        _time(runner._ray(points[:workers], workers, None))  # each worker imports xytable and loads the engine
        startup = time.perf_counter() - t0
        ray_s = statistics.median(_time(runner._ray(points, workers, None)) for _ in range(rounds))
        ray_module.shutdown()
        out |= {
            "ray_startup_s": startup,
            "ray_s": ray_s,
            "ray_throughput_vs_local": local / ray_s,
            "ray_target": RAY_TARGET,
        }
    return out


def format_sweep(s: dict[str, Any]) -> str:
    line = (
        f"sweep: {s['runs']} runs of {s['duration_s']:g} s, {s['workers']} workers: {s['serial_s']:.2f} s "
        f"serial, {s['local_s']:.2f} s local after a {s['local_startup_s']:.2f} s start-up, "
        f"x{s['local_speedup']:.2f} "
        f"(target >= {s['local_target']})"
    )
    if "ray_s" in s:
        line += (
            f"; Ray {s['ray_s']:.2f} s after a {s['ray_startup_s']:.1f} s start-up, "
            f"{s['ray_throughput_vs_local']:.2f} of the local throughput "
            f"(target >= {s['ray_target']})"
        )
    return line
