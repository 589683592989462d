"""The compliant table in the step-wise API and the Gymnasium environments: a step-wise run is the whole run,
the batched env is Gymnasium's SyncVectorEnv over the serial one, and MuJoCo's table is its twin, bit for bit."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence
from gymnasium.vector import AutoresetMode
from test_envs_vector import lockstep

import xytable
from xytable import Scenario
from xytable.engine.compliant_plants import CompliantPlant
from xytable.envs import OBSERVATION, OBSERVATION_MOTOR, XYTableEnv, XYTableVectorEnv

# a saturation limit cycle at 0.13 s below the gains that excite the screw's mode (which the scenario refuses)
DIVERGING = xytable.Params().with_changes(controller={"kv_rad_s": 1280.0, "kp_per_s": 40.0})
DRAWS = {"plant.scale": (0.7, 1.3), "plant.seed": (0, 1000), "plant.spread_pct": (0.0, 10.0)}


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


@pytest.mark.parametrize(
    ("mode", "kw", "settings"),
    [
        (AutoresetMode.NEXT_STEP, {"drive": "backlash-5um"}, {}),
        (AutoresetMode.SAME_STEP, {"drive": "backlash-8um", "feedback": "closed"}, {"action_repeat": 3}),
        (
            AutoresetMode.NEXT_STEP,
            {"feedback": "closed", "friction": "lugre", "motor_share": 0.5},
            {"observe_motor": True, "normalize": True, "dtype": "float32"},
        ),
        (AutoresetMode.NEXT_STEP, {"params": DIVERGING, "duration_s": 0.3}, {"action_repeat": 4}),
        (AutoresetMode.SAME_STEP, {"params": DIVERGING, "duration_s": 0.3, "feedback": "closed"}, {"action_repeat": 4}),
    ],
    ids=[
        "backlash-semi-closed",
        "backlash-closed-same-step",
        "lugre-closed-observe-motor",
        "diverging",
        "diverging-same",
    ],
)
def test_the_batched_compliant_env_is_gymnasiums_sync_vector_env_bit_for_bit(mode, kw, settings):
    s = _compliant(**kw)
    vec = XYTableVectorEnv(3, scenario=s, randomize=DRAWS, autoreset_mode=mode, **settings)
    one = [lambda: XYTableEnv(s, randomize=DRAWS, **settings)] * 3
    sync = gymnasium.vector.SyncVectorEnv(one, autoreset_mode=mode)
    first = vec.reset(seed=5), sync.reset(seed=5)
    assert data_equivalence(*first, exact=True)
    width = 12 if settings.get("observe_motor") else 10
    assert first[0][1]["motor_pos_m"].shape == (3, 2) and first[0][0].shape == (3, width)
    rng = np.random.default_rng(0)
    ends, errors = lockstep(vec, sync, 300, lambda: rng.uniform(-5, 5, (3, 2)))
    assert ends >= 3  # every table ended at least once: the autoresets were compared too
    assert (errors >= 3) == ("params" in kw)  # each diverging table at least once, with its reason
    vec.close()
    sync.close()


def test_the_serial_env_on_the_compliant_mujoco_table_is_its_twin_bit_for_bit():
    runs = []
    for plant in ("compliant", "compliant-analytic"):
        env = XYTableEnv(_compliant(plant, drive="backlash-5um", feedback="closed"), randomize=DRAWS, action_repeat=2)
        rng = np.random.default_rng(1)
        out = [env.reset(seed=3)]
        for _ in range(100):
            out.append(env.step(rng.uniform(-5, 5, 2)))
            if out[-1][2] or out[-1][3]:
                out.append(env.reset())
        runs.append(out)
        env.close()
    assert data_equivalence(*runs, exact=True)
    assert runs[0][-1][-1]["motor_pos_m"].shape == (2,) and runs[0][-1][0].shape == (10,)


def test_the_motor_position_in_the_info_and_the_observation_is_the_drive_record():
    env = XYTableEnv(_compliant(drive="backlash-5um"), action_repeat=5)
    seen = XYTableEnv(_compliant(drive="backlash-5um"), action_repeat=5, observe_motor=True, normalize=True)
    assert seen.observation_space.shape == (len(OBSERVATION) + len(OBSERVATION_MOTOR),) == (12,)
    env.reset(seed=0)
    seen.reset(seed=0)
    obs, _, _, _, info = env.step(np.zeros(2))
    wide, _, _, _, _ = seen.step(np.zeros(2))
    k = env.sim.samples_done - 1
    assert np.array_equal(info["motor_pos_m"], env.sim.result(metrics=False).drive.motor_pos_m[k])
    travel = env.params.table.travel_m
    assert np.array_equal(wide[-2:], info["motor_pos_m"] / travel) and np.array_equal(wide[:2], obs[:2] / travel)
    assert "motor_pos_m" not in XYTableEnv(_compliant(plant="analytic")).reset(seed=0)[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's advice on unbounded spaces
        check_env(seen, skip_render_check=True)
    with pytest.raises(xytable.InputError, match="observe_motor=True: the motor side is the compliant table's"):
        XYTableEnv(_compliant(plant="analytic"), observe_motor=True)
    with pytest.raises(xytable.InputError, match="observe_motor must be True or False, got 1"):
        XYTableEnv(_compliant(), observe_motor=1)


@pytest.mark.parametrize(
    ("scenario", "randomize", "message"),
    [
        ({}, {"plant.motor_share": (0.2, 0.4)}, r"randomize\['plant.motor_share'\]: the compliant plant's drive"),
        ({}, {"plant.drive": ("backlash-5um", "backlash-6um")}, r"randomize\['plant.drive'\]: the compliant"),
        (
            {"motor_share": 1.0},
            {"plant.ripple_pct": (0.0, 10.0)},
            r"randomize\['plant.ripple_pct'\]: on the compliant plant drift and ripple vary the guideways",
        ),
    ],
)
def test_draws_the_compliant_table_cannot_take_are_refused_by_key(scenario, randomize, message):
    with pytest.raises(xytable.InputError, match=message):
        XYTableEnv(_compliant(**scenario), randomize=randomize)
    XYTableEnv(_compliant(), randomize={"plant.ripple_pct": (0.0, 10.0)})  # the guideways' part varies


def test_the_deprecated_keywords_name_the_scenario_for_a_compliant_plant():
    with pytest.warns(DeprecationWarning), pytest.raises(xytable.InputError, match=r"plant 'compliant': the depr"):
        XYTableEnv(plant="compliant", duration_s=0.02)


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
