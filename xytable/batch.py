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

import dataclasses
import math
import multiprocessing
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

from xytable.analysis.spread import summary
from xytable.core.budget import check_memory, check_runs, check_workers, cores
from xytable.core.progress import bar, track
from xytable.core.validate import InputError, InputTypeError
from xytable.engine.trace import BYTES_PER_SAMPLE as TRACE_BYTES_PER_SAMPLE
from xytable.sim.ensemble import Variant, offset_params, variants
from xytable.sim.result import RunResult
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_checks import resolved


def variant(s: Scenario, start_phase: float, grid_offset: tuple[float, float]) -> Scenario:
    """The same run started at ``start_phase`` of its path (a path that starts where it is defined to keeps its
    start), with each axis' position grid offset: one repeat.  A scenario that sets its own start phase is
    refused: the ensemble draws it."""
    if s.path.start_phase:
        raise InputError(
            f"start_phase {s.path.start_phase:g} is set, but an ensemble draws the start phase itself: "
            "give one or the other (--start-phase or --repeats)"
        )
    phase = start_phase if s.path.start_anywhere else 0.0
    return dataclasses.replace(
        s, path=dataclasses.replace(s.path, start_phase=phase), repeats=1, params=offset_params(s.params, grid_offset)
    )


def repeat_specs(s: Scenario, repeats: int | None = None, seed: int | None = None) -> list[Scenario]:
    """The scenario's ensemble (``repeats`` and ``seed`` default to its own): one scenario per repeat."""
    draws = variants(s.repeats if repeats is None else repeats, s.seed if seed is None else seed)
    return _varied(s, draws)


def _varied(s: Scenario, draws: Sequence[Variant | None]) -> list[Scenario]:
    return [dataclasses.replace(s, repeats=1) if v is None else variant(s, *v) for v in draws]


def _run_spec(indexed: tuple[int, Scenario]) -> RunResult:
    from xytable.sim.run import run  # imported by run_batch before a pool forks

    i, s = indexed
    try:
        return run(s)
    except Exception as exc:
        exc.add_note(f"in batch run {i}: {s.path.name}/{s.compensator_name}")
        raise


def default_workers() -> int:
    return cores()


def check_kept(runs: int, samples: int, what: str = "") -> None:
    """Refuse ``runs`` whose traces (``samples`` in all) would not fit in memory at once, before any runs."""
    advice = "run fewer or shorter runs, or stream each to disk (record_to=, xytable run --stream)"
    check_memory(
        samples * TRACE_BYTES_PER_SAMPLE,
        what=f"{what or 'the batch'}: {runs:,} runs, {samples:,} samples in all,",
        advice=advice,
    )


def check_batch(specs: Sequence[Scenario], *, workers: int | None = None, max_runs: int | None = None) -> int:
    """The workers a batch of ``specs`` runs on, after its bounds: at most ``max_runs`` runs
    (:data:`~xytable.core.budget.MAX_RUNS` by default), their kept traces within the machine's memory, and
    no more workers than the cores can use.  Raised before anything runs."""
    if isinstance(specs, Scenario) or not isinstance(specs, Sequence):
        what = type(specs).__name__
        raise InputTypeError(
            f"run_batch takes a list of Scenarios, got a {what}"
            + (": give [scenario]" if isinstance(specs, Scenario) else "")
        )
    wrong = [i for i, x in enumerate(specs) if not isinstance(x, Scenario)]
    if wrong:
        raise InputTypeError(f"run_batch takes Scenarios; item {wrong[0]} is a {type(specs[wrong[0]]).__name__}")
    n = default_workers() if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    check_workers(n, option="workers (--workers)")
    check_runs(len(specs), what="the batch", max_runs=max_runs, option="max_runs (--max-runs)")
    check_kept(len(specs), sum(resolved(s)[2] for s in specs))
    return min(n, len(specs)) or 1


def run_batch(specs: Sequence[Scenario], *, workers: int | None = None, max_runs: int | None = None) -> list[RunResult]:
    """Run the scenarios ``specs`` on ``workers`` threads or processes (default: one per core); results in the
    order given.

    ``workers=1`` runs them here, one after the other.  Runs on the compiled engine go to threads (it holds no
    GIL), runs on the Python engine to worker processes; either way each is the :func:`xytable.run` call it
    would be serially, so the results equal serial ones.  The first failing run in the order given raises its
    own exception, with a note naming the run.  The batch's bounds (:func:`check_batch`) are checked before any
    run starts.

    Parameters
    ----------
    specs : sequence of Scenario
        The runs, each of one repeat (an ensemble's repeats: :func:`run_ensemble`).
    workers : int, optional
        Threads or processes to run them on; default one per core, at most the number of runs.
    max_runs : int, optional
        Bound on the number of runs; default :data:`~xytable.core.budget.MAX_RUNS` (10,000).

    Returns
    -------
    list of RunResult
        One per scenario, in the order given.

    Raises
    ------
    InputTypeError
        An item of ``specs`` that is not a Scenario.
    InputError
        ``workers`` not a positive integer or more than the cores can use, more runs than ``max_runs``, their
        traces beyond the machine's memory, or a run that fails (its own error, as :func:`xytable.run` raises
        it).

    Examples
    --------
    >>> import xytable
    >>> from xytable.batch import run_batch
    >>> specs = [xytable.Scenario.from_names("circle", plant="analytic", duration_s=0.2, metrics=False, radius_m=r)
    ...          for r in (0.02, 0.05)]                        # two radii (m)
    >>> results = run_batch(specs, workers=2)
    >>> [r.path.radius_m for r in results], [r.trace.t_s.shape for r in results]
    ([0.02, 0.05], [(800,), (800,)])
    >>> run_batch(["circle"])
    Traceback (most recent call last):
    ...
    xytable.core.validate.InputTypeError: run_batch takes Scenarios; item 0 is a str
    """
    import xytable.sim.run  # noqa: F401  (before a pool forks, so that workers inherit it)
    from xytable.engine.engines import runs_on_threads  # the engines load with the first batch, not with the API

    n = check_batch(specs, workers=workers, max_runs=max_runs)
    specs = list(specs)
    if n == 1:
        return [_run_spec(item) for item in track(enumerate(specs), total=len(specs), desc="runs", unit="run")]
    pool: Executor
    if runs_on_threads([s.engine for s in specs]):
        pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="xytable-batch")
    else:
        methods = multiprocessing.get_all_start_methods()
        context: Any = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        pool = ProcessPoolExecutor(max_workers=n, mp_context=context)
    with pool, bar(total=len(specs), desc="runs", unit="run") as progress:
        futures = [pool.submit(_run_spec, item) for item in enumerate(specs)]
        try:
            for _ in as_completed(futures):
                progress.update(1)
        except BaseException:  # Ctrl-C, SIGTERM: the runs not started are dropped, not waited for
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        return [f.result() for f in futures]  # in the order given; the first failing run in that order raises


def scalar_metrics(metrics: dict[str, Any]) -> dict[str, float | None]:
    """A run's top-level numeric metrics (unit-suffixed names); a non-finite one is None."""
    out: dict[str, float | None] = {}
    for name, value in metrics.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        out[name] = float(value) if math.isfinite(value) else None
    return out


@dataclass
class Ensemble:
    """Seeded repeats of one run (:func:`variants`): the runs, what each varied, and their numbers."""

    results: list[RunResult]
    variants: list[Variant | None]
    seed: int

    def summary(self) -> dict[str, dict[str, Any]]:
        """Each scalar metric's mean, spread and 95% interval over the repeats
        (:func:`~xytable.analysis.spread.summary`); a metric some repeat lacks is left out."""
        per = [scalar_metrics(r.metrics) for r in self.results]
        names = [k for k in per[0] if all(p.get(k) is not None for p in per)]
        return {k: summary([p[k] for p in per]) for k in names}  # type: ignore[misc]

    @property
    def varied(self) -> str:
        """What the repeats varied, in words."""
        if len(self.results) == 1:
            return "nothing (one run)"
        return "start phase, grid offsets" if self.results[0].path.start_anywhere else "grid offsets"

    def describe(self) -> list[dict[str, Any]]:
        """What each repeat varied, and its scalar metrics."""
        out = []
        for v, r in zip(self.variants, self.results, strict=True):
            varied = {} if v is None else {"start_phase": r.path.start_phase, "grid_offset": list(v[1])}
            out.append({**varied, **scalar_metrics(r.metrics)})
        return out


def run_ensemble(
    spec: Scenario,
    repeats: int | None = None,
    *,
    seed: int | None = None,
    workers: int | None = None,
    max_runs: int | None = None,
) -> Ensemble:
    """``repeats`` seeded variants of ``spec`` (:func:`variants`) on all cores (:func:`run_batch`); ``repeats``
    and ``seed`` default to the scenario's own.

    One repeat is ``spec`` itself.  The quantized loop is chaotic, so with the
    paper's sensors a single run is one sample of it; :meth:`Ensemble.summary`
    gives the mean with its interval.
    """
    repeats, seed = (spec.repeats if repeats is None else repeats), (spec.seed if seed is None else seed)
    draws = variants(repeats, seed)
    return Ensemble(run_batch(_varied(spec, draws), workers=workers, max_runs=max_runs), draws, seed)
