"""The compliant table in the step-wise API and the Gymnasium environments: a step-wise run is the whole run,
the batched env is Gymnasium's SyncVectorEnv over the serial one, and MuJoCo's table is its twin, bit for bit."""

import numpy as np
import pytest

import xytable
from xytable import Scenario
from xytable.engine.compliant_plants import CompliantPlant


def _compliant(plant="compliant-analytic", **kw):
    return Scenario.from_names("circle", plant=plant, metrics=False, **{"duration_s": 0.03, **kw})


@pytest.mark.parametrize("engine", ["fast", "python"])
@pytest.mark.parametrize("plant", ["compliant", "compliant-analytic"])
def test_a_step_wise_run_of_the_compliant_table_is_its_whole_run(plant, engine):
    s = _compliant(plant, drive="backlash-5um", feedback="closed", engine=engine, duration_s=0.02)
    whole = xytable.run(s)
    with xytable.Simulation(s) as sim:
        sim.step_samples(1)
        while not sim.done:
            sim.step_samples(7)
        stepped = sim.result(metrics=False)
    assert stepped.engine == whole.engine == engine
    for name in ("pos_m", "vel_m_s", "u_c_n", "friction_n"):
        assert np.array_equal(getattr(stepped.trace, name), getattr(whole.trace, name)), name
    for name in ("motor_pos_m", "motor_vel_m_s", "motor_friction_n", "screw_force_n"):
        assert np.array_equal(getattr(stepped.drive, name), getattr(whole.drive, name)), name


def test_an_action_moves_the_compliant_table_as_it_moves_the_rigid_one():
    with xytable.Simulation(_compliant()) as still, xytable.Simulation(_compliant()) as pushed:
        still.step_samples(40)
        pushed.step((20.0, -20.0))  # N, held
        pushed.step_samples(39)
        a, b = still.state, pushed.state
        assert b.action_n.tolist() == [20.0, -20.0] and a.action_n.tolist() == [0.0, 0.0]
        assert b.pos_m[0] > a.pos_m[0] and b.pos_m[1] < a.pos_m[1]


def test_one_open_simulation_at_a_time_on_a_compliant_mujoco_plant_object():
    plant = CompliantPlant(xytable.Params())
    s = _compliant(plant)
    with xytable.Simulation(s) as sim:
        sim.step_samples(4)
        with pytest.raises(xytable.InputError, match="this CompliantPlant is stepped by another open Simulation"):
            xytable.Simulation(s)
        with pytest.raises(xytable.InputError, match="this CompliantPlant is stepped by another open Simulation"):
            xytable.run(s)
    xytable.Simulation(s).close()  # closed: the plant is free again
