"""A finished run, and the metrics that apply to its path."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from xytable.analysis.contour import contour_metrics
from xytable.analysis.metrics import circle_metrics, step_metrics, tracking_metrics
from xytable.core import provenance
from xytable.core.validate import InputError
from xytable.engine.trace import DriveTrace, Trace
from xytable.paths import Path
from xytable.paths.families import CircleFamily, StepsFamily
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim import learned
from xytable.sim.run_in import RunIn, run_in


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
    window: RunResult | None = None  # a streamed run's last whole periods, in memory: its metrics and figures
    scenario_digest: str = ""  # the digest of the Scenario it ran (Scenario.digest), as its outputs name it
    drive: DriveTrace | None = None  # the compliant plants' motor side (trace.npz holds it too); None: rigid
    drive_options: dict[str, Any] | None = None  # the compliant plants' drive, feedback and split, as they ran
    # What its learning compensators learned at each whole period of the path: {"t_s": (k,), name: (k, 2)};
    # None for a run whose laws learn nothing, or one not run whole (streamed, step-wise)
    learned_per_period: dict[str, np.ndarray] | None = None

    @property
    def learned(self) -> dict[str, dict[str, float | None]]:
        """What its learning compensators learned by the end, by name and axis: ``{"theta": {"x": .., "y": ..}}``
        (:attr:`CompensatorLaw.reports <xytable.core.law.CompensatorLaw>`); {} for laws that learn nothing."""
        return learned.at_end(self.compensator_laws, self.compensator_states)

    @property
    def run_in(self) -> RunIn:
        """The run-in the path's metrics leave out, from the loop (:mod:`xytable.sim.run_in`)."""
        return run_in(self.path, self.params)

    @property
    def scenario(self) -> str:
        return self.path.name

    def to_dataframe(self) -> Any:
        """The trace as a pandas DataFrame: a row per sample, unit-suffixed columns (``t_s``, ``x_pos_m``,
        ``y_friction_n``, ...; on the compliant table ``x_motor_pos_m`` and the rest of :attr:`drive` too).
        pandas is imported here, not by a run."""
        import pandas as pd

        drive = self.drive.columns() if self.drive is not None else {}  # the compliant table's motor side
        return pd.DataFrame({**self.trace.columns(), **drive})

    def stamp(self, scenario_file: Any = None) -> dict[str, Any]:
        """The ``schema_version`` and ``provenance`` its outputs carry: the versions, the scenario's digest,
        ``scenario_file`` (where the scenario was read from, if it was) and the sample time."""
        return provenance.stamp(
            scenario_digest=self.scenario_digest, scenario_file=scenario_file, sample_s=self.params.controller.sample_s
        )

    def describe(self) -> dict[str, Any]:
        return {
            "scenario": self.path.name,
            "compensator": self.compensator,
            "friction": self.friction,
            "plant": self.plant,
            "engine": self.engine,
            "duration_s": self.duration_s,
            "path": self.path.describe(),
            "servo": [_servo(c, self.params.table.screw_lead_m) for c in self.params.axis_controllers],
            "friction_params": None
            if self.friction_laws is None
            else [{"law": law.name, **dataclasses.asdict(law.params)} for law in self.friction_laws],
            "variation": None if self.variation is None else dataclasses.asdict(self.variation),
            **({"drive": self.drive_options} if self.drive_options is not None else {}),
        }


def _servo(c: Any, screw_lead_m: float) -> dict[str, Any]:
    """A servo's fields, and the codes its sensor model reads (a user's 16-bit converter: 1/16 of the fields')."""
    codes = {"position_code_m": c.position_code_m(screw_lead_m), "velocity_code_m_s": c.velocity_code_m_s(screw_lead_m)}
    return {**dataclasses.asdict(c), **codes}


def evaluate(result: RunResult) -> dict[str, Any]:
    """The metrics of a run: each family its path names; the others listed under ``skipped`` with why."""
    tr, path = result.trace, result.path
    settle = result.run_in
    out: dict[str, Any] = tracking_metrics(tr.t_s, tr.ref_m, tr.pos_m)
    out["steady"] = tracking_metrics(tr.t_s, tr.ref_m, tr.pos_m, from_s=settle.s) if tr.t_s[-1] >= settle.s else None
    out["run_in"] = settle.describe()
    skipped: dict[str, str] = {}
    try:
        contour = contour_metrics(
            tr.t_s,
            tr.ref_m,
            tr.pos_m,
            from_s=settle.s,
            period_s=path.period_s,
            corners=path.corners(),
            distance=path.distance_m,
        )
        out.update(contour)
    except InputError as exc:
        skipped["contour"] = str(exc)
    circle, steps = path.family(CircleFamily), path.family(StepsFamily)
    if circle is not None:
        try:
            circle_kw = {"period_s": circle.period_s, "settle_s": settle.s, "nominal_radius_m": circle.nominal_radius_m}
            out.update(circle_metrics(tr.t_s, tr.pos_m, **circle_kw))
        except InputError as exc:  # too short: say so in the metrics rather than drop the keys
            out.update({"circular_deviation_m": None, "max_reversal_spike_m": None, "circle_metrics_note": str(exc)})
    else:
        skipped["circle"] = f"circular deviation and reversal spikes apply to the circle path, not {path.name}"
    if steps is not None:
        try:
            out.update(step_metrics(tr.t_s, tr.ref_m, tr.pos_m, interval_s=steps.interval_s))
        except InputError as exc:  # a step-wise run stopped early: say so, as for the circle
            out.update({"step_settling_error_m": None, "steps_metrics_note": str(exc)})
    else:
        skipped["steps"] = f"step settling errors apply to the steps path, not {path.name}"
    out["skipped"] = skipped
    if result.learned:
        out["learned"] = result.learned
    return out
