"""The compliant table in ``xytable bench``: the loop's cost against MuJoCo's bare ``mj_step`` of the same
model, which takes 8 physics steps a sample (its axial mode needs them), so its ratios are to that bare step."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import mujoco

from xytable.engine.compliant_plants import CompliantPlant, CompliantTwin
from xytable.physics.params import Params
from xytable.sim.run import run

TARGET = 1.5  # compliant_fast_nn at most this many times the bare mj_step of the compliant model (issue 42)
BARE = "bare_mj_step_compliant"


def compliant_methods(duration_s: float) -> dict[str, tuple[float, Callable[[], Any]]]:
    """name -> (simulated seconds, the call to time): the circle under the network and without, with 5 um of
    backlash, on MuJoCo and on the twin; and the bare step of the model they run."""
    params = Params()
    plant = CompliantPlant(params, drive_name="backlash-5um", engine="fast")
    m, d = plant.model, plant.data
    steps = round(duration_s / m.opt.timestep)

    def bare() -> None:
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, steps)

    circle = partial(run, "circle", duration_s=duration_s, metrics=False, drive="backlash-5um")
    twin = CompliantTwin(params, drive_name="backlash-5um", engine="fast")
    return {
        BARE: (duration_s, bare),
        "compliant_fast_nn": (duration_s, partial(circle, compensator="nn", plant=plant)),
        "compliant_fast_none": (duration_s, partial(circle, compensator="none", plant=plant)),
        "compliant_analytic_fast_nn": (duration_s, partial(circle, compensator="nn", plant=twin)),
    }


def compliant_summary(methods: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Each compliant method's time per sample over the compliant model's bare step, and the target."""
    bare = methods[BARE]["us_per_step"]
    ratios = {k: v["us_per_step"] / bare for k, v in methods.items() if k.startswith("compliant")}
    return {"ratio_to_bare_compliant": ratios, "target": {"compliant_fast_nn": TARGET}}


def format_compliant(summary: dict[str, Any]) -> list[str]:
    r = summary["ratio_to_bare_compliant"]
    target = summary["target"]["compliant_fast_nn"]
    met = "met" if r["compliant_fast_nn"] <= target else "NOT met"
    return [
        "the compliant table (8 physics steps a sample), x its own bare mj_step: "
        + ", ".join(f"{k} {v:.2f}" for k, v in r.items())
        + f"  (compliant_fast_nn target <= {target}x: {met})"
    ]
