"""The MJCF plant: the model, the callbacks, and agreement with the analytic twin."""

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import xytable
from xytable.controller import AxisServo, NoCompensator
from xytable.fast import FastUnavailable
from xytable.loop import ForceDriver, ServoDriver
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
    assert m.ncam == 3 and m.site("tool").id >= 0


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


class Counting:
    """A compensator that records the samples it is asked about (and can fail on one)."""

    name = "counting"

    def __init__(self, fail_at=None):
        self.calls = 0
        self.fail_at = fail_at

    def reset(self):
        self.calls = 0

    def __call__(self, v_meas):
        if self.calls == self.fail_at:
            raise ZeroDivisionError("inside the callback")
        self.calls += 1
        return 0.0


def _servo_loop(plant, comp, n):
    p = plant.params
    axes = tuple(
        AxisServo(params=p.controller, mass_kg=m, force_limit_n=p.force_limit_n, compensator=c)
        for m, c in zip(p.axis_mass_kg, (comp, NoCompensator()), strict=True)
    )
    return make_loop(plant, ServoDriver(axes=axes, ref=np.zeros((n, 2))), n)


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_controller_runs_once_per_sample_even_with_extra_forward_calls(engine):
    def forward_twice(m, d):  # as a renderer or a user would, with the callback installed
        mujoco.mj_forward(m, d)
        mujoco.mj_forward(m, d)
        forwards.append(d.time)

    forwards = []
    plant = MujocoPlant(Params(), engine="python")
    comp = Counting()
    loop = _servo_loop(plant, comp, 50)
    plant.run(loop, (0.0, 0.0), chunk_steps=3, between=forward_twice)
    assert len(forwards) == 17
    assert comp.calls == 50
    plain = MujocoPlant(Params(), engine=engine)
    ref_loop = _servo_loop(plain, NoCompensator(), 50)
    plain.run(ref_loop, (0.0, 0.0))
    assert_array_equal(loop.trace.pos, ref_loop.trace.pos)  # the extra calls changed nothing


def test_callback_exception_reaches_caller_and_callbacks_are_removed():
    plant = MujocoPlant(Params(), engine="python")
    loop = _servo_loop(plant, Counting(fail_at=10), 20)
    with pytest.raises(ZeroDivisionError, match="inside the callback"):
        plant.run(loop, (0.0, 0.0), chunk_steps=5)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None
    assert plant.data.time == pytest.approx(15 * 250e-6)  # stopped at the end of the chunk where it failed
    assert len(loop.rows) == 10


def test_custom_compensator_needs_the_python_engine():
    plant = MujocoPlant(Params(), engine="fast")
    with pytest.raises(FastUnavailable, match="Counting"):
        plant.run(_servo_loop(plant, Counting(), 5), (0.0, 0.0))
    auto = MujocoPlant(Params())
    with pytest.warns(RuntimeWarning, match="Python engine"):
        auto.run(_servo_loop(auto, Counting(), 5), (0.0, 0.0))
    assert auto.engine_used == "python"


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_callbacks_removed_after_a_normal_run(engine):
    xytable.run("circle", duration_s=0.05, metrics=False, engine=engine)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_mujoco_warning_fails_the_run(engine):
    force = np.zeros((10, 2))
    force[3, 0] = np.nan  # run_open_loop refuses this; the loop itself passes it to MuJoCo
    plant = MujocoPlant(Params(), engine=engine)
    with pytest.raises(MujocoWarningError, match="MuJoCo warned"):
        plant.run(make_loop(plant, ForceDriver(force), 10), (0.0, 0.0))
