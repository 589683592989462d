"""The MJCF plant: the model, the callbacks, and agreement with the analytic twin."""

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose

import xytable
from xytable.loop import ForceDriver
from xytable.model import check_model, load_model, model_path, substeps_per_sample
from xytable.params import Params
from xytable.plant import MujocoPlant, MujocoWarningError
from xytable.sim import make_loop
from xytable.twin import compare_plants


def test_model_objects_and_compiled_values_equal_params():
    p = Params()
    m = load_model()
    assert (m.nbody, m.njnt, m.nu, m.nv) == (4, 2, 2, 2)
    assert [m.joint(i).name for i in range(2)] == ["x", "y"]
    assert_allclose(m.dof_armature, [p.armature_kg] * 2, rtol=1e-12)
    assert p.armature_kg == pytest.approx(1.41e-4 * (2 * np.pi / 0.02) ** 2)
    assert_allclose(m.actuator_gear[:, 0], [2 * np.pi / 0.02] * 2, rtol=1e-12)
    assert m.opt.timestep == 250e-6
    assert np.all(m.dof_damping == 0) and np.all(m.dof_frictionloss == 0)


def test_scene_loads_with_mujocos_own_loader():
    m = mujoco.MjModel.from_xml_path(str(model_path(scene=True)))
    assert m.ncam == 2 and m.site("tool").id >= 0


def test_edited_model_is_refused():
    m = load_model()
    m.dof_armature[0] *= 1.01
    with pytest.raises(ValueError, match="armature"):
        check_model(m, Params())


def test_changed_params_are_applied_to_the_compiled_model():
    p = Params().with_changes(table={"screw_lead_m": 0.01, "carriage_x_kg": 3.0})
    plant = MujocoPlant(p)
    assert plant.mass_kg == pytest.approx(p.axis_mass_kg)


def test_control_period_must_be_a_multiple_of_the_timestep():
    with pytest.raises(ValueError, match="whole multiple"):
        substeps_per_sample(load_model(), 300e-6)


def test_tool_site_follows_the_joints():
    plant = MujocoPlant(Params())
    xytable.run("circle", plant=plant, duration_s=0.1, metrics=False)
    x, y, _ = plant.tool_position
    assert (x, y) == pytest.approx((plant.x_position, plant.y_position))


def test_mjcf_matches_same_discretization_twin_and_reports_fine_step():
    rep = compare_plants(duration_s=2.0)
    assert rep["max_position_deviation_m"] <= 1e-6
    assert rep["max_position_deviation_m"] < 1e-12  # in fact, rounding level
    fine = rep["fine_step"]["max_position_deviation_m"]
    assert 1e-9 < fine < 1e-3  # the 250 us step has a real, bounded discretization error


def test_quantized_runs_agree_between_plants():
    a = xytable.run("steps", plant="mujoco", duration_s=1.0).trace
    b = xytable.run("steps", plant="analytic", duration_s=1.0).trace
    assert_allclose(a.pos, b.pos, atol=1e-6)


def _loop(plant, driver, n):
    return make_loop(plant, driver, n)


def test_controller_runs_once_per_step_even_with_extra_forward_calls():
    p = Params()
    plant = MujocoPlant(p)
    calls = []

    class Counting(ForceDriver):
        def observe(self, k, q, v, trace):
            calls.append(k)

    loop = _loop(plant, Counting(np.zeros((50, 2))), 50)
    forwards = []

    def forward_twice(m, d):  # as a renderer or a user would, with the callbacks installed
        mujoco.mj_forward(m, d)
        mujoco.mj_forward(m, d)
        forwards.append(d.time)

    plant.run(loop, (0.0, 0.0), chunk_steps=3, between=forward_twice)
    assert len(forwards) == 17
    assert calls == list(range(50))


def _run_raising(plant):
    class Boom(ForceDriver):
        def observe(self, k, q, v, trace):
            if k == 10:
                raise ZeroDivisionError("inside the callback")

    loop = _loop(plant, Boom(np.zeros((20, 2))), 20)
    plant.run(loop, (0.0, 0.0))


def test_callback_exception_reaches_caller_and_callbacks_are_removed():
    plant = MujocoPlant(Params())
    with pytest.raises(ZeroDivisionError, match="inside the callback"):
        _run_raising(plant)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None
    assert plant.data.time == pytest.approx(10 * 250e-6)  # stopped where it failed


def test_callbacks_removed_after_a_normal_run():
    xytable.run("circle", duration_s=0.05, metrics=False)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None


def test_mujoco_warning_fails_the_run():
    plant = MujocoPlant(Params())
    force = np.zeros((10, 2))

    class NaNDriver(ForceDriver):
        def command(self, k):
            return (float("nan"), 0.0) if k == 3 else (0.0, 0.0)

    loop = _loop(plant, NaNDriver(force), 10)
    with pytest.raises(MujocoWarningError, match="MuJoCo warned"):
        plant.run(loop, (0.0, 0.0))
