"""The README's robustness claims, on the default circle and on circles nobody tuned for.

Each G is the mean of 8 seeded repeats (start phase, grid offsets): with the paper's sensors one run is one
sample of a chaotic loop.
"""

import numpy as np
import pytest

from xytable.batch import repeat_specs, run_batch
from xytable.report.robustness import CASES, COMPENSATORS
from xytable.sim.scenario import Scenario

BY_NAME = {c.name: c for c in CASES}
REPEATS = 8


def on_twin(spec):
    """The claims are the compensator's, so they run on the analytic twin: the same loop (`xytable bench`: within
    3e-16 m of MuJoCo over 4 s; on the slow circle its 21 means equal MuJoCo's to 0.1 um) in two thirds of the
    time.  A law that MuJoCo computes itself, on either axis, stays on MuJoCo."""
    return spec if any(law.native for law in spec.friction) else spec.replace(**{"plant.model": "analytic"})


def deviations(case_names, **path_params):
    """G in um for each (plant case, compensator) on one circle, the mean over the repeats."""
    keys, specs = [], []
    for name in case_names:
        c = BY_NAME[name]
        for comp_name, comp in COMPENSATORS.items():
            keys.append((name, comp_name))
            path = {f"path.{k}": v for k, v in path_params.items()}
            spec = on_twin(Scenario().replace(**c.changes, **comp, **path))
            specs += repeat_specs(spec, REPEATS)
    g = [r.metrics["circular_deviation_m"] * 1e6 for r in run_batch(specs)]
    return {k: float(np.mean(g[i * REPEATS : (i + 1) * REPEATS])) for i, k in enumerate(keys)}


FRICTION_PLANTS = ["karnopp", "lugre", "mujoco-lugre", "friction +20%", "friction -20%", "drift", "ripple"]


def test_on_the_default_circle_the_network_is_the_nominal_model_and_helps_least_on_less_friction():
    g = deviations(FRICTION_PLANTS)
    cut = {p: 1 - g[p, "nn"] / g[p, "none"] for p in FRICTION_PLANTS}
    for p in FRICTION_PLANTS:
        assert g[p, "nn"] == pytest.approx(g[p, "model"], rel=0.05)
        assert 0.2 < cut[p] < 0.9
    assert cut["friction -20%"] == min(cut.values())
    assert cut["friction +20%"] == max(cut.values())


@pytest.mark.parametrize(("radius_m", "frequency_hz"), [(0.05, 0.8), (0.02, 1.0)])
def test_on_faster_circles_it_helps_except_with_less_friction(radius_m, frequency_hz):
    g = deviations(FRICTION_PLANTS, radius_m=radius_m, frequency_hz=frequency_hz)
    for p in FRICTION_PLANTS:
        if p == "friction -20%" and radius_m == 0.02:
            assert g[p, "nn"] == pytest.approx(g[p, "none"], rel=0.05)  # no help at all
        else:
            assert g[p, "nn"] < 0.85 * g[p, "none"]  # drift on the small circle: 230 -> 190 um


def test_on_a_slow_circle_it_makes_things_worse_unless_the_friction_is_heavier():
    g = deviations(FRICTION_PLANTS, radius_m=0.15, frequency_hz=0.2)
    for p in FRICTION_PLANTS:
        assert (g[p, "nn"] < g[p, "none"]) == (p == "friction +20%")
