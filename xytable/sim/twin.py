"""The MJCF plant checked against its analytic twin."""

from __future__ import annotations

from typing import Any

import numpy as np

from xytable.engine.plants import AnalyticPlant, MujocoPlant
from xytable.physics.params import Params
from xytable.sim.run import run


def compare_plants(*, duration_s: float = 2.0, fine_substeps: int = 25, params: Params | None = None) -> dict[str, Any]:
    """Run the closed-loop circle, unquantized, on MuJoCo and on the twin; report the largest deviations.

    Top level: against the twin with MuJoCo's own discretization (the MJCF
    encodes the intended plant if these are at rounding level).  Under
    ``fine_step``: against the twin with ``fine_substeps`` substeps per 250 us
    (the discretization error of the 250 us step).
    """
    params = (params or Params()).with_changes(controller={"quantize": False})
    fine = AnalyticPlant(params, fine_substeps=fine_substeps)  # refuses a bad count before anything runs
    kw = {"compensator": "none", "duration_s": duration_s, "params": params, "metrics": False}
    mj = run("circle", plant=MujocoPlant(params), **kw).trace
    out: dict[str, Any] = {"duration_s": duration_s, "scenario": "circle", "quantized": False}
    for key, plant in (("same_step", AnalyticPlant(params)), ("fine_step", fine)):
        tw = run("circle", plant=plant, **kw).trace
        dev = {
            "max_position_deviation_m": float(np.max(np.abs(mj.pos - tw.pos))),
            "max_velocity_deviation_m_s": float(np.max(np.abs(mj.vel - tw.vel))),
        }
        if key == "same_step":
            out.update(dev)
        else:
            out["fine_step"] = {**dev, "substeps_per_sample": fine_substeps}
    return out
