"""The Python API: one call per run, returning a :class:`RunResult`."""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from xytable.analysis.contour import contour_metrics
from xytable.analysis.metrics import circle_metrics, step_metrics, tracking_metrics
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
from xytable.sim.bounds import check_period, check_travel, n_samples
from xytable.sim.laws import PerAxis, compensator_laws, law_name, plant_friction

BETWEEN_STEPS = 400  # 0.1 s of 250 us steps between calls of run(between=...)
REFERENCE_CACHE_WORDS = 1 << 22  # references up to 32 MiB are kept for the next run of the same path


@dataclass
class RunResult:
    """A finished run: its inputs, the per-sample trace and the metrics."""

    path: Path
    compensator: str
    friction: str
    plant: str
    duration_s: float
    params: Params
    trace: Trace
    metrics: dict[str, Any] = field(default_factory=dict)
    engine: str | None = None  # "fast" or "python"
    friction_laws: tuple[Any, Any] | None = None  # the plant's laws per axis, as they ran (scaled)
    compensator_laws: tuple[Any, Any] | None = None  # the compensator per axis, as it ran
    compensator_states: tuple[np.ndarray, np.ndarray] | None = None  # its state words at the end (learnt weights)
    variation: Variation | None = None

    @property
    def scenario(self) -> str:
        return self.path.name

    def to_dataframe(self) -> Any:
        """The trace as a pandas DataFrame: a row per sample, unit-suffixed columns (``t_s``, ``x_pos_m``,
        ``y_friction_n``, ...).  pandas is imported here, not by a run."""
        import pandas as pd

        return pd.DataFrame(self.trace.columns())

    def describe(self) -> dict[str, Any]:
        return {
            "scenario": self.path.name,
            "compensator": self.compensator,
            "friction": self.friction,
            "plant": self.plant,
            "engine": self.engine,
            "duration_s": self.duration_s,
            "path": self.path.describe(),
            "servo": [dataclasses.asdict(c) for c in self.params.axis_controllers],
            "friction_params": None
            if self.friction_laws is None
            else [{"law": law.name, **dataclasses.asdict(law.params)} for law in self.friction_laws],
            "variation": None if self.variation is None else dataclasses.asdict(self.variation),
        }


@functools.lru_cache(maxsize=8)
def _reference(path: Path, n: int, sample_s: float) -> np.ndarray:
    """The reference of ``n`` samples as the step reads it, (n, IN_WIDTH), read-only.

    Kept for the runs that follow (a sweep runs one path many times), so that a
    short compiled run is not dominated by sampling it again with the GIL held.
    """
    inputs = np.concatenate(path.sample(np.arange(n) * sample_s), axis=1)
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
    plant: Plant, path: Path, n: int, friction: tuple, compensator: tuple, variation: Variation | None = None
) -> Setup:
    """The closed-loop run of ``path`` for ``n`` samples on ``plant``."""
    p = plant.params
    inputs = reference(path, n, p.controller.sample_s)
    check_travel(path, inputs, p.table.travel_m)
    axes = tuple(
        AxisSetup(mass_kg=plant.mass_kg[i], friction=friction[i], controller=p.axis_controllers[i],
                  servo_mass_kg=p.axis_mass_kg[i], force_limit_n=p.force_limit_n, compensator=compensator[i],
                  variation=variation)
        for i in range(2)
    )  # fmt: skip
    return _pack(plant, axes, inputs)


def _pack(plant: Plant, axes: tuple, inputs: np.ndarray) -> Setup:
    p = plant.params
    return pack(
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
    or under 4 samples.
    """
    job = prepare(path, compensator, friction, plant, duration_s, params, weights, engine, variation, path_params,
                  max_samples)  # fmt: skip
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
            max_samples: int | None = None) -> Job:  # fmt: skip
    """Resolve and check a run's arguments, naming the one at fault; nothing runs yet."""
    params = params or Params()
    if not isinstance(params, Params):
        raise TypeError(f"params must be an xytable.Params, got {type(params).__name__}")
    if weights is not None and not isinstance(weights, NNWeights):
        raise TypeError(f"weights must be an NNWeights (xytable.control.nn_weights.load_weights), got {weights!r}")
    traj = make_path(path, **path_params) if isinstance(path, str) else path
    if not isinstance(traj, Path):
        raise TypeError(f"path must be a path name or an xytable.paths.Path, got {type(path).__name__}")
    check_period(traj, params.controller.sample_s)
    n = n_samples(traj.default_duration_s if duration_s is None else duration_s, params.controller.sample_s,
                  max_samples)  # fmt: skip
    check_stable(params)
    plant_obj = make_plant(plant, params, engine=engine) if isinstance(plant, str) else plant
    fric = plant_friction(friction, params, variation)
    comp = compensator_laws(compensator, fric, weights, params, traj)
    return Job(traj, plant_obj, fric, comp, params, n, variation)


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


def evaluate(result: RunResult) -> dict[str, Any]:
    """The metrics of a run: each family its path names; the others listed under ``skipped`` with why."""
    tr, path = result.trace, result.path
    out: dict[str, Any] = tracking_metrics(tr.t, tr.ref, tr.pos)
    skipped: dict[str, str] = {}
    try:
        kw = {
            "from_s": path.run_in_s,
            "period_s": path.period_s,
            "corners": path.corners(),
            "distance": path.distance_m,
        }
        out.update(contour_metrics(tr.t, tr.ref, tr.pos, **kw))
    except ValueError as exc:
        skipped["contour"] = str(exc)
    if "circle" in path.metrics:
        try:
            kw = {"period_s": path.period_s, "settle_s": path.run_in_s, "nominal_radius_m": path.radius_m}
            out.update(circle_metrics(tr.t, tr.pos, **kw))
        except ValueError as exc:  # too short: say so in the metrics rather than drop the keys
            out.update({"circular_deviation_m": None, "max_reversal_spike_m": None, "circle_metrics_note": str(exc)})
    else:
        skipped["circle"] = f"circular deviation and reversal spikes apply to the circle path, not {path.name}"
    if "steps" in path.metrics:
        out.update(step_metrics(tr.t, tr.ref, tr.pos))
    else:
        skipped["steps"] = f"step settling errors apply to the steps path, not {path.name}"
    out["skipped"] = skipped
    return out


def run_open_loop(
    force_n: np.ndarray,
    *,
    friction: PerAxis = "karnopp",
    plant: str | Plant = "mujoco",
    params: Params | None = None,
    start_m: tuple[float, float] = (0.0, 0.0),
    engine: str = "auto",
    variation: Variation | None = None,
) -> Trace:
    """Drive either plant with a force profile ``force_n`` (n, 2), N per axis and 250 us sample.

    Returns the trace; ``pos``, ``vel``, ``force`` and ``friction`` are filled.
    """
    params = params or Params()
    force_n = np.asarray(force_n, dtype=float)
    if force_n.ndim != 2 or force_n.shape[1] != 2 or len(force_n) == 0:
        raise ValueError(f"force_n must have shape (n, 2), got {force_n.shape}")
    if not np.all(np.isfinite(force_n)):
        raise ValueError("force_n contains NaN or infinite values")
    plant_obj = make_plant(plant, params, engine=engine) if isinstance(plant, str) else plant
    fric = plant_friction(friction, params, variation)
    axes = tuple(AxisSetup(mass_kg=plant_obj.mass_kg[i], friction=fric[i], variation=variation) for i in range(2))
    setup = _pack(plant_obj, axes, force_n)
    plant_obj.run(setup, start_m)
    return Trace.from_record(setup.rec, setup.inp, servo=False)
