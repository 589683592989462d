"""Open-loop runs: either plant driven by a force profile, with no servo."""

from __future__ import annotations

import numpy as np

from xytable.core.validate import InputError
from xytable.engine.context import AxisSetup
from xytable.engine.plants import Plant, make_plant
from xytable.engine.trace import Trace
from xytable.physics.params import Params
from xytable.physics.variation import Variation
from xytable.sim.laws import PerAxis, plant_friction
from xytable.sim.run import _pack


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
        raise InputError(f"force_n must have shape (n, 2), got {force_n.shape}")
    if not np.all(np.isfinite(force_n)):
        raise InputError("force_n contains NaN or infinite values")
    plant_obj = make_plant(plant, params, engine=engine) if isinstance(plant, str) else plant
    fric = plant_friction(friction, params, variation)
    x, y = (AxisSetup(mass_kg=plant_obj.mass_kg[i], friction=fric[i], variation=variation) for i in range(2))
    setup = _pack(plant_obj, (x, y), force_n)
    plant_obj.run(setup, start_m)
    return Trace.from_record(setup.rec, setup.inp, servo=False)
