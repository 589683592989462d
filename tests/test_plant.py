"""The MJCF plant: the model, the callbacks, and agreement with the analytic twin."""

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import xytable
from xytable.core.law import CompensatorLaw, Words
from xytable.engine.context import AxisSetup
from xytable.engine.errors import MujocoWarningError
from xytable.engine.faults import LawError
from xytable.engine.layout import USERDATA_WORDS
from xytable.engine.plants import MujocoPlant
from xytable.paths import Steps
from xytable.physics.model import check_model, load_model, model_path, substeps_per_sample
from xytable.physics.params import Params
from xytable.sim.laws import plant_friction
from xytable.sim.run import _pack, servo_setup
from xytable.sim.twin import compare_plants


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
    assert m.key("home").qpos.tolist() == [0.0, 0.0]


def test_userdata_is_reserved_from_python_not_in_the_physics_file():
    assert "nuserdata" not in model_path().read_text()
    assert load_model().nuserdata == 0
    assert load_model(nuserdata=USERDATA_WORDS).nuserdata == USERDATA_WORDS == MujocoPlant(Params()).model.nuserdata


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
    mujoco.mj_kinematics(plant.model, plant.data)
    x, y, _ = plant.data.site("tool").xpos
    assert (x, y) == pytest.approx(tuple(plant.data.qpos))


def test_mjcf_matches_same_discretization_twin_and_reports_fine_step():
    rep = compare_plants(duration_s=2.0)
    assert rep["max_position_deviation_m"] < 1e-12  # in fact, rounding level
    fine = rep["fine_step"]["max_position_deviation_m"]
    assert 1e-9 < fine < 1e-3  # the 250 us step has a real, bounded discretization error


def test_quantized_runs_agree_between_plants():
    a = xytable.run("steps", plant="mujoco", duration_s=1.0).trace
    b = xytable.run("steps", plant="analytic", duration_s=1.0).trace
    assert_allclose(a.pos, b.pos, atol=1e-6)


@dataclass(frozen=True)
class FailAt:
    """Raise at this sample (in Python: a division by zero); never, if negative."""

    sample: float = -1.0


def counting(ctx: Words, p: int, s: int, sig: int) -> float:
    """Counts the samples it is asked about in its state word; at ``FailAt.sample`` it divides by zero."""
    ctx[s] += 1.0
    return 0.0 if ctx[s] != ctx[p] + 1.0 else 1.0 / (ctx[s] - ctx[s])


def counter(fail_at: float = -1.0) -> CompensatorLaw:
    return CompensatorLaw(name="counting", kernel=counting, params=FailAt(fail_at), state_size=lambda _: 1, reads=())


def _setup(plant, comp, n):
    return servo_setup(plant, Steps(), n, plant_friction("karnopp", plant.params), (comp, comp))


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_controller_runs_once_per_sample_even_with_extra_forward_calls(engine):
    def forward_twice(m, d):  # as a renderer or a user would, with the callback installed
        mujoco.mj_forward(m, d)
        mujoco.mj_forward(m, d)
        forwards.append(d.time)

    forwards = []
    plant = MujocoPlant(Params(), engine=engine)
    setup = _setup(plant, counter(), 50)
    plant.run(setup, (0.0, 0.0), chunk_steps=3, between=forward_twice)
    assert plant.engine_used == engine
    assert len(forwards) == 17
    assert setup.ctx[_state_offset(setup)] == 50  # one compensator call per sample on X
    plain = MujocoPlant(Params(), engine=engine)
    ref = _setup(plain, counter(), 50)
    plain.run(ref, (0.0, 0.0))
    assert_array_equal(setup.rec, ref.rec)  # the extra calls changed nothing


def _state_offset(setup):
    from xytable.engine.layout import AXIS_X, CS

    return int(setup.ctx[int(setup.ctx[AXIS_X]) + CS])


def test_callback_exception_reaches_caller_and_callbacks_are_removed():
    plant = MujocoPlant(Params(), engine="python")
    setup = _setup(plant, counter(fail_at=10), 20)
    with pytest.raises(LawError, match="'counting' on X raised ZeroDivisionError") as info:
        plant.run(setup, (0.0, 0.0), chunk_steps=5)
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None
    assert plant.data.time == pytest.approx(15 * 250e-6)  # stopped at the end of the chunk where it failed
    assert np.count_nonzero(~np.isnan(setup.rec[:, 0])) == 10


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_callbacks_removed_after_a_normal_run(engine):
    xytable.run("circle", duration_s=0.05, metrics=False, engine=engine)
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None


@pytest.mark.parametrize("engine", ["python", "fast"])
def test_mujoco_warning_fails_the_run(engine):
    force = np.zeros((10, 2))
    force[3, 0] = np.nan  # run_open_loop refuses this; the step itself passes it to MuJoCo
    plant = MujocoPlant(Params(), engine=engine)
    fric = plant_friction("karnopp", plant.params)
    axes = tuple(AxisSetup(mass_kg=plant.mass_kg[i], friction=fric[i]) for i in range(2))
    with pytest.raises(MujocoWarningError, match="MuJoCo warned"):
        plant.run(_pack(plant, axes, force), (0.0, 0.0))
