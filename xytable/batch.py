"""Many independent runs at once, over all cores.

MuJoCo's callbacks are process-global.  The compiled engine is built for
that: one callback serves every MjData, each run keeps its state in its own
context, and neither it nor ``mj_step`` holds the GIL, so runs go to threads
(the compiled twin, ``plant="analytic"``, releases the GIL too)
and their traces need no copying back.  The Python engine holds the GIL on
every step and allows one run per process, so its runs go to worker
processes (forked where the platform allows, so they start with the
parent's modules loaded).  Either way each run is the same
:func:`xytable.sim.run.run` call it would be serially, so batch results equal
serial ones.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

from xytable.control.nn_weights import NNWeights
from xytable.core.progress import bar, track
from xytable.engine import compiled
from xytable.engine.context import EngineUnavailable
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim.run import PerAxis, RunResult, run


@dataclass(frozen=True)
class RunSpec:
    """One run of a batch: the arguments of :func:`xytable.sim.run.run`."""

    path: Any = "circle"  # a name or a path object
    compensator: PerAxis = "none"
    friction: PerAxis = "karnopp"
    duration_s: float | None = None
    params: Params | None = None
    weights: NNWeights | None = None
    metrics: bool = True
    engine: str = "auto"
    plant: str = "mujoco"
    path_params: dict[str, Any] = field(default_factory=dict)  # radius_m, frequency_hz, amplitude_m, ...
    variation: Variation | None = None
    max_samples: int | None = None
    nominal_friction: Any = None  # FrictionParams or a pair: what feedforward and model believe

    def run(self) -> RunResult:
        return run(
            self.path,
            compensator=self.compensator,
            friction=self.friction,
            plant=self.plant,
            duration_s=self.duration_s,
            params=self.params,
            weights=self.weights,
            metrics=self.metrics,
            engine=self.engine,
            variation=self.variation,
            max_samples=self.max_samples,
            nominal_friction=self.nominal_friction,
            **self.path_params,
        )


def _run_spec(indexed: tuple[int, RunSpec]) -> RunResult:
    i, spec = indexed
    try:
        return spec.run()
    except Exception as exc:
        exc.add_note(f"in batch run {i}: {spec.path}/{spec.compensator}")
        raise


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def run_batch(specs: Sequence[RunSpec], *, workers: int | None = None) -> list[RunResult]:
    """Run ``specs`` on ``workers`` threads or processes (default: one per core); results in the order given.

    ``workers=1`` runs them here, one after the other.  The first failing run
    raises its own exception, with a note naming the run.
    """
    specs = list(specs)
    n = default_workers() if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    n = min(n, len(specs)) or 1
    if n == 1:
        return [_run_spec(item) for item in track(enumerate(specs), total=len(specs), desc="runs", unit="run")]
    pool: Executor
    if all(s.engine != "python" for s in specs) and compiled_engine_runs():
        pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="xytable-batch")
    else:
        methods = multiprocessing.get_all_start_methods()
        context: Any = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        pool = ProcessPoolExecutor(max_workers=n, mp_context=context)
    with pool, bar(total=len(specs), desc="runs", unit="run") as progress:
        futures = [pool.submit(_run_spec, item) for item in enumerate(specs)]
        for _ in as_completed(futures):
            progress.update(1)
        return [f.result() for f in futures]  # in the order given; the first failing run in that order raises


def compiled_engine_runs() -> bool:
    try:
        compiled.compiled()
    except EngineUnavailable:
        return False
    return True
