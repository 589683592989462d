"""The Python API: one call per run, returning a :class:`RunResult`."""

from __future__ import annotations

import dataclasses
import functools
import os
import pathlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.analysis.stability import check_stable
from xytable.control.nn_weights import NNWeights
from xytable.engine.context import AxisSetup, Setup, pack
from xytable.engine.layout import IN_WIDTH
from xytable.engine.plants import MujocoPlant, Plant, make_plant
from xytable.engine.python_engine import Between
from xytable.engine.trace import Trace
from xytable.paths import Path, make_path
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim import stream
from xytable.sim.bounds import check_period, check_travel, n_samples
from xytable.sim.laws import PerAxis, compensator_laws, law_name, plant_friction
from xytable.sim.result import RunResult, evaluate
from xytable.sim.run_in import check_settles, default_duration_s

BETWEEN_STEPS = 400  # 0.1 s of 250 us steps between calls of run(between=...)
REFERENCE_CACHE_WORDS = 1 << 22  # references up to 32 MiB are kept for the next run of the same path


@functools.lru_cache(maxsize=8)
def _reference(path: Path, n: int, sample_s: float) -> np.ndarray:
    """The reference of ``n`` samples as the step reads it, (n, IN_WIDTH), read-only.

    Kept for the runs that follow (a sweep runs one path many times), so that a
    short compiled run is not dominated by sampling it again with the GIL held.
    """
    inputs = np.concatenate(path.reference(np.arange(n) * sample_s), axis=1)
    inputs.flags.writeable = False
    return inputs


def reference(path: Path, n: int, sample_s: float) -> np.ndarray:
    if n * IN_WIDTH <= REFERENCE_CACHE_WORDS:
        try:
            return _reference(path, n, sample_s)
        except TypeError:  # a path of the user's own that cannot be hashed: sample it afresh
            pass
    return _reference.__wrapped__(path, n, sample_s)


def servo_setup(
    plant: Plant, path: Path, n: int, friction: tuple, compensator: tuple, variation: Variation | None = None,
    *, inputs: np.ndarray | None = None, record: np.ndarray | None = None,
) -> Setup:  # fmt: skip
    """The closed-loop run of ``path`` for ``n`` samples on ``plant``; a streamed run brings its own arrays."""
    p = plant.params
    if inputs is None:
        inputs = reference(path, n, p.controller.sample_s)
        check_travel(path, inputs, p.table.travel_m)
    axes = tuple(
        AxisSetup(mass_kg=plant.mass_kg[i], friction=friction[i], controller=p.axis_controllers[i],
                  servo_mass_kg=p.axis_mass_kg[i], force_limit_n=p.force_limit_n, compensator=compensator[i],
                  variation=variation)
        for i in range(2)
    )  # fmt: skip
    return _pack(plant, axes, inputs, record)


def _pack(plant: Plant, axes: tuple, inputs: np.ndarray, record: np.ndarray | None = None) -> Setup:
    p = plant.params
    return pack(
        record=record,
        axes=axes,  # type: ignore[arg-type]
        inputs=inputs,
        timestep_s=plant.timestep_s,
        substeps=plant.substeps,
        travel_m=p.table.travel_m,
        gear_rad_per_m=p.table.gear_rad_per_m,
        torque_limit_n_m=p.motor.torque_limit_n_m,
    )


def run(
    path: str | Path = "circle",
    *,
    compensator: PerAxis = "none",
    friction: PerAxis = "karnopp",
    plant: str | Plant = "mujoco",
    duration_s: float | None = None,
    params: Params | None = None,
    weights: NNWeights | None = None,
    metrics: bool = True,
    engine: str = "auto",
    between: Between | None = None,
    variation: Variation | None = None,
    max_samples: int | None = None,
    record_to: str | os.PathLike | None = None,
    nominal_friction: Any = None,
    **path_params: Any,
) -> RunResult:
    """Run one closed-loop path and return its trace and metrics.

    ``path`` is a registered name (``circle``, ``steps``, ``square``,
    ``diamond``, ``eight``) or a path object; ``path_params`` set its fields
    (``radius_m``, ``frequency_hz``, ...).  ``compensator`` and ``friction``
    are names, law objects, or (X, Y) pairs of them.  ``duration_s``
    defaults to the path's own.  ``engine`` (``auto``, ``fast``, ``python``)
    picks MuJoCo's callback when ``plant`` is ``"mujoco"``.  ``between(model,
    data)``, on the MuJoCo plant, is called every 0.1 s of simulated time
    with the callback installed, so it may call ``mj_forward`` (to read a
    site, render, or log) without changing the run.  ``variation``
    (:class:`~xytable.physics.variation.Variation`) scales, spreads, drifts
    or ripples the plant's friction levels; the compensator is not told.
    Refused before anything runs: gains whose sampled cascade is unstable
    (:mod:`xytable.analysis.stability`), a path repeating in under 20
    samples, a reference outside the travel, and a run of more than
    ``max_samples`` (default :data:`xytable.sim.bounds.MAX_SAMPLES`, 10 min)
    or under 4 samples.  ``record_to`` (a directory) streams the run: its reference and record are
    written to ``reference.npy`` and ``record.npy`` there as it runs, so memory stays bounded
    (:mod:`xytable.sim.stream`); ``max_samples`` then defaults to 24 h.  ``nominal_friction``
    (:class:`~xytable.physics.params.FrictionParams`, or an (X, Y) pair; ``load_identified`` reads one) is
    the friction that the model-based compensators chosen by name (``feedforward``, ``feedforward-adaptive``,
    ``model``) believe, instead of Table 1's (or, for ``model``, the plant's own).
    """
    if record_to is not None and max_samples is None:
        max_samples = stream.MAX_STREAM_SAMPLES
    job = prepare(path, compensator, friction, plant, duration_s, params, weights, engine, variation, path_params,
                  max_samples, nominal_friction, metrics=metrics)  # fmt: skip
    if record_to is not None:
        return _streamed(job, pathlib.Path(record_to), between, metrics)
    traj, plant_obj, fric, comp, params = job.path, job.plant, job.friction, job.compensator, job.params
    setup = servo_setup(plant_obj, traj, job.n_samples, fric, comp, variation)
    if between is None:
        plant_obj.run(setup, traj.start_m)
    elif isinstance(plant_obj, MujocoPlant):
        plant_obj.run(setup, traj.start_m, chunk_steps=BETWEEN_STEPS, between=between)
    else:
        raise ValueError("between= applies to the MuJoCo plant only")
    return finish(job, setup, plant_obj.engine_used, setup.n_samples, metrics=metrics)


@dataclass(frozen=True)
class Job:
    """A run's inputs, resolved and checked: what :func:`run` and :class:`~xytable.sim.simulation.Simulation` share."""

    path: Path
    plant: Plant
    friction: tuple[Any, Any]
    compensator: tuple[Any, Any]
    params: Params
    n_samples: int
    variation: Variation | None


def prepare(path: Any, compensator: PerAxis, friction: PerAxis, plant: Any, duration_s: Any, params: Any,
            weights: Any, engine: str, variation: Any, path_params: dict[str, Any],
            max_samples: int | None = None, nominal_friction: Any = None, *, metrics: bool = False) -> Job:  # fmt: skip
    """Resolve and check a run's arguments, naming the one at fault; nothing runs yet.

    With ``metrics``, a run too short for one settled period after the loop's run-in is refused
    (:mod:`xytable.sim.run_in`); the default duration is long enough for the path's settled periods.
    """
    params = params or Params()
    if not isinstance(params, Params):
        raise TypeError(f"params must be an xytable.Params, got {type(params).__name__}")
    if weights is not None and not isinstance(weights, NNWeights):
        raise TypeError(f"weights must be an NNWeights (xytable.control.nn_weights.load_weights), got {weights!r}")
    traj = make_path(path, **path_params) if isinstance(path, str) else path
    if not isinstance(traj, Path):
        raise TypeError(f"path must be a path name or an xytable.paths.Path, got {type(path).__name__}")
    check_period(traj, params.controller.sample_s)
    check_stable(params)
    duration = default_duration_s(traj, params) if duration_s is None else duration_s
    n = n_samples(duration, params.controller.sample_s, max_samples)
    plant_obj = make_plant(plant, params, engine=engine) if isinstance(plant, str) else plant
    fric = plant_friction(friction, params, variation)
    comp = compensator_laws(compensator, fric, weights, params, traj, nominal=nominal_friction)
    if metrics:  # last: a run that cannot start at all says why first
        check_settles(traj, params, n * params.controller.sample_s)
    return Job(traj, plant_obj, fric, comp, params, n, variation)


def _streamed(job: Job, directory: pathlib.Path, between: Between | None, metrics: bool) -> RunResult:
    plant = job.plant
    if not isinstance(plant, MujocoPlant):
        raise ValueError("a streamed run (record_to) runs on the mujoco plant")
    native = [law.name for law in job.friction if law.native]
    if native:
        raise ValueError(f"a streamed run cannot take friction law {native[0]!r}, which MuJoCo computes")
    disk = stream.DiskRecord(directory, job.n_samples)
    try:
        travel = job.params.table.travel_m
        inputs = disk.sample(job.path, job.params.controller.sample_s, lambda p, c: check_travel(p, c, travel))
        setup = servo_setup(plant, job.path, job.n_samples, job.friction, job.compensator, job.variation,
                            inputs=inputs, record=disk.record.array)  # fmt: skip
        setup.mark_unreached = False
        chunk = BETWEEN_STEPS if between is not None else stream.RELEASE_SAMPLES * plant.substeps
        plant.run(setup, job.path.start_m, chunk_steps=chunk, between=disk.between(1 / plant.substeps, between))
        result = finish(job, setup, plant.engine_used, setup.n_samples, metrics=False)
        if metrics:
            result.metrics = _streamed_metrics(result, disk)
    except BaseException:
        disk.close()
        disk.remove()
        raise
    disk.close()
    return result


def _streamed_metrics(result: RunResult, disk: stream.DiskRecord) -> dict[str, Any]:
    """The path's metrics over the last whole periods (in memory), and the tracking error over the whole run."""
    tr = result.trace
    start = stream.window_start(len(tr.t), result.params.controller.sample_s, result.path, result.run_in.s)
    window = Trace(**{k: np.array(v[start:]) for k, v in tr.as_dict().items()})
    result.window = dataclasses.replace(result, trace=window, duration_s=len(window.t) * (tr.t[1] - tr.t[0]))
    disk.rewind()
    disk.release(len(tr.t))  # the window is copied: its file pages go back
    result.window.metrics = evaluate(result.window)
    out = dict(result.window.metrics)
    disk.rewind()
    out["whole_run"] = stream.chunked_tracking(tr.t, tr.ref, tr.pos, done=disk.release)
    out["window"] = {
        "from_s": float(window.t[0]),
        "to_s": float(window.t[-1]),
        "note": f"a streamed run: the path's metrics cover its last whole periods within {stream.WINDOW_S:g} s; "
        "whole_run has the tracking error over all of it",
    }
    return out


def finish(job: Job, setup: Setup, engine_used: str | None, n_done: int, *, metrics: bool = True) -> RunResult:
    """The result of the first ``n_done`` samples of ``setup``'s run."""
    trace = Trace.from_record(setup.rec[:n_done], setup.inp[:n_done], servo=True)
    result = RunResult(
        path=job.path,
        compensator=law_name(job.compensator),
        friction=law_name(job.friction),
        plant=job.plant.name,
        duration_s=n_done * job.params.controller.sample_s,
        params=job.params,
        trace=trace,
        engine=engine_used,
        friction_laws=job.friction,
        variation=job.variation,
        compensator_laws=job.compensator,
        compensator_states=(setup.compensator_state(0), setup.compensator_state(1)),
    )
    if metrics:
        result.metrics = evaluate(result)
    return result
