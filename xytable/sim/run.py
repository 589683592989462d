"""The Python API: one call per run, returning a :class:`RunResult`."""

from __future__ import annotations

import dataclasses
import os
import pathlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from xytable.core.law import CompensatorLaw, FrictionLaw
from xytable.core.provenance import stamp
from xytable.core.validate import InputError, InputTypeError
from xytable.engine import layout
from xytable.engine.compliant_plants import COMPLIANT_PLANTS, CompliantPlant
from xytable.engine.context import AxisSetup, Setup, pack
from xytable.engine.plants import MujocoPlant, Plant, make_plant
from xytable.engine.python_engine import Between
from xytable.engine.trace import DriveTrace, Trace
from xytable.paths import Path
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim import learned, stream
from xytable.sim.bounds import check_travel
from xytable.sim.laws import law_name
from xytable.sim.reference import reference
from xytable.sim.result import RunResult, evaluate
from xytable.sim.scenario import Scenario
from xytable.sim.scenario_checks import motor_law, resolved

BETWEEN_STEPS = 400  # 0.1 s of 250 us steps between calls of run(between=...)


def servo_setup(
    plant: Plant,
    path: Path,
    n: int,
    friction: tuple[FrictionLaw, FrictionLaw],
    compensator: tuple[CompensatorLaw, CompensatorLaw],
    variation: Variation | None = None,
    *,
    inputs: np.ndarray | None = None,
    record: np.ndarray | None = None,
    drive_record: np.ndarray | None = None,
) -> Setup:
    """The closed-loop run of ``path`` for ``n`` samples on ``plant``; a streamed run (or a batch) brings its own
    arrays: the compliant table's ``drive_record`` too."""
    p = plant.params
    if inputs is None:
        inputs = reference(path, n, p.controller.sample_s)
        check_travel(path, inputs, p.table.travel_m)
    drives = [plant.axis_laws(friction[i], i) if hasattr(plant, "axis_laws") else (friction[i], None) for i in (0, 1)]
    x, y = (
        AxisSetup(
            mass_kg=plant.mass_kg[i],
            friction=drives[i][0],  # on the compliant table, the guideway's part
            controller=p.axis_controllers[i],
            servo_mass_kg=p.axis_mass_kg[i],
            force_limit_n=p.force_limit_n,
            compensator=compensator[i],
            variation=variation,
            drive=drives[i][1],
        )
        for i in range(2)
    )
    return _pack(plant, (x, y), inputs, record, drive_record)


def _pack(
    plant: Plant,
    axes: tuple[AxisSetup, AxisSetup],
    inputs: np.ndarray,
    record: np.ndarray | None = None,
    drive_record: np.ndarray | None = None,
) -> Setup:
    p = plant.params
    return pack(
        record=record,
        drive_record=drive_record,
        axes=axes,
        inputs=inputs,
        timestep_s=plant.timestep_s,
        substeps=plant.substeps,
        travel_m=p.table.travel_m,
        gear_rad_per_m=p.table.gear_rad_per_m,
        torque_limit_n_m=p.motor.torque_limit_n_m,
        feedback=getattr(plant, "feedback_word", layout.FEEDBACK_MOTOR),
    )


def run(
    scenario: Scenario | str | Path | None = None,
    *,
    between: Between | None = None,
    record_to: str | os.PathLike | None = None,
    **names: Any,
) -> RunResult:
    """Run one closed loop and return its trace and metrics.

    The run is described by a :class:`~xytable.sim.scenario.Scenario`, or by a path and the keywords of
    :meth:`Scenario.from_names <xytable.sim.scenario.Scenario.from_names>`.
    It is refused when the Scenario is built, before anything runs: gains whose sampled cascade is unstable
    (:mod:`xytable.analysis.stability`), a path repeating in under 20 samples, a reference outside the travel,
    a run of more than ``max_samples`` or under 4 samples, and, with metrics, one too short for a settled
    period.  A scenario of several repeats is an ensemble: :func:`xytable.batch.run_ensemble` runs it.

    Parameters
    ----------
    scenario : Scenario or str or xytable.paths.Path, optional
        The run, or its path: a registered name (``circle``, ``steps``, ``square``, ``diamond``, ``eight``) or a
        path object, with ``names`` describing the rest (default: the circle).  ``path=`` among ``names``
        gives the path instead.
    between : callable, optional
        ``between(model, data)``, on the MuJoCo plant only: called every 0.1 s of simulated time with the
        callback installed, so it may call ``mj_forward`` (to read a site, render, or log) without changing the
        run.
    record_to : str or os.PathLike, optional
        A directory to stream the run to: its reference and record are written to ``reference.npy`` and
        ``record.npy`` there as it runs, so memory stays bounded (:mod:`xytable.sim.stream`).  MuJoCo plant
        only, and no friction law that MuJoCo computes; a run by keywords then has ``max_samples`` 24 h by
        default, and its metrics cover the last whole periods (``whole_run`` has the tracking error of all).
    **names
        What :meth:`Scenario.from_names <xytable.sim.scenario.Scenario.from_names>` takes: its object keywords
        (``params``, ``weights``, ``variation``, ``nominal_friction``, ``metrics``), and the scenario's dotted
        keys or their aliases (``compensator``, ``friction``, ``plant``, ``duration_s`` in s, ``radius_m`` in
        m, ...), whose one table is the API reference's "Scenario keys".  Refused with a Scenario
        (``scenario.replace(**{"dotted.key": value})`` changes one).

    Returns
    -------
    RunResult
        The path, laws and parameters as they ran, the per-sample ``trace`` (SI units, (n, 2) arrays of X and
        Y) and ``metrics`` (a dict of unit-suffixed figures; empty with ``metrics=False``).

    Raises
    ------
    InputError
        A scenario that cannot run, as :class:`~xytable.sim.scenario_checks.ScenarioError` naming its dotted key
        (an unstable loop, a reference outside the travel, a bad duration, ...); a scenario of several repeats;
        ``between`` on the analytic plant; a streamed run on the analytic plant or with a law MuJoCo computes.
    InputTypeError
        A value of the wrong type, a Scenario given with keywords, the path given twice, or a ``between`` that
        is not callable.
    xytable.engine.errors.DivergenceError
        The loop diverged during the run (left the travel, saturated the amplifier, or a compensator's output
        became non-finite); an InputError and a RuntimeError.

    Examples
    --------
    >>> import xytable
    >>> r = xytable.run("circle", plant="analytic", compensator="nn", duration_s=0.2, metrics=False)
    >>> r.trace.pos_m.shape                      # 0.2 s of 250 us samples, (X, Y) in m
    (800, 2)
    >>> bool(abs(r.trace.pos_m).max() <= r.params.table.travel_m)
    True

    A run long enough for its metrics (the steps path's own duration):

    >>> r = xytable.run("steps", plant="analytic")
    >>> r.duration_s, 0 < r.metrics["rms_tracking_error_m"] < 0.01
    (4.0, True)
    """
    if record_to is not None:
        record_to = _record_dir(record_to)
    s = as_scenario(scenario, names, streamed=record_to is not None)
    if s.repeats != 1:
        raise InputError(f"the scenario has {s.repeats} repeats: run_ensemble(scenario) runs them; run() runs one")
    if between is not None and not callable(between):
        raise InputTypeError(f"between must be a function of (model, data), got {type(between).__name__}")
    job = prepare(s)
    if record_to is not None:
        return _streamed(job, pathlib.Path(record_to), between, s.metrics)
    traj, plant_obj = job.path, job.plant
    setup = servo_setup(plant_obj, traj, job.n_samples, job.friction, job.compensator, job.variation)
    # Before the steps, while Python's code is in the caches: after 5 s of MuJoCo it took 0.7 ms, not 0.15.
    digest = s.digest()
    samples = None
    if between is None:  # a learner's run goes period by period, to sample what it learned
        samples = learned.run(plant_obj, setup, traj, job.params.controller.sample_s)
    elif isinstance(plant_obj, MujocoPlant | CompliantPlant):
        plant_obj.run(setup, traj.start_m, chunk_steps=BETWEEN_STEPS, between=between)
    else:
        raise InputError("between= applies to the MuJoCo plant only")
    result = finish(job, setup, plant_obj.engine_used, setup.n_samples, metrics=s.metrics, digest=digest)
    result.learned_per_period = samples
    return result


def _record_dir(record_to: Any) -> pathlib.Path:
    """A streamed run's directory: new, or empty (its files are not mixed among others); never ``""``."""
    if not isinstance(record_to, str | os.PathLike):
        raise InputTypeError(f"record_to must be a directory's path, got {type(record_to).__name__}")
    if not str(record_to).strip():
        raise InputError("record_to '' is empty: give a directory (it would stream into the current one)")
    d = pathlib.Path(record_to)
    if d.exists() and not d.is_dir():
        raise InputError(f"record_to {d} is not a directory")
    held = sorted(d.iterdir(), key=lambda f: (*stream.FILES, f.name).index(f.name)) if d.exists() else []
    if held:  # an earlier record first: it is never overwritten, nor another's files mixed in
        raise InputError(f"record_to {d} already holds {held[0].name}: give a new or empty directory")
    return d


def as_scenario(scenario: Any, names: dict[str, Any], *, streamed: bool = False) -> Scenario:
    """A Scenario as given, or built from a path and keywords; the two together are refused."""
    names = dict(names)
    if "path" in names:  # run(path=...), as the keywords of a pass or a spec name it
        if scenario is not None:
            raise InputTypeError(f"give the path once: run({scenario!r}) or run(path={names['path']!r}), not both")
        scenario = names.pop("path")
    scenario = "circle" if scenario is None else scenario
    if isinstance(scenario, Scenario):
        if names:
            raise InputTypeError(
                f"a Scenario comes with no other arguments ({', '.join(names)}): "
                "scenario.replace(**{'dotted.key': value}) changes one"
            )
        return scenario
    if streamed and names.get("max_samples") is None:
        names = {**names, "max_samples": stream.MAX_STREAM_SAMPLES}
    return Scenario.from_names(scenario, **names)


@dataclass(frozen=True)
class Job:
    """A run's inputs, resolved and checked: what :func:`run` and :class:`~xytable.sim.simulation.Simulation` share."""

    path: Path
    plant: Plant
    friction: tuple[FrictionLaw, FrictionLaw]
    compensator: tuple[CompensatorLaw, CompensatorLaw]
    params: Params
    n_samples: int
    variation: Variation | None
    scenario: Scenario


def prepare(s: Scenario) -> Job:
    """The run of a (checked) Scenario: its plant made, its laws as the Scenario resolved them; nothing runs."""
    friction, compensator, n = resolved(s)
    plant = scenario_plant(s) if isinstance(s.plant, str) else s.plant
    return Job(s.path, plant, friction, compensator, s.params, n, s.variation, s)


def scenario_plant(s: Scenario) -> Plant:
    """The plant a Scenario names: rigid (``mujoco``, ``analytic``) or compliant, with its drive's keys."""
    name = str(s.plant)
    if name in COMPLIANT_PLANTS:
        kw = {"drive_name": s.drive, "feedback": s.feedback, "motor_share": s.motor_share, "engine": s.engine,
              "motor_friction": motor_law(s)}  # fmt: skip
        return COMPLIANT_PLANTS[name](s.params, **kw)
    return make_plant(name, s.params, engine=s.engine)


def _streamed(job: Job, directory: pathlib.Path, between: Between | None, metrics: bool) -> RunResult:
    plant = job.plant
    if not isinstance(plant, MujocoPlant):
        raise InputError("a streamed run (record_to) runs on the mujoco plant")
    native = [law.name for law in job.friction if law.native]
    if native:
        raise InputError(f"a streamed run cannot take friction law {native[0]!r}, which MuJoCo computes")
    disk = stream.DiskRecord(
        directory,
        job.n_samples,
        stamp=stamp(scenario_digest=job.scenario.digest(), sample_s=job.params.controller.sample_s),
    )
    try:
        travel = job.params.table.travel_m
        inputs = disk.sample(job.path, job.params.controller.sample_s, lambda p, c: check_travel(p, c, travel))
        setup = servo_setup(
            plant,
            job.path,
            job.n_samples,
            job.friction,
            job.compensator,
            job.variation,
            inputs=inputs,
            record=disk.record.array,
        )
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
    start = stream.window_start(len(tr.t_s), result.params.controller.sample_s, result.path, result.run_in.s)
    window = Trace(**{k: np.array(v[start:]) for k, v in tr.as_dict().items()})
    result.window = dataclasses.replace(result, trace=window, duration_s=len(window.t_s) * (tr.t_s[1] - tr.t_s[0]))
    disk.rewind()
    disk.release(len(tr.t_s))  # the window is copied: its file pages go back
    result.window.metrics = evaluate(result.window)
    out = dict(result.window.metrics)
    disk.rewind()
    out["whole_run"] = stream.chunked_tracking(tr.t_s, tr.ref_m, tr.pos_m, done=disk.release)
    out["window"] = {
        "from_s": float(window.t_s[0]),
        "to_s": float(window.t_s[-1]),
        "note": f"a streamed run: the path's metrics cover its last whole periods within {stream.WINDOW_S:g} s; "
        "whole_run has the tracking error over all of it",
    }
    return out


def finish(
    job: Job, setup: Setup, engine_used: str | None, n_done: int, *, metrics: bool = True, digest: str | None = None
) -> RunResult:
    """The result of the first ``n_done`` samples of ``setup``'s run; ``digest``, the scenario's if known."""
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
        scenario_digest=job.scenario.digest() if digest is None else digest,
        drive=DriveTrace.from_record(setup.drive_rec[:n_done]) if setup.drive_rec is not None else None,
        drive_options=job.plant.describe() if hasattr(job.plant, "describe") else None,
    )
    if metrics:
        result.metrics = evaluate(result)
    return result
