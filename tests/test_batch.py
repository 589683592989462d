"""Many runs at once: batch results equal serial ones, on either engine."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from xytable.batch import run_batch
from xytable.control.none import NONE
from xytable.core.law import CompensatorLaw
from xytable.engine.faults import LawError
from xytable.physics.params import Params
from xytable.sim.run import run
from xytable.sim.scenario import Scenario

SPECS = [
    Scenario.from_names("circle", compensator="nn", duration_s=5.5),  # the loop's run-in and a revolution
    Scenario.from_names("steps", compensator="model", duration_s=1.0),
    Scenario.from_names(
        "circle", compensator="none", duration_s=4.0, params=Params().with_changes(controller={"kp_per_s": 12})
    ),
    Scenario.from_names("steps", compensator="nn", duration_s=1.0, amplitude_m=0.005),
]


def test_twin_batch_equals_serial():
    specs = [
        Scenario.from_names("circle", compensator=c, duration_s=5.5, plant="analytic") for c in ("nn", "none", "model")
    ]
    serial = [run(s) for s in specs]
    batch = run_batch(specs, workers=2)
    assert [r.engine for r in batch] == ["fast"] * 3
    for a, b in zip(serial, batch, strict=True):
        assert_array_equal(a.trace.pos, b.trace.pos)
        assert a.metrics == b.metrics


@pytest.mark.parametrize("engine", ["fast", "python"])
def test_batch_equals_serial(engine):
    specs = [dataclasses.replace(s, engine=engine) for s in SPECS]
    serial = [run(s) for s in specs]
    batch = run_batch(specs, workers=2)
    assert [r.engine for r in batch] == [engine] * len(specs)
    for a, b in zip(serial, batch, strict=True):
        assert (a.scenario, a.compensator, a.duration_s) == (b.scenario, b.compensator, b.duration_s)
        assert_array_equal(a.trace.pos, b.trace.pos)
        assert_array_equal(a.trace.u_c, b.trace.u_c)
        assert a.metrics == b.metrics
    assert not np.array_equal(batch[0].trace.pos[:4000], batch[2].trace.pos[:4000])  # really different runs


def _failing(ctx, p, s, sig):
    return 1.0 / 0.0


def test_batch_failure_names_the_run():
    with pytest.raises(ValueError, match="unstable with kp 4000"):  # refused when the scenario is made
        Scenario.from_names("circle", duration_s=1.0, params=Params().with_changes(controller={"kp_per_s": 4000.0}))
    law = CompensatorLaw(name="failing", kernel=_failing, params=NONE.params)
    bad = Scenario.from_names("circle", compensator=law, duration_s=1.0, metrics=False, engine="python")
    with pytest.raises(LawError, match="'failing' on X raised ZeroDivisionError") as info:  # it fails in the run
        run_batch([SPECS[1], bad], workers=2)
    assert any("batch run 1" in note for note in getattr(info.value, "__notes__", []))


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_worker_count_is_refused(workers):
    with pytest.raises(ValueError, match="workers"):
        run_batch(SPECS, workers=workers)


def test_bench_reports_every_method():
    out = subprocess.run(
        [sys.executable, "-m", "xytable.cli", "bench", "--quick", "--json"], capture_output=True, text=True, check=True
    )
    report = json.loads(out.stdout)
    methods = {
        "bare_mj_step",
        *(f"mujoco_{e}_{c}" for e in ("python", "fast") for c in ("nn", "none", "model", "lugre")),
        "mujoco_fast_nn_online",
        "mujoco_fast_none_observer",
        "mujoco_fast_none_kalman_friction",
        "mujoco_fast_none_kalman",
        "analytic_python_nn",
        "analytic_fast_nn",
        "analytic_fast_none",
        "peer_numpy_euler",
        "peer_solve_ivp",
        "gym_env_step",
        "gym_env_step_x10",
        "simulation_step",
        "vector_env_64",
        "vector_env_64_x10",
        "vector_env_64_compliant",
        "bare_mj_step_compliant",
        "compliant_fast_nn",
        "compliant_fast_none",
        "compliant_analytic_fast_nn",
    }
    assert set(report["methods"]) == methods
    compliant = report["compliant"]["ratio_to_bare_compliant"]  # to the compliant model's own bare step
    assert set(compliant) == {"compliant_fast_nn", "compliant_fast_none", "compliant_analytic_fast_nn"}
    assert all(v > 0 for v in compliant.values()) and report["compliant"]["target"] == {"compliant_fast_nn": 1.5}
    env = report["env"]
    for name in ("gym_env_step", "gym_env_step_x10", "simulation_step"):
        assert env[name]["env_steps_per_s"] > 0 and 0 < env[name]["ratio_to_fast_engine"] < 1.5, name
    assert env["gym_env_step_x10"]["env_steps_per_s"] < env["gym_env_step_x10"]["samples_per_s"]
    for name in ("vector_env_64", "vector_env_64_x10"):  # 64 tables a call: faster than one, whatever the load
        assert env[name]["samples_per_s"] > env["gym_env_step"]["samples_per_s"], name
    assert 0 < env["vector_env_64_compliant"]["ratio_to_rigid_vector_env"] < 1.5  # 8 physics steps a sample
    for name, m in report["methods"].items():
        assert m["us_per_step"] > 0 and m["realtime_factor"] > 0, name
    assert report["methods"]["bare_mj_step"]["ratio_to_bare"] == 1.0
    assert report["fast_vs_python_max_deviation_m"] == 0.0
    assert report["analytic_fast_vs_mujoco_max_deviation_m"] <= 1e-12
    for key in ("batch", "batch_twin", "batch_twin_metrics"):
        assert report[key]["workers"] >= 1 and report[key]["speedup"] > 0
    assert report["parallel_ceiling"]["speedup"] > 0
    assert set(report["estimator_extra_to_bare"]) == {"observer", "kalman", "kalman_friction"}
    assert set(report["targets"]) == {
        "mujoco_fast_nn",
        "mujoco_python_nn",
        "analytic_fast_nn",
        "mujoco_fast_lugre",
        "mujoco_fast_nn_online",
    }
