"""The Python API: one call per run, returning a :class:`RunResult`."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xytable.compensator import NNWeights, load_weights, make_compensator
from xytable.controller import AxisServo
from xytable.loop import Driver, ForceDriver, ServoDriver, StepLoop, Trace
from xytable.metrics import circle_metrics, step_metrics, tracking_metrics
from xytable.output import staged_output
from xytable.params import Params
from xytable.plant import AnalyticPlant, Plant, make_plant
from xytable.trajectories import Circle, Trajectory, make_trajectory

DEFAULT_PERIODS = {"circle": 3, "steps": 2}  # default duration, in periods of the trajectory


@dataclass
class RunResult:
    """A finished run: its inputs, the per-sample trace and the metrics."""

    scenario: str
    compensator: str
    plant: str
    duration_s: float
    trajectory: Trajectory
    params: Params
    trace: Trace
    metrics: dict[str, Any] = field(default_factory=dict)
    engine: str | None = None  # "fast" or "python" on MuJoCo; None on the analytic twin

    def describe(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "compensator": self.compensator,
            "plant": self.plant,
            "engine": self.engine,
            "duration_s": self.duration_s,
            "trajectory": asdict(self.trajectory),
        }

    def save(self, out_dir: Path | str, *, figures: bool = True) -> Path:
        """Write trace.npz, metrics.json and figures to ``out_dir``, all or nothing."""
        out = Path(out_dir)
        with staged_output(out) as tmp_dir:
            np.savez_compressed(tmp_dir / "trace.npz", **self.trace.as_dict())
            doc = {**self.describe(), **self.metrics}
            (tmp_dir / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
            if figures:
                from xytable.plots import run_figures

                run_figures([self], tmp_dir)
        return out


def make_loop(plant: Plant, driver: Driver, n_samples: int, *, ref_vel: np.ndarray | None = None) -> StepLoop:
    """The per-step loop for ``plant`` (its timestep, inertia and parameters) and ``driver``."""
    p = plant.params
    return StepLoop(
        driver=driver,
        friction=p.friction,
        mass_kg=plant.mass_kg,
        timestep_s=plant.timestep_s,
        substeps=plant.substeps,
        n_samples=n_samples,
        travel_m=p.table.travel_m,
        gear_rad_per_m=p.table.gear_rad_per_m,
        torque_limit_n_m=p.motor.torque_limit_n_m,
        ref_vel=ref_vel,
    )


def _check_duration(duration_s: float) -> None:
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) or not math.isfinite(duration_s):
        raise ValueError(f"duration must be a finite number of seconds, got {duration_s!r}")
    if duration_s <= 0:
        raise ValueError(f"duration must be positive, got {duration_s!r} s")


def run(
    scenario: str | Trajectory = "circle",
    *,
    compensator: str = "none",
    plant: str | Plant = "mujoco",
    duration_s: float | None = None,
    params: Params | None = None,
    weights: NNWeights | None = None,
    metrics: bool = True,
    engine: str = "auto",
    **trajectory_kwargs: float,
) -> RunResult:
    """Run one closed-loop scenario and return its trace and metrics.

    ``scenario`` is ``"circle"``, ``"steps"`` or a trajectory object;
    ``trajectory_kwargs`` set its fields (``radius_m``, ``frequency_hz``,
    ``amplitude_m``, ``period_s``).  ``duration_s`` defaults to three periods
    of the circle or two of the steps.  ``engine`` (``auto``, ``fast``,
    ``python``) picks MuJoCo's callback when ``plant`` is ``"mujoco"``.
    """
    params = params or Params()
    if compensator == "nn" and weights is None:
        weights = load_weights()
    traj = make_trajectory(scenario, **trajectory_kwargs) if isinstance(scenario, str) else scenario
    if duration_s is None:
        duration_s = DEFAULT_PERIODS[traj.name] * traj.period_s
    _check_duration(duration_s)
    plant_obj = make_plant(plant, params, engine=engine) if isinstance(plant, str) else plant
    c = params.controller
    n = max(1, round(duration_s / c.sample_s))
    t = np.arange(n) * c.sample_s
    ref, ref_vel = traj.sample(t)
    axes = tuple(
        AxisServo(
            params=c,
            mass_kg=mass,
            force_limit_n=params.force_limit_n,
            compensator=make_compensator(compensator, friction=params.friction, weights=weights),
        )
        for mass in params.axis_mass_kg
    )
    loop = make_loop(plant_obj, ServoDriver(axes=axes, ref=ref), n, ref_vel=ref_vel)  # type: ignore[arg-type]
    plant_obj.run(loop, traj.start_m)
    result = RunResult(
        scenario=traj.name,
        compensator=compensator,
        plant=plant_obj.name,
        duration_s=n * c.sample_s,
        trajectory=traj,
        params=params,
        trace=loop.trace,
        engine=getattr(plant_obj, "engine_used", None),
    )
    if metrics:
        result.metrics = evaluate(result)
    return result


def evaluate(result: RunResult) -> dict[str, Any]:
    """The metrics of a run: tracking errors, and for a circle the contouring figures."""
    tr, traj = result.trace, result.trajectory
    out = tracking_metrics(tr.t, tr.ref, tr.pos)
    if isinstance(traj, Circle):
        try:
            out.update(
                circle_metrics(
                    tr.t, tr.pos, period_s=traj.period_s, settle_s=traj.period_s, nominal_radius_m=traj.radius_m
                )
            )
        except ValueError as exc:  # too short: say so in the metrics rather than drop the keys
            out.update({"circular_deviation_m": None, "max_reversal_spike_m": None, "circle_metrics_note": str(exc)})
    else:
        out.update(step_metrics(tr.t, tr.ref, tr.pos))
    return out


def run_open_loop(
    force_n: np.ndarray,
    *,
    plant: str | Plant = "mujoco",
    params: Params | None = None,
    start_m: tuple[float, float] = (0.0, 0.0),
    engine: str = "auto",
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
    loop = make_loop(plant_obj, ForceDriver(force_n), len(force_n))
    plant_obj.run(loop, start_m)
    return loop.trace


__all__ = ["AnalyticPlant", "RunResult", "evaluate", "run", "run_open_loop"]
