"""The MJCF plant checked against its analytic twin."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from xytable.engine.plants import AnalyticPlant, MujocoPlant, Plant
from xytable.paths import PATHS
from xytable.physics.params import Params
from xytable.physics.sensors import IDEAL
from xytable.sim.run import run

if TYPE_CHECKING:
    from xytable.engine.trace import Trace


def compare_plants(*, duration_s: float = 2.0, fine_substeps: int = 25, params: Params | None = None) -> dict[str, Any]:
    """Run the closed-loop circle, unquantized, on MuJoCo and on the twin; report the largest deviations.

    Top level: against the twin with MuJoCo's own discretization (the MJCF
    encodes the intended plant if these are at rounding level).  Under
    ``fine_step``: against the twin with ``fine_substeps`` substeps per 250 us
    (the discretization error of the 250 us step).  Under ``compiled``: the
    compiled twin against the compiled MuJoCo engine, on the paper's
    quantized loop with the network, every path.
    """
    params = (params or Params()).with_changes(controller={"sensors": IDEAL.name})
    fine = AnalyticPlant(params, fine_substeps=fine_substeps)  # refuses a bad count before anything runs

    def trace(plant: Plant) -> Trace:
        return run("circle", plant=plant, compensator="none", duration_s=duration_s, params=params, metrics=False).trace

    mj = trace(MujocoPlant(params))
    out: dict[str, Any] = {"duration_s": duration_s, "scenario": "circle", "quantized": False}
    out["compiled"] = compiled_twin_deviation(duration_s)
    for key, plant in (("same_step", AnalyticPlant(params)), ("fine_step", fine)):
        tw = trace(plant)
        dev = {
            "max_position_deviation_m": float(np.max(np.abs(mj.pos_m - tw.pos_m))),
            "max_velocity_deviation_m_s": float(np.max(np.abs(mj.vel_m_s - tw.vel_m_s))),
        }
        if key == "same_step":
            out.update(dev)
        else:
            out["fine_step"] = {**dev, "substeps_per_sample": fine_substeps}
    return out


def compiled_twin_deviation(duration_s: float) -> dict[str, Any]:
    """The compiled twin against the compiled MuJoCo engine: the largest position difference over every path."""
    worst = 0.0
    twin, mj = AnalyticPlant(Params(), engine="fast"), MujocoPlant(Params(), engine="fast")
    for path in PATHS.names():
        a, b = (run(path, compensator="nn", plant=p, duration_s=duration_s, metrics=False) for p in (twin, mj))
        worst = max(worst, float(np.max(np.abs(a.trace.pos_m - b.trace.pos_m))))
    return {"max_position_deviation_m": worst, "compensator": "nn", "paths": list(PATHS.names()), "engine": a.engine}
